//! The stage systems of one force pass (`MassSpringSubstepSchedule`): clear the forces, every
//! link's force, integration — the barrier between links and masses is the only ordering they
//! need (`theory.md` §2). The macro-links' systems are in [`macro_links`](crate::macro_links).

use bevy::prelude::*;

use crate::clock::MassSpringClock;
use crate::dimension::PhysicsVector;
use crate::divergence::{DivergencePolicy, SimulationDiverged};
use crate::fusion::PassSystems;
use crate::gravity::Gravity;
use crate::macro_links::{Drag, Ground, Wind};
use crate::solver::MassSpringSolver;
use crate::stage_times::StageTimes;
use crate::watch::watch_divergence;
use mass_spring_core::Vector;
use mass_spring_core::macro_links::{HalfSpace, PlaneContact};

/// `ClearForces`: every mass's force accumulator starts the pass at what the macro-links of its
/// own state put there — [`Gravity`]'s weight, [`Drag`], the [`Ground`]'s contacts, the
/// [`Wind`] on masses — in one pass over the forces, with the bits of a clear and their passes
/// one after the other. When the pass may run fused ([`crate::fusion`]), that start is left
/// pending for `Links`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn clear_forces<V: PhysicsVector>(
    mut solver: ResMut<MassSpringSolver<V>>,
    gravity: Option<Res<Gravity<V>>>,
    drag: Option<Res<Drag>>,
    ground: Option<Res<Ground<V>>>,
    wind: Option<Res<Wind<V>>>,
    clock: Res<MassSpringClock>,
    passes: Option<Res<PassSystems>>,
    times: Option<Res<StageTimes>>,
) {
    let solver = &mut *solver;
    // The wind on surfaces acts in its own system, on the triangles.
    let t = clock.simulated_seconds() as f32;
    solver.mass_wind = wind.filter(|w| !w.surfaces).map(|w| (Wind::clone(&w), t));
    let starting = &mut solver.starting;
    starting.gravity = gravity.map(|g| (g.acceleration.to_dense(), g.groups));
    starting.drag = drag.map(|d| (d.coefficient, d.groups));
    starting.planes.clear();
    starting.ground = ground.map(|ground| {
        for p in &ground.planes {
            let n = p.normal.to_dense();
            let len = n.length();
            if len > 0.0 && len.is_finite() {
                starting.planes.push(HalfSpace {
                    normal: n * (1.0 / len),
                    offset: p.offset,
                });
            }
        }
        let law = PlaneContact {
            stiffness: ground.stiffness,
            damping: ground.damping,
            friction: ground.friction,
        };
        (law, ground.groups)
    });
    let fusable =
        passes.is_some_and(|p| p.alone) && times.is_none() && solver.integrator.passes() == 1;
    solver.pending_clear = fusable;
    if !fusable {
        solver.start_forces_now();
    }
    // The wind gives energy: the watch counts its work (`Links`).
    solver.driven = solver.mass_wind.is_some();
    solver.fused_finite = None;
}

/// True when this world takes part in the current pass (its integrator and substeps need it,
/// and no divergence froze it).
fn takes_part<V: PhysicsVector>(solver: &MassSpringSolver<V>, clock: &MassSpringClock) -> bool {
    clock.pass() < solver.passes() && !solver.frozen
}

/// Run condition: this world takes part in the current pass.
pub(crate) fn in_pass<V: PhysicsVector>(
    solver: Res<MassSpringSolver<V>>,
    clock: Res<MassSpringClock>,
) -> bool {
    takes_part(&solver, &clock)
}

/// Run condition: the last pass of one of this world's substeps (its state is then a whole
/// step further: ruptures are decided).
pub(crate) fn substep_ends<V: PhysicsVector>(
    solver: Res<MassSpringSolver<V>>,
    clock: Res<MassSpringClock>,
) -> bool {
    let passes = solver.integrator.passes();
    takes_part(&solver, &clock) && clock.pass() % passes + 1 == passes
}

/// `Links`: every link computes its force, every mass gathers those of its links. First, at
/// the first pass of a (sub)step in which an active macro-link acted, the divergence watch
/// counts the work it does.
pub(crate) fn distribute_link_forces<V: PhysicsVector>(
    mut solver: ResMut<MassSpringSolver<V>>,
    clock: Res<MassSpringClock>,
) {
    let solver = &mut *solver;
    let (h, integrator, gravity) = (solver.h, solver.integrator, solver.gravity);
    let counts_work = solver.driven && clock.pass().is_multiple_of(integrator.passes());
    if std::mem::take(&mut solver.pending_clear) {
        // Nothing but the starting forces acted: the whole pass in one call, or its start now.
        // The step sums the watch's energy of motion as it integrates, and the work of the
        // forces it starts (the wind's) as it starts them.
        solver.model.tally_motion_energy(gravity);
        solver.model.tally_external_work(counts_work);
        let fused =
            solver.with_field(|model, par, field| model.step_fused(h, integrator, par, field));
        match fused {
            Some(finite) => {
                if let Some(work) = solver.model.take_step_external_work() {
                    solver.watch.supply(work);
                }
                solver.fused_finite = Some(finite);
                solver.fused_passes += 1;
                return;
            }
            None => solver.start_forces_now(),
        }
    }
    if counts_work {
        let work = solver.model.masses.external_work(h, gravity);
        solver.watch.supply(work);
    }
    solver.model.distribute_link_forces(&solver.par);
}

/// `Integrate`: every mass updates its state; at the end of each of this world's substeps the
/// divergence watch looks at it ([`watch_divergence`]).
pub(crate) fn integrate<V: PhysicsVector>(
    mut solver: ResMut<MassSpringSolver<V>>,
    mut clock: ResMut<MassSpringClock>,
    policy: Option<Res<DivergencePolicy>>,
    mut diverged: MessageWriter<SimulationDiverged>,
) {
    let solver = &mut *solver;
    // The pass within this world's current (sub)step.
    let pass = clock.pass() % solver.integrator.passes();
    let finite = match solver.fused_finite.take() {
        // `Links` ran the pass fused: the masses are integrated.
        Some(finite) => finite,
        None => solver
            .integrator
            .integrate_pass(&mut solver.model, pass, solver.h, &solver.par),
    };
    // The watch looks at the end of each of this world's (sub)steps, whatever other worlds do.
    if pass + 1 == solver.integrator.passes() {
        let policy = policy.map(|p| *p).unwrap_or_default();
        if let Some(message) = watch_divergence(solver, &mut clock, policy, finite) {
            diverged.write(message);
        }
    }
}
