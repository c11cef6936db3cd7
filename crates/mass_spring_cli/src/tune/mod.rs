//! `mass-spring tune`: the cheapest integrator, sample rate and substeps that run *this* scene
//! within an accuracy. Every configuration is the same physical scene (algorithmic `ka`/`za`
//! rescaled, [`SceneFile::retimed`]) run through the plugin headless; its error is measured
//! against a reference proved converged ([`reference`]) at the scene's clock steps, its cost as
//! wall seconds per simulated second (median of repeats). The predictor's unstable calls are
//! skipped and runs that diverge are marked, so a stiff scene is steered to a stable choice.

mod chart;
mod ladder;
mod metric;
mod reference;
mod rewrite;
mod trajectory;

use bevy_mass_spring_physics::PhysicsVector;
use mass_spring_core::Integrator;
use mass_spring_scene::SceneFile;
use serde_json::{Value, json};

use ladder::{MIN_STEPS, RUNGS, Rung, rungs_at};
pub use metric::Metric;
use reference::Reference;
use trajectory::{Outcome, configured, cost, record};

pub use chart::draw as chart;
pub use rewrite::write_choice;

/// What `tune` was asked.
pub struct Request {
    /// The error not to exceed, in the metric's unit.
    pub tolerance: f64,
    /// Simulated seconds of every run.
    pub seconds: f64,
    /// What the error measures.
    pub metric: Metric,
    /// Timed runs a configuration (the median is its cost).
    pub repeats: u32,
    /// Solver threads.
    pub threads: usize,
}

/// One configuration tried.
pub struct Row {
    /// The scheme.
    pub integrator: &'static str,
    /// Its clock and substeps.
    pub rung: Rung,
    /// The clock rate, Hz.
    pub sample_rate: f32,
    /// The error against the reference (`None` if it was not run or diverged; infinite if the
    /// metric could not be measured on it).
    pub error: Option<f64>,
    /// Wall seconds per simulated second.
    pub cost: Option<f64>,
    /// Neither called unstable by the predictor nor diverged.
    pub stable: bool,
}

/// The whole answer.
pub struct Tuning {
    /// What was asked.
    pub tolerance: f64,
    /// What was measured.
    pub metric: Metric,
    /// Simulated seconds of each run.
    pub seconds: f64,
    /// The scene's clock rate (the rate runs are compared at).
    pub scene_rate: f32,
    /// The reference.
    pub reference: Reference,
    /// Every configuration tried, scheme by scheme, cheapest rung first.
    pub rows: Vec<Row>,
    /// The cheapest row within the tolerance, if any (and if the reference converged).
    pub choice: Option<usize>,
    /// Parameters the file gives as `ka` or `za` (rescaled in every configuration).
    pub algorithmic: usize,
}

/// Runs the whole search on `file` (named `name`, its masses `names`).
pub fn tune<V: PhysicsVector>(
    file: &SceneFile,
    names: &[String],
    name: &str,
    request: &Request,
) -> Result<Tuning, String> {
    let scene_rate = file.sample_rate;
    let grid = (request.seconds * f64::from(scene_rate)).round();
    if grid < MIN_STEPS as f64 {
        return Err(format!(
            "{name}: {} s is {grid} clock steps at {scene_rate} Hz: too short to measure (at least {MIN_STEPS})",
            request.seconds
        ));
    }
    let grid = grid as u64;
    let (tolerance, metric, threads) = (request.tolerance, request.metric, request.threads);
    let reference = reference::reference::<V>(file, grid, metric, tolerance, names, name, threads)?;
    let mut rows = Vec::new();
    for integrator in Integrator::ALL.map(Integrator::name) {
        // Climbs from the cheapest rung; one rung past the first that meets the tolerance is
        // run for the chart, none after (each costs twice the one below).
        let mut met: Option<i32> = None;
        for level in -RUNGS..=RUNGS {
            if met.is_some_and(|m| level > m + 1) {
                break;
            }
            for rung in rungs_at(level, file.substeps) {
                if rung.clock_steps(grid) < MIN_STEPS {
                    continue;
                }
                let configured = configured(file, rung, integrator);
                let outcome = record::<V>(&configured, rung, grid, name, threads)?;
                let (error, cost) = match outcome {
                    Outcome::Ran(run) => {
                        let scene_rate = f64::from(scene_rate);
                        let probe = reference.probe;
                        let error =
                            metric::error(metric, &reference.trajectory, &run, probe, scene_rate);
                        let repeats = request.repeats;
                        let cost = cost::<V>(&configured, rung, grid, repeats, name, threads)?;
                        (Some(error), cost)
                    }
                    Outcome::Unstable | Outcome::Diverged => (None, None),
                };
                if error.is_some_and(|e| e <= tolerance) {
                    met.get_or_insert(level);
                }
                rows.push(Row {
                    integrator,
                    rung,
                    sample_rate: rung.sample_rate(scene_rate),
                    stable: cost.is_some(),
                    error: error.filter(|_| cost.is_some()),
                    cost,
                });
            }
        }
    }
    let choice = reference
        .converged
        .then(|| cheapest(&rows, tolerance))
        .flatten();
    Ok(Tuning {
        tolerance,
        metric,
        seconds: grid as f64 / f64::from(scene_rate),
        scene_rate,
        reference,
        rows,
        choice,
        algorithmic: file.algorithmic_parameters().len(),
    })
}

/// The cheapest stable row within `tolerance`.
fn cheapest(rows: &[Row], tolerance: f64) -> Option<usize> {
    let meets = |r: &Row| r.stable && r.error.is_some_and(|e| e <= tolerance);
    (0..rows.len())
        .filter(|&i| meets(&rows[i]))
        .min_by(|&a, &b| rows[a].cost.unwrap().total_cmp(&rows[b].cost.unwrap()))
}

/// A number for JSON: `null` when not finite.
fn number(v: Option<f64>) -> Value {
    v.filter(|v| v.is_finite())
        .map_or(Value::Null, |v| json!(v))
}

impl Tuning {
    /// The row chosen.
    pub fn chosen(&self) -> Option<&Row> {
        self.choice.map(|i| &self.rows[i])
    }

    /// The answer as one JSON object: `reference`, `table`, `choice` (null when nothing meets
    /// the tolerance or the reference did not converge).
    pub fn to_json(&self) -> Value {
        let r = &self.reference;
        // A row as the table and the choice share it.
        let config = |row: &Row| {
            json!({
                "integrator": row.integrator,
                "sample_rate": row.sample_rate,
                "substeps": row.rung.substeps,
                "error": number(row.error),
                "cost": number(row.cost),
            })
        };
        let with = |mut v: Value, key: &str, value: Value| {
            v[key] = value;
            v
        };
        let table: Vec<Value> = (self.rows.iter())
            .map(|row| with(config(row), "stable", json!(row.stable)))
            .collect();
        let choice = self.chosen().map_or(Value::Null, |row| {
            let margin = number(row.error.map(|e| self.tolerance / e));
            with(config(row), "margin", margin)
        });
        json!({
            "reference": {
                "integrator": reference::INTEGRATOR,
                "sample_rate": self.scene_rate,
                "substeps": r.rung.substeps,
                "converged": r.converged,
                "agreement": number(Some(r.agreement)),
                "refinements": r.refinements,
                "metric": self.metric.name(),
                "tolerance": self.tolerance,
                "seconds": self.seconds,
            },
            "table": table,
            "choice": choice,
        })
    }

    /// The answer as a table for a reader.
    pub fn to_text(&self, name: &str) -> String {
        use std::fmt::Write as _;
        let r = &self.reference;
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{name}: {} over {} s, against RK4 at {} Hz × {} substeps",
            self.metric.meaning(),
            self.seconds,
            self.scene_rate,
            r.rung.substeps
        );
        let _ = if r.converged {
            writeln!(
                out,
                "reference converged: its last two refinements differ by {:.2e}, under tolerance / {}",
                r.agreement,
                reference::AGREEMENT
            )
        } else {
            writeln!(
                out,
                "reference NOT converged: its last two refinements differ by {:.2e}, more than tolerance / {} = {:.2e}; the errors below are not trusted and nothing is chosen",
                r.agreement,
                reference::AGREEMENT,
                self.tolerance / reference::AGREEMENT
            )
        };
        if self.algorithmic > 0 {
            let _ = writeln!(
                out,
                "{} parameters are given as ka/za: each configuration rescales them to keep k and z (as --write does; run --sample-rate alone keeps ka, another spring)",
                self.algorithmic
            );
        }
        let _ = writeln!(
            out,
            "{:<17} {:>12} {:>9} {:>11} {:>12}  stable",
            "integrator", "sample_rate", "substeps", "error", "cost (s/s)"
        );
        let sci = |v: Option<f64>| match v {
            Some(v) if v.is_finite() => format!("{v:.3e}"),
            Some(_) => "unmeasured".into(),
            None => "-".into(),
        };
        for (i, row) in self.rows.iter().enumerate() {
            let _ = writeln!(
                out,
                "{:<17} {:>12} {:>9} {:>11} {:>12}  {}{}",
                row.integrator,
                row.sample_rate,
                row.rung.substeps,
                sci(row.error),
                sci(row.cost),
                if row.stable { "yes" } else { "no" },
                if self.choice == Some(i) {
                    "  <- choice"
                } else {
                    ""
                }
            );
        }
        match self.chosen() {
            Some(row) => {
                let (e, c) = (row.error.unwrap(), row.cost.unwrap());
                let _ = writeln!(
                    out,
                    "cheapest within {:e}: {} at {} Hz, {} substep{}: error {e:.3e} ({:.1}× under), {c:.3e} s per simulated second ({:.0}× real time)",
                    self.tolerance,
                    row.integrator,
                    row.sample_rate,
                    row.rung.substeps,
                    if row.rung.substeps == 1 { "" } else { "s" },
                    self.tolerance / e,
                    1.0 / c
                );
            }
            None if r.converged => {
                let best = self
                    .rows
                    .iter()
                    .filter_map(|r| r.error)
                    .fold(f64::INFINITY, f64::min);
                let _ = writeln!(
                    out,
                    "nothing meets {:e}: the smallest error was {best:.3e}",
                    self.tolerance
                );
            }
            None => {}
        }
        out
    }
}
