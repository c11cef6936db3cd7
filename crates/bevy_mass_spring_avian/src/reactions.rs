//! What the masses put on the colliders, back to the rigid bodies: each new
//! [`ObstacleReaction`] is applied, once, as a force at the collider's origin plus the torque
//! about it over avian's next step — its impulse spread over the step, as the contacts spread
//! it over the run of mass-spring steps (a body at rest on a cloth then has no velocity
//! ripple).

use avian3d::prelude::*;
use bevy::ecs::entity::EntityHashMap;
use bevy::prelude::*;
use bevy_mass_spring_physics::ObstacleReaction;

use crate::colliders::FromCollider;

/// The mass-spring step of the last reaction applied, per collider (each applied once).
#[derive(Resource, Default)]
pub struct AppliedReactions(EntityHashMap<u64>);

impl AppliedReactions {
    /// Records that `entity`'s reaction of step `at_step` is applied; the step applied before.
    pub(crate) fn record(&mut self, entity: Entity, at_step: u64) -> Option<u64> {
        self.0.insert(entity, at_step)
    }
}

/// Applies every collider's new reaction to its body.
pub(crate) fn apply_reactions(
    time: Res<Time>,
    mut applied: ResMut<AppliedReactions>,
    colliders: Query<
        (Entity, &ObstacleReaction, &Transform, Option<&ColliderOf>),
        With<FromCollider>,
    >,
    bodies: Query<&Transform>,
    mut forces: Query<Forces>,
) {
    let dt = time.delta_secs();
    if dt <= 0.0 {
        return;
    }
    for (entity, reaction, transform, of) in &colliders {
        let last = applied.record(entity, reaction.at_step);
        if last == Some(reaction.at_step) || reaction.at_step == 0 {
            continue;
        }
        let body = of.map_or(entity, |c| c.body);
        // The collider's origin in the world (a child collider's through its body).
        let origin = if body == entity {
            transform.translation
        } else {
            match bodies.get(body) {
                Ok(at) => at.transform_point(transform.translation),
                Err(_) => continue,
            }
        };
        if let Ok(mut f) = forces.get_mut(body)
            && reaction.impulse.is_finite()
            && reaction.angular_impulse.is_finite()
        {
            f.apply_force_at_point(reaction.impulse / dt, origin);
            f.apply_torque(reaction.angular_impulse / dt);
        }
    }
    if applied.0.len() > colliders.iter().len() * 2 + 16 {
        applied.0.retain(|e, _| colliders.contains(*e));
    }
}
