//! A jelly: a 3D soft volume (`assets/scenes/jelly.ron`: a 6 × 6 × 6 lattice linking every
//! pair of masses within one cell) dropped on the ground (the `Ground` macro-link). It lands,
//! squashes, wobbles and settles. Its skin — the lattice's outer faces — is a lit mesh whose
//! normals follow the deformation (`MassSpringSurface`).
//!
//! Keys: `J` drop it again, `M` show the masses and links inside, and the viewer's keys (HUD):
//! `Space` pause, `S` step, `R` reset, `K`/`D`/`F` (+`Shift`) tuning, `I` integrator; drag the
//! jelly with the mouse.
//!
//! `cargo run --example jelly [-- --screenshot jelly.png --frames 28]`

use bevy::prelude::*;
use bevy_mass_spring::prelude::*;
use bevy_mass_spring::render::box_skin;

const SCENE: &str = "scenes/jelly.ron";
const N: usize = 6;

fn main() -> AppExit {
    App::new()
        .add_plugins((
            DefaultPlugins.set(WindowPlugin {
                primary_window: Some(Window {
                    title: "bevy_mass_spring — jelly".into(),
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
            mass_radius: 0.012,
            ..default()
        })
        .insert_resource(HudExtra(
            "jelly: 6 x 6 x 6 lattice from assets/scenes/jelly.ron on the ground  |  J drop again  M masses/links".into(),
        ))
        .add_systems(Startup, setup)
        .add_systems(Update, (build_skin, keys))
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
        Transform::from_xyz(1.3, 1.0, 2.1).looking_at(Vec3::new(0.0, 0.45, 0.0), Vec3::Y),
    ));
    commands.spawn((
        DirectionalLight {
            illuminance: 9000.0,
            ..default()
        },
        Transform::from_xyz(1.5, 4.0, 2.5).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    commands.spawn((
        Mesh3d(meshes.add(Plane3d::default().mesh().size(4.0, 4.0))),
        MeshMaterial3d(materials.add(Color::srgb(0.3, 0.3, 0.34))),
    ));
    commands.spawn(MassSpringScene(assets.load(SCENE)));
}

/// `(i, j, k)` from a `jelly/i_j_k` name.
fn lattice_index(name: &str) -> Option<[usize; 3]> {
    let mut parts = name.strip_prefix("jelly/")?.split('_');
    let mut next = || parts.next()?.parse::<usize>().ok();
    let ijk = [next()?, next()?, next()?];
    ijk.iter().all(|&c| c < N).then_some(ijk)
}

#[derive(Component)]
struct Skin;

/// After each (re)load of the scene, the skin over its masses.
fn build_skin(
    mut commands: Commands,
    added: Query<(), Added<PMat<Vec3>>>,
    names: Query<(Entity, &Name), With<PMat<Vec3>>>,
    old: Query<Entity, With<Skin>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    if added.is_empty() {
        return;
    }
    let mut grid = vec![None; N * N * N];
    for (entity, name) in &names {
        if let Some([i, j, k]) = lattice_index(name.as_str()) {
            grid[(i * N + j) * N + k] = Some(entity);
        }
    }
    let triangles = box_skin([N; 3], |[i, j, k]| grid[(i * N + j) * N + k]);
    if triangles.is_empty() {
        return;
    }
    for e in &old {
        commands.entity(e).despawn();
    }
    commands.spawn((
        Skin,
        MassSpringSurface::<Vec3>::new(triangles),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::srgb(0.2, 0.8, 0.35),
            perceptual_roughness: 0.25,
            reflectance: 0.6,
            ..default()
        })),
    ));
}

fn keys(
    input: Res<ButtonInput<KeyCode>>,
    mut style: ResMut<MassSpringStyle>,
    mut resets: MessageWriter<ResetSimulation>,
) {
    if input.just_pressed(KeyCode::KeyJ) {
        resets.write(ResetSimulation);
    }
    if input.just_pressed(KeyCode::KeyM) {
        style.show_masses = !style.show_masses;
        style.show_links = style.show_masses;
    }
}
