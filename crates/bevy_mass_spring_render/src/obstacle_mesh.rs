//! Obstacles drawn for the games that do not draw them: an [`Obstacle`] entity without a mesh of
//! its own gets one of its shape — lit `Mesh3d` in 3D worlds, flat `Mesh2d` in 1D and 2D — in
//! [`MassSpringStyle::obstacle_color`], redrawn when its shape changes. An entity that already
//! has a mesh (the game's own model of the sphere or the crate) is left alone.

use core::marker::PhantomData;

use bevy::asset::RenderAssetUsages;
use bevy::mesh::{Indices, PrimitiveTopology};
use bevy::prelude::*;
use bevy_mass_spring_physics::{Obstacle, PhysicsVector, Shape};

use crate::style::MassSpringStyle;

/// Half the side of the square a plane obstacle is drawn as.
const PLANE_HALF_SIDE: f32 = 10.0;

/// Marks an obstacle mesh this renderer made (and the shape it was made for).
#[derive(Component)]
pub struct ObstacleMesh<V: PhysicsVector> {
    shape: Shape,
    _dimension: PhantomData<fn() -> V>,
}

/// The mesh of a shape in 3D.
pub fn shape_mesh_3d(shape: &Shape) -> Mesh {
    match shape {
        Shape::Sphere { radius } => Sphere::new(*radius).mesh().uv(48, 24),
        Shape::Box { half_extents } => Cuboid::from_size(*half_extents * 2.0).into(),
        Shape::Capsule {
            radius,
            half_height,
        } => Capsule3d::new(*radius, 2.0 * half_height)
            .mesh()
            .longitudes(48)
            .into(),
        Shape::Plane { normal } => {
            let n = Dir3::new(*normal).unwrap_or(Dir3::Y);
            Plane3d::new(*n, Vec2::splat(PLANE_HALF_SIDE)).mesh().into()
        }
        Shape::Mesh(mesh) => {
            // Flat-shaded: three vertices per triangle, each with its face's normal.
            let (mut positions, mut normals) = (Vec::new(), Vec::new());
            for [a, b, c] in mesh.triangles() {
                let n = (b - a).cross(c - a).normalize_or_zero();
                for p in [a, b, c] {
                    positions.push(p.to_array());
                    normals.push(n.to_array());
                }
            }
            let count = positions.len() as u32;
            Mesh::new(
                PrimitiveTopology::TriangleList,
                RenderAssetUsages::default(),
            )
            .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, positions)
            .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, normals)
            .with_inserted_indices(Indices::U32((0..count).collect()))
        }
    }
}

/// The mesh of a shape cut by the plane `z = 0` (2D), or by the line `y = 0` (1D).
pub fn shape_mesh_2d(shape: &Shape) -> Mesh {
    match shape {
        Shape::Sphere { radius } => Circle::new(*radius).mesh().resolution(64).into(),
        Shape::Box { half_extents } => {
            Rectangle::new(2.0 * half_extents.x, 2.0 * half_extents.y).into()
        }
        Shape::Capsule {
            radius,
            half_height,
        } => Capsule2d::new(*radius, 2.0 * half_height)
            .mesh()
            .resolution(32)
            .into(),
        Shape::Plane { normal } => {
            // A wide band on the solid side: a rectangle below the line, turned to the normal.
            let n = normal.truncate().normalize_or(Vec2::Y);
            let angle = n.to_angle() - core::f32::consts::FRAC_PI_2;
            Rectangle::new(2.0 * PLANE_HALF_SIDE, PLANE_HALF_SIDE)
                .mesh()
                .build()
                .translated_by(Vec3::new(0.0, -0.5 * PLANE_HALF_SIDE, 0.0))
                .rotated_by(Quat::from_rotation_z(angle))
        }
        Shape::Mesh(mesh) => shape_mesh_3d(&Shape::Mesh(mesh.clone())),
    }
}

/// Gives each undrawn obstacle a mesh of its shape, and redraws those whose shape changed.
#[allow(clippy::type_complexity)]
pub(crate) fn draw_obstacles<V: PhysicsVector>(
    mut commands: Commands,
    style: Res<MassSpringStyle>,
    undrawn: Query<(Entity, &Obstacle), (Without<Mesh3d>, Without<Mesh2d>)>,
    mut drawn: Query<(&Obstacle, &mut ObstacleMesh<V>, AnyOf<(&Mesh3d, &Mesh2d)>)>,
    mut meshes: ResMut<Assets<Mesh>>,
    standard: Option<ResMut<Assets<StandardMaterial>>>,
    color: Option<ResMut<Assets<ColorMaterial>>>,
) {
    let mesh_of = |shape: &Shape| {
        if V::DIM == 3 {
            shape_mesh_3d(shape)
        } else {
            shape_mesh_2d(shape)
        }
    };
    for (obstacle, mut mark, (m3, m2)) in &mut drawn {
        if mark.shape != obstacle.shape {
            mark.shape = obstacle.shape.clone();
            let id = m3.map(|m| m.id()).or(m2.map(|m| m.id()));
            if let Some(mut mesh) = id.and_then(|id| meshes.get_mut(id)) {
                *mesh = mesh_of(&obstacle.shape);
            }
        }
    }
    if undrawn.is_empty() {
        return;
    }
    let mark = |shape: &Shape| ObstacleMesh::<V> {
        shape: shape.clone(),
        _dimension: PhantomData,
    };
    if V::DIM == 3 {
        let Some(mut materials) = standard else {
            return;
        };
        let material = materials.add(StandardMaterial {
            base_color: style.obstacle_color,
            perceptual_roughness: 0.7,
            double_sided: true,
            cull_mode: None,
            ..default()
        });
        for (entity, obstacle) in &undrawn {
            commands.entity(entity).insert((
                Mesh3d(meshes.add(mesh_of(&obstacle.shape))),
                MeshMaterial3d(material.clone()),
                mark(&obstacle.shape),
            ));
        }
    } else {
        let Some(mut materials) = color else {
            return;
        };
        let material = materials.add(ColorMaterial::from(style.obstacle_color));
        for (entity, obstacle) in &undrawn {
            commands.entity(entity).insert((
                Mesh2d(meshes.add(mesh_of(&obstacle.shape))),
                MeshMaterial2d(material.clone()),
                mark(&obstacle.shape),
            ));
        }
    }
}
