//! Macro-links: one link acting on many masses at once (the course notes' recommended way to apply
//! gravity, rather than wiring it into the integrator: an isolated particle feels nothing unless a
//! macro-link acts on it). Each is a function over the mass table; every one but gravity takes a
//! group mask, and acts on the mobile masses whose groups intersect it.

mod contacts;
mod drag;
mod exclusion;
mod field;
mod gravity;
mod obstacles;
mod plane;
mod wind;

pub use contacts::{ContactGrid, ContactLaw, brute_force_contacts};
pub use drag::apply_drag;
pub use exclusion::Exclusion;
pub use field::{MassField, MassWind, WindVelocity, set_forces_to_field};
pub(crate) use gravity::weight;
pub use gravity::{apply_gravity, clear_forces_to_gravity};
pub use obstacles::{
    MeshError, Obstacle, ObstacleGrid, ObstacleLaw, Reaction, Shape, Surface, TriMesh,
    apply_obstacles,
};
#[cfg(target_arch = "x86_64")]
pub(crate) use plane::STICK_SPEED;
pub use plane::{HalfSpace, PlaneContact, apply_plane_contacts};
pub use wind::{apply_surface_wind, apply_wind, triangle_normal};

/// True when a macro-link with group mask `mask` acts on a mass of inverse mass `inv_mass` and
/// groups `groups`: mobile, and in one of the groups.
#[inline]
pub(crate) fn feels(inv_mass: f32, groups: u32, mask: u32) -> bool {
    inv_mass > 0.0 && groups & mask != 0
}
