//! `mass-spring tune` held to closed forms: on scenes whose exact motion is known, the
//! configuration it chooses is within the tolerance of the *exact* answer, the errors it reports
//! are the true ones, and nothing measured cheaper meets the tolerance; a stiff scene is steered to a stable choice; `--write` keeps the physics.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mass-spring"))
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("mass-spring-tune-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn scene(name: &str, text: &str) -> PathBuf {
    let path = tmp(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// `tune --json` on `path`; its exit code and its answer.
fn tune(path: &Path, args: &[&str]) -> (i32, Value) {
    let o = bin()
        .arg("tune")
        .arg(path)
        .args(args)
        .args(["--json", "--repeats", "1"])
        .output()
        .unwrap();
    let answer = serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&o.stderr)));
    (o.status.code().unwrap(), answer)
}

/// A configuration: integrator, sample rate, substeps.
#[derive(Clone, Debug, PartialEq)]
struct Config(String, f64, u64);

impl Config {
    fn of(v: &Value) -> Config {
        Config(
            v["integrator"].as_str().unwrap().into(),
            v["sample_rate"].as_f64().unwrap(),
            v["substeps"].as_u64().unwrap(),
        )
    }

    /// The rung one cheaper of the same scheme: half the substeps, or half the clock.
    fn cheaper(&self) -> Config {
        if self.2 >= 2 {
            Config(self.0.clone(), self.1, self.2 / 2)
        } else {
            Config(self.0.clone(), self.1 / 2.0, 1)
        }
    }
}

/// Rows `(time, mass name, position)` of `path` run under `config` for `seconds`.
fn trajectory(path: &Path, config: &Config, seconds: f64) -> Vec<(f64, String, [f64; 3])> {
    let out = tmp(&format!("{}-{}-{}.csv", config.0, config.1, config.2));
    let o = bin()
        .arg("run")
        .arg(path)
        .args(["--integrator", &config.0])
        .args(["--sample-rate", &config.1.to_string()])
        .args(["--substeps", &config.2.to_string()])
        .args(["--seconds", &seconds.to_string(), "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(&out).unwrap();
    csv.lines()
        .skip(1)
        .map(|line| {
            let f: Vec<&str> = line.split(',').collect();
            let n = |i: usize| f[i].parse::<f64>().unwrap();
            (n(1), f[2].to_string(), [n(3), n(4), n(5)])
        })
        .collect()
}

/// The largest distance of mass `name` from `exact(t)` over the run.
fn position_error(
    rows: &[(f64, String, [f64; 3])],
    name: &str,
    exact: impl Fn(f64) -> [f64; 3],
) -> f64 {
    rows.iter()
        .filter(|r| r.1 == name)
        .map(|(t, _, x)| {
            let e = exact(*t);
            ((x[0] - e[0]).powi(2) + (x[1] - e[1]).powi(2) + (x[2] - e[2]).powi(2)).sqrt()
        })
        .fold(0.0, f64::max)
}

/// The configuration `tune` chose, after checking the answer's shape.
fn chosen(answer: &Value, tolerance: f64) -> Config {
    assert_eq!(answer["reference"]["converged"], true, "{answer:#}");
    let choice = &answer["choice"];
    assert!(choice.is_object(), "nothing chosen: {answer:#}");
    let table = answer["table"].as_array().unwrap();
    for row in table {
        for key in [
            "integrator",
            "sample_rate",
            "substeps",
            "error",
            "cost",
            "stable",
        ] {
            assert!(row.get(key).is_some(), "{key} missing from {row}");
        }
    }
    // The choice is the cheapest stable row within the tolerance.
    let within = |r: &Value| r["error"].as_f64().is_some_and(|e| e <= tolerance);
    let meets = |r: &&Value| r["stable"] == true && within(r);
    let cheapest = table
        .iter()
        .filter(meets)
        .map(|r| r["cost"].as_f64().unwrap())
        .fold(f64::INFINITY, f64::min);
    assert_eq!(choice["cost"].as_f64().unwrap(), cheapest);
    assert!(choice["error"].as_f64().unwrap() <= tolerance);
    Config::of(choice)
}

/// The chosen configuration is within `tolerance` of the exact motion, and the rung one cheaper
/// of the same scheme is honestly reported: its error in the table is its true error (within
/// a tenth of the tolerance), so when it was measured cheaper than the choice it truly misses.
///
/// Costs are timings, so which of two close rungs is cheaper can change from run to run (on a
/// busy machine RK4 at 62.5 Hz has been timed above RK4 at 125 Hz); the errors cannot.
fn holds_to_the_exact_answer(
    path: &Path,
    answer: &Value,
    tolerance: f64,
    seconds: f64,
    true_error: impl Fn(&[(f64, String, [f64; 3])]) -> f64,
) {
    let choice = chosen(answer, tolerance);
    let e = true_error(&trajectory(path, &choice, seconds));
    assert!(
        e <= tolerance,
        "{choice:?}: true error {e} > {tolerance}\n{answer:#}"
    );
    let cheaper = choice.cheaper();
    let table = answer["table"].as_array().unwrap();
    let Some(row) = table.iter().find(|r| Config::of(r) == cheaper) else {
        return; // the bottom of the ladder: nothing cheaper was run
    };
    let (Some(reported), Some(cost)) = (row["error"].as_f64(), row["cost"].as_f64()) else {
        return; // skipped as unstable, or diverged
    };
    let e = true_error(&trajectory(path, &cheaper, seconds));
    assert!(
        (e - reported).abs() <= tolerance / 10.0,
        "{cheaper:?}: true error {e}, reported {reported}\n{answer:#}"
    );
    if cost < answer["choice"]["cost"].as_f64().unwrap() {
        assert!(
            e > tolerance,
            "{cheaper:?}: true error {e} ≤ {tolerance}, and cheaper\n{answer:#}"
        );
    }
}

/// The chart's CSV has a point for every measured row, the tolerance line and the choice; the
/// PNG is the lab's size (its pixels are checked by `scripts/check_png.py` in CI).
fn chart_carries_the_table(png: &Path, answer: &Value) {
    let bytes = std::fs::read(png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    assert_eq!((width, height), (1230, 620));
    let csv = std::fs::read_to_string(png.with_extension("csv")).unwrap();
    let points: Vec<(String, f64, f64)> = csv
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[0].to_string(),
                f[1].parse().unwrap(),
                f[2].parse().unwrap(),
            )
        })
        .collect();
    let measured: Vec<&Value> = answer["table"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["error"].is_f64() && r["cost"].is_f64())
        .collect();
    for row in &measured {
        let (e, c) = (
            row["error"].as_f64().unwrap(),
            row["cost"].as_f64().unwrap(),
        );
        let name = row["integrator"].as_str().unwrap();
        // serde_json's float parsing is within an ulp or two, not exact.
        let same = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
        assert!(
            points
                .iter()
                .any(|p| p.0 == name && same(p.1, c) && same(p.2, e)),
            "{row} not charted"
        );
    }
    assert_eq!(
        points.len(),
        measured.len() + 2 + 1,
        "points, the tolerance line, the choice"
    );
}

const OSCILLATOR: &str = "// 1 kg on 400 N/m (ω = 20 rad/s), released 0.1 m from rest.
(
    dimension: 1,
    sample_rate: 1000.0,
    masses: [
        (name: \"wall\", fixed: true, position: (0.0)),
        (name: \"bob\", mass: 1.0, position: (1.1)),
    ],
    links: [(a: \"wall\", b: \"bob\", stiffness: 400.0, rest_length: 1.0)],
)
";

#[test]
fn an_undamped_oscillator_gets_the_cheapest_run_within_the_tolerance() {
    let path = scene("oscillator.ron", OSCILLATOR);
    let tolerance = 1e-3;
    let png = tmp("oscillator.png");
    let (code, answer) = tune(
        &path,
        &["--tolerance", "1e-3", "--chart", png.to_str().unwrap()],
    );
    assert_eq!(code, 0);
    chart_carries_the_table(&png, &answer);
    assert_eq!(answer["reference"]["metric"], "position");
    // The predictor calls explicit Euler unstable on an undamped spring at every rate: skipped.
    let table = answer["table"].as_array().unwrap();
    let euler: Vec<&Value> = table
        .iter()
        .filter(|r| r["integrator"] == "explicit-euler")
        .collect();
    assert!(
        !euler.is_empty()
            && euler
                .iter()
                .all(|r| r["stable"] == false && r["error"].is_null())
    );
    holds_to_the_exact_answer(&path, &answer, tolerance, 1.0, |rows| {
        position_error(rows, "bob", |t| [1.0 + 0.1 * (20.0 * t).cos(), 0.0, 0.0])
    });
}

/// A fixed–fixed chain of five 1 kg masses on 2500 N/m links, started in its lowest mode.
fn chain() -> (String, f64) {
    let (n, k, amplitude) = (5usize, 2500.0f64, 0.05f64);
    let mut masses = String::from("(name: \"left\", fixed: true, position: (0.0)),\n");
    let mut links = String::new();
    for i in 1..=n {
        let x = i as f64 + amplitude * (i as f64 * PI / (n as f64 + 1.0)).sin();
        masses += &format!("(name: \"m{i}\", position: ({x})),\n");
        links += &format!(
            "(a: \"m{}\", b: \"m{i}\", stiffness: {k}, rest_length: 1.0),\n",
            i - 1
        );
    }
    masses += &format!(
        "(name: \"m{}\", fixed: true, position: ({}.0)),\n",
        n + 1,
        n + 1
    );
    links += &format!(
        "(a: \"m{n}\", b: \"m{}\", stiffness: {k}, rest_length: 1.0),\n",
        n + 1
    );
    let text = format!(
        "(dimension: 1, sample_rate: 1000.0, masses: [{masses}], links: [{}])",
        links.replacen("\"m0\"", "\"left\"", 1)
    );
    // ω₁ = 2 sqrt(k/m) sin(π / 2(n+1)).
    let omega = 2.0 * k.sqrt() * (PI / (2.0 * (n as f64 + 1.0))).sin();
    (text, omega / (2.0 * PI))
}

/// Frequency of `y(t)` from its upward crossings of its mean (the test's own count).
fn frequency(samples: &[(f64, f64)]) -> f64 {
    let mean = samples.iter().map(|s| s.1).sum::<f64>() / samples.len() as f64;
    let ups: Vec<f64> = samples
        .windows(2)
        .filter(|w| w[0].1 < mean && w[1].1 >= mean)
        .map(|w| w[0].0 + (w[1].0 - w[0].0) * (mean - w[0].1) / (w[1].1 - w[0].1))
        .collect();
    (ups.len() - 1) as f64 / (ups.last().unwrap() - ups[0])
}

#[test]
fn a_chains_lowest_mode_rings_within_the_tolerance_of_its_exact_frequency() {
    let (text, f1) = chain();
    let path = scene("chain.ron", &text);
    let tolerance = 1e-4;
    let (code, answer) = tune(
        &path,
        &[
            "--tolerance",
            "1e-4",
            "--metric",
            "frequency",
            "--seconds",
            "2",
        ],
    );
    assert_eq!(code, 0, "{answer:#}");
    holds_to_the_exact_answer(&path, &answer, tolerance, 2.0, |rows| {
        // The middle mass moves most: the coordinate the metric follows.
        let samples: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.1 == "m3")
            .map(|r| (r.0, r.2[0]))
            .collect();
        (frequency(&samples) - f1).abs() / f1
    });
}

#[test]
fn a_mass_thrown_through_drag_lands_within_the_tolerance() {
    let path = scene(
        "throw.ron",
        "(dimension: 3, sample_rate: 1000.0, gravity: (0.0, -9.81, 0.0), drag: 20.0,
          masses: [(name: \"ball\", mass: 1.0, position: (0.0, 0.0, 0.0), velocity: (2.0, 6.0, 0.0))])",
    );
    // Without drag LeapFrog, velocity Verlet and RK4 are exact at any step (the cheapest rung
    // wins and none is cheaper); a strong drag (λ = 20 /s) makes every scheme pay for accuracy.
    let tolerance = 1e-4;
    let (code, answer) = tune(&path, &["--tolerance", "1e-4"]);
    assert_eq!(code, 0);
    // x(t) = v∞ t + (v0 − v∞)(1 − e^{−λt})/λ, λ = c/m, v∞ = g/λ.
    let lambda = 20.0;
    let exact = |t: f64| {
        let fall = |v0: f64, g: f64| {
            let terminal = g / lambda;
            terminal * t + (v0 - terminal) * (1.0 - (-lambda * t).exp()) / lambda
        };
        [fall(2.0, 0.0), fall(6.0, -9.81), 0.0]
    };
    holds_to_the_exact_answer(&path, &answer, tolerance, 1.0, |rows| {
        position_error(rows, "ball", exact)
    });
}

#[test]
fn a_stiff_scene_is_steered_to_a_stable_choice() {
    // Ka = h² k / m = 5 at 1 kHz: past LeapFrog's limit of 4. The mass hangs on its stiff spring
    // under gravity (a sag of m g / k = 2 µm).
    let path = scene(
        "stiff.ron",
        "(dimension: 1, sample_rate: 1000.0, gravity: (-9.81),
          masses: [(name: \"wall\", fixed: true, position: (0.0)),
                   (name: \"bob\", mass: 1.0, position: (-1.0))],
          links: [(a: \"wall\", b: \"bob\", stiffness: 5e6, rest_length: 1.0)])",
    );
    let tolerance = 1e-4;
    let (code, answer) = tune(&path, &["--tolerance", "1e-4"]);
    assert_eq!(code, 0, "{answer:#}");
    let table = answer["table"].as_array().unwrap();
    let own = table
        .iter()
        .find(|r| Config::of(r) == Config("leapfrog".into(), 1000.0, 1))
        .unwrap();
    assert_eq!(own["stable"], false, "the scene as written is unstable");
    let choice = chosen(&answer, tolerance);
    let row = table.iter().find(|r| Config::of(r) == choice).unwrap();
    assert_eq!(row["stable"], true);
    // x(t) = −1 − (m g / k)(1 − cos ω t), ω = sqrt(k / m).
    let rows = trajectory(&path, &choice, 1.0);
    let (sag, omega) = (9.81 / 5e6, 5e6f64.sqrt());
    let e = position_error(&rows, "bob", |t| {
        [-1.0 - sag * (1.0 - (omega * t).cos()), 0.0, 0.0]
    });
    assert!(e <= tolerance, "{choice:?}: {e}");
    assert!(rows.iter().all(|r| r.2[0].is_finite()));
}

#[test]
fn a_tolerance_below_what_f32_can_resolve_chooses_nothing_and_says_why() {
    let path = scene("oscillator-tight.ron", OSCILLATOR);
    let (code, answer) = tune(&path, &["--tolerance", "1e-12", "--seconds", "0.1"]);
    assert_eq!(code, 1);
    assert_eq!(answer["reference"]["converged"], false);
    assert!(answer["reference"]["agreement"].as_f64().unwrap() > 1e-12 / 20.0);
    assert!(answer["choice"].is_null());
}

#[test]
fn write_puts_the_choice_in_the_file_and_keeps_its_springs() {
    // The course notes' rope gives its links in ka and za: at another rate they must be
    // rescaled, or the rope would be another rope.
    let original = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes/rope.ron");
    let text = std::fs::read_to_string(&original).unwrap();
    let path = scene("rope.ron", &text);
    let tolerance = 1e-3;
    let o = bin()
        .arg("tune")
        .arg(&path)
        .args(["--tolerance", "1e-3", "--write", "--json", "--repeats", "1"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let answer: Value = serde_json::from_slice(&o.stdout).unwrap();
    let choice = chosen(&answer, tolerance);
    let written = std::fs::read_to_string(&path).unwrap();
    // Comments and layout kept: the same lines, the first (a comment) untouched.
    assert_eq!(written.lines().count(), text.lines().count());
    assert_eq!(written.lines().next(), text.lines().next());
    assert!(written.contains(&format!("sample_rate: {:?},", choice.1 as f32)));
    assert!(written.contains(&format!("integrator: \"{}\",", choice.0)));
    // The written file runs the same rope: within the tolerance of the original as it was
    // written (LeapFrog at 1 kHz, itself within the tolerance of the reference) ...
    let mine = trajectory(&path, &Config(choice.0.clone(), choice.1, choice.2), 1.0);
    let theirs = trajectory(&original, &Config("leapfrog".into(), 1000.0, 1), 1.0);
    let position = |rows: &[(f64, String, [f64; 3])], t: f64, name: &str| {
        rows.iter()
            .find(|r| (r.0 - t).abs() < 1e-9 && r.1 == name)
            .map(|r| r.2)
    };
    let distance = |rows: &[(f64, String, [f64; 3])]| {
        let mut worst = 0.0f64;
        for (t, name, x) in rows {
            if let Some(y) = position(&theirs, *t, name) {
                let d = ((x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2)).sqrt();
                worst = worst.max(d);
            }
        }
        worst
    };
    let d = distance(&mine);
    assert!(
        d <= 2.0 * tolerance,
        "the written rope is {d} m from the original"
    );
    // ... where the same rate without the rescaling is another rope altogether.
    let unscaled = trajectory(&original, &choice, 1.0);
    assert!(
        distance(&unscaled) > 20.0 * tolerance,
        "{}",
        distance(&unscaled)
    );
}
