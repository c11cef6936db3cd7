//! The answer runs are measured against: RK4 from the scene's own step, halved again and again
//! until two successive refinements agree to a twentieth of the tolerance, or refining stops
//! helping (the f32 state's round-off floor) — and then the statement that they did not agree.

use std::time::Instant;

use bevy_mass_spring_physics::PhysicsVector;
use mass_spring_scene::SceneFile;

use super::ladder::Rung;
use super::metric::{Metric, Probe, error, frequency_of};
use super::trajectory::{Outcome, Trajectory, configured, record};

/// Refinements of the reference: RK4 at the scene's clock with its substeps `× 2^k`, `k` from 0
/// up to this.
pub const MAX_REFINEMENT: i32 = 12;
/// Two refinements agree when they differ by less than the tolerance over this.
pub const AGREEMENT: f64 = 20.0;
/// Refinements that may fail to agree better than the best pair so far before the search stops:
/// past a point the f32 state's round-off (a step's `h v` against the ulp of the position)
/// grows as `h` shrinks, and refining only makes the reference worse.
pub const PATIENCE: u32 = 2;
/// A refinement is not started if it would take longer than this (s): twice the last one.
pub const BUDGET_SECONDS: f64 = 120.0;
/// The scheme of the reference.
pub const INTEGRATOR: &str = "rk4";

/// The reference run and how far it can be trusted.
pub struct Reference {
    /// Every scene clock step of the finest refinement run.
    pub trajectory: Trajectory,
    /// Its configuration (RK4 at the scene's clock, `substeps` of it).
    pub rung: Rung,
    /// The metric between it and the refinement before it (infinite if there was none).
    pub agreement: f64,
    /// Whether `agreement` is below the tolerance `/ AGREEMENT`.
    pub converged: bool,
    /// The coordinate the frequency metric follows.
    pub probe: Option<Probe>,
    /// Refinements run.
    pub refinements: u32,
}

/// The reference of `file` over `grid_steps` scene clock steps, under `metric` at `tolerance`.
pub fn reference<V: PhysicsVector>(
    file: &SceneFile,
    grid_steps: u64,
    metric: Metric,
    tolerance: f64,
    names: &[String],
    name: &str,
    threads: usize,
) -> Result<Reference, String> {
    // The finer run of the best-agreeing pair so far, with its agreement.
    let mut best: Option<(Trajectory, Rung, f64)> = None;
    let mut previous: Option<Trajectory> = None;
    let (mut last_seconds, mut refinements, mut without_better) = (0.0, 0, 0);
    for k in 0..=MAX_REFINEMENT {
        if 2.0 * last_seconds > BUDGET_SECONDS || without_better >= PATIENCE {
            break;
        }
        let rung = Rung {
            level: k,
            clock_shift: 0,
            substeps: file.substeps << k,
        };
        let start = Instant::now();
        let configured = configured(file, rung, INTEGRATOR);
        let outcome = record::<V>(&configured, rung, grid_steps, name, threads)?;
        last_seconds = start.elapsed().as_secs_f64();
        let Outcome::Ran(run) = outcome else {
            previous = None;
            continue;
        };
        refinements += 1;
        let probe = Probe::of(&run);
        if metric == Metric::Frequency {
            let Some(p) = probe else {
                return Err(format!(
                    "{name}: nothing moves in the reference run: the frequency metric has nothing to measure"
                ));
            };
            if frequency_of(&run, p, f64::from(file.sample_rate)).is_none() {
                return Err(format!(
                    "{name}: mass \"{}\" (the one that moves most) does not make a whole period along {} in the run: run longer (--seconds) or use another --metric",
                    names[p.mass],
                    ["x", "y", "z"][p.axis]
                ));
            }
        }
        if let Some(coarser) = &previous {
            let agreement = error(metric, &run, coarser, probe, f64::from(file.sample_rate));
            if best.as_ref().is_none_or(|b| agreement < b.2) {
                best = Some((run.clone(), rung, agreement));
                without_better = 0;
            } else {
                without_better += 1;
            }
            if agreement <= tolerance / AGREEMENT {
                break;
            }
        }
        previous = Some(run);
    }
    let Some((trajectory, rung, agreement)) = best else {
        return Err(format!(
            "{name}: no reference: RK4 diverged or was predicted unstable at all but one refinement up to {} substeps",
            file.substeps << MAX_REFINEMENT
        ));
    };
    let probe = Probe::of(&trajectory);
    Ok(Reference {
        trajectory,
        rung,
        agreement,
        converged: agreement <= tolerance / AGREEMENT,
        probe,
        refinements,
    })
}
