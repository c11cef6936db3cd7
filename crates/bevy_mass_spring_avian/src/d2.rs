//! The same coupling in 2D, with avian2d 0.7 and the 2D mass-spring world
//! (`MassSpringPlugin2d`): colliders (circle, rectangle, capsule along `y`, half-plane) become
//! obstacles in the plane, their reactions go back to the bodies (force and torque about `z`),
//! and [`AttachedToBody2d`] ties a fixed PMat to a body's point.

use avian2d::parry::shape::TypedShape;
use avian2d::prelude::{
    AngularVelocity, Collider, ColliderOf, ComputedCenterOfMass, Forces, LinearVelocity,
    PhysicsSystems, RigidBody, WriteRigidBodyForces,
};
use bevy::ecs::entity::EntityHashSet;
use bevy::prelude::*;
use bevy_mass_spring_physics::{
    MassSpringClock, MassSpringSolver, MassSpringSubstepSchedule, MassSpringSubstepSystems,
    Obstacle, ObstacleReaction, ObstacleVelocity, Shape, StepSimulation,
};

use crate::ColliderContact;
use crate::reactions::AppliedReactions;

/// Marks an [`Obstacle`] made from the entity's avian2d `Collider`.
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct FromCollider2d;

/// The obstacle shape of an avian2d collider (in the plane), or why it has none.
pub fn shape_of_2d(collider: &Collider) -> Result<Shape, String> {
    match collider.shape_scaled().as_typed_shape() {
        TypedShape::Ball(b) => Ok(Shape::Sphere { radius: b.radius }),
        TypedShape::Cuboid(c) => Ok(Shape::Box {
            half_extents: c.half_extents.extend(0.0),
        }),
        TypedShape::Capsule(c) => {
            let (a, b) = (c.segment.a, c.segment.b);
            if (a + b).length() < 1e-6 * (1.0 + c.radius) && a.x.abs() < 1e-6 {
                Ok(Shape::Capsule {
                    radius: c.radius,
                    half_height: a.y.abs(),
                })
            } else {
                Err("a capsule not centred on its body's y axis".into())
            }
        }
        TypedShape::HalfSpace(h) => Ok(Shape::Plane {
            normal: h.normal.extend(0.0),
        }),
        _ => Err("a collider shape other than a circle, rectangle, capsule or half-plane".into()),
    }
}

/// Couples the 2D mass-spring world with avian2d: add it beside avian2d's `PhysicsPlugins` and
/// `MassSpringPlugin2d`.
#[derive(Default)]
pub struct MassSpringAvian2dPlugin {
    /// The law of the obstacles made from colliders.
    pub contact: ColliderContact,
}

impl Plugin for MassSpringAvian2dPlugin {
    fn build(&self, app: &mut App) {
        if !app.world().contains_resource::<ColliderContact>() {
            app.insert_resource(self.contact);
        }
        app.init_resource::<AppliedReactions>()
            .add_systems(
                FixedUpdate,
                (make_obstacles, follow_bodies)
                    .chain()
                    .before(StepSimulation),
            )
            .add_systems(
                MassSpringSubstepSchedule,
                (
                    drive_attachments
                        .after(MassSpringSubstepSystems::ClearForces)
                        .before(MassSpringSubstepSystems::Links),
                    gather_attachment_forces
                        .after(MassSpringSubstepSystems::Links)
                        .before(MassSpringSubstepSystems::Integrate),
                ),
            )
            .add_systems(
                FixedPostUpdate,
                (apply_reactions, apply_attachment_impulses).in_set(PhysicsSystems::First),
            );
    }
}

#[allow(clippy::type_complexity)]
fn make_obstacles(
    mut commands: Commands,
    law: Res<ColliderContact>,
    colliders: Query<(Entity, &Collider, Has<FromCollider2d>, Has<Obstacle>), Changed<Collider>>,
    mut refused: Local<EntityHashSet>,
) {
    for (entity, collider, ours, theirs) in &colliders {
        if theirs && !ours {
            continue;
        }
        match shape_of_2d(collider) {
            Ok(shape) => {
                refused.remove(&entity);
                commands.entity(entity).insert((
                    law.obstacle(shape),
                    FromCollider2d,
                    ObstacleReaction::default(),
                    ObstacleVelocity::default(),
                ));
            }
            Err(why) => {
                if refused.insert(entity) {
                    warn!(
                        "mass-spring: collider {entity} is not an obstacle for the masses: {why}"
                    );
                }
                if ours {
                    commands
                        .entity(entity)
                        .remove::<(Obstacle, FromCollider2d)>();
                }
            }
        }
    }
}

fn follow_bodies(
    mut obstacles: Query<
        (
            &mut ObstacleVelocity,
            &Transform,
            Option<&ColliderOf>,
            Entity,
        ),
        With<FromCollider2d>,
    >,
    bodies: Query<(
        &LinearVelocity,
        &AngularVelocity,
        &Transform,
        Option<&RigidBody>,
    )>,
) {
    for (mut velocity, transform, of, entity) in &mut obstacles {
        let body = of.map_or(entity, |c| c.body);
        let (linear, angular) = match bodies.get(body) {
            Ok((_, _, _, Some(RigidBody::Static))) | Err(_) => (Vec3::ZERO, Vec3::ZERO),
            Ok((v, w, at, _)) => {
                let arm = if body == entity {
                    Vec3::ZERO
                } else {
                    at.rotation * transform.translation
                };
                let w = Vec3::Z * w.0;
                (v.0.extend(0.0) + w.cross(arm), w)
            }
        };
        *velocity = ObstacleVelocity { linear, angular };
    }
}

fn apply_reactions(
    time: Res<Time>,
    mut applied: ResMut<AppliedReactions>,
    colliders: Query<
        (Entity, &ObstacleReaction, &Transform, Option<&ColliderOf>),
        With<FromCollider2d>,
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
            f.apply_force_at_point(reaction.impulse.truncate() / dt, origin.truncate());
            f.apply_torque(reaction.angular_impulse.z / dt);
        }
    }
}

/// Ties this PMat (a fixed point of the 2D world) to the point `anchor` of avian2d body `body`.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct AttachedToBody2d {
    /// The avian2d rigid body.
    pub body: Entity,
    /// The point, in the body's frame.
    pub anchor: Vec2,
    gathering: (Vec2, f32),
    last: (Vec2, f32),
}

impl AttachedToBody2d {
    /// Ties the PMat to `anchor` on `body`.
    pub fn new(body: Entity, anchor: Vec2) -> Self {
        AttachedToBody2d {
            body,
            anchor,
            gathering: (Vec2::ZERO, 0.0),
            last: (Vec2::ZERO, 0.0),
        }
    }

    /// The mean force the PMat's links put on the body over the last run applied, N.
    pub fn force(&self) -> Vec2 {
        if self.last.1 > 0.0 {
            self.last.0 / self.last.1
        } else {
            Vec2::ZERO
        }
    }
}

type Body2d<'a> = (
    &'a Transform,
    &'a LinearVelocity,
    &'a AngularVelocity,
    Option<&'a ComputedCenterOfMass>,
);

fn drive_attachments(
    clock: Res<MassSpringClock>,
    mut solver: ResMut<MassSpringSolver<Vec2>>,
    attached: Query<(Entity, &AttachedToBody2d)>,
    bodies: Query<Body2d>,
) {
    let (k, _) = clock.step_in_run();
    let per_substep = solver.integrator().passes().max(1);
    let substeps = solver.substeps().max(1);
    let substep = (clock.pass() / per_substep).min(substeps - 1);
    let t = clock.h() * (k as f32 + substep as f32 / substeps as f32);
    for (entity, a) in &attached {
        if let Ok((transform, v, w, com)) = bodies.get(a.body) {
            let com_local = com.map_or(Vec2::ZERO, |c| c.0);
            let turn = transform.rotation.to_euler(EulerRot::ZYX).0;
            let rot = Vec2::from_angle(turn + w.0 * t);
            let centre = transform.translation.truncate()
                + Vec2::from_angle(turn).rotate(com_local)
                + v.0 * t;
            let arm = rot.rotate(a.anchor - com_local);
            let velocity = v.0 + w.0 * arm.perp();
            solver.drive(entity, centre + arm, velocity);
        }
    }
}

fn gather_attachment_forces(
    solver: Res<MassSpringSolver<Vec2>>,
    mut attached: Query<(Entity, &mut AttachedToBody2d)>,
) {
    let dt = solver.h() / solver.integrator().passes().max(1) as f32;
    for (entity, mut a) in &mut attached {
        if let Some(f) = solver.force(entity)
            && f.is_finite()
        {
            a.gathering.0 += f * dt;
            a.gathering.1 += dt;
        }
    }
}

fn apply_attachment_impulses(
    time: Res<Time>,
    mut attached: Query<&mut AttachedToBody2d>,
    bodies: Query<&Transform, With<RigidBody>>,
    mut forces: Query<Forces>,
) {
    let dt = time.delta_secs();
    for mut a in &mut attached {
        let (impulse, seconds) = core::mem::take(&mut a.gathering);
        a.last = (impulse, seconds);
        let Ok(at) = bodies.get(a.body) else {
            continue;
        };
        if let Ok(mut f) = forces.get_mut(a.body)
            && impulse != Vec2::ZERO
            && dt > 0.0
        {
            let point = at.transform_point(a.anchor.extend(0.0)).truncate();
            f.apply_force_at_point(impulse / dt, point);
        }
    }
}
