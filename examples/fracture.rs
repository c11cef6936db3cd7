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
use bevy_mass_spring::scene::{Builder, Coords, LawEntry, Pin};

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
            exclude_within_links: 1,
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
    // The plate: a cloth builder (structural and shear links, the end columns clamped), every
    // link breaking past BREAKING_STRAIN of its own length.
    let width = (COLUMNS - 1) as f32 * SPACING;
    let law = LawEntry {
        ka: Some(0.1),
        za: Some(0.01),
        break_stretch: Some(BREAKING_STRAIN),
        ..default()
    };
    let plate = Builder::Cloth {
        name: "plate".into(),
        origin: Coords(vec![-width / 2.0, 0.0]),
        across: Coords(vec![SPACING, 0.0]),
        down: Coords(vec![0.0, -SPACING]),
        columns: COLUMNS as u32,
        rows: ROWS as u32,
        mass: Some(0.01),
        radius: Some(SPACING / 2.0),
        pin: Pin::Sides,
        law,
        shear: Some(law),
        bend: None,
    };
    plate
        .spawn::<Vec2>(&mut commands, ())
        .expect("the plate fits a 2D world");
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
