//! Uniform gravity: adds the weight `m g` to every mobile mass of the macro-link's groups.

use crate::macro_links::feels;
use crate::model::MassTable;
use crate::parallel::Parallelism;
use crate::vector::Vector;

/// Adds the weight `m g` of every mobile mass in `mask`'s groups to its force (fixed points are
/// skipped).
pub fn apply_gravity<V: Vector>(masses: &mut MassTable<V>, g: V, mask: u32, par: &Parallelism) {
    let (mass, inv_mass, groups) = (&masses.mass, &masses.inv_mass, &masses.groups);
    par.for_each(&mut masses.force, |i, f| {
        if feels(inv_mass[i], groups[i], mask) {
            *f += g * mass[i];
        }
    });
}

/// Sets every force to the weight `m g` of its mass if it is a mobile mass in `mask`'s groups,
/// to zero otherwise: the clear of a force pass and [`apply_gravity`] in one pass over the
/// forces, with their bits (`0 + m g`).
pub fn clear_forces_to_gravity<V: Vector>(
    masses: &mut MassTable<V>,
    g: V,
    mask: u32,
    par: &Parallelism,
) {
    let (mass, inv_mass, groups) = (&masses.mass, &masses.inv_mass, &masses.groups);
    par.for_each(&mut masses.force, |i, f| {
        *f = weight(g, mass[i], inv_mass[i], groups[i], mask);
    });
}

/// The weight `0 + m g` of a mass of `mask`'s groups if it is mobile, zero otherwise: a cleared
/// force and then gravity's addition, with their bits.
#[inline]
pub(crate) fn weight<V: Vector>(g: V, mass: f32, inv_mass: f32, groups: u32, mask: u32) -> V {
    let mut weight = V::ZERO;
    if feels(inv_mass, groups, mask) {
        weight += g * mass;
    }
    weight
}
