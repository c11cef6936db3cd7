//! The divergence watch: a non-finite state, or a kinetic energy that runs away, stops the world
//! as [`DivergencePolicy`] says, diagnosed in the terms of `theory.md` §8.

use bevy::prelude::*;
use mass_spring_core::Vector;
use mass_spring_core::divergence::classify;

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
    let runaway = finite && {
        let kinetic = solver.model.kinetic_energy();
        solver.watch.observe(kinetic, &solver.model.masses.state)
    };
    if finite && !runaway {
        return None;
    }
    let fastest = solver.fastest_masses(5);
    let cause = if finite {
        classify(&solver.model, &fastest, solver.h)
    } else {
        DivergenceCause::NonFinite
    };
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
    error!(
        "mass-spring: diverged at step {step}: {} (masses {masses:?}); {policy:?}",
        cause.advice()
    );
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
    solver.watch.reset();
    Some(SimulationDiverged {
        step,
        cause,
        masses,
        links,
    })
}

impl<V: PhysicsVector> MassSpringSolver<V> {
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
