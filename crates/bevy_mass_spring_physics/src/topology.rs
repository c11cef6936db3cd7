//! `Topology`: rupture links past their threshold break for good, at the end of every substep
//! (`theory.md` §3).

use bevy::prelude::*;
use mass_spring_core::BreakCause;

use crate::clock::MassSpringClock;
use crate::dimension::PhysicsVector;
use crate::errors::LinkBroken;
use crate::link::{Link, OnBreak};
use crate::solver::MassSpringSolver;

/// `Topology`: rupture links whose length or force passed their threshold break for good; a
/// [`LinkBroken`] message says which, when and why.
pub(crate) fn break_links<V: PhysicsVector>(
    mut solver: ResMut<MassSpringSolver<V>>,
    clock: Res<MassSpringClock>,
    mut links: Query<&mut Link>,
    mut commands: Commands,
    mut messages: MessageWriter<LinkBroken>,
    mut broken: Local<Vec<(u32, BreakCause)>>,
) {
    if solver.model.links.ruptures().is_empty() {
        return;
    }
    broken.clear();
    let solver = &mut *solver;
    solver.model.break_links_on(&mut broken, &solver.par);
    for &(l, cause) in broken.iter() {
        let Some(entity) = solver.link_entity(l as usize) else {
            continue;
        };
        let [a, b] =
            solver.model.links.ends()[l as usize].map(|i| solver.mass_entities[i as usize]);
        messages.write(LinkBroken {
            link: entity,
            a,
            b,
            step: clock.steps(),
            cause,
        });
        if let Ok(mut link) = links.get_mut(entity) {
            match link.rupture.map(|r| r.on_break).unwrap_or_default() {
                OnBreak::Despawn => commands.entity(entity).try_despawn(),
                // The component remembers, so a later rebuild keeps it broken.
                OnBreak::Deactivate => link.bypass_change_detection().broken = true,
            }
        }
    }
}
