//! # mass-spring
//!
//! Runs, checks and records scene files (`docs/scene-format.md`) headless, as fast as the machine
//! goes, without Bevy.
//!
//! ```text
//! mass-spring run SCENE [--steps N | --seconds T] [--sample-rate HZ] [--integrator NAME]
//!                       [--threads N] [--record-every K] [--out FILE.csv] [--summary]
//! mass-spring check SCENE [--json]
//! ```
//!
//! Exit status: 0 success; 1 `check` found the model unstable; 2 bad input (a malformed scene,
//! a wrong option), with one message naming the file and where. No partial output file is left.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use glam::{Vec2, Vec3A};
use mass_spring_core::divergence::{DivergenceWatch, classify};
use mass_spring_core::macro_links::ContactGrid;
use mass_spring_core::{Integrator, Parallelism, Vector};
use mass_spring_scene::{Scene, SceneFile};
use serde_json::json;

const USAGE: &str = "usage:
  mass-spring run SCENE [--steps N | --seconds T] [--sample-rate HZ] [--integrator NAME]
                        [--threads N] [--record-every K] [--out FILE.csv] [--summary]
  mass-spring check SCENE [--json]";

/// Options of `run`.
struct Run {
    scene: PathBuf,
    steps: Option<u64>,
    seconds: Option<f64>,
    sample_rate: Option<f32>,
    integrator: Option<String>,
    threads: usize,
    record_every: u64,
    out: Option<PathBuf>,
    summary: bool,
}

fn value<T: std::str::FromStr>(
    args: &mut impl Iterator<Item = String>,
    flag: &str,
) -> Result<T, String> {
    let v = args.next().ok_or_else(|| format!("{flag} needs a value"))?;
    v.parse().map_err(|_| format!("{flag}: '{v}' is not valid"))
}

fn parse_run(mut args: impl Iterator<Item = String>) -> Result<Run, String> {
    let scene = args.next().ok_or("run: which scene file?")?;
    let mut run = Run {
        scene: scene.into(),
        steps: None,
        seconds: None,
        sample_rate: None,
        integrator: None,
        threads: 1,
        record_every: 1,
        out: None,
        summary: false,
    };
    while let Some(flag) = args.next() {
        match flag.as_str() {
            "--steps" => run.steps = Some(value(&mut args, "--steps")?),
            "--seconds" => run.seconds = Some(value(&mut args, "--seconds")?),
            "--sample-rate" => run.sample_rate = Some(value(&mut args, "--sample-rate")?),
            "--integrator" => run.integrator = Some(value(&mut args, "--integrator")?),
            "--threads" => run.threads = value(&mut args, "--threads")?,
            "--record-every" => run.record_every = value(&mut args, "--record-every")?,
            "--out" => run.out = Some(value::<String>(&mut args, "--out")?.into()),
            "--summary" => run.summary = true,
            other => return Err(format!("run: unknown option '{other}'\n{USAGE}")),
        }
    }
    if run.steps.is_some() && run.seconds.is_some() {
        return Err("run: give --steps or --seconds, not both".into());
    }
    if run.record_every == 0 {
        return Err("--record-every: must be at least 1".into());
    }
    Ok(run)
}

fn load(path: &Path) -> Result<SceneFile, String> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| format!("{name}: cannot read: {e}"))?;
    mass_spring_scene::parse(&text, &name).map_err(|e| e.to_string())
}

/// Writes the CSV rows of every mass at `step`.
fn record<V: Vector>(
    out: &mut impl std::io::Write,
    scene: &Scene<V>,
    step: u64,
) -> std::io::Result<()> {
    let t = step as f64 / f64::from(scene.sample_rate);
    for (s, name) in scene.model.masses.state.iter().zip(&scene.names) {
        let (x, v) = (s.position.to_vec3(), s.velocity.to_vec3());
        writeln!(
            out,
            "{step},{t},{name},{},{},{},{},{},{}",
            x.x, x.y, x.z, v.x, v.y, v.z
        )?;
    }
    Ok(())
}

fn run_scene<V: Vector>(run: &Run, file: &SceneFile, name: &str) -> Result<(), String> {
    let mut scene = file.build::<V>(name).map_err(|e| e.to_string())?;
    let steps = run.steps.unwrap_or_else(|| {
        (run.seconds.unwrap_or(1.0) * f64::from(scene.sample_rate)).round() as u64
    });
    let par = Parallelism::with_threads(run.threads).map_err(|e| format!("--threads: {e}"))?;
    // Written next to the target and renamed at the end: no partial output on failure.
    let partial = run.out.as_ref().map(|p| p.with_extension("csv.partial"));
    let mut csv = match &partial {
        Some(p) => {
            let f = std::fs::File::create(p).map_err(|e| format!("{}: {e}", p.display()))?;
            let mut w = std::io::BufWriter::new(f);
            writeln!(w, "step,time,name,x,y,z,vx,vy,vz").map_err(|e| e.to_string())?;
            record(&mut w, &scene, 0).map_err(|e| e.to_string())?;
            Some(w)
        }
        None => None,
    };
    let bar = indicatif::ProgressBar::new(steps);
    let energy_start = scene.energy();
    let mut grid = ContactGrid::new();
    let mut broken = Vec::new();
    let mut watch = DivergenceWatch::default();
    let mut divergence = None;
    let mut stepping = 0.0_f64;
    let mut done = 0;
    for n in 1..=steps {
        let t = Instant::now();
        let outcome = scene.step(&mut grid, &par, &mut broken);
        stepping += t.elapsed().as_secs_f64();
        done = n;
        let runaway = watch.observe(scene.model.kinetic_energy(), &scene.model.masses.state);
        if !outcome.finite || runaway {
            let cause = if outcome.finite {
                let fastest = fastest(&scene, 5);
                classify(&scene.model, &fastest, 1.0 / scene.sample_rate)
            } else {
                mass_spring_core::divergence::DivergenceCause::NonFinite
            };
            divergence = Some((n - 1, cause));
            break;
        }
        if let Some(w) = csv.as_mut()
            && n % run.record_every == 0
        {
            record(w, &scene, n).map_err(|e| e.to_string())?;
        }
        if n % 1024 == 0 {
            bar.set_position(n);
        }
    }
    bar.finish_and_clear();
    if let (Some(mut w), Some(p), Some(out)) = (csv, &partial, &run.out) {
        w.flush().map_err(|e| e.to_string())?;
        drop(w);
        std::fs::rename(p, out).map_err(|e| format!("{}: {e}", out.display()))?;
    }
    if run.summary {
        let finite = |e: f64| if e.is_finite() { json!(e) } else { json!(null) };
        let summary = json!({
            "steps": done,
            "masses": scene.model.masses.len(),
            "links": scene.model.links.len(),
            "step_seconds": stepping,
            "links_broken": broken.len(),
            "diverged": divergence.is_some(),
            "divergence": divergence.map(|(step, cause)| json!({"step": step, "cause": cause.name()})),
            "energy_start": finite(energy_start),
            "energy_end": finite(scene.energy()),
        });
        println!("{summary}");
    }
    Ok(())
}

fn fastest<V: Vector>(scene: &Scene<V>, n: usize) -> Vec<usize> {
    let m = &scene.model.masses;
    let mut order: Vec<(f32, usize)> = (0..m.len())
        .filter(|&i| m.inv_mass[i] > 0.0)
        .map(|i| (m.state[i].velocity.length_squared(), i))
        .collect();
    order.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    order.into_iter().take(n).map(|(_, i)| i).collect()
}

fn cmd_run(run: Run) -> Result<(), String> {
    let name = run.scene.display().to_string();
    let mut file = load(&run.scene)?;
    if let Some(fe) = run.sample_rate {
        file.sample_rate = fe;
    }
    if let Some(i) = &run.integrator {
        file.integrator = i.clone();
    }
    let result = match file.dimension {
        1 => run_scene::<f32>(&run, &file, &name),
        2 => run_scene::<Vec2>(&run, &file, &name),
        3 => run_scene::<Vec3A>(&run, &file, &name),
        d => Err(format!("{name}: dimension {d} (must be 1, 2 or 3)")),
    };
    if result.is_err()
        && let Some(out) = &run.out
    {
        let _ = std::fs::remove_file(out.with_extension("csv.partial"));
    }
    result
}

fn check<V: Vector>(
    file: &SceneFile,
    name: &str,
) -> Result<mass_spring_core::StabilityReport, String> {
    let scene = file.build::<V>(name).map_err(|e| e.to_string())?;
    let integrator: Integrator = scene.integrator;
    Ok(mass_spring_core::stability::predict(
        &scene.model,
        1.0 / scene.sample_rate,
        integrator,
    ))
}

fn cmd_check(mut args: impl Iterator<Item = String>) -> Result<bool, String> {
    let path: PathBuf = args.next().ok_or("check: which scene file?")?.into();
    let json_out = match args.next().as_deref() {
        None => false,
        Some("--json") => true,
        Some(other) => return Err(format!("check: unknown option '{other}'\n{USAGE}")),
    };
    let name = path.display().to_string();
    let file = load(&path)?;
    let report = match file.dimension {
        1 => check::<f32>(&file, &name),
        2 => check::<Vec2>(&file, &name),
        3 => check::<Vec3A>(&file, &name),
        d => Err(format!("{name}: dimension {d} (must be 1, 2 or 3)")),
    }?;
    if json_out {
        println!(
            "{}",
            json!({
                "stable": report.stable,
                "highest_mode_ka": report.highest_mode_ka,
                "highest_mode_za": report.highest_mode_za,
                "limit": if report.limit.is_finite() { json!(report.limit) } else { json!(null) },
                "margin": report.margin,
                "advice": report.advice,
            })
        );
    } else {
        println!("{name}: {}", report.advice);
    }
    Ok(report.stable)
}

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let result = match args.next().as_deref() {
        Some("run") => parse_run(args)
            .and_then(cmd_run)
            .map(|()| ExitCode::SUCCESS),
        Some("check") => cmd_check(args).map(|stable| {
            if stable {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            }
        }),
        Some("--help" | "-h") => {
            println!("{USAGE}");
            Ok(ExitCode::SUCCESS)
        }
        _ => Err(USAGE.to_string()),
    };
    result.unwrap_or_else(|message| {
        eprintln!("mass-spring: {message}");
        ExitCode::from(2)
    })
}
