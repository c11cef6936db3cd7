//! # bevy_mass_spring_avian
//!
//! Two-way coupling of `bevy_mass_spring` models with [avian3d](https://docs.rs/avian3d) 0.7
//! rigid bodies: cloth, ropes and soft bodies in an avian game.
//!
//! - **Colliders are obstacles.** Every avian `Collider` (ball, cuboid, capsule along `y`,
//!   half-space, triangle mesh) gets an [`Obstacle`] of its shape ([`colliders`]), moved by its
//!   body's velocity across each run of mass-spring steps, so PMats with a radius collide with
//!   it. A collider that already has an `Obstacle` keeps yours (its own law).
//! - **Contacts push back** ([`reactions`]): what the masses' contacts put on a collider over a
//!   run is applied to its rigid body (force and torque, the run's impulse spread over avian's
//!   next step) — momentum is exchanged, not created.
//! - **Ropes tie to bodies** ([`attach`]): a fixed PMat with [`AttachedToBody`] rides on a point
//!   of a body (its links feel the body move) and the force of its links goes back to the body
//!   at that point.
//!
//! [`d2`] does the same in 2D with avian2d ([`MassSpringAvian2dPlugin`], [`AttachedToBody2d`]).
//!
//! Timing: avian steps in `FixedPostUpdate`, the mass-spring world in `FixedUpdate` at its own
//! `Fe` (many steps per avian step). Each run of mass-spring steps sees the bodies as avian left
//! them, moving at their velocities; the impulses of the run reach the bodies before avian's
//! next step. The coupling is explicit: stable while a body's contact or rope frequency `ω`
//! keeps `ω Δt < 2` at avian's step `Δt` (raise `Time<Fixed>`'s rate for stiff couplings).

/// The avian2d of the 2D coupling ([`d2`]).
pub use avian2d;
/// The avian3d this crate couples with (its prelude for the examples and games).
pub use avian3d;

pub mod attach;
pub mod colliders;
pub mod d2;
pub mod reactions;

use avian3d::prelude::PhysicsSystems;
use bevy::prelude::*;
use bevy_mass_spring_physics::{
    MassSpringSubstepSchedule, MassSpringSubstepSystems, Obstacle, Param, StepSimulation,
};

pub use attach::AttachedToBody;
pub use colliders::{FromCollider, shape_of};
pub use d2::{AttachedToBody2d, FromCollider2d, MassSpringAvian2dPlugin, shape_of_2d};

/// The contact law given to the obstacles made from colliders.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct ColliderContact {
    /// `k` or `Ka` of the contact with a PMat.
    pub stiffness: Param,
    /// `z` or `Za`, in the same kind of unit.
    pub damping: Param,
    /// Coulomb friction coefficient.
    pub friction: f32,
}

impl Default for ColliderContact {
    /// Contact `Ka = 0.1`, `Za = 0.05` (the same for every mass whatever its mass; stable
    /// under LeapFrog with margin), friction 0.4.
    fn default() -> Self {
        ColliderContact {
            stiffness: Param::Algorithmic(0.1),
            damping: Param::Algorithmic(0.05),
            friction: 0.4,
        }
    }
}

impl ColliderContact {
    /// The obstacle of this law and `shape`.
    pub fn obstacle(&self, shape: bevy_mass_spring_physics::Shape) -> Obstacle {
        Obstacle {
            stiffness: self.stiffness,
            damping: self.damping,
            ..Obstacle::new(shape, 0.0, 0.0).with_friction(self.friction)
        }
    }
}

/// Couples the 3D mass-spring world with avian3d: add it beside `PhysicsPlugins` and
/// `MassSpringPlugin3d`.
#[derive(Default)]
pub struct MassSpringAvianPlugin {
    /// The law of the obstacles made from colliders.
    pub contact: ColliderContact,
}

impl Plugin for MassSpringAvianPlugin {
    fn build(&self, app: &mut App) {
        if !app.world().contains_resource::<ColliderContact>() {
            app.insert_resource(self.contact);
        }
        app.init_resource::<reactions::AppliedReactions>()
            .add_systems(
                FixedUpdate,
                (colliders::make_obstacles, colliders::follow_bodies)
                    .chain()
                    .before(StepSimulation),
            )
            .add_systems(
                MassSpringSubstepSchedule,
                (
                    attach::drive_attachments
                        .after(MassSpringSubstepSystems::ClearForces)
                        .before(MassSpringSubstepSystems::Links),
                    attach::gather_attachment_forces
                        .after(MassSpringSubstepSystems::Links)
                        .before(MassSpringSubstepSystems::Integrate),
                ),
            )
            .add_systems(
                FixedPostUpdate,
                (
                    reactions::apply_reactions,
                    attach::apply_attachment_impulses,
                )
                    .in_set(PhysicsSystems::First),
            );
    }
}
