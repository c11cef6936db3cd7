//! `tune --write`: the choice put into the scene file as the user wrote it — only numbers and the
//! integrator's name change, comments and layout stay. The clock fields (`sample_rate`,
//! `integrator`, `substeps`) are set, and every `ka` and `za` is rescaled to the new rate so that
//! the file still describes the same springs. The edited text is parsed back and must be the
//! tuned scene exactly, or nothing is written.

use std::ops::Range;
use std::path::Path;

use mass_spring_scene::{SceneFile, parse, retimed_ka, retimed_za};

/// A token of RON text: what the edit needs to find fields and their values.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    Ident,
    Number,
    Str,
    Open,
    Close,
    Comma,
    Colon,
    Other,
}

/// The tokens of `text` (comments and whitespace dropped), each with its byte range.
fn tokens(text: &str) -> Vec<(Kind, Range<usize>)> {
    let bytes = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        let start = i;
        match c {
            b' ' | b'\t' | b'\r' | b'\n' => {
                i += 1;
                continue;
            }
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            b'/' if bytes.get(i + 1) == Some(&b'*') => {
                // RON's block comments nest.
                let mut depth = 0;
                while i < bytes.len() {
                    if bytes[i..].starts_with(b"/*") {
                        depth += 1;
                        i += 2;
                    } else if bytes[i..].starts_with(b"*/") {
                        depth -= 1;
                        i += 2;
                        if depth == 0 {
                            break;
                        }
                    } else {
                        i += 1;
                    }
                }
                continue;
            }
            b'"' => {
                i += 1;
                while i < bytes.len() && bytes[i] != b'"' {
                    i += if bytes[i] == b'\\' { 2 } else { 1 };
                }
                i += 1;
                out.push((Kind::Str, start..i.min(bytes.len())));
                continue;
            }
            b'(' | b'[' | b'{' => out.push((Kind::Open, i..i + 1)),
            b')' | b']' | b'}' => out.push((Kind::Close, i..i + 1)),
            b',' => out.push((Kind::Comma, i..i + 1)),
            b':' => out.push((Kind::Colon, i..i + 1)),
            b'0'..=b'9' | b'-' | b'+' | b'.' => {
                i += 1;
                while i < bytes.len() {
                    let d = bytes[i];
                    let exponent_sign =
                        (d == b'-' || d == b'+') && matches!(bytes[i - 1], b'e' | b'E');
                    if d.is_ascii_alphanumeric() || d == b'.' || d == b'_' || exponent_sign {
                        i += 1;
                    } else {
                        break;
                    }
                }
                out.push((Kind::Number, start..i));
                continue;
            }
            c if c.is_ascii_alphabetic() || c == b'_' => {
                while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                    i += 1;
                }
                out.push((Kind::Ident, start..i));
                continue;
            }
            _ => out.push((Kind::Other, i..i + 1)),
        }
        i += 1;
    }
    out
}

/// Line of byte `at` (1-based), for messages.
fn line(text: &str, at: usize) -> usize {
    text[..at].bytes().filter(|&b| b == b'\n').count() + 1
}

/// A top-level field: the range of its name and of its value, and whether a comma follows.
struct Field {
    name: Range<usize>,
    value: Range<usize>,
    comma: Option<usize>,
}

/// The fields of the outermost structure.
fn top_level(text: &str, tokens: &[(Kind, Range<usize>)]) -> Vec<(String, Field)> {
    let mut fields = Vec::new();
    let mut depth = 0;
    let mut k = 0;
    while k < tokens.len() {
        let (kind, range) = (&tokens[k].0, tokens[k].1.clone());
        match kind {
            Kind::Open => depth += 1,
            Kind::Close => depth -= 1,
            Kind::Ident if depth == 1 && tokens.get(k + 1).is_some_and(|t| t.0 == Kind::Colon) => {
                // The value: every token up to the comma (or the close) at this depth.
                let first = k + 2;
                let mut end = first;
                let mut inner = 0;
                while end < tokens.len() {
                    match tokens[end].0 {
                        Kind::Open => inner += 1,
                        Kind::Close if inner == 0 => break,
                        Kind::Close => inner -= 1,
                        Kind::Comma if inner == 0 => break,
                        _ => {}
                    }
                    end += 1;
                }
                if end > first {
                    let value = tokens[first].1.start..tokens[end - 1].1.end;
                    let comma = tokens
                        .get(end)
                        .filter(|t| t.0 == Kind::Comma)
                        .map(|t| t.1.start);
                    fields.push((
                        text[range.clone()].to_string(),
                        Field {
                            name: range,
                            value,
                            comma,
                        },
                    ));
                }
                k = end;
                continue;
            }
            _ => {}
        }
        k += 1;
    }
    fields
}

/// `text` with the clock fields set and every `ka`/`za` rescaled from `from_rate` to `to_rate`
/// (model steps per second).
fn edited(
    text: &str,
    sample_rate: f32,
    integrator: &str,
    substeps: u32,
    from_rate: f64,
    to_rate: f64,
) -> Result<String, String> {
    let tokens = tokens(text);
    let fields = top_level(text, &tokens);
    let field = |name: &str| fields.iter().find(|(n, _)| n == name).map(|(_, f)| f);
    // Edits as (range replaced, new text), applied from the end.
    let mut edits: Vec<(Range<usize>, String)> = Vec::new();
    let rate = field("sample_rate").ok_or("it has no top-level sample_rate field")?;
    edits.push((rate.value.clone(), format!("{sample_rate:?}")));
    // A field the file leaves out is written after `sample_rate`, on a line of its own.
    let line_start = text[..rate.name.start].rfind('\n').map_or(0, |i| i + 1);
    let indent: String = text[line_start..rate.name.start]
        .chars()
        .take_while(|c| c.is_whitespace())
        .collect();
    let mut added = String::new();
    let mut set = |name: &str, value: String, default: bool| match field(name) {
        Some(f) => edits.push((f.value.clone(), value)),
        None if default => {}
        None => added.push_str(&format!("\n{indent}{name}: {value},")),
    };
    set(
        "integrator",
        format!("\"{integrator}\""),
        integrator == "leapfrog",
    );
    set("substeps", substeps.to_string(), substeps == 1);
    if !added.is_empty() {
        match rate.comma {
            Some(comma) => edits.push((comma + 1..comma + 1, added)),
            None => edits.push((rate.value.end..rate.value.end, format!(",{added}"))),
        }
    }
    let ratio = from_rate / to_rate;
    if ratio != 1.0 {
        for k in 0..tokens.len() {
            let (kind, range) = (&tokens[k].0, &tokens[k].1);
            let key = &text[range.clone()];
            if *kind != Kind::Ident || !(key == "ka" || key == "za") {
                continue;
            }
            if tokens.get(k + 1).is_none_or(|t| t.0 != Kind::Colon) {
                continue;
            }
            let value = tokens
                .get(k + 2)
                .filter(|t| t.0 == Kind::Number)
                .ok_or_else(|| {
                    format!(
                        "line {}: {key} is not a plain number: cannot rescale it",
                        line(text, range.start)
                    )
                })?;
            let old: f32 = text[value.1.clone()]
                .replace('_', "")
                .parse()
                .map_err(|_| format!("line {}: {key} is not a number", line(text, range.start)))?;
            let new = if key == "ka" {
                retimed_ka(old, ratio)
            } else {
                retimed_za(old, ratio)
            };
            edits.push((value.1.clone(), format!("{new:?}")));
        }
    }
    edits.sort_by_key(|(r, _)| std::cmp::Reverse(r.start));
    let mut out = text.to_string();
    for (range, new) in edits {
        out.replace_range(range, &new);
    }
    Ok(out)
}

/// Writes the choice into the scene file at `path` (its text `text`, parsed as `file`): refused
/// with a message, and nothing written, if the edit cannot be made exactly. Returns what
/// changed, for the user.
pub fn write_choice(
    path: &Path,
    text: &str,
    file: &SceneFile,
    sample_rate: f32,
    integrator: &str,
    substeps: u32,
) -> Result<String, String> {
    let name = path.display().to_string();
    let wanted = file.retimed(sample_rate, substeps, integrator);
    if wanted == *file {
        return Ok(format!(
            "{name}: already the cheapest configuration; left as it is"
        ));
    }
    let refuse = |why: String| format!("{name}: --write refused, the file is unchanged: {why}");
    let new = edited(
        text,
        sample_rate,
        integrator,
        substeps,
        file.model_rate(),
        wanted.model_rate(),
    )
    .map_err(refuse)?;
    let written =
        parse(&new, &name).map_err(|e| refuse(format!("the edit would not parse: {e}")))?;
    if written != wanted {
        return Err(refuse(
            "the edited text does not read back as the tuned scene (a field this edit does not know?)"
                .into(),
        ));
    }
    let temporary = path.with_extension("ron.tune-partial");
    std::fs::write(&temporary, &new).map_err(|e| refuse(e.to_string()))?;
    std::fs::rename(&temporary, path).map_err(|e| {
        let _ = std::fs::remove_file(&temporary);
        refuse(e.to_string())
    })?;
    let rescaled = file.algorithmic_parameters().len();
    let mut said = format!(
        "{name}: wrote integrator \"{integrator}\", sample_rate {sample_rate}, substeps {substeps}"
    );
    if rescaled > 0 && file.model_rate() != wanted.model_rate() {
        said.push_str(&format!(
            "; {rescaled} ka/za value{} rescaled to keep their k and z",
            if rescaled == 1 { "" } else { "s" }
        ));
    }
    Ok(said)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCENE: &str = "// A spring, and a comment that says sample_rate: 5.0 and ka: 1.0.
(
    dimension: 1,
    sample_rate: 1000.0, // Fe
    masses: [
        (name: \"wall\", fixed: true, position: (0.0)),
        (name: \"bob\", position: (1.1)),
    ],
    /* block /* nested */ comment */
    links: [(a: \"wall\", b: \"bob\", ka: 0.004, za: 2e-4, rest_length: 1.0)],
)
";

    #[test]
    fn the_choice_is_written_with_the_comments_and_the_layout_kept() {
        let file = parse(SCENE, "s").unwrap();
        // Half the rate: Ka × 4, Za × 2; the integrator and substeps were defaults.
        let new = edited(SCENE, 500.0, "rk4", 3, 1000.0, 1500.0).unwrap();
        let expected = SCENE
            .replace(
                "sample_rate: 1000.0, // Fe",
                "sample_rate: 500.0,\n    integrator: \"rk4\",\n    substeps: 3, // Fe",
            )
            .replace(
                "ka: 0.004",
                &format!("ka: {:?}", retimed_ka(0.004, 1000.0 / 1500.0)),
            )
            .replace(
                "za: 2e-4",
                &format!("za: {:?}", retimed_za(2e-4, 1000.0 / 1500.0)),
            );
        assert_eq!(new, expected);
        assert_eq!(parse(&new, "s").unwrap(), file.retimed(500.0, 3, "rk4"));
        // Fields already there are replaced where they are.
        let again = edited(&new, 250.0, "leapfrog", 1, 1500.0, 250.0).unwrap();
        assert!(again.contains(
            "sample_rate: 250.0,\n    integrator: \"leapfrog\",\n    substeps: 1, // Fe"
        ));
        assert!(
            again.starts_with("// A spring, and a comment that says sample_rate: 5.0 and ka: 1.0.")
        );
        let tuned = parse(&new, "s").unwrap();
        assert_eq!(
            parse(&again, "s").unwrap(),
            tuned.retimed(250.0, 1, "leapfrog")
        );
    }

    #[test]
    fn a_value_that_is_not_a_number_is_refused() {
        let text = SCENE.replace("ka: 0.004", "ka: Some(0.004)");
        let e = edited(&text, 500.0, "rk4", 1, 1000.0, 500.0).unwrap_err();
        assert_eq!(e, "line 10: ka is not a plain number: cannot rescale it");
    }
}
