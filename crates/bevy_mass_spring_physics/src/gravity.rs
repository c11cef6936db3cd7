//! `Gravity`, the first macro-link: a resource whose presence makes every mobile PMat feel `m g`.

use bevy::prelude::*;
use mass_spring_core::macro_links::apply_gravity;

use crate::dimension::PhysicsVector;
use crate::solver::MassSpringSolver;

/// Uniform gravity `g` (m/s²) acting on every mobile PMat, as a macro-link. Insert the resource to
/// switch it on, remove it to switch it off: while absent, its system does not run and an
/// isolated particle feels nothing.
#[derive(Resource, Reflect, Clone, Copy, Debug, PartialEq)]
#[reflect(Resource, Debug)]
pub struct Gravity<V: PhysicsVector>(pub V);

pub(crate) fn apply_gravity_system<V: PhysicsVector>(
    gravity: Res<Gravity<V>>,
    mut solver: ResMut<MassSpringSolver<V>>,
) {
    let solver = &mut *solver;
    apply_gravity(&mut solver.model.masses, gravity.0.to_dense(), &solver.par);
}
