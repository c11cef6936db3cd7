//! Avian colliders as mass-spring obstacles: the shape mapped once (and again when the collider
//! changes), the body's velocity copied before each run of mass-spring steps.

use std::sync::Arc;

use avian3d::parry::shape::TypedShape;
use avian3d::prelude::*;
use bevy::ecs::entity::EntityHashSet;
use bevy::prelude::*;
use bevy_mass_spring_physics::{Obstacle, ObstacleReaction, ObstacleVelocity, Shape, TriMesh};

use crate::ColliderContact;

/// Marks an [`Obstacle`] made from the entity's avian `Collider` (it follows the collider).
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct FromCollider;

/// The obstacle shape of an avian collider, or why it has none: balls, cuboids, capsules along
/// their `y` axis, half-spaces and triangle meshes map exactly; other shapes are not obstacles
/// (yet): compounds, convex hulls, cylinders, cones, heightfields.
pub fn shape_of(collider: &Collider) -> Result<Shape, String> {
    match collider.shape_scaled().as_typed_shape() {
        TypedShape::Ball(b) => Ok(Shape::Sphere { radius: b.radius }),
        TypedShape::Cuboid(c) => Ok(Shape::Box {
            half_extents: c.half_extents,
        }),
        TypedShape::Capsule(c) => {
            let (a, b) = (c.segment.a, c.segment.b);
            let centred = (a + b).length() < 1e-6 * (1.0 + c.radius);
            let along_y = a.x.abs() < 1e-6 && a.z.abs() < 1e-6;
            if centred && along_y {
                Ok(Shape::Capsule {
                    radius: c.radius,
                    half_height: a.y.abs(),
                })
            } else {
                Err("a capsule not centred on its body's y axis".into())
            }
        }
        TypedShape::HalfSpace(h) => Ok(Shape::Plane { normal: h.normal }),
        TypedShape::TriMesh(m) => TriMesh::new(m.vertices().to_vec(), m.indices())
            .map(|mesh| Shape::Mesh(Arc::new(mesh)))
            .map_err(|e| format!("its triangle mesh: {e}")),
        other => Err(format!("a {:?} collider", other_name(&other))),
    }
}

fn other_name(shape: &TypedShape) -> &'static str {
    match shape {
        TypedShape::Compound(_) => "compound",
        TypedShape::ConvexPolyhedron(_) => "convex polyhedron",
        TypedShape::Cylinder(_) => "cylinder",
        TypedShape::Cone(_) => "cone",
        TypedShape::HeightField(_) => "height field",
        _ => "non-supported",
    }
}

/// Gives every new or changed collider (but those with an `Obstacle` of the game's own) the
/// obstacle of its shape, a reaction to receive, and a velocity to follow.
#[allow(clippy::type_complexity)]
pub(crate) fn make_obstacles(
    mut commands: Commands,
    law: Res<ColliderContact>,
    colliders: Query<(Entity, &Collider, Has<FromCollider>, Has<Obstacle>), Changed<Collider>>,
    mut refused: Local<EntityHashSet>,
) {
    for (entity, collider, ours, theirs) in &colliders {
        if theirs && !ours {
            continue;
        }
        match shape_of(collider) {
            Ok(shape) => {
                refused.remove(&entity);
                commands.entity(entity).insert((
                    law.obstacle(shape),
                    FromCollider,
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
                    commands.entity(entity).remove::<(Obstacle, FromCollider)>();
                }
            }
        }
    }
}

/// Before each run of mass-spring steps: every collider obstacle moves at the velocity of its
/// body's material at the collider's origin (at rest for static bodies).
pub(crate) fn follow_bodies(
    mut obstacles: Query<
        (
            &mut ObstacleVelocity,
            &Transform,
            Option<&ColliderOf>,
            Entity,
        ),
        With<FromCollider>,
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
                // A child collider: the body's point under the collider's origin.
                let arm = if body == entity {
                    Vec3::ZERO
                } else {
                    at.rotation * transform.translation
                };
                (v.0 + w.0.cross(arm), w.0)
            }
        };
        *velocity = ObstacleVelocity { linear, angular };
    }
}
