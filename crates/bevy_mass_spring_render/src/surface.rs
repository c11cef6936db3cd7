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

/// Triangles of a `columns × rows` grid of PMats (`at(i, j)`, `i` the column), two per cell,
/// wound so that the front face points along `across × down` (the cloth's `across` and `down`
/// edge vectors). Cells with a missing corner are left out.
pub fn grid_triangles(
    columns: usize,
    rows: usize,
    at: impl Fn(usize, usize) -> Option<Entity>,
) -> Vec<[Entity; 3]> {
    let mut triangles = Vec::with_capacity(2 * columns.saturating_sub(1) * rows.saturating_sub(1));
    for j in 0..rows.saturating_sub(1) {
        for i in 0..columns.saturating_sub(1) {
            if let [Some(a), Some(b), Some(c), Some(d)] =
                [at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)]
            {
                triangles.push([a, b, c]);
                triangles.push([a, c, d]);
            }
        }
    }
    triangles
}

/// The outer faces of an `n[0] × n[1] × n[2]` lattice of PMats (`at([i, j, k])`), as triangles
/// facing outwards: the skin of a soft box.
pub fn box_skin(n: [usize; 3], at: impl Fn([usize; 3]) -> Option<Entity>) -> Vec<[Entity; 3]> {
    let mut triangles = Vec::new();
    for axis in 0..3 {
        // The face's in-plane axes (u, v), with u × v along +axis.
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        for (side, outward) in [(0, false), (n[axis].saturating_sub(1), true)] {
            let face = grid_triangles(n[u], n[v], |a, b| {
                let mut c = [0; 3];
                c[axis] = side;
                c[u] = a;
                c[v] = b;
                at(c)
            });
            // A grid's triangles face u × v: flip those of the face on the − side.
            triangles.extend(face.into_iter().map(
                |[a, b, c]| {
                    if outward { [a, b, c] } else { [a, c, b] }
                },
            ));
        }
    }
    triangles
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
        let masses = corners.map(|e| solver.drawn_index(e).map(|i| i as u32));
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
    if drawn.positions.len() != solver.drawn_masses() {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Entities standing for grid points, and back.
    fn entity(index: usize) -> Entity {
        Entity::from_raw_u32(index as u32 + 1).unwrap()
    }

    fn index(e: Entity) -> usize {
        e.index_u32() as usize - 1
    }

    #[test]
    fn grid_triangles_cover_the_cells_facing_across_cross_down() {
        let (columns, rows) = (4, 3);
        let t = grid_triangles(columns, rows, |i, j| Some(entity(j * columns + i)));
        assert_eq!(t.len(), 2 * 3 * 2);
        // Grid point (i, j) at across·i + down·j with across = +x, down = +y: facing +z.
        let at = |e: Entity| {
            let k = index(e);
            Vec3::new((k % columns) as f32, (k / columns) as f32, 0.0)
        };
        for [a, b, c] in &t {
            let n = (at(*b) - at(*a)).cross(at(*c) - at(*a));
            assert!(n.z > 0.0 && n.x == 0.0 && n.y == 0.0);
        }
        // A missing corner drops its cell's two triangles.
        let holed = grid_triangles(columns, rows, |i, j| {
            ((i, j) != (0, 0)).then(|| entity(j * columns + i))
        });
        assert_eq!(holed.len(), t.len() - 2);
    }

    #[test]
    fn box_skin_is_closed_and_faces_out() {
        let n = [3, 4, 2];
        let id = |c: [usize; 3]| (c[0] * n[1] + c[1]) * n[2] + c[2];
        let t = box_skin(n, |c| Some(entity(id(c))));
        let cells =
            2 * ((n[0] - 1) * (n[1] - 1) + (n[1] - 1) * (n[2] - 1) + (n[2] - 1) * (n[0] - 1));
        assert_eq!(t.len(), 2 * cells);
        let at = |e: Entity| {
            let k = index(e);
            Vec3::new(
                (k / (n[1] * n[2])) as f32,
                ((k / n[2]) % n[1]) as f32,
                (k % n[2]) as f32,
            )
        };
        let centre = Vec3::new(1.0, 1.5, 0.5);
        let mut edges = std::collections::HashMap::new();
        for tri in &t {
            let [a, b, c] = tri.map(at);
            let normal = (b - a).cross(c - a);
            assert!(
                normal.dot((a + b + c) / 3.0 - centre) > 0.0,
                "{tri:?} faces in"
            );
            for k in 0..3 {
                let (p, q) = (index(tri[k]), index(tri[(k + 1) % 3]));
                *edges.entry((p.min(q), p.max(q))).or_insert(0) += 1;
            }
        }
        // Closed: every edge is shared by exactly two triangles.
        assert!(edges.values().all(|&k| k == 2));
    }
}
