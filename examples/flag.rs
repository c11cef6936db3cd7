//! A flag: a 3D cloth (`assets/scenes/flag.ron`: structural, shear and bend links, left edge
//! pinned to a pole) in a wind that pushes on its triangles (`Wind` with `surfaces`, on a
//! `WindSurface`), drawn as a lit, double-sided mesh whose normals are recomputed every frame
//! (`MassSpringSurface`). The wind is a travelling wave of side gusts over a steady breeze.
//!
//! Keys: `W` wind on/off, `M` show the masses and links over the cloth, and the viewer's keys
//! (HUD): `Space` pause, `S` step, `R` reset, `K`/`D`/`F` (+`Shift`) tuning, `I` integrator;
//! drag the cloth with the mouse.
//!
//! `cargo run --example flag [-- --screenshot flag.png --frames 256]`

use std::sync::Arc;

use bevy::prelude::*;
use bevy_mass_spring::prelude::*;
use bevy_mass_spring::render::grid_triangles;

const SCENE: &str = "scenes/flag.ron";
const COLUMNS: usize = 24;
const ROWS: usize = 16;

fn main() -> AppExit {
    App::new()
        .add_plugins((
            DefaultPlugins.set(WindowPlugin {
                primary_window: Some(Window {
                    title: "bevy_mass_spring — flag".into(),
                    resolution: (960, 540).into(),
                    ..default()
                }),
                ..default()
            }),
            MassSpringPlugin3d::default(),
            MassSpringScenePlugin::<Vec3>::default(),
            MassSpringViewerPlugin::<Vec3>::default(),
        ))
        .insert_resource(MassSpringStyle {
            show_masses: false,
            show_links: false,
            mass_radius: 0.008,
            ..default()
        })
        .insert_resource(HudExtra(
            "flag: 24 x 16 cloth from assets/scenes/flag.ron, wind on its triangles  |  W wind  M masses/links".into(),
        ))
        .insert_resource(breeze())
        .add_systems(Startup, setup)
        .add_systems(Update, (build_surface, keys))
        .run()
}

/// A breeze along the flag (+x) with side gusts travelling down it.
fn breeze() -> Wind<Vec3> {
    Wind {
        field: Some(Arc::new(|x: Vec3, t: f32| {
            let side = 2.5 * (4.0 * x.x - 5.0 * t).sin() + 1.5 * (1.3 * t).sin();
            Vec3::new(7.0, 0.5 * (3.0 * x.y + 2.0 * t).sin(), side)
        })),
        surfaces: true,
        ..Wind::constant(Vec3::ZERO, 3.0)
    }
}

fn setup(
    mut commands: Commands,
    assets: Res<AssetServer>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    commands.spawn((
        Camera3d::default(),
        Transform::from_xyz(0.9, 1.1, 3.0).looking_at(Vec3::new(0.6, 1.45, 0.0), Vec3::Y),
    ));
    commands.spawn((
        DirectionalLight {
            illuminance: 9000.0,
            ..default()
        },
        Transform::from_xyz(2.0, 4.0, 3.0).looking_at(Vec3::new(0.5, 1.5, 0.0), Vec3::Y),
    ));
    // Ordinary Bevy entities: the pole and the ground.
    commands.spawn((
        Mesh3d(meshes.add(Cylinder::new(0.02, 2.1))),
        MeshMaterial3d(materials.add(Color::srgb(0.6, 0.6, 0.62))),
        Transform::from_xyz(-0.02, 1.05, 0.0),
    ));
    commands.spawn((
        Mesh3d(meshes.add(Plane3d::default().mesh().size(6.0, 6.0))),
        MeshMaterial3d(materials.add(Color::srgb(0.25, 0.32, 0.25))),
    ));
    commands.spawn(MassSpringScene(assets.load(SCENE)));
}

#[derive(Component)]
struct Cloth;

/// Once the scene's PMats are spawned (and after every reload), one surface over them: drawn
/// by the renderer, pushed by the wind.
fn build_surface(
    mut commands: Commands,
    added: Query<(), Added<PMat<Vec3>>>,
    names: Query<(Entity, &Name), With<PMat<Vec3>>>,
    old: Query<Entity, With<Cloth>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    if added.is_empty() {
        return;
    }
    let mut grid = vec![None; COLUMNS * ROWS];
    for (entity, name) in &names {
        let Some((i, j)) = name
            .as_str()
            .strip_prefix("flag/")
            .and_then(|ij| ij.split_once('_'))
            .and_then(|(i, j)| Some((i.parse::<usize>().ok()?, j.parse::<usize>().ok()?)))
        else {
            continue;
        };
        if i < COLUMNS && j < ROWS {
            grid[j * COLUMNS + i] = Some(entity);
        }
    }
    // The cloth's triangles over the names the scene's `Cloth` builder gives (`flag/i_j`).
    let triangles = grid_triangles(COLUMNS, ROWS, |i, j| grid[j * COLUMNS + i]);
    if triangles.is_empty() {
        return;
    }
    for e in &old {
        commands.entity(e).despawn();
    }
    commands.spawn((
        Cloth,
        MassSpringSurface::<Vec3>::new(triangles.clone()),
        WindSurface { triangles },
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::srgb(0.75, 0.12, 0.12),
            perceptual_roughness: 0.8,
            double_sided: true,
            cull_mode: None,
            ..default()
        })),
    ));
}

fn keys(
    input: Res<ButtonInput<KeyCode>>,
    mut commands: Commands,
    wind: Option<Res<Wind<Vec3>>>,
    mut style: ResMut<MassSpringStyle>,
) {
    if input.just_pressed(KeyCode::KeyW) {
        if wind.is_some() {
            commands.remove_resource::<Wind<Vec3>>();
        } else {
            commands.insert_resource(breeze());
        }
    }
    if input.just_pressed(KeyCode::KeyM) {
        style.show_masses = !style.show_masses;
        style.show_links = style.show_masses;
    }
}
