//! `Writeback`: the state goes back from the tables to the `PMat` components (and `Transform`),
//! never a non-finite value.

use bevy::prelude::*;
use mass_spring_core::Vector;

use crate::clock::MassSpringClock;
use crate::dimension::PhysicsVector;
use crate::pmat::{MassIndex, PMat};
use crate::sleep::Awake;
use crate::solver::MassSpringSolver;

/// `Writeback`: state goes back to the `PMat` components (bypassing change detection) and, on
/// the last step of a run, to `Transform`. Non-finite values are never written.
pub(crate) fn writeback<V: PhysicsVector>(
    solver: Res<MassSpringSolver<V>>,
    clock: Res<MassSpringClock>,
    mut pmats: Query<(&MassIndex, &mut PMat<V>, Option<&mut Transform>), Awake>,
) {
    let write_transform = clock.is_last_step_of_run();
    let masses = &solver.model.masses;
    pmats.iter_mut().for_each(|(index, mut pmat, transform)| {
        // Spawned during this step: not in the tables yet.
        let Some(&s) = masses.state.get(index.0 as usize) else {
            return;
        };
        if solver.inert[index.0 as usize] || !s.position.is_finite() || !s.velocity.is_finite() {
            return;
        }
        let pmat = pmat.bypass_change_detection();
        pmat.position = V::from_dense(s.position);
        pmat.velocity = V::from_dense(s.velocity);
        if let (true, Some(mut transform)) = (write_transform, transform) {
            let mut translation = transform.translation;
            s.position.write_into(&mut translation);
            if translation != transform.translation {
                transform.translation = translation;
            }
        }
    });
}
