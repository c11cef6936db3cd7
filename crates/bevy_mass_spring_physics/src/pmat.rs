//! `PMat`, the material point: a mobile particle with a mass, or a fixed point.

use bevy::prelude::*;

use crate::dimension::PhysicsVector;

/// A material point (the course notes' PMat): a mobile particle of mass `m`, or its degenerate form, the
/// fixed point (infinite mass), which no force moves.
///
/// The component is the truth between steps: read `position` and `velocity` from it, or write
/// them to teleport or drive a mass; the solver picks the edit up at the next step
/// ([`MassSpringSystems::SyncIn`](crate::MassSpringSystems::SyncIn)). The solver's own write-back
/// bypasses change detection, so `Changed<PMat<V>>` means an edit by the user.
///
/// With the LeapFrog integrator the velocity is the half step behind the position (the backward
/// difference `(x(n) - x(n-1)) / h`).
#[derive(Component, Reflect, Clone, Copy, Debug, PartialEq)]
#[reflect(Component, Debug)]
#[require(MassIndex)]
pub struct PMat<V: PhysicsVector> {
    /// Position `x`.
    pub position: V,
    /// Velocity `v`.
    pub velocity: V,
    /// Mass `m` (kg); `f32::INFINITY` for a fixed point. Zero, negative or NaN is refused with
    /// an error message (the mass is then left out of the simulation, untouched).
    pub mass: f32,
    /// Radius (m) for [`Contacts`](crate::Contacts) and [`Ground`](crate::Ground), which act on
    /// the centre offset by it; 0, a point, by default.
    pub radius: f32,
}

impl<V: PhysicsVector> PMat<V> {
    /// A mobile particle of mass `mass` at rest at `position`.
    pub fn particle(mass: f32, position: V) -> Self {
        PMat {
            position,
            velocity: V::ZERO,
            mass,
            radius: 0.0,
        }
    }

    /// A fixed point at `position`.
    pub fn fixed(position: V) -> Self {
        PMat {
            position,
            velocity: V::ZERO,
            mass: f32::INFINITY,
            radius: 0.0,
        }
    }

    /// The same PMat with initial velocity `velocity`.
    pub fn with_velocity(mut self, velocity: V) -> Self {
        self.velocity = velocity;
        self
    }

    /// The same PMat with radius `radius` (for contacts and the ground).
    pub fn with_radius(mut self, radius: f32) -> Self {
        self.radius = radius;
        self
    }

    /// True for a fixed point.
    pub fn is_fixed(&self) -> bool {
        self.mass == f32::INFINITY
    }
}

/// The macro-link groups a PMat belongs to, as a bit mask (all groups without this component).
/// A macro-link acts on the PMats whose groups meet its own `groups` mask.
#[derive(Component, Reflect, Clone, Copy, Debug, PartialEq, Eq)]
#[reflect(Component, Debug)]
pub struct MacroLinkGroups(pub u32);

/// Index of a PMat in its world's dense mass table (`MassSpringSolver::model().masses`), set
/// each time the tables are rebuilt; [`MassIndex::NONE`] while the PMat is not simulated.
/// Added automatically with [`PMat`].
#[derive(Component, Reflect, Clone, Copy, Debug, PartialEq, Eq)]
#[reflect(Component, Debug)]
pub struct MassIndex(pub u32);

impl MassIndex {
    /// Not in the tables (yet).
    pub const NONE: MassIndex = MassIndex(u32::MAX);
}

impl Default for MassIndex {
    fn default() -> Self {
        MassIndex::NONE
    }
}

impl<V: PhysicsVector> Default for PMat<V> {
    /// A particle of the default mass `m = 1` at the origin.
    fn default() -> Self {
        PMat::particle(1.0, V::ZERO)
    }
}
