//! The seed's rope ("corde"): two fixed points, seven particles and eight spring-dampers under
//! gravity, a macro-link — loaded from `assets/scenes/rope.ron`. Edit that file while the example
//! runs: the rope is rebuilt from it. The rope is plucked at the start and swings until damping
//! settles it. Links are coloured by strain: red stretched, blue compressed.
//!
//! Keys: `Space` pause/resume, `S` single step (while paused), `P` pluck, `G` gravity on/off,
//! `R` reload the scene file.
//!
//! `cargo run --example rope [-- --screenshot rope.png --frames 120]`

use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

const SCENE: &str = "scenes/rope.ron";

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
            MassSpringPlugin2d::default(),
            MassSpringScenePlugin::<Vec2>::default(),
            MassSpringGizmosPlugin::<Vec2>::default(),
            ScreenshotPlugin,
        ))
        .insert_resource(MassSpringGizmos {
            mass_radius: 0.04,
            strain_scale: 0.02,
            ..default()
        })
        .add_systems(Startup, setup)
        .add_systems(Update, (pluck_when_loaded, keys, hud))
        .run();
}

#[derive(Component)]
struct Hud;

/// Plucks the rope once after each (re)load.
#[derive(Resource, Default)]
struct Plucked(bool);

fn setup(mut commands: Commands, assets: Res<AssetServer>) {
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
    commands.spawn(MassSpringScene(assets.load(SCENE)));
    commands.init_resource::<Plucked>();
}

/// Gives the third particle an upward kick.
fn pluck(pmats: &mut Query<(&Name, &mut PMat<Vec2>)>) {
    for (name, mut p) in pmats.iter_mut() {
        if name.as_str() == "p3" {
            p.velocity.y += 3.0;
        }
    }
}

fn pluck_when_loaded(mut plucked: ResMut<Plucked>, mut pmats: Query<(&Name, &mut PMat<Vec2>)>) {
    // Reading `is_added` through `Mut` does not mark the component changed.
    if pmats.iter_mut().any(|(_, p)| p.is_added()) {
        plucked.0 = false;
    } else if !plucked.0 && !pmats.is_empty() {
        pluck(&mut pmats);
        plucked.0 = true;
    }
}

fn keys(
    input: Res<ButtonInput<KeyCode>>,
    mut clock: ResMut<MassSpringClock>,
    mut commands: Commands,
    gravity: Option<Res<Gravity<Vec2>>>,
    assets: Res<AssetServer>,
    mut pmats: Query<(&Name, &mut PMat<Vec2>)>,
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
        pluck(&mut pmats);
    }
    if input.just_pressed(KeyCode::KeyG) {
        if gravity.is_some() {
            commands.remove_resource::<Gravity<Vec2>>();
        } else {
            commands.insert_resource(Gravity(Vec2::new(0.0, -9.81)));
        }
    }
    if input.just_pressed(KeyCode::KeyR) {
        assets.reload(SCENE);
    }
}

fn hud(
    clock: Res<MassSpringClock>,
    solver: Res<MassSpringSolver<Vec2>>,
    gravity: Option<Res<Gravity<Vec2>>>,
    mut text: Single<&mut Text, With<Hud>>,
) {
    let model = solver.model();
    let verdict = solver.stability().map_or("…".to_string(), |r| {
        format!(
            "highest mode Ka {:.4} / limit {:.2}",
            r.highest_mode_ka, r.limit
        )
    });
    text.0 = format!(
        "{SCENE}  |  Fe {} Hz  |  {}  |  {} masses, {} links\n\
         {verdict}\n\
         step {}  ({} this frame){}{}\n\
         energy {:.3} J (kinetic + springs)\n\
         Space pause  S step  P pluck  G gravity  R reload (or edit the file)",
        clock.sample_rate,
        solver.integrator().name(),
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
