//! # mass-spring-lab
//!
//! Regenerates every accuracy chart and table of the project into `docs/lab/` (PNG, plus the CSV
//! behind each chart, plus `docs/lab/README.md` with the measured orders):
//!
//! - work-precision diagrams (error against wall time, one curve per integrator) on a damped
//!   oscillator (exact solution), a fixed–fixed chain (exact modal solution) and a hanging 3D
//!   cloth (against an RK4 reference at a much smaller step);
//! - convergence (error against `h`, measured order per method);
//! - energy error against time over a long run;
//! - stability maps in the (Ka, Za) plane over the theoretical boundaries.
//!
//! `cargo run --release -p mass_spring_lab [-- --out DIR]` (default `docs/lab`, under the current
//! directory: run it from the repository's root to regenerate the committed charts).

mod problems;

use std::path::PathBuf;

use indicatif::{ProgressBar, ProgressStyle};
use mass_spring_core::Integrator;
use mass_spring_core::stability::oscillator_stable;
use mass_spring_lab::charts::{
    Legend, Series, StabilityPanel, loglog, loglog_with, stability_map, write_csv,
};
use problems::{Chain, DampedOscillator, HangingCloth, Problem, diverges, energy_error};

type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

/// Step counts swept on each problem, coarse to fine.
const STEPS: [u32; 9] = [8, 12, 20, 32, 50, 80, 128, 200, 320];
/// Step counts of the convergence chart: far enough into the asymptotic range for the first-order
/// schemes.
const CONVERGENCE_STEPS: [u32; 12] = [10, 16, 25, 40, 64, 100, 160, 250, 400, 640, 1000, 1600];

fn label(i: Integrator) -> &'static str {
    i.name()
}

/// Least-squares slope of log(error) against log(h) over the points above the f32 floor and
/// below 0.1 (asymptotic range).
fn order(points: &[(f64, f64)]) -> Option<f64> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| p.1.is_finite() && p.1 > 3e-6 && p.1 < 0.02)
        .map(|p| (p.0.ln(), p.1.ln()))
        .collect();
    if pts.len() < 3 {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
    let num: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let den: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    Some(num / den)
}

/// Wall time of one run, averaged over enough repetitions to last 2 ms.
/// Mean seconds of stepping per run, and the error of the last run: runs are repeated until
/// they add up to 2 ms of stepping.
fn timed(problem: &dyn Problem, integrator: Integrator, steps: u32) -> (f64, f64) {
    let (mut reps, mut total) = (0u32, 0.0);
    let mut error = 0.0;
    while reps == 0 || total < 2e-3 {
        let (seconds, e) = problem.run(integrator, steps);
        total += seconds;
        error = e;
        reps += 1;
    }
    (total / f64::from(reps), error)
}

/// The accuracy lab: work-precision, convergence, energy and stability charts of every
/// integrator, with the CSV behind each.
#[derive(clap::Parser)]
#[command(name = "mass-spring-lab", version)]
struct Args {
    /// Where the charts, their CSV and the README go.
    #[arg(long, value_name = "DIR", default_value = "docs/lab")]
    out: PathBuf,
    /// Instead of the lab: draw the benchmarks' CSVs (`benches/step.rs`, `benches/contacts.rs`
    /// and the peers' `--csv FILE`) as one chart per scene, `SCENE.png` in `--out`, with the
    /// rows behind it as `SCENE.csv`: ns per link-step against the number of links.
    #[arg(long, value_name = "FILE", num_args = 1..)]
    perf_csv: Vec<PathBuf>,
    /// Instead of the lab: render a plucked 20-mass string at 44.1 kHz and chart its measured
    /// modes against LeapFrog's dispersion (`modes.png` and `modes.csv` in DIR).
    #[arg(long, value_name = "DIR")]
    audio_modes: Option<PathBuf>,
}

/// The string's modes, measured on one second of its sound against LeapFrog's dispersion
/// relation (`docs/theory.md` §10) and the continuous-time formula.
fn modes(dir: &std::path::Path) -> Result<()> {
    use mass_spring_core::audio::{AudioWorld, Listen, Signal, string};
    use mass_spring_core::spectrum::peak_near;
    use mass_spring_lab::charts::{ModeRow, modes_chart};
    let (n, ka, rate) = (20usize, 0.1_f64, 44_100.0_f64);
    let (m, spacing) = (1.0_f32, 1.0_f32);
    let k = (ka * rate * rate) as f32 * m;
    let mut model = string(n, m, spacing, k, 0.0);
    // Plucked at mass 2 by a hundredth of the spacing, heard at mass 5: every mode sounds.
    model.masses.state[2].position += 0.01;
    let listen = Listen {
        signal: Signal::Displacement { mass: 5, axis: 0 },
        gain: 1.0,
    };
    let (mut world, _) = AudioWorld::new(model, rate as f32, Integrator::LeapFrog, vec![listen])
        .map_err(|e| e.to_string())?;
    let mut x = vec![0.0; rate as usize];
    world.render(&mut x);
    let omega0 = ka.sqrt() * rate;
    let mut csv = String::from("mode,continuous_hz,leapfrog_hz,measured_hz,relative_error\n");
    let rows: Vec<ModeRow> = (1..=n)
        .map(|j| {
            let s = (j as f64 * std::f64::consts::PI / (2.0 * (n as f64 + 1.0))).sin();
            let tau = 2.0 * std::f64::consts::PI;
            let predicted = (1.0 - 2.0 * ka * s * s).acos() * rate / tau;
            let continuous = 2.0 * omega0 * s / tau;
            let measured = peak_near(&x, rate, predicted, 3.0);
            ModeRow {
                mode: j,
                continuous,
                predicted,
                measured,
            }
        })
        .collect();
    for r in &rows {
        csv.push_str(&format!(
            "{},{:.4},{:.4},{:.4},{:e}\n",
            r.mode,
            r.continuous,
            r.predicted,
            r.measured,
            (r.measured / r.predicted - 1.0).abs()
        ));
    }
    std::fs::create_dir_all(dir)?;
    std::fs::write(dir.join("modes.csv"), csv)?;
    let worst = rows
        .iter()
        .map(|r| (r.measured / r.predicted - 1.0).abs())
        .fold(0.0, f64::max);
    let png = dir.join("modes.png");
    modes_chart(
        &png,
        "The modes of a plucked string of 20 masses (LeapFrog, Ka = 0.1, 44.1 kHz)",
        &format!(
            "one second of mass 5's displacement, Hann-windowed peaks; measured within {:.1e} \
             of the dispersion relation at worst",
            worst
        ),
        &rows,
    )?;
    println!("wrote {} (worst relative error {worst:.2e})", png.display());
    Ok(())
}

/// The header every benchmark's CSV starts with (the peers' adds columns after these).
const PERF_HEADER: &str = "scene,size,masses,links,variant,ns_per_link_step,ratio_to_naive";

/// The variants a chart draws; the others (memory, the predictor, the watch, the kernels and
/// layouts kept as baselines, "(before …)") stay in the tables.
fn charted(variant: &str) -> bool {
    [
        "naive",
        "core Vec3A, 1 thread",
        "core Vec3A, 2 threads",
        "core Vec3A + the watch's energy",
        "core f32 (the rope in 1D)",
        "plugin, 1 thread",
        "plugin, 2 threads",
        "grid, ",
        "avian3d",
        "rapier3d",
        "peers run: core, 2 threads",
    ]
    .iter()
    .any(|p| variant.starts_with(p))
        && !variant.contains("per-step")
        && !variant.contains("four lanes")
        && !variant.contains("rayon")
        && !variant.contains("rupture link")
        && !variant.contains("apart")
        && !variant.contains("(before")
}

/// The fields of one CSV line, a quoted field's commas kept.
fn csv_fields(line: &str) -> Vec<String> {
    let (mut fields, mut field, mut quoted) = (Vec::new(), String::new(), false);
    for c in line.chars() {
        match c {
            '"' => quoted = !quoted,
            ',' if !quoted => fields.push(std::mem::take(&mut field)),
            c => field.push(c),
        }
    }
    fields.push(field);
    fields
}

/// The benchmarks' charts: for each scene found in `csvs`, `SCENE.png` in `out` (one curve per
/// charted variant, ns per link-step against links, log-log) and `SCENE.csv`, its rows.
fn perf_chart(csvs: &[PathBuf], out: &std::path::Path) -> Result<()> {
    // scene → (rows as read, series)
    let mut scenes: Vec<(String, Vec<String>, Vec<Series>)> = Vec::new();
    for csv in csvs {
        let text = std::fs::read_to_string(csv)
            .map_err(|e| format!("cannot read {}: {e}", csv.display()))?;
        let mut lines = text.lines().enumerate();
        match lines.next() {
            Some((_, header)) if header.starts_with(PERF_HEADER) => {}
            _ => {
                return Err(
                    format!("{}:1: expected the header {PERF_HEADER}", csv.display()).into(),
                );
            }
        }
        for (n, line) in lines {
            let bad = || format!("{}:{}: expected {PERF_HEADER}", csv.display(), n + 1);
            let f = csv_fields(line);
            if f.len() < 7 {
                return Err(bad().into());
            }
            let links: f64 = f[3].parse().map_err(|_| bad())?;
            let ns: f64 = f[5].parse().map_err(|_| bad())?;
            let (scene, variant) = (f[0].clone(), f[4].clone());
            let at = match scenes.iter().position(|(s, ..)| *s == scene) {
                Some(at) => at,
                None => {
                    scenes.push((scene, Vec::new(), Vec::new()));
                    scenes.len() - 1
                }
            };
            let (_, rows, series) = &mut scenes[at];
            rows.push(
                f[..7]
                    .iter()
                    .map(|v| {
                        if v.contains(',') {
                            format!("\"{v}\"")
                        } else {
                            v.clone()
                        }
                    })
                    .collect::<Vec<_>>()
                    .join(","),
            );
            if !charted(&variant) {
                continue;
            }
            match series.iter_mut().find(|s| s.label == variant) {
                Some(s) => s.points.push((links, ns)),
                None => series.push(Series {
                    label: variant,
                    points: vec![(links, ns)],
                }),
            }
        }
    }
    if scenes.iter().all(|(_, rows, _)| rows.is_empty()) {
        return Err("the CSVs hold no rows".into());
    }
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    for (scene, rows, series) in &scenes {
        let csv = out.join(format!("{scene}.csv"));
        std::fs::write(&csv, format!("{PERF_HEADER}\n{}\n", rows.join("\n")))
            .map_err(|e| format!("cannot write {}: {e}", csv.display()))?;
        let (title, x, y) = match scene.as_str() {
            "cloth" => (
                "One step of a cloth: structural + shear links, pinned",
                "links",
                "ns per link-step",
            ),
            "rope" => (
                "One step of a rope pinned at both ends",
                "links",
                "ns per link-step",
            ),
            "lattice" => (
                "One step of a 3D lattice of rupture links",
                "links",
                "ns per link-step",
            ),
            "particles" => (
                "One contact pass of a 2D pile of particles",
                "particles",
                "ns per particle",
            ),
            _ => ("One step", "links", "ns per link-step"),
        };
        let png = out.join(format!("{scene}.png"));
        loglog_with(
            &png,
            title,
            "one run per benchmark, lower is faster; 16 steps a frame for the plugin; peers timed in their own run (crates/mass_spring_peers)",
            x,
            y,
            series,
            Legend::Beside,
        )?;
        println!("wrote {} and {}", png.display(), csv.display());
    }
    Ok(())
}

fn main() -> Result<()> {
    let args = <Args as clap::Parser>::parse();
    mass_spring_lab::register_font()?;
    if !args.perf_csv.is_empty() {
        return perf_chart(&args.perf_csv, &args.out);
    }
    if let Some(dir) = &args.audio_modes {
        return modes(dir);
    }
    let out = args.out;
    std::fs::create_dir_all(&out)?;

    let problems: Vec<Box<dyn Problem>> = vec![
        Box::new(DampedOscillator {
            omega: std::f64::consts::TAU,
            zeta: 0.05,
        }),
        Box::new(Chain { n: 7, k: 40.0 }),
        Box::new(HangingCloth::new(320 * 8)),
    ];
    let integrators = Integrator::ALL;
    let (ka_cells, za_cells) = (80usize, 40usize);
    let total = (problems.len() * integrators.len() * STEPS.len()
        + integrators.len() * CONVERGENCE_STEPS.len()
        + integrators.len()
        + integrators.len() * ka_cells * za_cells) as u64;
    let bar = ProgressBar::new(total);
    bar.set_style(ProgressStyle::with_template(
        "{msg:28} {wide_bar} {pos}/{len} {elapsed}",
    )?);
    let mut report = String::from(
        "# Accuracy lab\n\nGenerated by `cargo run --release -p mass_spring_lab`; every chart has its CSV \
         beside it. The core computes in f32: errors below ≈ 1e-6 are round-off, not truncation.\n\n",
    );

    // Work-precision diagrams.
    for (p, problem) in problems.iter().enumerate() {
        bar.set_message(format!("work-precision {}", p + 1));
        let mut series = Vec::new();
        for &integrator in &integrators {
            let mut points = Vec::new();
            for &steps in &STEPS {
                let (time, error) = timed(problem.as_ref(), integrator, steps);
                if error.is_finite() && error < 10.0 {
                    points.push((time, error));
                }
                bar.inc(1);
            }
            series.push(Series {
                label: label(integrator).into(),
                points,
            });
        }
        let slug = ["oscillator", "chain", "cloth"][p];
        let png = out.join(format!("work_precision_{slug}.png"));
        loglog(
            &png,
            &format!("Work-precision: {}", problem.name()),
            "error at the end of the run against wall time per run (diverged runs left out); f32",
            "wall time per run (s)",
            "error (m)",
            &series,
        )?;
        write_csv(
            &out.join(format!("work_precision_{slug}.csv")),
            "seconds",
            "error",
            &series,
        )?;
        report += &format!("![work-precision {slug}](work_precision_{slug}.png)\n\n");
    }

    // Convergence on the undamped oscillator.
    bar.set_message("convergence");
    let oscillator = DampedOscillator {
        omega: std::f64::consts::TAU,
        zeta: 0.0,
    };
    let mut series = Vec::new();
    report += "## Convergence on the undamped 1 Hz oscillator\n\n| integrator | expected order | measured |\n| --- | ---: | ---: |\n";
    for &integrator in &integrators {
        let points: Vec<(f64, f64)> = CONVERGENCE_STEPS
            .iter()
            .map(|&steps| {
                bar.inc(1);
                (
                    oscillator.duration() / f64::from(steps),
                    oscillator.run(integrator, steps).1,
                )
            })
            .collect();
        let measured = order(&points);
        let text = measured.map_or("–".into(), |o| format!("{o:.2}"));
        report += &format!(
            "| {} | {} | {text} |\n",
            label(integrator),
            integrator.order()
        );
        series.push(Series {
            label: format!("{} (order {text})", label(integrator)),
            points,
        });
    }
    loglog(
        &out.join("convergence.png"),
        "Convergence: error against step h, undamped 1 Hz oscillator at t = 0.7 s",
        "measured order = least-squares slope of the points between 3e-6 (f32 round-off floor) and 0.02",
        "h (s)",
        "|x - x_exact| (m)",
        &series,
    )?;
    write_csv(&out.join("convergence.csv"), "h", "error", &series)?;
    report += "\n![convergence](convergence.png)\n\n";

    // Energy over a long run.
    bar.set_message("energy");
    let series: Vec<Series> = integrators
        .iter()
        .map(|&integrator| {
            bar.inc(1);
            Series {
                label: label(integrator).into(),
                points: energy_error(integrator, 0.1, 200_000),
            }
        })
        .collect();
    loglog(
        &out.join("energy.png"),
        "Energy error against time, undamped oscillator, Ka = 0.1 (200 000 steps)",
        "symplectic schemes stay bounded; explicit Euler grows ×(1 + Ka) per step, implicit Euler loses ×1/(1 + Ka), RK4 drifts slowly; clamped to [1e-7, 1e3]",
        "t (s)",
        "|E - E0| / E0",
        &series,
    )?;
    write_csv(
        &out.join("energy.csv"),
        "t",
        "relative_energy_error",
        &series,
    )?;
    report += "![energy](energy.png)\n\n";

    // Stability maps.
    let (ka_max, za_max) = (10.0_f32, 3.0_f32);
    let cell = (
        f64::from(ka_max) / ka_cells as f64,
        f64::from(za_max) / za_cells as f64,
    );
    let mut panels = Vec::new();
    let mut csv = String::from("integrator,ka,za,diverged\n");
    for &integrator in &integrators {
        bar.set_message(format!("stability {}", label(integrator)));
        let mut cells = Vec::new();
        for j in 0..za_cells {
            for i in 0..ka_cells {
                let ka = (i as f32 + 0.5) * ka_max / ka_cells as f32;
                let za = (j as f32 + 0.5) * za_max / za_cells as f32;
                let d = diverges(integrator, ka, za);
                csv += &format!("{},{ka},{za},{d}\n", label(integrator));
                cells.push((ka, za, d));
                bar.inc(1);
            }
        }
        // Every change of stability along Ka, row by row: the whole theoretical boundary.
        let mut boundary = Vec::new();
        for k in 0..=300 {
            let za = za_max * k as f32 / 300.0;
            let mut was = oscillator_stable(integrator, 1e-4, za);
            for i in 1..=2000 {
                let ka = ka_max * i as f32 / 2000.0;
                let now = oscillator_stable(integrator, ka, za);
                if now != was {
                    boundary.push((f64::from(ka), f64::from(za)));
                }
                was = now;
            }
        }
        panels.push(StabilityPanel {
            title: label(integrator).into(),
            cells,
            boundary,
        });
    }
    stability_map(
        &out.join("stability.png"),
        &panels,
        f64::from(ka_max),
        f64::from(za_max),
        cell,
    )?;
    std::fs::write(out.join("stability.csv"), csv)?;
    report += "## Stability maps\n\n![stability](stability.png)\n";
    std::fs::write(out.join("README.md"), report)?;
    bar.finish_with_message("done");
    println!("charts written to {}", out.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The benchmarks' CSVs become one chart per scene with one curve per charted variant
    /// (memory, predictor and comparison rows left to the table) and the rows behind it; a
    /// malformed row is refused with its line.
    #[test]
    fn the_perf_chart_reads_the_benchmarks_csv() {
        mass_spring_lab::register_font().unwrap();
        let dir = std::env::temp_dir().join(format!("perf-chart-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let step = dir.join("step.csv");
        std::fs::write(
            &step,
            format!(
                "{PERF_HEADER}\n\
                 cloth,32,1024,3906,\"naive dense, 1 thread\",3.3,1.0\n\
                 cloth,32,1024,3906,\"core Vec3A, 1 thread\",4.0,1.2\n\
                 cloth,32,1024,3906,\"stability predictor, Gershgorin only\",6.0,1.8\n\
                 cloth,128,16384,64770,\"naive dense, 1 thread\",5.2,1.0\n\
                 cloth,128,16384,64770,\"core Vec3A, 1 thread\",4.2,0.8\n"
            ),
        )
        .unwrap();
        let peers = dir.join("peers.csv");
        std::fs::write(
            &peers,
            format!(
                "{PERF_HEADER},core_2_threads_speedup\n\
                 cloth,128,16384,64770,\"avian3d 0.7 distance joints, 2 threads\",150.0,30.0,40.0\n\
                 rope,10000,10000,9999,\"rapier3d 0.36 soft body, 2 threads\",80.0,16.0,20.0\n"
            ),
        )
        .unwrap();
        let out = dir.join("out");
        perf_chart(&[step.clone(), peers], &out).unwrap();
        for scene in ["cloth", "rope"] {
            let png = std::fs::read(out.join(format!("{scene}.png"))).unwrap();
            assert_eq!(&png[1..4], b"PNG");
        }
        let cloth = std::fs::read_to_string(out.join("cloth.csv")).unwrap();
        // Every cloth row of both runs, charted or not, and none of the rope's.
        assert_eq!(cloth.lines().count(), 1 + 6, "{cloth}");
        assert!(cloth.contains("\"avian3d 0.7 distance joints, 2 threads\",150.0"));
        assert!(!cloth.contains("rapier"));
        std::fs::write(
            &step,
            format!("{PERF_HEADER}\ncloth,32,1024,many,\"x\",1,1\n"),
        )
        .unwrap();
        let err = perf_chart(&[step], &out).unwrap_err().to_string();
        assert!(
            err.ends_with(&format!("step.csv:2: expected {PERF_HEADER}")),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
