//! A 2D particle system: 2000 grains poured from a spout into a box, where they splash, pile up
//! and settle. No `Link` entity at all: every pair of grains closer than the sum of their radii
//! interacts through a spring-damper (the `Contacts` macro-link, the course notes' fully connected
//! conditional links, found in O(n) by a cell-sorted grid), and the box is a `Ground` of three
//! planes. Grains are coloured by speed.
//!
//! Keys: `Space` pause, `S` step, `R` reset (pour again), `I` integrator, `F`/`Shift+F` `Fe`;
//! drag a grain with the mouse. The HUD shows the cost of a step.
//!
//! `cargo run --example particles [-- --screenshot particles.png --frames 256]`

use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

/// Grains poured in all.
const GRAINS: usize = 2000;
/// Grains side by side across the spout.
const SPOUT_WIDTH: usize = 6;
const RADIUS: f32 = 0.015;
const MASS: f32 = 0.01;
/// Half the box width, m.
const HALF_WIDTH: f32 = 0.9;

fn main() -> AppExit {
    App::new()
        .add_plugins((
            DefaultPlugins.set(WindowPlugin {
                primary_window: Some(Window {
                    title: "bevy_mass_spring — particles".into(),
                    resolution: (960, 540).into(),
                    ..default()
                }),
                ..default()
            }),
            MassSpringPlugin2d::default().sample_rate(1000.0),
            MassSpringViewerPlugin::<Vec2>::default(),
        ))
        .insert_resource(MassSpringStyle {
            mass_coloring: MassColoring::Speed { max_speed: 3.0 },
            particle_color: Color::srgb(0.25, 0.55, 0.95),
            fast_color: Color::srgb(0.95, 0.95, 1.0),
            ..default()
        })
        .insert_resource(HudExtra(format!(
            "particles: {GRAINS} grains, contacts k = 1000 N/m, z = 0.3 N s/m (no Link entities), box of 3 planes"
        )))
        // Macro-links: singleton resources.
        .insert_resource(Gravity::new(Vec2::new(0.0, -9.81)))
        .insert_resource(Contacts::new(1000.0, 0.3))
        .insert_resource(
            Ground::floor(0.0, 2000.0, 0.5)
                .with_plane(Vec2::X, -HALF_WIDTH)
                .with_plane(Vec2::NEG_X, -HALF_WIDTH),
        )
        .init_resource::<Pour>()
        .add_systems(Startup, setup)
        .add_systems(Update, (restart, pour).chain())
        .run()
}

/// Grains poured so far, and the simulated time of the next row.
#[derive(Resource, Default)]
struct Pour {
    poured: usize,
    next: f64,
}

#[derive(Component)]
struct Grain;

fn setup(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<ColorMaterial>>,
) {
    commands.spawn((
        Camera2d,
        Projection::Orthographic(OrthographicProjection {
            scaling_mode: bevy::camera::ScalingMode::FixedVertical {
                viewport_height: 1.75,
            },
            ..OrthographicProjection::default_2d()
        }),
        Transform::from_xyz(0.0, 0.72, 0.0),
    ));
    // The box, drawn as ordinary sprites-like meshes (the physics is the Ground resource).
    let wall = materials.add(Color::srgb(0.45, 0.45, 0.5));
    for (size, at) in [
        (
            Vec2::new(2.0 * HALF_WIDTH + 0.04, 0.02),
            Vec2::new(0.0, -0.01),
        ),
        (Vec2::new(0.02, 0.9), Vec2::new(-HALF_WIDTH - 0.01, 0.45)),
        (Vec2::new(0.02, 0.9), Vec2::new(HALF_WIDTH + 0.01, 0.45)),
    ] {
        commands.spawn((
            Mesh2d(meshes.add(Rectangle::from_size(size))),
            MeshMaterial2d(wall.clone()),
            Transform::from_translation(at.extend(0.0)),
        ));
    }
}

/// Pours a row of grains every 20 ms of simulated time, from a spout above the left half.
fn pour(mut commands: Commands, clock: Res<MassSpringClock>, mut pour: ResMut<Pour>) {
    let t = clock.simulated_seconds();
    while pour.poured < GRAINS && t >= pour.next {
        for k in 0..SPOUT_WIDTH.min(GRAINS - pour.poured) {
            let x = -0.5 + 2.3 * RADIUS * k as f32;
            commands.spawn((
                Grain,
                PMat::particle(MASS, Vec2::new(x, 1.05))
                    .with_velocity(Vec2::new(1.2, -1.5))
                    .with_radius(RADIUS),
            ));
            pour.poured += 1;
        }
        pour.next += 0.02;
    }
}

/// `R`: despawn the grains and pour again.
fn restart(
    mut commands: Commands,
    mut resets: MessageReader<ResetSimulation>,
    mut pour: ResMut<Pour>,
    clock: Res<MassSpringClock>,
    grains: Query<Entity, With<Grain>>,
) {
    if resets.read().count() == 0 {
        return;
    }
    for grain in &grains {
        commands.entity(grain).despawn();
    }
    *pour = Pour {
        poured: 0,
        next: clock.simulated_seconds(),
    };
}
