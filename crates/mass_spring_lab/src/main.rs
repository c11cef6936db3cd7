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
    /// Instead of the lab: draw the step benchmark's CSV (`benches/step.rs --csv FILE`) as
    /// `step.png` beside it, ns per link-step against the number of links.
    #[arg(long, value_name = "FILE")]
    perf_csv: Option<PathBuf>,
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

/// The step benchmark's chart: one curve per variant, ns per link-step against links.
fn perf_chart(csv: &std::path::Path) -> Result<()> {
    let text =
        std::fs::read_to_string(csv).map_err(|e| format!("cannot read {}: {e}", csv.display()))?;
    let mut series: Vec<Series> = Vec::new();
    for (n, line) in text.lines().enumerate().skip(1) {
        // side,masses,links,"variant",ns_per_link_step,ratio_to_naive
        let bad = || {
            format!(
                "{}:{}: expected side,masses,links,\"variant\",ns,ratio",
                csv.display(),
                n + 1
            )
        };
        let mut head = line.splitn(4, ',');
        let links: f64 = head.nth(2).and_then(|v| v.parse().ok()).ok_or_else(bad)?;
        let rest = head.next().ok_or_else(bad)?;
        let mut tail = rest.rsplitn(3, ',');
        let _ratio = tail.next().ok_or_else(bad)?;
        let ns: f64 = tail.next().and_then(|v| v.parse().ok()).ok_or_else(bad)?;
        let variant = tail.next().ok_or_else(bad)?.trim_matches('"').to_string();
        // The chart keeps the step's variants; memory and predictor rows are the table's.
        if !(variant.starts_with("naive")
            || variant.starts_with("core")
            || variant.starts_with("plugin"))
        {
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
    if series.is_empty() {
        return Err(format!("{}: no rows", csv.display()).into());
    }
    let png = csv.with_extension("png");
    loglog_with(
        &png,
        "One step of a pinned cloth (benches/step.rs)",
        "ns per link-step against links, one run; lower is faster; 16 steps a frame for the plugin",
        "links",
        "ns per link-step",
        &series,
        Legend::Beside,
    )?;
    println!("wrote {}", png.display());
    Ok(())
}

fn main() -> Result<()> {
    let args = <Args as clap::Parser>::parse();
    mass_spring_lab::register_font()?;
    if let Some(csv) = &args.perf_csv {
        return perf_chart(csv);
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

    /// The step benchmark's CSV becomes a chart with one curve per step variant (memory and
    /// predictor rows left to the table); a malformed row is refused with its line.
    #[test]
    fn the_perf_chart_reads_the_benchmarks_csv() {
        mass_spring_lab::register_font().unwrap();
        let dir = std::env::temp_dir().join(format!("perf-chart-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let csv = dir.join("step.csv");
        std::fs::write(
            &csv,
            "side,masses,links,variant,ns_per_link_step,ratio_to_naive\n\
             32,1024,3906,\"naive dense, 1 thread\",3.3,1.0\n\
             32,1024,3906,\"core Vec3A, 1 thread\",4.0,1.2\n\
             32,1024,3906,\"stability predictor, Gershgorin only\",6.0,1.8\n\
             128,16384,64770,\"naive dense, 1 thread\",5.2,1.0\n\
             128,16384,64770,\"core Vec3A, 1 thread\",4.2,0.8\n",
        )
        .unwrap();
        perf_chart(&csv).unwrap();
        let png = std::fs::read(dir.join("step.png")).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        std::fs::write(
            &csv,
            "side,masses,links,variant,ns,ratio\n32,1024,many,\"x\",1,1\n",
        )
        .unwrap();
        let err = perf_chart(&csv).unwrap_err().to_string();
        assert!(
            err.ends_with("step.csv:2: expected side,masses,links,\"variant\",ns,ratio"),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
