//! The divergence watch: a non-finite state, or a kinetic energy that runs away (fast growth, or
//! far above the energy the model was given: [`DivergenceWatch`]), stops the world as
//! [`DivergencePolicy`] says, diagnosed in the terms of `theory.md` §8.
//!
//! [`DivergenceWatch`]: mass_spring_core::divergence::DivergenceWatch

use bevy::prelude::*;
use mass_spring_core::Vector;
use mass_spring_core::divergence::{Fix, Growth, cause_of, classify, fix, growth};

use crate::clock::MassSpringClock;
use crate::dimension::PhysicsVector;
use crate::divergence::{DivergenceCause, DivergencePolicy, SimulationDiverged};
use crate::solver::MassSpringSolver;

/// Looks at the state after one of the world's substeps (`finite`: the integrator found it
/// finite). On a divergence, applies `policy` and returns the message to write.
pub(crate) fn watch_divergence<V: PhysicsVector>(
    solver: &mut MassSpringSolver<V>,
    clock: &mut MassSpringClock,
    policy: DivergencePolicy,
    finite: bool,
) -> Option<SimulationDiverged> {
    // Summed by a fused step as it integrated (taken even when unused: never seen stale).
    let tallied = solver.model.take_step_motion_energy();
    let runaway = finite && {
        let energy = match tallied {
            Some(energy) => energy,
            None => solver
                .model
                .masses
                .motion_energy_on(solver.gravity, &solver.par),
        };
        solver.watch.supply(solver.gravity_kick);
        let found = solver.watch.observe(energy, &solver.model.masses.state);
        if let Some(kind) = found {
            info!(
                "mass-spring: runaway ({kind:?}): kinetic energy {:.3e} J, budget {:.3e} J",
                energy.kinetic,
                solver.watch.supplied - energy.gravity_potential
            );
        }
        found.is_some()
    };
    if finite && !runaway {
        return None;
    }
    let fastest = solver.fastest_masses(5);
    let step = clock.steps();
    let masses: Vec<Entity> = fastest
        .iter()
        .filter_map(|&i| solver.mass_entity(i))
        .collect();
    let links: Vec<Entity> = (0..solver.model.links.len())
        .filter(|&l| {
            let [a, b] = solver.model.links.ends()[l];
            fastest.contains(&(a as usize)) || fastest.contains(&(b as usize))
        })
        .filter_map(|l| solver.link_entity(l))
        .collect();
    error!("mass-spring: diverged at step {step} (masses {masses:?}); {policy:?}");
    match policy {
        DivergencePolicy::Pause => {
            clock.pause();
            clock.end_run_here();
            // Resuming restarts from the components, which hold the last written finite state.
            solver.rebuild = true;
        }
        DivergencePolicy::Reset => {
            clock.pause();
            clock.end_run_here();
            solver.restore_good_state();
        }
        DivergencePolicy::Continue => {}
        DivergencePolicy::Freeze => {
            solver.restore_good_state();
            solver.frozen = true;
        }
    }
    // The budget starts again from what the world holds now — for a pause, from the
    // components it resumes from (the rebuild then sets it).
    let held = match policy {
        DivergencePolicy::Pause => 0.0,
        _ => solver.model.total_energy(solver.gravity),
    };
    solver.watch.reset(held);
    let (cause, growth, fix) = solver.diagnose(finite, &fastest);
    Some(SimulationDiverged {
        step,
        cause,
        growth,
        fix,
        masses,
        links,
    })
}

impl<V: PhysicsVector> MassSpringSolver<V> {
    /// Cause, growth and fix of a divergence, from the highest mode of the model: linearised
    /// at the current state when it is finite (after the policy restored the last good one),
    /// else as the predictor last found it.
    fn diagnose(&self, finite: bool, fastest: &[usize]) -> (DivergenceCause, Growth, Fix) {
        let state_finite = self
            .model
            .masses
            .state
            .iter()
            .all(|s| s.position.is_finite() && s.velocity.is_finite());
        let report = if state_finite {
            Some(self.predict_stability())
        } else {
            self.stability.clone()
        };
        let (cause, growth, fix) = match report.filter(|r| !r.stable) {
            Some(r) => {
                let (ka, za) = (r.highest_mode_ka, r.highest_mode_za);
                let i = self.integrator;
                (cause_of(i, ka, za), growth(i, ka, za), fix(i, ka, za))
            }
            // The linearised model is stable: a nonlinearity ran away. The old rule of thumb
            // on the fastest masses' links still names a cause.
            None => {
                let cause = classify(&self.model, fastest, self.h);
                let growth = match cause {
                    DivergenceCause::TooViscous => Growth::Monotone,
                    _ => Growth::Oscillating,
                };
                (cause, growth, Fix::NONE)
            }
        };
        if finite {
            warn!("mass-spring: {}; fix: {fix:?}", cause.advice());
            (cause, growth, fix)
        } else {
            warn!(
                "mass-spring: {}; fix: {fix:?}",
                DivergenceCause::NonFinite.advice()
            );
            (DivergenceCause::NonFinite, Growth::NonFinite, fix)
        }
    }

    /// Back to the state from before the runaway began, or, if the tables changed shape since,
    /// to the components at the next step.
    pub(crate) fn restore_good_state(&mut self) {
        if self.watch.good.len() == self.model.masses.len() {
            self.model.masses.state.clone_from(&self.watch.good);
        } else {
            self.rebuild = true;
        }
    }

    /// Dense indices of the `n` mobile masses with the largest kinetic energy, largest first.
    pub(crate) fn fastest_masses(&self, n: usize) -> Vec<usize> {
        let masses = &self.model.masses;
        let mut order: Vec<(f32, usize)> = (0..masses.len())
            .filter(|&i| masses.inv_mass[i] > 0.0 && !self.inert[i])
            .map(|i| {
                let v2 = masses.state[i].velocity.length_squared();
                (
                    if v2.is_finite() {
                        masses.mass[i] * v2
                    } else {
                        f32::INFINITY
                    },
                    i,
                )
            })
            .collect();
        order.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        order.into_iter().take(n).map(|(_, i)| i).collect()
    }
}
