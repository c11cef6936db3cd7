//! The seed's rope ("corde"): two fixed points, seven particles and eight spring-dampers under
//! gravity, a macro-link. The rope is plucked at the start and swings until damping settles it.
//! Links are coloured by strain: red stretched, blue compressed.
//!
//! Keys: `Space` pause/resume, `S` single step (while paused), `P` pluck, `G` gravity on/off,
//! `R` reset.
//!
//! `cargo run --release --example rope [-- --screenshot rope.png --frames 120]`

use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

const FE: f32 = 1000.0;
const PARTICLES: usize = 7;
const SPAN: f32 = 2.0;

fn main() {
    App::new()
        .add_plugins((
            DefaultPlugins.set(WindowPlugin {
                primary_window: Some(Window {
                    title: "bevy_mass_spring — rope".into(),
                    resolution: (960, 540).into(),
                    ..default()
                }),
                ..default()
            }),
            MassSpringPlugin2d::default().sample_rate(FE),
            MassSpringGizmosPlugin::<Vec2>::default(),
            ScreenshotPlugin,
        ))
        .insert_resource(Gravity(Vec2::new(0.0, -9.81)))
        .insert_resource(MassSpringGizmos {
            mass_radius: 0.04,
            strain_scale: 0.02,
            ..default()
        })
        .add_systems(Startup, (setup_camera, spawn_rope))
        .add_systems(Update, (keys, hud))
        .run();
}

/// Marks every entity of the model, so that a reset can despawn them.
#[derive(Component)]
struct RopePart;

#[derive(Component)]
struct Hud;

fn setup_camera(mut commands: Commands) {
    commands.spawn((
        Camera2d,
        Projection::Orthographic(OrthographicProjection {
            scaling_mode: bevy::camera::ScalingMode::FixedVertical {
                viewport_height: 1.6,
            },
            ..OrthographicProjection::default_2d()
        }),
        Transform::from_xyz(0.0, -0.3, 0.0),
    ));
    commands.spawn((
        Hud,
        Text::new(""),
        TextFont {
            font_size: FontSize::Px(16.0),
            ..default()
        },
        Node {
            position_type: PositionType::Absolute,
            top: Val::Px(10.0),
            left: Val::Px(10.0),
            ..default()
        },
    ));
}

fn spawn_rope(mut commands: Commands) {
    let spacing = SPAN / (PARTICLES + 1) as f32;
    let x = |i: usize| -SPAN / 2.0 + i as f32 * spacing;
    let mut chain = vec![
        commands
            .spawn((RopePart, PMat::fixed(Vec2::new(x(0), 0.0))))
            .id(),
    ];
    for i in 1..=PARTICLES {
        chain.push(
            commands
                .spawn((RopePart, PMat::particle(1.0, Vec2::new(x(i), 0.0))))
                .id(),
        );
    }
    chain.push(
        commands
            .spawn((RopePart, PMat::fixed(Vec2::new(x(PARTICLES + 1), 0.0))))
            .id(),
    );
    for pair in chain.windows(2) {
        // Ka = 0.004 at 1 kHz (k = 4000 N/m for m = 1): soft enough to sag visibly.
        commands.spawn((
            RopePart,
            Link::spring_damper(pair[0], pair[1]).ka(0.004).za(0.0004),
        ));
    }
    commands.queue(pluck);
}

/// Gives the third particle an upward kick.
fn pluck(world: &mut World) {
    let mut query = world.query::<&mut PMat<Vec2>>();
    if let Some(mut p) = query.iter_mut(world).filter(|p| !p.is_fixed()).nth(2) {
        p.velocity.y += 3.0;
    }
}

fn keys(
    input: Res<ButtonInput<KeyCode>>,
    mut clock: ResMut<MassSpringClock>,
    mut commands: Commands,
    gravity: Option<Res<Gravity<Vec2>>>,
    parts: Query<Entity, With<RopePart>>,
) {
    if input.just_pressed(KeyCode::Space) {
        if clock.paused {
            clock.resume();
        } else {
            clock.pause();
        }
    }
    if input.just_pressed(KeyCode::KeyS) {
        clock.single_step();
    }
    if input.just_pressed(KeyCode::KeyP) {
        commands.queue(pluck);
    }
    if input.just_pressed(KeyCode::KeyG) {
        if gravity.is_some() {
            commands.remove_resource::<Gravity<Vec2>>();
        } else {
            commands.insert_resource(Gravity(Vec2::new(0.0, -9.81)));
        }
    }
    if input.just_pressed(KeyCode::KeyR) {
        for e in &parts {
            commands.entity(e).despawn();
        }
        commands.run_system_cached(spawn_rope);
    }
}

fn hud(
    clock: Res<MassSpringClock>,
    solver: Res<MassSpringSolver<Vec2>>,
    gravity: Option<Res<Gravity<Vec2>>>,
    mut text: Single<&mut Text, With<Hud>>,
) {
    let model = solver.model();
    text.0 = format!(
        "Fe {} Hz  |  LeapFrog  |  Ka 0.004  Za 0.0004  |  {} masses, {} links\n\
         step {}  ({} this frame){}{}\n\
         energy {:.3} J (kinetic + springs)\n\
         Space pause  S step  P pluck  G gravity  R reset",
        clock.sample_rate,
        model.masses.len(),
        model.links.len(),
        clock.steps(),
        clock.steps_this_frame(),
        if clock.paused { "  PAUSED" } else { "" },
        if gravity.is_some() {
            ""
        } else {
            "  (no gravity)"
        },
        solver.energy(),
    );
}
