//! The `mass-spring` command as a user runs it: CSV and JSON shapes, thread-count determinism,
//! the stability check, and every error leaving no partial output.

use std::path::{Path, PathBuf};
use std::process::Command;

use mass_spring_core::spectrum::{peak_near, windowed_magnitude};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mass-spring"))
}

fn rope() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes/rope.ron")
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("mass-spring-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn run_writes_the_csv_and_the_summary() {
    let out = tmp("rope.csv");
    let o = bin()
        .args([
            "run",
            rope().to_str().unwrap(),
            "--steps",
            "100",
            "--record-every",
            "10",
            "--summary",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "step,time,name,x,y,z,vx,vy,vz");
    // 9 masses × (step 0 and 10 records).
    assert_eq!(lines.len(), 1 + 9 * 11);
    assert!(
        lines[1].starts_with("0,0,left,-1,0,0,0,0,0"),
        "{}",
        lines[1]
    );
    let last: Vec<&str> = lines.last().unwrap().split(',').collect();
    assert_eq!(
        (last[0], last[2], last[5]),
        ("100", "right", "0"),
        "z unused in 2D"
    );
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["steps"], 100);
    assert_eq!(summary["masses"], 9);
    assert_eq!(summary["links"], 8);
    assert_eq!(summary["links_broken"], 0);
    assert_eq!(summary["diverged"], false);
    assert!(summary["divergence"].is_null());
    assert!(summary["step_seconds"].as_f64().unwrap() > 0.0);
    // Released from rest under gravity: the energy (with gravity's potential) is conserved
    // up to the damping and the scheme.
    let (e0, e1) = (
        summary["energy_start"].as_f64().unwrap(),
        summary["energy_end"].as_f64().unwrap(),
    );
    assert!((e1 - e0).abs() < 0.05 * 9.81, "{e0} → {e1}");
}

/// A 2D sheet of 130 × 130 masses (past the parallel threshold), written as a scene.
fn big_scene() -> PathBuf {
    sheet(130, "sheet.ron")
}

/// A 2D sheet of `n` × `n` masses hanging from its top row, written as a scene.
fn sheet(n: usize, file: &str) -> PathBuf {
    let path = tmp(file);
    let mut s =
        String::from("(dimension: 2, sample_rate: 1000.0, gravity: (0.0, -9.81), masses: [\n");
    for j in 0..n {
        for i in 0..n {
            let fixed = if j == 0 { "fixed: true, " } else { "" };
            s += &format!(
                "(name: \"m{i}_{j}\", {fixed}position: ({}, {})),\n",
                i as f32 * 0.01,
                -(j as f32) * 0.01
            );
        }
    }
    s += "], links: [\n";
    for j in 0..n {
        for i in 0..n {
            if i + 1 < n {
                s += &format!(
                    "(a: \"m{i}_{j}\", b: \"m{}_{j}\", ka: 0.1, za: 0.01),\n",
                    i + 1
                );
            }
            if j + 1 < n {
                s += &format!(
                    "(a: \"m{i}_{j}\", b: \"m{i}_{}\", ka: 0.1, za: 0.01),\n",
                    j + 1
                );
            }
        }
    }
    s += "])";
    std::fs::write(&path, s).unwrap();
    path
}

#[test]
fn results_are_identical_for_any_thread_count() {
    let scene = big_scene();
    let run = |threads: &str, out: &Path| {
        let o = bin()
            .args([
                "run",
                scene.to_str().unwrap(),
                "--steps",
                "50",
                "--record-every",
                "50",
                "--threads",
                threads,
                "--out",
            ])
            .arg(out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::read(out).unwrap()
    };
    let one = run("1", &tmp("one.csv"));
    let two = run("2", &tmp("two.csv"));
    assert!(one.len() > 100_000);
    assert!(one == two, "the CSVs differ between 1 and 2 threads");
}

#[test]
fn check_reports_the_stability_predictor() {
    let o = bin()
        .args(["check", rope().to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(r["stable"], true);
    assert!(r["highest_mode_ka"].as_f64().unwrap() <= 4.0 * 2.0 * 0.004 + 1e-6);
    assert!((r["limit"].as_f64().unwrap() - (4.0 - 2.0 * 0.0008)).abs() < 0.05);
    assert!(r["advice"].as_str().unwrap().contains("stable"));

    let path = tmp("stiff.ron");
    std::fs::write(
        &path,
        r#"(dimension: 1, sample_rate: 100.0, masses: [(name: "a", fixed: true, position: (0.0)),
        (name: "b", position: (1.0))], links: [(a: "a", b: "b", ka: 5.0)])"#,
    )
    .unwrap();
    let o = bin()
        .args(["check", path.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "unstable: exit 1");
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(r["stable"], false);
    assert!(r["advice"].as_str().unwrap().contains("raise Fe"));
}

#[test]
fn bad_input_exits_2_with_one_message_and_no_output_file() {
    let cases: [(&str, &str); 4] = [
        (
            "(dimension: 2, sample_rate: 1000.0,\n masses: [(name: \"a\" position: (0.0, 0.0))])",
            "bad.ron:2:",
        ),
        (
            "(dimension: 2, sample_rate: 1000.0, masses: [(name: \"a\", position: (0.0, 0.0))], links: [(a: \"a\", b: \"zz\", stiffness: 1.0)])",
            "no mass named \"zz\"",
        ),
        (
            "(dimension: 2, sample_rate: 1000.0, integrator: \"euler\")",
            "unknown integrator",
        ),
        (
            "(dimension: 2, sample_rate: 1000.0, masses: [(name: \"a\", mass: -1.0, position: (0.0, 0.0))])",
            "mass -1",
        ),
    ];
    for (text, expected) in cases {
        let scene = tmp("bad.ron");
        std::fs::write(&scene, text).unwrap();
        let out = tmp("never.csv");
        let o = bin()
            .args(["run", scene.to_str().unwrap(), "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.lines().count(), 1, "one message: {err}");
        assert!(err.contains("bad.ron") && err.contains(expected), "{err}");
        assert!(
            !out.exists() && !out.with_extension("csv.partial").exists(),
            "no partial output"
        );
    }
    let o = bin()
        .args(["run", rope().to_str().unwrap(), "--steps", "ten"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("invalid value 'ten' for '--steps"), "{err}");
    // A misspelt flag: exit 2 and a suggestion.
    let o = bin()
        .args(["run", rope().to_str().unwrap(), "--step", "10"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("'--step'") && err.contains("--steps"), "{err}");
}

#[test]
fn run_sleep_lets_a_settled_chain_sleep_and_holds_it_where_it_sleeps() {
    // Two 1 kg masses hung on 1000 N/m links of 1 m, placed where they hang at rest: calm from
    // the start, they sleep once calm for 0.5 s, and their rows then hold them there, at rest.
    let scene = tmp("hanging.ron");
    std::fs::write(
        &scene,
        "(dimension: 1, sample_rate: 1000.0, gravity: (-9.81),
          masses: [(name: \"top\", fixed: true, position: (0.0)),
                   (name: \"a\", mass: 1.0, position: (-1.01962)),
                   (name: \"b\", mass: 1.0, position: (-2.02943))],
          links: [(a: \"top\", b: \"a\", stiffness: 1000.0, damping: 1.0, rest_length: 1.0),
                  (a: \"a\", b: \"b\", stiffness: 1000.0, damping: 1.0, rest_length: 1.0)])",
    )
    .unwrap();
    let out = tmp("hanging.csv");
    let o = bin()
        .arg("run")
        .arg(&scene)
        .args(["--seconds", "1", "--sleep", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(&out).unwrap();
    let rows: Vec<(u64, String, f32, f32)> = csv
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[0].parse().unwrap(),
                f[2].into(),
                f[3].parse().unwrap(),
                f[6].parse().unwrap(),
            )
        })
        .collect();
    for name in ["a", "b"] {
        let of: Vec<&(u64, String, f32, f32)> = rows.iter().filter(|r| r.1 == name).collect();
        // Asleep a step or two after step 500 (0.5 s calm): still, at rest, where it was.
        let asleep: Vec<_> = of.iter().filter(|r| r.0 >= 503).collect();
        assert!(asleep.len() >= 400);
        assert!(
            asleep.iter().all(|r| r.3 == 0.0 && r.2 == asleep[0].2),
            "{name}"
        );
        // Awake before, it had not slept: its velocity was still the integrator's.
        assert!(
            of.iter().filter(|r| r.0 < 500).any(|r| r.3 != 0.0),
            "{name}"
        );
        let start = of[0].2;
        assert!(
            (asleep[0].2 - start).abs() < 1e-4,
            "{name}: {start} → {}",
            asleep[0].2
        );
    }
    // Without --sleep nothing freezes.
    let o = bin()
        .arg("run")
        .arg(&scene)
        .args(["--seconds", "1", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success());
    let csv = std::fs::read_to_string(&out).unwrap();
    let late_velocities = csv
        .lines()
        .skip(1)
        .filter(|l| l.starts_with("9") && l.contains(",b,"))
        .filter(|l| l.split(',').nth(6) != Some("0"))
        .count();
    assert!(late_velocities > 0, "the awake run keeps its velocities");
}

#[test]
fn help_lists_every_option_with_its_default() {
    let o = bin().args(["run", "--help"]).output().unwrap();
    assert!(o.status.success());
    let help = String::from_utf8_lossy(&o.stdout);
    for flag in [
        "--steps",
        "--seconds",
        "--sample-rate",
        "--integrator",
        "--substeps",
        "--threads",
        "--record-every",
        "--out",
        "--summary",
        "--sleep",
    ] {
        assert!(help.contains(flag), "{flag} missing from:\n{help}");
    }
    assert!(help.contains("[default: 1]"), "{help}");
}

/// A scene that uses every macro-link a file can name, ruptures and substeps: a 2D rope of
/// grains dropped on the ground, the middle link breakable.
const EVERYTHING: &str = r#"(dimension: 2, sample_rate: 500.0, substeps: 2, integrator: "velocity-verlet",
    masses: [
        (name: "a", position: (-0.3, 0.5), radius: 0.05),
        (name: "b", position: (-0.1, 0.52), radius: 0.05, velocity: (0.0, 1.0)),
        (name: "c", mass: 2.0, position: (0.1, 0.5), radius: 0.05),
        (name: "d", position: (0.3, 0.55), radius: 0.05),
        (name: "loose", position: (0.12, 0.9), radius: 0.06),
    ],
    links: [
        (a: "a", b: "b", stiffness: 400.0, damping: 0.2),
        (a: "b", b: "c", ka: 0.05, za: 0.002, break_distance: 0.203),
        (a: "c", b: "d", stiffness: 400.0, active_above: 0.19),
    ],
    gravity: (0.0, -9.81),
    drag: 0.01,
    contacts: (stiffness: 2000.0, damping: 0.5),
    ground: (height: 0.0, stiffness: 5000.0, damping: 2.0),
)"#;

/// The last CSV row of each mass, as bits.
fn last_rows(csv: &str) -> std::collections::BTreeMap<String, [u32; 4]> {
    let mut out = std::collections::BTreeMap::new();
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let bits = |i: usize| f[i].parse::<f32>().unwrap().to_bits();
        out.insert(f[2].to_string(), [bits(3), bits(4), bits(6), bits(7)]);
    }
    out
}

#[test]
fn the_command_runs_what_a_game_runs_to_the_bit() {
    use bevy::asset::AssetPlugin;
    use bevy::prelude::*;
    use bevy_mass_spring_assets::{MassSpringScene, MassSpringScenePlugin};
    use bevy_mass_spring_physics::prelude::*;

    let dir = std::env::temp_dir().join(format!("mass-spring-cli-game-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("everything.ron");
    std::fs::write(&scene, EVERYTHING).unwrap();
    let steps = 600;

    // The command.
    let out = tmp("everything.csv");
    let o = bin()
        .args([
            "run",
            scene.to_str().unwrap(),
            "--steps",
            &steps.to_string(),
            "--summary",
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["links_broken"], 1, "{summary}");
    let cli = last_rows(&std::fs::read_to_string(&out).unwrap());

    // A game: the file through the AssetServer, the plugin in FixedUpdate, paused while it
    // loads.
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin {
            file_path: dir.to_string_lossy().into(),
            ..default()
        },
        MassSpringPlugin2d::default(),
        MassSpringScenePlugin::<Vec2>::default(),
    ));
    app.world_mut().resource_mut::<MassSpringClock>().pause();
    let handle = app.world().resource::<AssetServer>().load("everything.ron");
    app.world_mut().spawn(MassSpringScene(handle));
    for _ in 0..500 {
        app.update();
        let mut q = app.world_mut().query::<&PMat<Vec2>>();
        if q.iter(app.world()).count() == 5 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    app.update(); // the configured resources land
    bevy_mass_spring_physics::run_steps(app.world_mut(), steps);
    assert_eq!(
        app.world().resource::<MassSpringClock>().steps(),
        u64::from(steps)
    );
    let mut q = app.world_mut().query::<(&Name, &PMat<Vec2>)>();
    let game: std::collections::BTreeMap<String, [u32; 4]> = q
        .iter(app.world())
        .map(|(n, p)| {
            let bits = [p.position.x, p.position.y, p.velocity.x, p.velocity.y].map(f32::to_bits);
            (n.to_string(), bits)
        })
        .collect();
    assert_eq!(cli.len(), 5);
    assert_eq!(cli, game);
}

/// `mass-spring run` on the 60 × 60 sheet for 40,000 steps with a row every 1000 and a
/// checkpoint every 2000, plus `extra` arguments.
fn long_run(scene: &Path, out: &Path, checkpoint: &Path) -> Command {
    let mut c = bin();
    c.args(["run", scene.to_str().unwrap(), "--steps", "40000"])
        .args([
            "--record-every",
            "1000",
            "--checkpoint-every",
            "2000",
            "--summary",
        ])
        .arg("--out")
        .arg(out)
        .arg("--checkpoint")
        .arg(checkpoint);
    c
}

/// The summary without its wall-clock field.
fn summary_of(stdout: &[u8]) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_slice(stdout).unwrap();
    v.as_object_mut().unwrap().remove("step_seconds");
    v
}

#[test]
fn a_run_killed_part_way_and_resumed_writes_what_the_uninterrupted_run_writes() {
    let scene = sheet(60, "sheet60.ron");
    let (whole, whole_ck) = (tmp("whole.csv"), tmp("whole.ck"));
    let o = long_run(&scene, &whole, &whole_ck).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let expected_summary = summary_of(&o.stdout);
    let expected = std::fs::read(&whole).unwrap();

    let (out, ck) = (tmp("killed.csv"), tmp("killed.ck"));
    let mut child = long_run(&scene, &out, &ck)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Killed (SIGKILL) at some instant after the second checkpoint was written.
    let started = std::time::Instant::now();
    let stamp = || {
        std::fs::metadata(&ck)
            .ok()
            .map(|m| (m.modified().unwrap(), m.len()))
    };
    let changed = |from| {
        while stamp() == from {
            assert!(started.elapsed().as_secs() < 120, "no checkpoint appeared");
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
        stamp()
    };
    let first = changed(None);
    changed(first);
    std::thread::sleep(std::time::Duration::from_millis(37));
    assert!(
        child.try_wait().unwrap().is_none(),
        "the run ended before the kill"
    );
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!out.exists(), "no finished CSV after the kill");
    let partial = out.with_extension("csv.partial");
    assert!(partial.exists());
    assert!(std::fs::read(&partial).unwrap().len() < expected.len());

    let resume = || {
        let o = long_run(&scene, &out, &ck)
            .arg("--resume")
            .arg(&ck)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        o
    };
    let o = resume();
    assert!(!partial.exists());
    let resumed = std::fs::read(&out).unwrap();
    assert_eq!(resumed.len(), expected.len());
    assert!(
        resumed == expected,
        "the resumed CSV differs from the uninterrupted one"
    );
    assert_eq!(summary_of(&o.stdout), expected_summary);

    // Resuming the finished run again (from its last checkpoint) gives the same file.
    resume();
    assert!(std::fs::read(&out).unwrap() == expected);
}

#[test]
fn a_corrupt_or_mismatched_checkpoint_exits_2_and_overwrites_nothing() {
    let scene = rope();
    let (out, ck) = (tmp("rope-ck.csv"), tmp("rope.ck"));
    let args = |c: &mut Command| {
        c.args(["run", scene.to_str().unwrap(), "--steps", "300"])
            .args(["--checkpoint-every", "100", "--out"])
            .arg(&out)
            .arg("--checkpoint")
            .arg(&ck);
    };
    let mut c = bin();
    args(&mut c);
    assert!(c.output().unwrap().status.success());
    let csv = std::fs::read(&out).unwrap();
    let good = std::fs::read(&ck).unwrap();
    let fails = |ck_bytes: &[u8], extra: &[&str]| {
        std::fs::write(&ck, ck_bytes).unwrap();
        let mut c = bin();
        args(&mut c);
        let o = c.args(extra).arg("--resume").arg(&ck).output().unwrap();
        assert_eq!(o.status.code(), Some(2));
        assert_eq!(std::fs::read(&out).unwrap(), csv, "the CSV is untouched");
        assert_eq!(
            std::fs::read(&ck).unwrap(),
            ck_bytes,
            "the checkpoint is untouched"
        );
        String::from_utf8(o.stderr).unwrap()
    };
    let err = fails(&good[..good.len() / 2], &[]);
    assert!(
        err.contains("rope.ck: corrupt checkpoint: checksum mismatch"),
        "{err}"
    );
    let mut version = good.clone();
    version[8] = 9;
    let err = fails(&version, &[]);
    assert!(err.contains("checkpoint format version 9"), "{err}");
    let err = fails(b"hello", &[]);
    assert!(err.contains("not a mass-spring checkpoint"), "{err}");
    let err = fails(&good, &["--sample-rate", "2000"]);
    assert!(err.contains("written with other arguments"), "{err}");
    // Another scene: the 1D rope.
    std::fs::write(&ck, &good).unwrap();
    let other = scene.with_file_name("rope_1d.ron");
    let o = bin()
        .args(["run", other.to_str().unwrap(), "--steps", "300"])
        .args(["--out"])
        .arg(&out)
        .arg("--resume")
        .arg(&ck)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(err.contains("written for another scene"), "{err}");
    assert_eq!(std::fs::read(&out).unwrap(), csv);
}

/// A 1D mass on a spring-damper to a fixed point, in physical units, displaced from rest by
/// 1 mm (rest length 100 m: the mass never reaches its anchor, the law stays linear).
fn oscillator_scene(file: &str, k: f32, z: f32) -> PathBuf {
    let path = tmp(file);
    let text = format!(
        "(dimension: 1, sample_rate: 1000.0, masses: [(name: \"anchor\", fixed: true, position: (0.0)), \
         (name: \"bob\", mass: 1.0, position: (100.001))], \
         links: [(a: \"anchor\", b: \"bob\", stiffness: {k}, damping: {z}, rest_length: 100.0)])"
    );
    std::fs::write(&path, text).unwrap();
    path
}

/// `mass-spring run SCENE --steps STEPS --summary EXTRA…`, run to its end.
fn run_for(scene: &Path, steps: u64, extra: &[&str]) -> std::process::Output {
    bin()
        .args([
            "run",
            scene.to_str().unwrap(),
            "--steps",
            &steps.to_string(),
            "--summary",
        ])
        .args(extra)
        .output()
        .unwrap()
}

fn summary_of_run(scene: &Path, extra: &[&str]) -> serde_json::Value {
    let o = run_for(scene, 3000, extra);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn a_diverging_scene_gets_a_fix_and_each_factor_alone_makes_it_stable() {
    // LeapFrog at Ka = h²k/m = 3.2, Za = hz/m = 0.6: Ka + 2 Za = 4.4 > 4, a real root of
    // −1.54 (energy ×2.4 a step: the watch's runaway).
    let (k, z) = (3.2e6_f32, 600.0_f32);
    let s = summary_of_run(&oscillator_scene("unstable.ron", k, z), &[]);
    assert_eq!(s["diverged"], true, "{s}");
    let d = &s["divergence"];
    assert_eq!(d["growth"], "oscillating", "{d}");
    assert!(d["step"].as_u64().unwrap() < 30, "{d}");
    let factor = |name: &str| d["fix"][name].as_f64().unwrap() as f32;
    // The exact boundaries (Ka < 2.8; Za < 0.4; 3.2/c² + 1.2/c < 4), 10 % inside.
    assert!((factor("stiffness") - 0.9 * 2.8 / 3.2).abs() < 1e-3, "{d}");
    assert!((factor("damping") - 0.9 * 0.4 / 0.6).abs() < 1e-3, "{d}");
    let c = (1.2 + (1.44f32 + 51.2).sqrt()) / 8.0;
    assert!((factor("sample_rate") - 1.1 * c).abs() < 2e-3, "{d}");
    for (file, k, z) in [
        ("stiffer.ron", k * factor("stiffness"), z),
        ("less_damped.ron", k, z * factor("damping")),
    ] {
        let s = summary_of_run(&oscillator_scene(file, k, z), &[]);
        assert_eq!(s["diverged"], false, "{file}: {s}");
    }
    let fe = format!("{}", 1000.0 * factor("sample_rate"));
    let s = summary_of_run(
        &oscillator_scene("faster.ron", k, z),
        &["--sample-rate", &fe],
    );
    assert_eq!(s["diverged"], false, "Fe = {fe}: {s}");
}

/// Resident memory of a running process, in kB (`VmRSS` of `/proc/PID/status`).
fn resident_kb(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

#[test]
fn a_million_step_run_keeps_its_resident_memory_flat() {
    // The 1D rope for 1e6 steps, a row every 1e5: memory is measured, not assumed.
    let out = tmp("long.csv");
    let mut child = bin()
        .args([
            "run",
            rope().with_file_name("rope_1d.ron").to_str().unwrap(),
        ])
        .args(["--steps", "1000000", "--record-every", "100000", "--out"])
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut samples = Vec::new();
    while child.try_wait().unwrap().is_none() {
        if let Some(kb) = resident_kb(child.id()) {
            samples.push(kb);
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(child.wait().unwrap().success());
    assert!(
        samples.len() >= 10,
        "the run was too short to sample: {samples:?}"
    );
    // After the first tenth (the App built, the tables compiled), it does not grow.
    let settled = samples[samples.len() / 10];
    let peak = *samples.iter().max().unwrap();
    eprintln!(
        "resident memory: settled {settled} kB, peak {peak} kB over {} samples",
        samples.len()
    );
    assert!(peak <= settled + 512, "grew from {settled} kB to {peak} kB");
    let rows = std::fs::read_to_string(&out).unwrap().lines().count();
    assert_eq!(rows, 1 + 9 * 11);
}

#[test]
fn a_million_mass_scene_loads_and_runs_and_a_larger_one_is_refused_at_once() {
    // A relaxed 1D rope of 1e6 masses (positions and rest lengths exact in f32): it loads,
    // runs, and stays exactly at rest — no force, no motion, zero energy throughout.
    let scene = tmp("million.ron");
    let rope = |segments: u64| {
        format!(
            "(dimension: 1, sample_rate: 1000.0, masses: [], links: [], builders: [Rope(name: \"r\", \
             from: (0.0), to: ({segments}.0), segments: {segments}, law: (stiffness: 100.0, damping: 0.1))])"
        )
    };
    std::fs::write(&scene, rope(999_999)).unwrap();
    let o = run_for(&scene, 10, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        (s["masses"].as_u64(), s["links"].as_u64()),
        (Some(1_000_000), Some(999_999))
    );
    assert_eq!(s["diverged"], false, "{s}");
    assert_eq!(
        (s["energy_start"].as_f64(), s["energy_end"].as_f64()),
        (Some(0.0), Some(0.0))
    );
    // Past the scene limit (2^24 masses), refused before a mass is made: exit 2, the builder
    // named.
    std::fs::write(&scene, rope(100_000_000)).unwrap();
    let o = run_for(&scene, 10, &[]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(
        err.contains("builder #0 (\"r\") brings the scene to 100000001 masses"),
        "{err}"
    );
}

/// A 1D fixed–fixed string of `n` unit masses at 44.1 kHz, each link `(Ka, Za)` (rest
/// length 1), mass `m2` plucked by `pluck`.
fn string_scene(file: &str, n: usize, ka: f64, za: f64, pluck: f64) -> PathBuf {
    let fe = 44_100.0_f64;
    let (k, z) = (ka * fe * fe, za * fe);
    let mut masses = vec!["(name: \"a\", fixed: true, position: (0.0))".to_string()];
    for i in 1..=n {
        let x = i as f64 + if i == 2 { pluck } else { 0.0 };
        masses.push(format!("(name: \"m{i}\", mass: 1.0, position: ({x}))"));
    }
    masses.push(format!(
        "(name: \"b\", fixed: true, position: ({}.0))",
        n + 1
    ));
    let names: Vec<String> = std::iter::once("a".to_string())
        .chain((1..=n).map(|i| format!("m{i}")))
        .chain(std::iter::once("b".to_string()))
        .collect();
    let links: Vec<String> = names
        .windows(2)
        .map(|w| {
            format!(
                "(a: \"{}\", b: \"{}\", stiffness: {k}, damping: {z}, rest_length: 1.0)",
                w[0], w[1]
            )
        })
        .collect();
    let text = format!(
        "(dimension: 1, sample_rate: {fe}, masses: [{}], links: [{}])",
        masses.join(", "),
        links.join(", ")
    );
    let path = tmp(file);
    std::fs::write(&path, text).unwrap();
    path
}

/// Renders `scene` for `steps` clock steps to a float WAV listening to `m5`, and reads it.
fn rendered(scene: &Path, steps: u64) -> Vec<f32> {
    let wav = scene.with_extension("wav");
    let wav_arg = wav.to_str().unwrap();
    let o = run_for(
        scene,
        steps,
        &["--wav", wav_arg, "--listen", "m5", "--wav-float"],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(s["wav"]["samples"], steps, "{s}");
    assert_eq!(s["wav"]["clipped"], 0, "{s}");
    let bytes = std::fs::read(&wav).unwrap();
    assert_eq!(&bytes[..4], b"RIFF");
    assert_eq!(u16::from_le_bytes([bytes[20], bytes[21]]), 3, "IEEE float");
    assert_eq!(
        u32::from_le_bytes(bytes[24..28].try_into().unwrap()),
        44_100
    );
    let x: Vec<f32> = bytes[44..]
        .chunks(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect();
    assert_eq!(x.len() as u64, steps);
    x
}

/// `4 sin²(jπ / (2(n+1)))`: the eigenvalue of mode `j` of the fixed–fixed chain's Laplacian.
fn chain_eigenvalue(j: usize, n: usize) -> f64 {
    let s = (j as f64 * std::f64::consts::PI / (2.0 * (n as f64 + 1.0))).sin();
    4.0 * s * s
}

#[test]
fn a_plucked_string_rings_at_the_frequencies_leapfrog_predicts() {
    // theory.md §10: mode j of a fixed–fixed string of n masses rings, under LeapFrog, at
    // cos(ω_j h) = 1 − 2 Ka sin²(jπ / (2(n+1))). Rendered to a float WAV (one second at
    // 44.1 kHz, listening to mass 5: every mode is heard there and at the pluck), each of the
    // twenty peaks is where the formula says to < 0.05 % (0.0016 % at worst, mode 1).
    let (n, ka, rate) = (20, 0.1_f64, 44_100.0_f64);
    let x = rendered(&string_scene("string.ron", n, ka, 0.0, 0.01), 44_100);
    for j in 1..=n {
        let lambda = chain_eigenvalue(j, n);
        let predicted = (1.0 - 0.5 * ka * lambda).acos() * rate / (2.0 * std::f64::consts::PI);
        let measured = peak_near(&x, rate, predicted, 3.0);
        let error = (measured / predicted - 1.0).abs();
        assert!(
            error < 5e-4,
            "mode {j}: predicted {predicted:.3} Hz, measured {measured:.3} Hz ({:.4} %)",
            100.0 * error
        );
    }
}

#[test]
fn a_damped_string_decays_at_the_rates_leapfrog_predicts() {
    // theory.md §10: with dampers Za on the links, mode j's two roots have modulus
    // sqrt(1 − Za λ_j): it decays at σ_j = −ln(1 − Za λ_j) / (2h), and rings at
    // cos(ω_j h) = (2 − (Ka + Za) λ_j) / (2 sqrt(1 − Za λ_j)). The frequencies from one
    // second; the decay from the peak's height over a window of T_j = 1/σ_j (at most half a
    // second) against the window before it (Hann windows of the same shape T_j apart: exactly
    // e^{−σ T_j} for a decaying tone). The pluck is large (0.3 of the rest length, still far
    // from a crossing) and the windows follow each mode's decay: the f32 state's rounding
    // drives every mode with a faint noise, which holds up a mode's height once it has decayed
    // near it.
    let (n, ka, za, rate) = (20, 0.1_f64, 2e-4_f64, 44_100.0_f64);
    let x = rendered(&string_scene("damped.ron", n, ka, za, 0.3), 44_100);
    for j in 1..=12 {
        let lambda = chain_eigenvalue(j, n);
        let modulus = (1.0 - za * lambda).sqrt();
        let sigma = -(1.0 - za * lambda).ln() / 2.0 * rate;
        let cos = (2.0 - (ka + za) * lambda) / (2.0 * modulus);
        let f = cos.acos() * rate / (2.0 * std::f64::consts::PI);
        let measured_f = peak_near(&x, rate, f, 3.0);
        assert!(
            (measured_f / f - 1.0).abs() < 5e-4,
            "mode {j}: {measured_f:.3} Hz against {f:.3} Hz"
        );
        let window = ((rate / sigma) as usize).min(x.len() / 2);
        let (first, second) = (&x[..window], &x[window..2 * window]);
        let ratio = windowed_magnitude(second, rate, f) / windowed_magnitude(first, rate, f);
        let measured_sigma = -ratio.ln() * rate / window as f64;
        assert!(
            (measured_sigma / sigma - 1.0).abs() < 0.01,
            "mode {j}: decays at {measured_sigma:.4}/s against {sigma:.4}/s"
        );
    }
}

#[test]
fn wav_options_are_checked_before_anything_runs() {
    let scene = string_scene("string_bad.ron", 4, 0.1, 0.0, 0.01);
    let wav = tmp("bad.wav");
    for (listen, message) in [
        ("nobody", "has no mass named \"nobody\""),
        ("m2:y", "is 1D (axes x)"),
    ] {
        let o = run_for(
            &scene,
            10,
            &["--wav", wav.to_str().unwrap(), "--listen", listen],
        );
        assert_eq!(o.status.code(), Some(2));
        let err = String::from_utf8(o.stderr).unwrap();
        assert!(err.contains(message), "{err}");
        assert!(!wav.exists());
    }
    // A fixed gain that clips says so, and the summary counts the clipped samples.
    let wav_arg = wav.to_str().unwrap();
    let o = run_for(
        &scene,
        100,
        &["--wav", wav_arg, "--listen", "m2", "--wav-gain", "1000"],
    );
    assert!(o.status.success());
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(
        err.contains("samples beyond full scale at gain 1000 (clipped)"),
        "{err}"
    );
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(s["wav"]["clipped"].as_u64().unwrap() > 0, "{s}");
}

#[test]
fn report_names_what_the_scene_does_not_need() {
    // A 3D rope swinging in its vertical plane, a ground it never reaches, a stop that never
    // closes, and a mass out of gravity's groups that never moves.
    let path = tmp("report.ron");
    std::fs::write(
        &path,
        r#"(
            dimension: 3,
            sample_rate: 1000.0,
            masses: [
                (name: "idle", position: (3.0, 3.0, 0.0), groups: 2),
                (name: "probe", position: (-1.0, 0.0, 0.0), groups: 1),
            ],
            links: [(a: "probe", b: "rope/8", stiffness: 10.0, active_below: 0.01)],
            builders: [Rope(name: "rope", from: (0.0, 0.0, 0.0), to: (2.0, 0.0, 0.0), segments: 8,
                            mass: 0.1, law: (stiffness: 200.0, damping: 0.05))],
            gravity: (0.0, -9.81, 0.0),
            gravity_groups: 1,
            ground: (height: -50.0, stiffness: 1e4, damping: 1.0),
        )"#,
    )
    .unwrap();
    let o = bin()
        .args(["report", path.to_str().unwrap(), "--seconds", "1", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(report["steps"], 1000);
    assert_eq!(
        (report["masses"].as_u64(), report["links"].as_u64()),
        (Some(11), Some(9))
    );
    let findings = report["findings"].as_array().unwrap();
    let kind = |k: &str| {
        findings
            .iter()
            .find(|f| f["kind"] == k)
            .unwrap_or_else(|| panic!("{k}: {report:#}"))
    };
    assert_eq!(kind("lower-dimension")["dimension"], 2);
    assert_eq!(kind("macro-link-idle")["macro_link"], "ground");
    assert_eq!(
        kind("conditional-never-active")["links"],
        serde_json::json!([0])
    );
    // The probe hangs out of everything's way too: gravity pulls it, nothing else.
    assert_eq!(
        kind("motionless-masses")["masses"],
        serde_json::json!(["idle"])
    );
    assert_eq!(findings.len(), 4, "{report:#}");
    // And in words.
    let o = bin()
        .args(["report", path.to_str().unwrap(), "--seconds", "1"])
        .output()
        .unwrap();
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("ground never acted"), "{text}");
    assert!(
        text.contains("never moved farther than") && text.contains(": idle"),
        "{text}"
    );
}
