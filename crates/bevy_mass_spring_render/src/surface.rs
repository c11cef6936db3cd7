//! Surfaces — cloth, the skin of a soft body — as lit meshes whose vertices are PMats, with the
//! normals recomputed every frame. Put a [`MassSpringSurface`] on an entity with a material
//! (`MeshMaterial3d` in 3D, `MeshMaterial2d` in 1D and 2D, where the surface is a filled flat
//! shape); the renderer gives it its mesh and keeps it in step with the masses.

use core::marker::PhantomData;

use bevy::asset::RenderAssetUsages;
use bevy::camera::visibility::NoFrustumCulling;
use bevy::mesh::{Indices, PrimitiveTopology, VertexAttributeValues};
use bevy::prelude::*;
use bevy_mass_spring_physics::{MassSpringSolver, PhysicsVector};

use crate::buffers::vertex_normals;
use crate::model_mesh::DrawnPositions;

/// A triangle mesh over PMat entities of world `V` (the component).
///
/// Each triangle names three PMats; the winding (right-hand rule) gives the front face. Drawn by
/// [`MassSpringRenderPlugin`](crate::MassSpringRenderPlugin) with the entity's material.
#[derive(Component, Clone, Debug)]
#[require(Transform, Visibility, NoFrustumCulling)]
pub struct MassSpringSurface<V: PhysicsVector> {
    /// Corners of each triangle.
    pub triangles: Vec<[Entity; 3]>,
    _world: PhantomData<fn() -> V>,
}

impl<V: PhysicsVector> MassSpringSurface<V> {
    /// A surface over these triangles.
    pub fn new(triangles: Vec<[Entity; 3]>) -> Self {
        MassSpringSurface {
            triangles,
            _world: PhantomData,
        }
    }
}

/// The surface's resolved topology: dense mass of each vertex, triangles over vertices.
#[derive(Component, Default)]
pub(crate) struct SurfaceTopology {
    rebuilds: u64,
    vertex_mass: Vec<u32>,
    triangles: Vec<[u32; 3]>,
    positions: Vec<[f32; 3]>,
    normals: Vec<[f32; 3]>,
}

/// Maps the surface's entities to dense masses; vertices are the distinct PMats.
fn resolve<V: PhysicsVector>(
    surface: &MassSpringSurface<V>,
    solver: &MassSpringSolver<V>,
    topology: &mut SurfaceTopology,
) -> usize {
    topology.vertex_mass.clear();
    topology.triangles.clear();
    let mut vertex_of = bevy::platform::collections::HashMap::<u32, u32>::default();
    let mut skipped = 0;
    for corners in &surface.triangles {
        let masses = corners.map(|e| solver.index_of(e).map(|i| i as u32));
        let [Some(a), Some(b), Some(c)] = masses else {
            skipped += 1;
            continue;
        };
        let t = [a, b, c].map(|m| {
            *vertex_of.entry(m).or_insert_with(|| {
                topology.vertex_mass.push(m);
                topology.vertex_mass.len() as u32 - 1
            })
        });
        topology.triangles.push(t);
    }
    topology.rebuilds = solver.rebuilds();
    skipped
}

#[allow(clippy::type_complexity)]
pub(crate) fn update_surfaces<V: PhysicsVector>(
    mut commands: Commands,
    solver: Res<MassSpringSolver<V>>,
    drawn: Res<DrawnPositions<V>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut surfaces: Query<(
        Entity,
        Ref<MassSpringSurface<V>>,
        Option<&mut SurfaceTopology>,
        Option<&Mesh3d>,
        Option<&Mesh2d>,
    )>,
) {
    if drawn.positions.len() != solver.model().masses.len() {
        return;
    }
    for (entity, surface, topology, mesh3d, mesh2d) in &mut surfaces {
        let Some(mut topology) = topology else {
            // First sight: the topology component and an empty mesh, filled next frame.
            // A degenerate triangle until then: the GPU allocator refuses empty buffers.
            let mesh = Mesh::new(
                PrimitiveTopology::TriangleList,
                RenderAssetUsages::default(),
            )
            .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, vec![[0.0f32; 3]; 3])
            .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, vec![[0.0f32, 0.0, 1.0]; 3])
            .with_inserted_indices(Indices::U32(vec![0, 1, 2]));
            let mesh = meshes.add(mesh);
            let mut entity = commands.entity(entity);
            entity.insert(SurfaceTopology {
                rebuilds: u64::MAX,
                ..default()
            });
            // Lit in 3D (`MeshMaterial3d`), flat in 1D and 2D (`MeshMaterial2d`, `Camera2d`).
            if V::DIM == 3 {
                entity.insert(Mesh3d(mesh));
            } else {
                entity.insert(Mesh2d(mesh));
            }
            continue;
        };
        let handle = mesh3d.map(|m| m.0.id()).or(mesh2d.map(|m| m.0.id()));
        let Some(mesh) = handle.and_then(|id| meshes.get_mut(id)) else {
            continue;
        };
        let mut mesh = mesh;
        let topology = &mut *topology;
        if surface.is_changed() || topology.rebuilds != solver.rebuilds() {
            let skipped = resolve(&surface, &solver, topology);
            if skipped > 0 {
                warn!(
                    "mass-spring render: {skipped} triangles of surface {entity} name PMats that are not simulated; left out"
                );
            }
            if !topology.triangles.is_empty() {
                let indices = topology.triangles.iter().flatten().copied().collect();
                mesh.insert_indices(Indices::U32(indices));
            }
        }
        if topology.triangles.is_empty() {
            continue;
        }
        topology.positions.clear();
        topology.positions.extend(
            topology
                .vertex_mass
                .iter()
                .map(|&m| drawn.positions[m as usize])
                .map(|p| if p.is_finite() { p } else { Vec3::ZERO }.to_array()),
        );
        vertex_normals(
            &topology.positions,
            &topology.triangles,
            &mut topology.normals,
        );
        for (attribute, data) in [
            (Mesh::ATTRIBUTE_POSITION, &topology.positions),
            (Mesh::ATTRIBUTE_NORMAL, &topology.normals),
        ] {
            if let Ok(Some(VertexAttributeValues::Float32x3(values))) =
                mesh.try_attribute_mut_option(attribute)
            {
                values.clear();
                values.extend_from_slice(data);
            }
        }
    }
}
