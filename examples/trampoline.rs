//! Trampoline: rigid avian balls dropped on a mass-spring cloth pinned at its edges
//! (`--features avian`). The balls are avian rigid bodies with sphere colliders: the cloth's
//! masses collide with them as obstacles, and what the masses put on a ball goes back to it as a
//! force — the balls bounce on the cloth, the cloth sags under them, and momentum passes both
//! ways (`bevy_mass_spring_avian`).
//!
//! Keys: `B` drops another ball, and the viewer's keys (HUD): `Space` pause, `S` step, `R` reset
//! the cloth; drag the cloth with the mouse.
//!
//! `cargo run --example trampoline --features avian [-- --screenshot trampoline.png --frames 200]`

use bevy::prelude::*;
use bevy_mass_spring::avian::avian3d::prelude::*;
use bevy_mass_spring::avian::{ColliderContact, MassSpringAvianPlugin};
use bevy_mass_spring::prelude::*;
use bevy_mass_spring::render::grid_triangles;

/// Masses along each side of the cloth.
const SIDE: usize = 25;
const SPACING: f32 = 0.05;

fn main() -> AppExit {
    App::new()
        .add_plugins((
            DefaultPlugins.set(WindowPlugin {
                primary_window: Some(Window {
                    title: "bevy_mass_spring — trampoline".into(),
                    resolution: (960, 540).into(),
                    ..default()
                }),
                ..default()
            }),
            PhysicsPlugins::default(),
            MassSpringPlugin3d::default(),
            // Softer than the default contact: a ball on the cloth rings at ω ≈ 60 rad/s, well
            // inside the coupling's limit 2 / Δt = 128 rad/s at avian's 64 Hz.
            MassSpringAvianPlugin {
                contact: ColliderContact {
                    stiffness: Param::Algorithmic(0.03),
                    damping: Param::Algorithmic(0.02),
                    friction: 0.4,
                },
            },
            MassSpringViewerPlugin::<Vec3>::default(),
        ))
        .insert_resource(MassSpringStyle {
            show_masses: false,
            show_links: false,
            ..default()
        })
        .insert_resource(HudExtra(
            "trampoline: avian rigid balls on a 25 x 25 pinned cloth, coupled both ways  |  B drop a ball".into(),
        ))
        .insert_resource(bevy_mass_spring::Gravity::new(Vec3::NEG_Y * 9.81))
        .insert_resource(bevy_mass_spring::avian::avian3d::prelude::Gravity(Vec3::NEG_Y * 9.81))
        .insert_resource(Drag::new(0.002))
        .add_systems(Startup, setup)
        .add_systems(Update, drop_ball)
        .run()
}

#[derive(Resource)]
struct BallLook(Handle<Mesh>, Handle<StandardMaterial>, u32);

fn setup(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    commands.spawn((
        Camera3d::default(),
        Transform::from_xyz(1.1, 0.35, 1.2).looking_at(Vec3::new(0.0, -0.08, 0.0), Vec3::Y),
    ));
    commands.spawn((
        DirectionalLight {
            illuminance: 9000.0,
            shadow_maps_enabled: true,
            ..default()
        },
        Transform::from_xyz(1.0, 3.0, 2.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    commands.spawn((
        Mesh3d(meshes.add(Plane3d::default().mesh().size(6.0, 6.0))),
        MeshMaterial3d(materials.add(Color::srgb(0.28, 0.3, 0.33))),
        Transform::from_xyz(0.0, -0.6, 0.0),
    ));
    // The cloth: a square of masses with a radius, its edge fixed, structural and shear links.
    let half = 0.5 * SPACING * (SIDE - 1) as f32;
    let mut grid = Vec::with_capacity(SIDE * SIDE);
    for j in 0..SIDE {
        for i in 0..SIDE {
            let p = Vec3::new(i as f32 * SPACING - half, 0.0, j as f32 * SPACING - half);
            let edge = i == 0 || j == 0 || i == SIDE - 1 || j == SIDE - 1;
            let mut pmat = if edge {
                PMat::fixed(p)
            } else {
                PMat::particle(0.01, p)
            };
            pmat.radius = 0.5 * SPACING;
            grid.push(commands.spawn(pmat).id());
        }
    }
    let at = |i: usize, j: usize| grid[j * SIDE + i];
    for j in 0..SIDE {
        for i in 0..SIDE {
            if i + 1 < SIDE {
                commands.spawn(
                    Link::spring_damper(at(i, j), at(i + 1, j))
                        .ka(0.08)
                        .za(0.004),
                );
            }
            if j + 1 < SIDE {
                commands.spawn(
                    Link::spring_damper(at(i, j), at(i, j + 1))
                        .ka(0.08)
                        .za(0.004),
                );
            }
            if i + 1 < SIDE && j + 1 < SIDE {
                commands.spawn(Link::spring_damper(at(i, j), at(i + 1, j + 1)).ka(0.002));
                commands.spawn(Link::spring_damper(at(i + 1, j), at(i, j + 1)).ka(0.002));
            }
        }
    }
    let triangles = grid_triangles(SIDE, SIDE, |i, j| Some(at(i, j)));
    commands.spawn((
        MassSpringSurface::<Vec3>::new(triangles),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::srgb(0.12, 0.55, 0.35),
            perceptual_roughness: 0.8,
            double_sided: true,
            cull_mode: None,
            ..default()
        })),
    ));
    let look = BallLook(
        meshes.add(Sphere::new(0.08).mesh().uv(32, 16)),
        materials.add(Color::srgb(0.85, 0.35, 0.15)),
        0,
    );
    for (k, x) in [-0.2_f32, 0.15].into_iter().enumerate() {
        spawn_ball(
            &mut commands,
            &look,
            Vec3::new(x, 0.5 + 0.3 * k as f32, 0.1 * x),
        );
    }
    commands.insert_resource(look);
}

fn spawn_ball(commands: &mut Commands, look: &BallLook, at: Vec3) {
    commands.spawn((
        RigidBody::Dynamic,
        Collider::sphere(0.08),
        Mass(0.5),
        Mesh3d(look.0.clone()),
        MeshMaterial3d(look.1.clone()),
        Transform::from_translation(at),
    ));
}

fn drop_ball(input: Res<ButtonInput<KeyCode>>, mut commands: Commands, mut look: ResMut<BallLook>) {
    if input.just_pressed(KeyCode::KeyB) {
        look.2 += 1;
        let k = look.2 as f32;
        let at = Vec3::new(0.25 * (1.7 * k).sin(), 0.6, 0.25 * (2.3 * k).cos());
        spawn_ball(&mut commands, &look, at);
    }
}
