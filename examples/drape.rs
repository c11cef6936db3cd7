//! Drape: a cloth (`assets/scenes/drape.ron`, 32 × 32 masses with a radius) dropped over three
//! obstacles — a sphere, a turned box and a capsule, `Obstacle` components the scene spawns and
//! the renderer draws — onto the floor, where it folds onto itself without passing through
//! (`Contacts` that skip the pairs within two links).
//!
//! Keys: `Space` pause, `S` step, `R` reset (drops the cloth again), `M` show the masses and
//! links over the cloth, and the viewer's keys (HUD); drag the cloth with the mouse, or push the
//! sphere with the arrow keys (the cloth feels its velocity).
//!
//! `cargo run --example drape [-- --screenshot drape.png --frames 300]`

use bevy::prelude::*;
use bevy_mass_spring::prelude::*;
use bevy_mass_spring::render::grid_triangles;

const SCENE: &str = "scenes/drape.ron";
const SIDE: usize = 32;

fn main() -> AppExit {
    App::new()
        .add_plugins((
            DefaultPlugins.set(WindowPlugin {
                primary_window: Some(Window {
                    title: "bevy_mass_spring — drape".into(),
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
            ..default()
        })
        .insert_resource(HudExtra(
            "drape: 32 x 32 cloth from assets/scenes/drape.ron over a sphere, a box and a capsule  |  arrows move the sphere  M masses/links".into(),
        ))
        .add_systems(Startup, setup)
        .add_systems(Update, (build_surface, keys))
        .run()
}

fn setup(
    mut commands: Commands,
    assets: Res<AssetServer>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    commands.spawn((
        Camera3d::default(),
        Transform::from_xyz(1.7, 1.2, 2.1).looking_at(Vec3::new(0.0, 0.25, 0.0), Vec3::Y),
    ));
    commands.spawn((
        DirectionalLight {
            illuminance: 9000.0,
            shadow_maps_enabled: true,
            ..default()
        },
        Transform::from_xyz(2.0, 4.0, 1.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    // The floor the scene's `ground` is: an ordinary Bevy mesh.
    commands.spawn((
        Mesh3d(meshes.add(Plane3d::default().mesh().size(6.0, 6.0))),
        MeshMaterial3d(materials.add(Color::srgb(0.28, 0.3, 0.33))),
    ));
    commands.spawn(MassSpringScene(assets.load(SCENE)));
}

#[derive(Component)]
struct Cloth;

/// Once the scene's PMats are spawned (and after every reload), a surface over them.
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
    let mut grid = vec![None; SIDE * SIDE];
    for (entity, name) in &names {
        let Some((i, j)) = name
            .as_str()
            .strip_prefix("cloth/")
            .and_then(|ij| ij.split_once('_'))
            .and_then(|(i, j)| Some((i.parse::<usize>().ok()?, j.parse::<usize>().ok()?)))
        else {
            continue;
        };
        if i < SIDE && j < SIDE {
            grid[j * SIDE + i] = Some(entity);
        }
    }
    let triangles = grid_triangles(SIDE, SIDE, |i, j| grid[j * SIDE + i]);
    if triangles.is_empty() {
        return;
    }
    for e in &old {
        commands.entity(e).despawn();
    }
    commands.spawn((
        Cloth,
        MassSpringSurface::<Vec3>::new(triangles),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::srgb(0.15, 0.38, 0.72),
            perceptual_roughness: 0.85,
            double_sided: true,
            cull_mode: None,
            ..default()
        })),
    ));
}

/// `M` toggles the masses and links; the arrow keys move the sphere (1 m/s).
fn keys(
    input: Res<ButtonInput<KeyCode>>,
    time: Res<Time>,
    mut style: ResMut<MassSpringStyle>,
    mut obstacles: Query<(&Name, &mut Transform), With<Obstacle>>,
) {
    if input.just_pressed(KeyCode::KeyM) {
        style.show_masses = !style.show_masses;
        style.show_links = style.show_masses;
    }
    let mut push = Vec3::ZERO;
    for (key, dir) in [
        (KeyCode::ArrowLeft, Vec3::NEG_X),
        (KeyCode::ArrowRight, Vec3::X),
        (KeyCode::ArrowUp, Vec3::NEG_Z),
        (KeyCode::ArrowDown, Vec3::Z),
    ] {
        if input.pressed(key) {
            push += dir;
        }
    }
    if push != Vec3::ZERO {
        for (name, mut t) in &mut obstacles {
            if name.as_str() == "sphere" {
                t.translation += push * time.delta_secs();
            }
        }
    }
}
