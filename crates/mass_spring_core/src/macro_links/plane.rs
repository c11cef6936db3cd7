//! Contact with planes (ground, walls): a one-sided spring-damper along the normal, active while a
//! mass's sphere (centre offset by its radius) is below the plane, with Coulomb friction.

use crate::model::MassTable;
use crate::parallel::Parallelism;
use crate::vector::Vector;

/// The solid below the plane `normal · x = offset` (the table side of the plugin's ground
/// `Plane`); the side `normal` points to is free space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HalfSpace<V> {
    /// Unit normal, pointing out of the solid.
    pub normal: V,
    /// `normal · x` on the plane.
    pub offset: f32,
}

/// The contact law of planes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneContact {
    /// `k`, N/m: a resting mass sinks by `m g / k`.
    pub stiffness: f32,
    /// `z`, N·s/m, along the normal.
    pub damping: f32,
    /// Coulomb friction coefficient `μ` (tangential force up to `μ` times the normal force).
    pub friction: f32,
}

/// Slip speed under which Coulomb friction is made proportional to the speed (so that a mass at
/// rest feels no jitter from the sign of its velocity).
pub(crate) const STICK_SPEED: f32 = 1e-3;

/// Adds the contact force of every plane to every mobile mass in `mask` that penetrates it.
pub fn apply_plane_contacts<V: Vector>(
    masses: &mut MassTable<V>,
    planes: &[HalfSpace<V>],
    law: PlaneContact,
    mask: u32,
    par: &Parallelism,
) {
    let (state, inv_mass, groups, radius) = (
        &masses.state,
        &masses.inv_mass,
        &masses.groups,
        &masses.radius,
    );
    par.for_each(&mut masses.force, |i, f| {
        if inv_mass[i] <= 0.0 || groups[i] & mask == 0 {
            return;
        }
        let s = state[i];
        for plane in planes {
            let depth = radius[i] - (plane.normal.dot(s.position) - plane.offset);
            if depth > 0.0 {
                *f += contact_force(plane.normal, depth, s.velocity, law);
            }
        }
    });
}

/// The force of a contact of penetration `depth > 0` along the unit `normal`, at the relative
/// velocity `v_rel` (the mass's minus the surface's): a one-sided spring-damper along the normal
/// (it pushes, never pulls) and Coulomb friction against the slip, up to `μ` times the normal
/// force. Planes and obstacles share it.
#[inline]
pub(crate) fn contact_force<V: Vector>(normal: V, depth: f32, v_rel: V, law: PlaneContact) -> V {
    let vn = normal.dot(v_rel);
    // Not `max(0.0)`, whose zero may keep either sign: `+0` where the spring-damper pulls
    // (or is NaN), as the eight-lane field's comparison gives (`crate::wide`).
    let push = law.stiffness * depth - law.damping * vn;
    let normal_force = if push > 0.0 { push } else { 0.0 };
    let mut f = normal * normal_force;
    if law.friction > 0.0 {
        let slip = v_rel - normal * vn;
        let speed = slip.length();
        if speed > 0.0 {
            f -= slip * (law.friction * normal_force / speed.max(STICK_SPEED));
        }
    }
    f
}
