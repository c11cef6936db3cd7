//! Fracture: a 2D plate seen from above — a 40 × 10 lattice of rupture links (neighbours and
//! diagonals), clamped at both ends — struck by a heavy ball (no gravity: it lies on a table). Each link breaks for good past 3 % of stretch; the ball
//! meets the plate's masses through the `Contacts` macro-link (linked neighbours excluded).
//! Links are coloured by strain, saturating at the breaking strain; broken links are not drawn,
//! so cracks open as gaps. Every break is a `LinkBroken` message, counted in the HUD.
//!
//! Keys: `B` throw the ball again, `R` reset (links mended), and the viewer's keys (HUD); drag a
//! mass with the mouse to tear the plate by hand.
//!
//! `cargo run --example fracture [-- --screenshot fracture.png --frames 40]`

use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

const COLUMNS: usize = 40;
const ROWS: usize = 10;
const SPACING: f32 = 0.04;
/// Links break past this relative stretch.
const BREAKING_STRAIN: f32 = 0.03;
const BALL_START: Vec2 = Vec2::new(0.15, 0.9);
const BALL_VELOCITY: Vec2 = Vec2::new(0.0, -5.0);

fn main() -> AppExit {
    App::new()
        .add_plugins((
            DefaultPlugins.set(WindowPlugin {
                primary_window: Some(Window {
                    title: "bevy_mass_spring — fracture".into(),
                    resolution: (960, 540).into(),
                    ..default()
                }),
                ..default()
            }),
            MassSpringPlugin2d::default(),
            MassSpringViewerPlugin::<Vec2>::default(),
        ))
        .insert_resource(MassSpringStyle {
            strain_scale: BREAKING_STRAIN,
            radius_scale: 0.45,
            ..default()
        })
        .insert_resource(Contacts {
            exclude_linked: true,
            ..Contacts::new(5000.0, 1.0)
        })
        .insert_resource(Drag::new(0.003))
        .init_resource::<Breaks>()
        .add_systems(Startup, setup)
        .add_systems(Update, (count_breaks, throw))
        .run()
}

#[derive(Component)]
struct Ball;

/// Links broken since the start.
#[derive(Resource, Default)]
struct Breaks(usize);

fn setup(mut commands: Commands) {
    commands.spawn((
        Camera2d,
        Projection::Orthographic(OrthographicProjection {
            scaling_mode: bevy::camera::ScalingMode::FixedVertical {
                viewport_height: 1.6,
            },
            ..OrthographicProjection::default_2d()
        }),
        Transform::from_xyz(0.0, 0.25, 0.0),
    ));
    let width = (COLUMNS - 1) as f32 * SPACING;
    let mut grid = Vec::with_capacity(COLUMNS * ROWS);
    for j in 0..ROWS {
        for i in 0..COLUMNS {
            let at = Vec2::new(i as f32 * SPACING - width / 2.0, -(j as f32) * SPACING);
            // The two end columns are clamped.
            let pmat = if i == 0 || i == COLUMNS - 1 {
                PMat::fixed(at)
            } else {
                PMat::particle(0.01, at)
            };
            grid.push(commands.spawn(pmat.with_radius(SPACING / 2.0)).id());
        }
    }
    let at = |i: usize, j: usize| grid[j * COLUMNS + i];
    let mut link = |a: Entity, b: Entity, rest: f32| {
        commands.spawn(
            Link::spring_damper(a, b)
                .ka(0.1)
                .za(0.01)
                .break_distance(rest * (1.0 + BREAKING_STRAIN)),
        );
    };
    let diagonal = SPACING * core::f32::consts::SQRT_2;
    for j in 0..ROWS {
        for i in 0..COLUMNS {
            if i + 1 < COLUMNS {
                link(at(i, j), at(i + 1, j), SPACING);
            }
            if j + 1 < ROWS {
                link(at(i, j), at(i, j + 1), SPACING);
            }
            if i + 1 < COLUMNS && j + 1 < ROWS {
                link(at(i, j), at(i + 1, j + 1), diagonal);
                link(at(i + 1, j), at(i, j + 1), diagonal);
            }
        }
    }
    commands.spawn((
        Ball,
        PMat::particle(0.3, BALL_START)
            .with_velocity(BALL_VELOCITY)
            .with_radius(0.12),
    ));
}

fn count_breaks(
    mut broken: MessageReader<LinkBroken>,
    mut resets: MessageReader<ResetSimulation>,
    mut breaks: ResMut<Breaks>,
    mut hud: ResMut<HudExtra>,
) {
    if resets.read().count() > 0 {
        breaks.0 = 0;
    }
    breaks.0 += broken.read().count();
    hud.0 = format!(
        "fracture: {COLUMNS} x {ROWS} lattice, links break past {:.0} % stretch  |  {} links broken  |  B throw the ball",
        100.0 * BREAKING_STRAIN,
        breaks.0
    );
}

fn throw(input: Res<ButtonInput<KeyCode>>, mut ball: Query<&mut PMat<Vec2>, With<Ball>>) {
    if input.just_pressed(KeyCode::KeyB)
        && let Ok(mut ball) = ball.single_mut()
    {
        ball.position = BALL_START;
        ball.velocity = BALL_VELOCITY;
    }
}
