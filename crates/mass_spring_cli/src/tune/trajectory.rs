//! A run of one configuration through the plugin, headless: its states at the scene's clock
//! steps it shares (what runs are compared at), or only its wall time (what it costs).

use std::time::Instant;

use bevy_mass_spring_physics::PhysicsVector;
use glam::Vec3;
use mass_spring_scene::{HeadlessScene, SceneFile};

use super::ladder::Rung;
use crate::{refused, start};

/// A run's record at the scene's clock steps it shares with the scene.
#[derive(Clone)]
pub struct Trajectory {
    /// The scene's clock step of each record, rising.
    pub grid: Vec<u64>,
    /// `masses` positions a record, in file order.
    pub positions: Vec<Vec3>,
    /// Total energy (kinetic, links, gravity's potential) of each record, J.
    pub energy: Vec<f64>,
    /// Masses a record.
    pub masses: usize,
}

impl Trajectory {
    /// Positions of record `r`.
    pub fn at(&self, r: usize) -> &[Vec3] {
        &self.positions[r * self.masses..(r + 1) * self.masses]
    }

    /// Records.
    pub fn len(&self) -> usize {
        self.grid.len()
    }
}

/// How a configuration ran.
pub enum Outcome {
    /// The predictor called it unstable: not run.
    Unstable,
    /// It diverged (the divergence watch stopped it, or a state became non-finite).
    Diverged,
    /// It ran to the end.
    Ran(Trajectory),
}

/// The scene as configuration `rung` of `integrator` runs it.
pub fn configured(file: &SceneFile, rung: Rung, integrator: &str) -> SceneFile {
    file.retimed(
        rung.sample_rate(file.sample_rate),
        rung.substeps,
        integrator,
    )
}

/// The scene spawned for `rung`, or `None` if the predictor calls it unstable.
fn spawned<V: PhysicsVector>(
    file: &SceneFile,
    name: &str,
    threads: usize,
) -> Result<Option<HeadlessScene<V>>, String> {
    let mut scene = start::<V>(file, name, threads)?;
    refused(&mut scene, name)?;
    let stable = scene.solver().stability().is_none_or(|r| r.stable);
    Ok(stable.then_some(scene))
}

/// Runs `file` (already configured) for `grid_steps` of the scene's clock, recording every
/// scene clock step it shares.
pub fn record<V: PhysicsVector>(
    file: &SceneFile,
    rung: Rung,
    grid_steps: u64,
    name: &str,
    threads: usize,
) -> Result<Outcome, String> {
    let Some(mut scene) = spawned::<V>(file, name, threads)? else {
        return Ok(Outcome::Unstable);
    };
    let masses = scene.spawned().masses.len();
    let (total, every) = (rung.clock_steps(grid_steps), rung.steps_per_record());
    let records = usize::try_from(total / every + 1).map_err(|_| "too many records")?;
    let mut t = Trajectory {
        grid: Vec::with_capacity(records),
        positions: Vec::with_capacity(records.saturating_mul(masses)),
        energy: Vec::with_capacity(records),
        masses,
    };
    let mut k = 0u64;
    loop {
        let grid = rung
            .grid_step(k)
            .expect("records fall on the scene's clock");
        let before = t.positions.len();
        t.positions.extend(
            scene
                .states()
                .map(|s| s.map_or(Vec3::NAN, |s| s.position.to_vec3())),
        );
        let energy = scene.energy();
        if !energy.is_finite() || !t.positions[before..].iter().all(|p| p.is_finite()) {
            return Ok(Outcome::Diverged);
        }
        t.grid.push(grid);
        t.energy.push(energy);
        if k + every > total {
            return Ok(Outcome::Ran(t));
        }
        let ran = scene.run(u32::try_from(every).map_err(|_| "too many clock steps")?);
        if ran < every {
            return Ok(Outcome::Diverged);
        }
        k += every;
    }
}

/// Median wall seconds per simulated second of `repeats` runs of `file` (already configured)
/// for `grid_steps` of the scene's clock, each spawned afresh and run in one call; `None` if a
/// run diverged.
pub fn cost<V: PhysicsVector>(
    file: &SceneFile,
    rung: Rung,
    grid_steps: u64,
    repeats: u32,
    name: &str,
    threads: usize,
) -> Result<Option<f64>, String> {
    let steps = rung.clock_steps(grid_steps);
    let simulated = steps as f64 / f64::from(file.sample_rate);
    let mut seconds = Vec::new();
    for _ in 0..repeats {
        let Some(mut scene) = spawned::<V>(file, name, threads)? else {
            return Ok(None);
        };
        let start = Instant::now();
        let mut left = steps;
        while left > 0 {
            let batch = left.min(u64::from(u32::MAX));
            if scene.run(batch as u32) < batch {
                return Ok(None);
            }
            left -= batch;
        }
        seconds.push(start.elapsed().as_secs_f64() / simulated);
    }
    seconds.sort_by(f64::total_cmp);
    Ok(seconds.get(seconds.len() / 2).copied())
}
