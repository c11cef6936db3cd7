//! Viscous drag against the medium: `F = -c v` on every mobile mass in the groups.

use crate::macro_links::feels;
use crate::model::MassTable;
use crate::parallel::Parallelism;
use crate::vector::Vector;

/// Adds `-c v` to every mobile mass whose groups meet `mask`.
pub fn apply_drag<V: Vector>(
    masses: &mut MassTable<V>,
    coefficient: f32,
    mask: u32,
    par: &Parallelism,
) {
    let (state, inv_mass, groups) = (&masses.state, &masses.inv_mass, &masses.groups);
    par.for_each(&mut masses.force, |i, f| {
        if feels(inv_mass[i], groups[i], mask) {
            *f -= state[i].velocity * coefficient;
        }
    });
}
