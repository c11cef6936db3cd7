//! Adding the plugin to a game: ordinary Bevy entities (a lantern mesh, a spinning crate, a
//! floor, a light) beside plugin entities (a short rope of PMats and Links). The lantern is both:
//! a `PMat` on your own entity with a `Transform` and a mesh — the physics writes its
//! `Transform`, so anything attached to it follows. A game system pushes it through an
//! `ExternalForce`, and the crate knows nothing of the physics at all.
//!
//! The whole integration is the three marked lines in `main` and `setup`.
//!
//! Keys: `←`/`→` push the lantern, and the viewer's keys (HUD); drag any mass with the mouse.
//!
//! `cargo run --example integration [-- --screenshot integration.png --frames 120]`

use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

fn main() -> AppExit {
    App::new()
        .add_plugins((
            DefaultPlugins.set(WindowPlugin {
                primary_window: Some(Window {
                    title: "bevy_mass_spring — integration".into(),
                    resolution: (960, 540).into(),
                    ..default()
                }),
                ..default()
            }),
            // (1) the physics, stepping at 1000 Hz in FixedUpdate;
            MassSpringPlugin3d::default(),
            // (2) drawing, mouse, keys and HUD (optional: the physics does not need it).
            MassSpringViewerPlugin::<Vec3>::default(),
        ))
        .insert_resource(Gravity::new(Vec3::NEG_Y * 9.81))
        .insert_resource(HudExtra(
            "integration: a lantern (your entity, with a PMat) on a 4-link rope, beside a crate the physics ignores  |  arrows push".into(),
        ))
        .add_systems(Startup, setup)
        .add_systems(Update, (push_lantern, spin_crate))
        .run()
}

#[derive(Component)]
struct Lantern;

#[derive(Component)]
struct Crate;

fn setup(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    commands.spawn((
        Camera3d::default(),
        Transform::from_xyz(0.0, 0.9, 3.8).looking_at(Vec3::new(0.0, 1.3, 0.0), Vec3::Y),
    ));
    commands.spawn((
        PointLight {
            intensity: 400_000.0,
            ..default()
        },
        Transform::from_xyz(1.5, 3.0, 2.0),
    ));
    commands.spawn((
        Mesh3d(meshes.add(Plane3d::default().mesh().size(5.0, 5.0))),
        MeshMaterial3d(materials.add(Color::srgb(0.3, 0.3, 0.33))),
    ));
    commands.spawn((
        Crate,
        Mesh3d(meshes.add(Cuboid::new(0.4, 0.4, 0.4))),
        MeshMaterial3d(materials.add(Color::srgb(0.7, 0.5, 0.3))),
        Transform::from_xyz(-1.1, 0.2, 0.0),
    ));

    // (3) plugin entities: a hook (fixed point), three rope masses, and the lantern at the end.
    let hook = commands.spawn(PMat::fixed(Vec3::new(0.0, 2.0, 0.0))).id();
    let mut previous = hook;
    for k in 1..=3 {
        let rope = commands
            .spawn(PMat::particle(
                0.05,
                Vec3::new(0.12 * k as f32, 2.0 - 0.2 * k as f32, 0.0),
            ))
            .id();
        commands.spawn(
            Link::spring_damper(previous, rope)
                .frequency(8.0)
                .damping_ratio(0.05),
        );
        previous = rope;
    }
    let lantern = commands
        .spawn((
            Lantern,
            // Your entity: a mesh and a Transform, plus a PMat the physics moves.
            PMat::particle(0.5, Vec3::new(0.5, 1.2, 0.0)),
            ExternalForce(Vec3::ZERO),
            Mesh3d(meshes.add(Sphere::new(0.08))),
            MeshMaterial3d(materials.add(StandardMaterial {
                base_color: Color::srgb(1.0, 0.85, 0.4),
                emissive: LinearRgba::rgb(2.0, 1.4, 0.4),
                ..default()
            })),
            Transform::from_xyz(0.5, 1.2, 0.0),
        ))
        .id();
    // The last link drives the heavy lantern: tuned by frequency, so it stays stable at any Fe.
    commands.spawn(
        Link::spring_damper(previous, lantern)
            .frequency(3.0)
            .damping_ratio(0.02),
    );
}

/// A game system: arrows push the lantern sideways with 3 N.
fn push_lantern(
    input: Res<ButtonInput<KeyCode>>,
    mut lantern: Query<&mut ExternalForce<Vec3>, With<Lantern>>,
) {
    let mut push = 0.0;
    if input.pressed(KeyCode::ArrowLeft) {
        push -= 3.0;
    }
    if input.pressed(KeyCode::ArrowRight) {
        push += 3.0;
    }
    for mut force in &mut lantern {
        force.set_if_neq(ExternalForce(Vec3::X * push));
    }
}

/// An ordinary entity, ignored by the physics.
fn spin_crate(time: Res<Time>, mut crates: Query<&mut Transform, With<Crate>>) {
    for mut t in &mut crates {
        t.rotate_y(0.8 * time.delta_secs());
    }
}
