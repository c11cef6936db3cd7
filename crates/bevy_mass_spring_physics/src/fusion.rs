//! When a force pass runs as one call: the core's fused step (one parallel region on several
//! threads, one sweep on one) through the plugin's stage systems.
//!
//! The pass's stages are systems — `ClearForces`, `MacroLinks`, `Links`, `Integrate` — so that
//! a game can put its own between them and see or add to the forces. When it has not, and the
//! pass has nothing but gravity to add, the stages are fused: `ClearForces` leaves the clear
//! pending, a macro-link system that acts settles it first ([`MassSpringSolver::forces_ready`]),
//! and `Links`, finding it still pending, runs the whole pass — weights, links, integration —
//! in one call of [`Model::step_fused`](mass_spring_core::Model::step_fused); `Integrate` then
//! only hands its result to the divergence watch. The bits are the stages' either way (the core
//! tests it; `tests/plugin` compares the plugin with the core step by step).
//!
//! The pass is fused only while every system of [`MassSpringSubstepSchedule`] is one of the
//! plugin's own (checked by type when the schedule's system count changes), the integrator
//! makes one pass a substep, and [`StageTimes`](crate::StageTimes) is absent (it times each
//! stage apart).

use core::any::TypeId;

use bevy::ecs::schedule::ApplyDeferred;
use bevy::ecs::system::IntoSystem;
use bevy::platform::collections::HashSet;
use bevy::prelude::*;

use crate::dimension::PhysicsVector;
use crate::schedule::MassSpringSubstepSchedule;
use crate::solver::MassSpringSolver;

/// The plugin's own systems in [`MassSpringSubstepSchedule`], by type, and whether they are
/// the only ones there.
#[derive(Resource, Debug)]
pub(crate) struct PassSystems {
    own: HashSet<TypeId>,
    /// The schedule's system count when `alone` was last decided.
    counted: Option<usize>,
    /// True when no system but the plugin's runs in the schedule.
    pub(crate) alone: bool,
}

impl Default for PassSystems {
    fn default() -> Self {
        PassSystems {
            // The sync points the schedule inserts after systems with commands (the topology
            // stage's) apply only what the plugin's systems deferred.
            own: HashSet::from_iter([TypeId::of::<ApplyDeferred>()]),
            counted: None,
            alone: false,
        }
    }
}

impl PassSystems {
    /// Counts `system` as one of the plugin's own.
    pub(crate) fn own<M>(&mut self, system: impl IntoSystem<(), (), M>) {
        self.own
            .insert(IntoSystem::into_system(system).system_type());
    }
}

/// Decides, when the substep schedule's system count changed, whether the plugin's systems are
/// alone in it (an uninitialised schedule — before its first run — is not: the next step asks
/// again).
pub(crate) fn check_alone(world: &mut World) {
    let Some(schedule) = world
        .get_resource::<Schedules>()
        .and_then(|s| s.get(MassSpringSubstepSchedule))
    else {
        return;
    };
    let count = schedule.systems_len();
    let Some(passes) = world.get_resource::<PassSystems>() else {
        return;
    };
    if passes.counted == Some(count) {
        return;
    }
    let decided = schedule
        .systems()
        .ok()
        .map(|mut systems| systems.all(|(_, system)| passes.own.contains(&system.system_type())));
    let mut passes = world.resource_mut::<PassSystems>();
    match decided {
        Some(alone) => {
            passes.alone = alone;
            passes.counted = Some(count);
        }
        None => passes.alone = false,
    }
}

impl<V: PhysicsVector> MassSpringSolver<V> {
    /// Settles a clear the fused pass left pending (every force to its weight, or to zero):
    /// what a system must call before it adds to this pass's forces.
    pub(crate) fn forces_ready(&mut self) {
        if let Some(gravity) = self.pending_clear.take() {
            self.clear_forces_now(gravity);
        }
    }

    /// Every force to its weight under `gravity` (acceleration, groups), or to zero.
    pub(crate) fn clear_forces_now(&mut self, gravity: Option<(V::Dense, u32)>) {
        match gravity {
            Some((g, groups)) => mass_spring_core::macro_links::clear_forces_to_gravity(
                &mut self.model.masses,
                g,
                groups,
                &self.par,
            ),
            None => self.model.clear_forces(&self.par),
        }
    }
}
