//! The model as two dynamic meshes per world: every mass a small glyph in one triangle mesh,
//! every link a segment in one line-list mesh, both with vertex colours. Two entities, whatever
//! the model's size: a frame costs one dense pass over the solver's tables (no entity per mass or
//! line), which keeps 100k masses interactive (`benches/render.rs`).
//!
//! 3D worlds draw with `Mesh3d` (lit glyphs, unlit lines) for a `Camera3d`; 1D and 2D worlds
//! with `Mesh2d` for a `Camera2d`. [`MassSpringSurface`](crate::MassSpringSurface)s are drawn
//! too (`surface.rs`). The systems read the solver and the clock, and write only their own
//! meshes; [`MassSpringRenderPlugin`](crate::MassSpringRenderPlugin) schedules them.

use core::marker::PhantomData;

use bevy::asset::RenderAssetUsages;
use bevy::camera::visibility::NoFrustumCulling;
use bevy::mesh::{Indices, PrimitiveTopology, VertexAttributeValues};
use bevy::prelude::*;
use bevy_mass_spring_physics::{MassSpringClock, MassSpringSolver, PhysicsVector, SleepingEnd};
use mass_spring_core::{Activity, Vector};

use crate::buffers::{Glyph, fill_lines_into};
use crate::style::{LinkState, MassSpringStyle, Palette};

/// Marks the entity holding the masses' mesh of world `V`.
#[derive(Component)]
pub struct MassesMesh<V: PhysicsVector>(PhantomData<fn() -> V>);

/// Marks the entity holding the links' mesh of world `V`.
#[derive(Component)]
pub struct LinksMesh<V: PhysicsVector>(PhantomData<fn() -> V>);

/// The positions the renderers draw this frame, by dense mass index (a resource): the solver's
/// state, or with [`MassSpringStyle::interpolate`] a blend of the last two fixed-timestep runs.
#[derive(Resource)]
pub struct DrawnPositions<V: PhysicsVector> {
    /// World-space position of each dense mass.
    pub positions: Vec<Vec3>,
    /// The solver's [`rebuilds`](MassSpringSolver::rebuilds) these indices belong to.
    pub rebuilds: u64,
    previous: Vec<Vec3>,
    current: Vec<Vec3>,
    snapshot_step: Option<u64>,
    _world: PhantomData<fn() -> V>,
}

impl<V: PhysicsVector> Default for DrawnPositions<V> {
    fn default() -> Self {
        DrawnPositions {
            positions: Vec::new(),
            rebuilds: u64::MAX,
            previous: Vec::new(),
            current: Vec::new(),
            snapshot_step: None,
            _world: PhantomData,
        }
    }
}

/// The tables' positions, then the sleeping parts' (which do not move).
fn copy_positions<V: PhysicsVector>(solver: &MassSpringSolver<V>, out: &mut Vec<Vec3>) {
    out.clear();
    out.extend(
        solver
            .model()
            .masses
            .state
            .iter()
            .map(|s| s.position.to_vec3()),
    );
    out.extend(&solver.sleeping().positions);
}

/// After a fixed-timestep run: the last two states, for interpolation.
pub(crate) fn snapshot<V: PhysicsVector>(
    solver: Res<MassSpringSolver<V>>,
    clock: Res<MassSpringClock>,
    style: Res<MassSpringStyle>,
    mut drawn: ResMut<DrawnPositions<V>>,
) {
    if !style.interpolate {
        return;
    }
    let drawn = &mut *drawn;
    let same_tables =
        drawn.current.len() == solver.drawn_masses() && drawn.rebuilds == solver.rebuilds();
    if same_tables && drawn.snapshot_step != Some(clock.steps()) {
        core::mem::swap(&mut drawn.previous, &mut drawn.current);
        copy_positions(&solver, &mut drawn.current);
    } else {
        // New tables, or no step since the last run (paused): nothing to blend.
        copy_positions(&solver, &mut drawn.current);
        drawn.previous.clone_from(&drawn.current);
    }
    drawn.snapshot_step = Some(clock.steps());
    drawn.rebuilds = solver.rebuilds();
}

/// The positions to draw this frame.
pub(crate) fn interpolate<V: PhysicsVector>(
    solver: Res<MassSpringSolver<V>>,
    clock: Res<MassSpringClock>,
    style: Res<MassSpringStyle>,
    fixed: Res<Time<Fixed>>,
    mut drawn: ResMut<DrawnPositions<V>>,
) {
    let drawn = &mut *drawn;
    // The snapshots hold only if the physics ran in the fixed timestep and nothing since.
    let blend = style.interpolate
        && drawn.snapshot_step == Some(clock.steps())
        && drawn.rebuilds == solver.rebuilds()
        && drawn.current.len() == solver.drawn_masses();
    if blend {
        let alpha = fixed.overstep_fraction().clamp(0.0, 1.0);
        drawn.positions.clear();
        drawn.positions.extend(
            drawn
                .previous
                .iter()
                .zip(&drawn.current)
                .map(|(a, b)| a.lerp(*b, alpha)),
        );
    } else {
        copy_positions(&solver, &mut drawn.positions);
        drawn.rebuilds = solver.rebuilds();
        drawn.snapshot_step = None;
    }
}

/// Vertices of the placeholder an empty model draws: one degenerate primitive at the origin
/// (the GPU allocator refuses empty buffers).
const PLACEHOLDER: [[f32; 3]; 3] = [[0.0; 3]; 3];

fn empty_mesh(topology: PrimitiveTopology) -> Mesh {
    // Kept in the main world too: the buffers are rewritten in place every frame.
    Mesh::new(topology, RenderAssetUsages::default())
        .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, PLACEHOLDER.to_vec())
        .with_inserted_attribute(Mesh::ATTRIBUTE_COLOR, vec![[0.0f32; 4]; 3])
}

pub(crate) fn spawn_model_meshes<V: PhysicsVector>(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    standard: Option<ResMut<Assets<StandardMaterial>>>,
    color: Option<ResMut<Assets<ColorMaterial>>>,
) {
    let mut masses = empty_mesh(PrimitiveTopology::TriangleList);
    if V::DIM == 3 {
        masses.insert_attribute(Mesh::ATTRIBUTE_NORMAL, vec![[0.0, 0.0, 1.0]; 3]);
    }
    let masses = meshes.add(masses);
    let links = meshes.add(empty_mesh(PrimitiveTopology::LineList));
    let name = |what: &str| Name::new(format!("mass-spring {what} ({}D)", V::DIM));
    if V::DIM == 3 {
        let Some(mut materials) = standard else {
            warn!(
                "mass-spring render: no StandardMaterial assets (add PbrPlugin); 3D model not drawn"
            );
            return;
        };
        let lit = materials.add(StandardMaterial {
            perceptual_roughness: 0.6,
            ..default()
        });
        let unlit = materials.add(StandardMaterial {
            unlit: true,
            ..default()
        });
        commands.spawn((
            name("masses"),
            MassesMesh::<V>(PhantomData),
            Visibility::default(),
            Mesh3d(masses),
            MeshMaterial3d(lit),
            NoFrustumCulling,
        ));
        commands.spawn((
            name("links"),
            LinksMesh::<V>(PhantomData),
            Visibility::default(),
            Mesh3d(links),
            MeshMaterial3d(unlit),
            NoFrustumCulling,
        ));
    } else {
        let Some(mut materials) = color else {
            warn!(
                "mass-spring render: no ColorMaterial assets (add SpriteRenderPlugin); 2D model not drawn"
            );
            return;
        };
        let white = materials.add(ColorMaterial::default());
        // Masses in front of links.
        commands.spawn((
            name("masses"),
            MassesMesh::<V>(PhantomData),
            Visibility::default(),
            Mesh2d(masses),
            MeshMaterial2d(white.clone()),
            Transform::from_xyz(0.0, 0.0, 0.2),
            NoFrustumCulling,
        ));
        commands.spawn((
            name("links"),
            LinksMesh::<V>(PhantomData),
            Visibility::default(),
            Mesh2d(links),
            MeshMaterial2d(white),
            Transform::from_xyz(0.0, 0.0, 0.1),
            NoFrustumCulling,
        ));
    }
}

/// What the masses' mesh holds, to skip what has not changed.
#[derive(Default)]
pub(crate) struct MassMeshState {
    glyph_count: usize,
    /// Tables and palette the colours were written for (static unless coloured by speed).
    colors_for: Option<(u64, u64, usize, Palette)>,
}

/// The mesh's own position (or normal) buffer, written in place: no copy per frame.
fn vec3_attribute(
    mesh: &mut Mesh,
    attribute: bevy::mesh::MeshVertexAttribute,
) -> Option<&mut Vec<[f32; 3]>> {
    match mesh.try_attribute_mut_option(attribute) {
        Ok(Some(VertexAttributeValues::Float32x3(values))) => Some(values),
        _ => None,
    }
}

fn color_attribute(mesh: &mut Mesh) -> Option<&mut Vec<[f32; 4]>> {
    match mesh.try_attribute_mut_option(Mesh::ATTRIBUTE_COLOR) {
        Ok(Some(VertexAttributeValues::Float32x4(values))) => Some(values),
        _ => None,
    }
}

fn write_attribute(mesh: &mut Mesh, attribute: bevy::mesh::MeshVertexAttribute, data: &[[f32; 3]]) {
    if let Some(values) = vec3_attribute(mesh, attribute) {
        values.clear();
        values.extend_from_slice(data);
    }
}

fn write_colors(mesh: &mut Mesh, data: &[[f32; 4]]) {
    if let Some(values) = color_attribute(mesh) {
        values.clear();
        values.extend_from_slice(data);
    }
}

/// Links per task when a buffer is filled in parallel.
const LINKS_PER_TASK: usize = 32 * 1024;

/// Runs `fill(first_link, chunk)` over a two-vertices-per-link buffer: in one go for small
/// models, in chunks on Bevy's compute task pool for large ones (the result is the same).
fn in_chunks<T: Send>(mut out: &mut [T], fill: impl Fn(usize, &mut [T]) + Send + Sync) {
    let pool = bevy::tasks::ComputeTaskPool::try_get();
    match pool {
        Some(pool) if out.len() > 2 * LINKS_PER_TASK && pool.thread_num() > 1 => {
            use bevy::tasks::ParallelSliceMut;
            out.par_chunk_map_mut(pool, 2 * LINKS_PER_TASK, |k, chunk| {
                fill(k * LINKS_PER_TASK, chunk)
            });
        }
        _ => fill(0, out),
    }
}

fn show_if(visibility: Option<Mut<Visibility>>, show: bool) {
    if let Some(mut visibility) = visibility {
        visibility.set_if_neq(if show {
            Visibility::Inherited
        } else {
            Visibility::Hidden
        });
    }
}

#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub(crate) fn update_model_meshes<V: PhysicsVector>(
    solver: Res<MassSpringSolver<V>>,
    style: Res<MassSpringStyle>,
    drawn: Res<DrawnPositions<V>>,
    mut meshes: ResMut<Assets<Mesh>>,
    masses_mesh: Query<(AnyOf<(&Mesh3d, &Mesh2d)>, Option<&mut Visibility>), With<MassesMesh<V>>>,
    links_mesh: Query<
        (AnyOf<(&Mesh3d, &Mesh2d)>, Option<&mut Visibility>),
        (With<LinksMesh<V>>, Without<MassesMesh<V>>),
    >,
    mut mass_state: Local<MassMeshState>,
) {
    let model = solver.model();
    let sleeping = solver.sleeping();
    let positions = &drawn.positions;
    let count = solver.drawn_masses();
    if positions.len() != count {
        return;
    }
    let palette = style.palette();
    let handle = |(m3, m2): (Option<&Mesh3d>, Option<&Mesh2d>)| {
        m3.map(|m| m.0.id()).or(m2.map(|m| m.0.id()))
    };

    for ((mesh, visibility), show) in masses_mesh.into_iter().map(|q| (q, style.show_masses)) {
        show_if(visibility, show);
        let (Some(id), true) = (handle(mesh), show) else {
            continue;
        };
        let Some(mut mesh) = meshes.get_mut(id) else {
            continue;
        };
        let masses = &model.masses;
        let glyph = if V::DIM == 3 {
            Glyph::sphere_for(count)
        } else {
            Glyph::disc(12)
        };
        let state = &mut *mass_state;
        let radius = |i: usize| {
            (masses.radius.get(i).copied()).unwrap_or_else(|| sleeping.radius[i - masses.len()])
        };
        if count == 0 {
            if state.glyph_count != 0 {
                // Everything despawned: back to the placeholder.
                state.glyph_count = 0;
                state.colors_for = None;
                write_attribute(&mut mesh, Mesh::ATTRIBUTE_POSITION, &PLACEHOLDER);
                write_colors(&mut mesh, &[[0.0; 4]; 3]);
                if V::DIM == 3 {
                    write_attribute(&mut mesh, Mesh::ATTRIBUTE_NORMAL, &[[0.0, 0.0, 1.0]; 3]);
                }
                mesh.insert_indices(Indices::U32(vec![0, 1, 2]));
            }
            continue;
        }
        if let Some(out) = vec3_attribute(&mut mesh, Mesh::ATTRIBUTE_POSITION) {
            glyph.fill(
                (0..count).map(|i| (positions[i], style.drawn_radius(radius(i)))),
                out,
            );
        }
        let colors_for = (solver.rebuilds(), solver.revision(), count, palette);
        if (palette.by_speed() || state.colors_for != Some(colors_for))
            && let Some(out) = color_attribute(&mut mesh)
        {
            out.resize(count * glyph.len(), [0.0; 4]);
            for (i, copy) in out.chunks_exact_mut(glyph.len()).enumerate() {
                let color = match masses.state.get(i) {
                    Some(s) => palette.mass_color(masses.is_fixed(i), s.velocity.length()),
                    // Past the tables: a mass of a sleeping part.
                    None => palette.sleeping_color(),
                };
                copy.fill(color.to_f32_array());
            }
            state.colors_for = Some(colors_for);
        }
        if state.glyph_count != count {
            state.glyph_count = count;
            // The glyph may change with the count: normals and indices follow.
            if V::DIM == 3 {
                mesh.insert_attribute(Mesh::ATTRIBUTE_NORMAL, glyph.normals(count));
            }
            mesh.insert_indices(Indices::U32(glyph.indices(count)));
        }
    }

    for ((mesh, visibility), show) in links_mesh.into_iter().map(|q| (q, style.show_links)) {
        show_if(visibility, show);
        let (Some(id), true) = (handle(mesh), show) else {
            continue;
        };
        let Some(mut mesh) = meshes.get_mut(id) else {
            continue;
        };
        let links = &model.links;
        let total = links.len() + sleeping.links.len();
        // A sleeping link's end, as an index into the drawn positions.
        let asleep = |l: usize| {
            sleeping.links[l - links.len()].map(|end| match end {
                SleepingEnd::Asleep(k) => model.masses.len() + k as usize,
                SleepingEnd::Awake(i) => i as usize,
            })
        };
        if total == 0 {
            write_attribute(&mut mesh, Mesh::ATTRIBUTE_POSITION, &PLACEHOLDER[..2]);
            write_colors(&mut mesh, &[[0.0; 4]; 2]);
            continue;
        }
        let show_inactive = style.show_inactive_links;
        // Two vertices per link; big models fill in chunks on Bevy's compute pool.
        let fill_positions = |first: usize, out: &mut [[f32; 3]]| {
            let ends = (first..first + out.len() / 2).map(|l| {
                if l >= links.len() {
                    let [a, c] = asleep(l);
                    return (positions[a], positions[c], true);
                }
                let [a, c] = links.ends()[l];
                let visible = show_inactive || links.active[l];
                (positions[a as usize], positions[c as usize], visible)
            });
            fill_lines_into(ends, out);
        };
        let fill_colors = |first: usize, out: &mut [[f32; 4]]| {
            for (k, pair) in out.chunks_exact_mut(2).enumerate() {
                let l = first + k;
                if l >= links.len() {
                    let [a, c] = asleep(l);
                    let d = positions[a].distance(positions[c]);
                    let rest = sleeping.rest_lengths[l - links.len()];
                    let color = palette
                        .link_color(LinkState::Active, d, rest)
                        .to_f32_array();
                    pair[0] = color;
                    pair[1] = color;
                    continue;
                }
                let [a, c] = links.ends()[l];
                let d = positions[a as usize].distance(positions[c as usize]);
                let state = match (links.active[l], links.activity()[l]) {
                    (_, Activity::Broken) => LinkState::Broken,
                    (true, _) => LinkState::Active,
                    (false, _) => LinkState::Off,
                };
                let color = palette
                    .link_color(state, d, links.law()[l].rest_length())
                    .to_f32_array();
                pair[0] = color;
                pair[1] = color;
            }
        };
        if let Some(out) = vec3_attribute(&mut mesh, Mesh::ATTRIBUTE_POSITION) {
            out.resize(2 * total, [0.0; 3]);
            in_chunks(out, fill_positions);
        }
        if let Some(out) = color_attribute(&mut mesh) {
            out.resize(2 * total, [0.0; 4]);
            in_chunks(out, fill_colors);
        }
    }
}
