//! Tune a model live: a 2D net of 14 × 8 masses hanging from its two top corners, with two
//! link families (its edges, and stiffer diagonals), under gravity and air drag, above the
//! ground — and the inspector panel (feature `inspector`): sliders for `Fe`, the integrator,
//! the substeps, each family's `Ka` and `Za` and each macro-link, the predictor's verdict and
//! each slider's stable range as you move it, the energy over the last seconds, the spectrum
//! of the net's lower left corner (its x coordinate at every step) and the links' strains.
//!
//! Push `Ka` past the range the panel shows and watch the verdict turn, then the net diverge
//! and freeze (the divergence watch); `R` resets it. Keys: `F2` hides the panel, and the
//! viewer's keys (shown in the HUD); drag a mass with the mouse.
//!
//! `cargo run --example inspector --features inspector [-- --screenshot inspector.png --frames 200]`

use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

/// Masses across and down.
const COLUMNS: usize = 14;
const ROWS: usize = 8;
/// Spacing, m.
const SPACING: f32 = 0.08;
/// kg a mass.
const MASS: f32 = 0.02;

fn main() -> AppExit {
    App::new()
        .add_plugins((
            DefaultPlugins.set(WindowPlugin {
                primary_window: Some(Window {
                    title: "bevy_mass_spring — inspector (tune it live)".into(),
                    resolution: (1280, 720).into(),
                    ..default()
                }),
                ..default()
            }),
            MassSpringPlugin2d::default().sample_rate(1000.0),
            MassSpringViewerPlugin::<Vec2>::default(),
            MassSpringInspectorPlugin::<Vec2>::default(),
        ))
        .insert_resource(MassSpringStyle {
            mass_radius: 0.012,
            strain_scale: 0.03,
            ..default()
        })
        .insert_resource(HudExtra(
            "inspector: a net of two link families under gravity and drag  |  F2 panel".into(),
        ))
        .insert_resource(Gravity::new(Vec2::new(0.0, -9.81)))
        .insert_resource(Drag::new(0.01))
        .insert_resource(Ground::<Vec2>::floor(-0.75, 2000.0, 1.0))
        .add_systems(Startup, setup)
        .run()
}

fn setup(mut commands: Commands, mut listened: ResMut<ListenedMass<Vec2>>) {
    commands.spawn((
        Camera2d,
        Projection::Orthographic(OrthographicProjection {
            scaling_mode: bevy::camera::ScalingMode::FixedVertical {
                viewport_height: 1.9,
            },
            ..OrthographicProjection::default_2d()
        }),
        // The panel covers the right third.
        Transform::from_xyz(0.35, -0.25, 0.0),
    ));
    let left = -0.5 * SPACING * (COLUMNS - 1) as f32;
    let mut grid = Vec::with_capacity(COLUMNS * ROWS);
    for j in 0..ROWS {
        for i in 0..COLUMNS {
            let p = Vec2::new(left + SPACING * i as f32, -SPACING * j as f32);
            let pinned = j == 0 && (i == 0 || i == COLUMNS - 1);
            let pmat = if pinned {
                PMat::fixed(p)
            } else {
                PMat::particle(MASS, p)
            };
            grid.push(commands.spawn(pmat).id());
        }
    }
    let at = |i: usize, j: usize| grid[j * COLUMNS + i];
    // Edges: one family; diagonals, stiffer: the other.
    let edge = |a, b| {
        Link::spring_damper(a, b)
            .stiffness(60.0)
            .damping(0.01)
            .rest_length(SPACING)
    };
    let diagonal = |a, b| {
        Link::spring_damper(a, b)
            .stiffness(25.0)
            .damping(0.004)
            .rest_length(SPACING * std::f32::consts::SQRT_2)
    };
    for j in 0..ROWS {
        for i in 0..COLUMNS {
            if i + 1 < COLUMNS {
                commands.spawn(edge(at(i, j), at(i + 1, j)));
            }
            if j + 1 < ROWS {
                commands.spawn(edge(at(i, j), at(i, j + 1)));
            }
            if i + 1 < COLUMNS && j + 1 < ROWS {
                commands.spawn(diagonal(at(i, j), at(i + 1, j + 1)));
                commands.spawn(diagonal(at(i + 1, j), at(i, j + 1)));
            }
        }
    }
    listened.entity = Some(at(0, ROWS - 1));
}
