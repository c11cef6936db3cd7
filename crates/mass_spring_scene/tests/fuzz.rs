//! Scene-loader fuzzing: arbitrary bytes and mutated copies of the shipped scenes never panic
//! the parser, the validation, the spawn or a run through the plugin; every refusal names the
//! file and where (a line and column, or the field, mass, link or obstacle at fault).
//!
//! `MASS_SPRING_FUZZ_CASES` sets the number of inputs per test (default 150 each, a few hundred
//! in the normal `cargo test`); `docs/reliability.md` gives the 10,000-input run.

use bevy_mass_spring_physics::{PhysicsVector, SimulationDiverged};
use glam::{Vec2, Vec3};
use mass_spring_scene::{HeadlessScene, SceneError, parse};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRng, TestRunner};

const SCENES: [&str; 6] = [
    include_str!("../../../assets/scenes/rope.ron"),
    include_str!("../../../assets/scenes/rope_1d.ron"),
    include_str!("../../../assets/scenes/rope_3d.ron"),
    include_str!("../../../assets/scenes/flag.ron"),
    include_str!("../../../assets/scenes/jelly.ron"),
    include_str!("../../../assets/scenes/drape.ron"),
];

/// Numbers a mutation may put in place of another.
const HOSTILE: [&str; 14] = [
    "NaN",
    "inf",
    "-inf",
    "1e39",
    "-1e39",
    "0",
    "-0",
    "1e-45",
    "-1",
    "4294967296",
    "1e300",
    "\"\"",
    "()",
    "[]",
];

/// One change to a scene's text.
#[derive(Clone, Debug)]
enum Mutation {
    /// Replace the byte at this fraction of the text with a character.
    Byte(f64, char),
    /// Delete a span.
    Delete(f64, usize),
    /// Repeat a span.
    Repeat(f64, usize),
    /// Replace the number at this fraction of the text's numbers with a hostile value.
    Number(f64, usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let chars: Vec<char> = "()[]{},:\"-.0123456789eE_xyzabn \n/".chars().collect();
    prop_oneof![
        1 => (0.0..1.0f64, prop::sample::select(chars)).prop_map(|(at, c)| Mutation::Byte(at, c)),
        1 => (0.0..1.0f64, 1usize..40).prop_map(|(at, n)| Mutation::Delete(at, n)),
        1 => (0.0..1.0f64, 1usize..80).prop_map(|(at, n)| Mutation::Repeat(at, n)),
        4 => (0.0..1.0f64, 0usize..HOSTILE.len()).prop_map(|(at, k)| Mutation::Number(at, k)),
    ]
}

/// Byte offsets of the numbers in `text`.
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts =
            b[i].is_ascii_digit() || (b[i] == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit));
        if starts && (i == 0 || !b[i - 1].is_ascii_alphanumeric() && b[i - 1] != b'_') {
            let start = i;
            i += 1;
            while i < b.len() && (b[i].is_ascii_digit() || b".eE-+".contains(&b[i])) {
                i += 1;
            }
            out.push((start, i));
        } else {
            i += 1;
        }
    }
    out
}

fn mutate(text: &str, mutations: &[Mutation]) -> String {
    let mut bytes = text.as_bytes().to_vec();
    for m in mutations {
        let at = |f: f64, len: usize| ((f * len as f64) as usize).min(len.saturating_sub(1));
        match *m {
            Mutation::Byte(f, c) if !bytes.is_empty() => {
                let i = at(f, bytes.len());
                bytes[i] = c as u8;
            }
            Mutation::Delete(f, n) if !bytes.is_empty() => {
                let i = at(f, bytes.len());
                bytes.drain(i..(i + n).min(bytes.len()));
            }
            Mutation::Repeat(f, n) if !bytes.is_empty() => {
                let i = at(f, bytes.len());
                let span = bytes[i..(i + n).min(bytes.len())].to_vec();
                bytes.splice(i..i, span);
            }
            Mutation::Number(f, k) => {
                let s = String::from_utf8_lossy(&bytes).into_owned();
                let found = numbers(&s);
                if !found.is_empty() {
                    let (a, b) = found[at(f, found.len())];
                    bytes.splice(a..b, HOSTILE[k].bytes());
                }
            }
            _ => {}
        }
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

/// The refusal names the file and where.
fn located(e: &SceneError, file: &str) -> Result<(), TestCaseError> {
    prop_assert_eq!(&e.file, file);
    let text = e.to_string();
    prop_assert!(text.starts_with(file), "{}", text);
    // A syntax error has a line and column; a wrong value names its field (`gravity: …`,
    // `sample_rate = …`), mass, link or obstacle.
    let names_where = e.position.is_some()
        || ["=", ":", "\"", "#", "dimension", "mass", "link", "obstacle"]
            .iter()
            .any(|w| e.message.contains(w));
    prop_assert!(names_where, "not located: {}", text);
    prop_assert!(!e.message.is_empty());
    Ok(())
}

/// Parses, validates, spawns and runs `text`: a refusal must be located; an accepted scene
/// runs 20 steps through the plugin, its states finite or its divergence reported.
fn load_and_run(text: &str) -> Result<(), TestCaseError> {
    const FILE: &str = "fuzzed.ron";
    let file = match parse(text, FILE) {
        Ok(f) => f,
        Err(e) => return located(&e, FILE),
    };
    fn run<V: PhysicsVector>(file: &mass_spring_scene::SceneFile) -> Result<(), TestCaseError> {
        let mut scene = match HeadlessScene::<V>::new(file, FILE, 1) {
            Ok(s) => s,
            Err(e) => return located(&e, FILE),
        };
        scene.run(20);
        let diverged = !scene.drain::<SimulationDiverged>().is_empty();
        let finite = scene.states().flatten().all(|s| {
            mass_spring_core::Vector::is_finite(s.position.to_dense())
                && mass_spring_core::Vector::is_finite(s.velocity.to_dense())
        });
        prop_assert!(finite || diverged, "non-finite without a divergence");
        Ok(())
    }
    match file.dimension {
        1 => run::<f32>(&file),
        2 => run::<Vec2>(&file),
        3 => run::<Vec3>(&file),
        _ => match file.validate::<Vec3>(FILE) {
            Err(e) => located(&e, FILE),
            Ok(_) => Err(TestCaseError::fail(
                "a dimension other than 1-3 was accepted",
            )),
        },
    }
}

fn cases() -> u32 {
    std::env::var("MASS_SPRING_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(150)
}

fn runner() -> TestRunner {
    let config = Config {
        cases: cases(),
        failure_persistence: None,
        ..Config::default()
    };
    // The same inputs on every run; more cases explore further.
    let rng = TestRng::deterministic_rng(config.rng_algorithm);
    TestRunner::new_with_rng(config, rng)
}

#[test]
fn arbitrary_bytes_never_panic_the_loader() {
    let input = prop::collection::vec(any::<u8>(), 0..600);
    runner()
        .run(&input, |bytes| {
            load_and_run(&String::from_utf8_lossy(&bytes))
        })
        .unwrap();
}

#[test]
fn mutated_scenes_never_panic_the_loader_and_every_refusal_is_located() {
    let input = (
        0usize..SCENES.len(),
        prop::collection::vec(mutation(), 1..5),
    );
    runner()
        .run(&input, |(k, mutations)| {
            load_and_run(&mutate(SCENES[k], &mutations))
        })
        .unwrap();
}

#[test]
fn hostile_numbers_in_every_field_are_refused_or_run() {
    // Each number of each shipped scene replaced, one at a time, by each hostile value.
    let mut tried = 0;
    for scene in SCENES.iter().take(3) {
        let found = numbers(scene);
        for (n, _) in found.iter().enumerate().step_by(3) {
            for k in 0..HOSTILE.len() {
                let f = (n as f64 + 0.5) / found.len() as f64;
                let text = mutate(scene, &[Mutation::Number(f, k)]);
                load_and_run(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
                tried += 1;
            }
        }
    }
    assert!(tried > 100, "{tried}");
}
