//! Crane: a mass-spring rope lifting an avian rigid crate (`--features avian`). The rope hangs
//! from a hook (a fixed PMat the crane moves) and its last mass is tied to the crate's top with
//! `AttachedToBody`: the crate's point drives the rope's end, the rope's tension goes back to the
//! crate. The crane lifts the crate off the floor as the example starts; the rope's masses have
//! a radius, so it also lies on the crate and the floor (avian colliders are obstacles).
//!
//! Keys: arrows move the hook (`Up`/`Down` lift and lower, `Left`/`Right` along x), drag the
//! rope with the mouse to swing the crate, and the viewer's keys (HUD).
//!
//! `cargo run --example crane --features avian [-- --screenshot crane.png --frames 200]`

use bevy::prelude::*;
use bevy_mass_spring::avian::avian3d::prelude::*;
use bevy_mass_spring::avian::{AttachedToBody, MassSpringAvianPlugin};
use bevy_mass_spring::prelude::*;

/// Rope masses (the hook and the tie aside) and their spacing.
const SEGMENTS: usize = 16;
const SPACING: f32 = 0.1;
/// The crate's half size.
const HALF: f32 = 0.2;

fn main() -> AppExit {
    App::new()
        .add_plugins((
            DefaultPlugins.set(WindowPlugin {
                primary_window: Some(Window {
                    title: "bevy_mass_spring — crane".into(),
                    resolution: (960, 540).into(),
                    ..default()
                }),
                ..default()
            }),
            PhysicsPlugins::default(),
            MassSpringPlugin3d::default(),
            MassSpringAvianPlugin::default(),
            MassSpringViewerPlugin::<Vec3>::default(),
        ))
        .insert_resource(MassSpringStyle {
            mass_radius: 0.02,
            ..default()
        })
        .insert_resource(HudExtra(
            "crane: a mass-spring rope lifting an avian crate  |  arrows move the hook, drag the rope to swing it".into(),
        ))
        .insert_resource(bevy_mass_spring::Gravity::new(Vec3::NEG_Y * 9.81))
        .insert_resource(bevy_mass_spring::avian::avian3d::prelude::Gravity(
            Vec3::NEG_Y * 9.81,
        ))
        .insert_resource(Drag::new(0.01))
        .add_systems(Startup, setup)
        .add_systems(Update, move_hook)
        .run()
}

#[derive(Component)]
struct Hook;

fn setup(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    commands.spawn((
        Camera3d::default(),
        Transform::from_xyz(2.6, 1.7, 3.8).looking_at(Vec3::new(0.0, 1.35, 0.0), Vec3::Y),
    ));
    commands.spawn((
        DirectionalLight {
            illuminance: 9000.0,
            shadow_maps_enabled: true,
            ..default()
        },
        Transform::from_xyz(2.0, 5.0, 2.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    // The floor and the crate: avian bodies with their own meshes.
    commands.spawn((
        RigidBody::Static,
        Collider::half_space(Vec3::Y),
        Mesh3d(meshes.add(Plane3d::default().mesh().size(8.0, 8.0))),
        MeshMaterial3d(materials.add(Color::srgb(0.28, 0.3, 0.33))),
    ));
    let crate_body = commands
        .spawn((
            RigidBody::Dynamic,
            Collider::cuboid(2.0 * HALF, 2.0 * HALF, 2.0 * HALF),
            Mass(5.0),
            AngularDamping(0.5),
            Mesh3d(meshes.add(Cuboid::from_size(Vec3::splat(2.0 * HALF)))),
            MeshMaterial3d(materials.add(Color::srgb(0.7, 0.5, 0.25))),
            Transform::from_xyz(0.0, HALF, 0.0),
        ))
        .id();
    // The rope: from the hook straight down to the crate's top, a little slack.
    let top = 2.0 * HALF + SPACING * (SEGMENTS + 1) as f32;
    let hook = commands
        .spawn((Hook, PMat::fixed(Vec3::new(0.0, top, 0.0))))
        .id();
    let mut ends = vec![hook];
    for k in 1..=SEGMENTS {
        let mut pmat = PMat::particle(0.02, Vec3::new(0.0, top - SPACING * k as f32, 0.0));
        pmat.radius = 0.02;
        ends.push(commands.spawn(pmat).id());
    }
    let tie = commands
        .spawn((
            PMat::fixed(Vec3::new(0.0, 2.0 * HALF, 0.0)),
            AttachedToBody::new(crate_body, Vec3::new(0.0, HALF, 0.0)),
        ))
        .id();
    ends.push(tie);
    for w in ends.windows(2) {
        commands.spawn(
            Link::spring_damper(w[0], w[1])
                .stiffness(5000.0)
                .damping(2.0)
                .rest_length(1.05 * SPACING),
        );
    }
}

/// The hook rises 0.8 m over the first 2.5 s (the crate leaves the floor), then follows the
/// arrow keys.
fn move_hook(
    input: Res<ButtonInput<KeyCode>>,
    time: Res<Time>,
    mut hooks: Query<&mut PMat<Vec3>, With<Hook>>,
) {
    let mut v = Vec3::ZERO;
    let t = time.elapsed_secs();
    if (0.5..2.5).contains(&t) {
        v.y += 0.4;
    }
    for (key, dir) in [
        (KeyCode::ArrowUp, Vec3::Y),
        (KeyCode::ArrowDown, Vec3::NEG_Y),
        (KeyCode::ArrowLeft, Vec3::NEG_X),
        (KeyCode::ArrowRight, Vec3::X),
    ] {
        if input.pressed(key) {
            v += dir * 0.5;
        }
    }
    if v != Vec3::ZERO {
        for mut hook in &mut hooks {
            hook.position += v * time.delta_secs();
        }
    }
}
