//! When a force pass runs as one call: the core's fused step (one parallel region on several
//! threads, one sweep on one) through the plugin's stage systems.
//!
//! The pass's stages are systems — `ClearForces`, `MacroLinks`, `Links`, `Integrate` — so that
//! a game can put its own between them and see or add to the forces. `ClearForces` starts the
//! forces at what the macro-links of each mass's own state put there — gravity, drag, the
//! ground — in one pass ([`StartingForces`]). When no system of the game's sits in the pass and
//! nothing else acts, the stages are fused: `ClearForces` leaves that start pending, a
//! macro-link system that acts (wind, contacts, obstacles, external forces) settles it first
//! ([`MassSpringSolver::forces_ready`]), and `Links`, finding it still pending, runs the whole
//! pass — starting forces, links, integration — in one call of
//! [`Model::step_fused`](mass_spring_core::Model::step_fused); `Integrate` then only hands its
//! result to the divergence watch. The bits are the stages' either way (the core
//! tests it; `tests/plugin` compares the plugin with the core step by step).
//!
//! The pass is fused only while every system of [`MassSpringSubstepSchedule`](crate::MassSpringSubstepSchedule) is one of the
//! plugin's own (checked by type when the schedule's system count changes), the integrator
//! makes one pass a substep and [`StageTimes`](crate::StageTimes) is absent (it times each
//! stage apart). The [`Wind`](crate::Wind) on masses starts the forces with gravity, in the
//! same pass; the divergence watch reads its work from those forces before the links add
//! theirs, which the fused step finds as it starts them
//! ([`Model::tally_external_work`](mass_spring_core::Model::tally_external_work)), as it sums
//! the watch's energy of motion as it integrates.

use core::any::TypeId;

use bevy::ecs::schedule::ApplyDeferred;
use bevy::ecs::system::IntoSystem;
use bevy::platform::collections::HashSet;
use bevy::prelude::*;
use mass_spring_core::macro_links::{
    HalfSpace, MassField, MassWind, PlaneContact, WindVelocity, set_forces_to_field,
};
use mass_spring_core::{Model, Parallelism};

use crate::dimension::PhysicsVector;
use crate::solver::MassSpringSolver;

/// The plugin's own systems in [`MassSpringSubstepSchedule`](crate::MassSpringSubstepSchedule), by type, and whether they are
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
/// alone in it (`schedule`, taken out of the world's [`Schedules`] to run) (an uninitialised schedule — before its first run — is not: the next step asks
/// again).
pub(crate) fn check_alone(world: &mut World, schedule: &Schedule) {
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

/// The macro-links a mass feels from its own state — [`Gravity`](crate::Gravity),
/// [`Drag`](crate::Drag), [`Ground`](crate::Ground), and [`Wind`](crate::Wind) on masses
/// (kept apart, in [`MassSpringSolver`], for its velocity field) — as `ClearForces` found them
/// this pass: they start each pass's forces in one pass over the masses
/// ([`MassField`](mass_spring_core::macro_links::MassField)).
#[derive(Clone, Debug, Default)]
pub(crate) struct StartingForces<D> {
    pub(crate) gravity: Option<(D, u32)>,
    pub(crate) drag: Option<(f32, u32)>,
    /// The ground's planes (unit normals; planes whose normal is zero or not finite left out),
    /// its law and groups, when there is a ground.
    pub(crate) planes: Vec<HalfSpace<D>>,
    pub(crate) ground: Option<(PlaneContact, u32)>,
}

impl<D: mass_spring_core::Vector> StartingForces<D> {
    /// As the core's field, with the wind on masses.
    pub(crate) fn field<'a>(&'a self, wind: Option<MassWind<'a, D>>) -> MassField<'a, D> {
        MassField {
            gravity: self.gravity,
            drag: self.drag,
            planes: self
                .ground
                .map(|(law, groups)| (self.planes.as_slice(), law, groups)),
            wind,
        }
    }
}

impl<V: PhysicsVector> MassSpringSolver<V> {
    /// Settles the start of the pass's forces that `ClearForces` left pending for a fused pass:
    /// what a system must call before it adds to this pass's forces.
    pub(crate) fn forces_ready(&mut self) {
        if std::mem::take(&mut self.pending_clear) {
            self.start_forces_now();
        }
    }

    /// Every force to what gravity, drag, the ground and the wind on masses put there
    /// ([`StartingForces`]).
    pub(crate) fn start_forces_now(&mut self) {
        self.with_field(|model, par, field| set_forces_to_field(&mut model.masses, field, par));
    }

    /// Runs `f` on the model with the field that starts this pass's forces.
    pub(crate) fn with_field<R>(
        &mut self,
        f: impl FnOnce(&mut Model<V::Dense>, &Parallelism, &MassField<'_, V::Dense>) -> R,
    ) -> R {
        let at = self.mass_wind.as_ref().map(|(wind, t)| {
            let t = *t;
            move |x: V::Dense| wind.at(V::from_dense(x), t).to_dense()
        });
        let wind = self
            .mass_wind
            .as_ref()
            .zip(at.as_ref())
            .map(|((wind, t), at)| MassWind {
                // A constant or gusting wind is the same at every mass: read once.
                velocity: match wind.field {
                    Some(_) => WindVelocity::Field(at),
                    None => WindVelocity::Uniform(wind.at(V::ZERO, *t).to_dense()),
                },
                coefficient: wind.coefficient,
                groups: wind.groups,
            });
        let field = self.starting.field(wind);
        // A small world's step stays on this thread (`MIN_FRAME_WORK`).
        let par = crate::solver::frame_parallelism(&self.par, &self.model);
        f(&mut self.model, par, &field)
    }
}
