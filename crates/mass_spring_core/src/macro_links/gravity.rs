//! Uniform gravity: adds `m g` to every mobile mass.

use crate::model::MassTable;
use crate::parallel::Parallelism;
use crate::vector::Vector;

/// Adds the weight `m g` of every mobile mass to its force (fixed points are skipped).
pub fn apply_gravity<V: Vector>(masses: &mut MassTable<V>, g: V, par: &Parallelism) {
    let mass = &masses.mass;
    par.for_each(&mut masses.force, |i, f| {
        let m = mass[i];
        if m.is_finite() {
            *f += g * m;
        }
    });
}
