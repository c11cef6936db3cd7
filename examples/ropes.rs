//! Fifty ropes of which one moves should not cost fifty: twelve ropes hang settled from a bar
//! and one swings beside them. With `SleepSettings` the settled ropes fall asleep half a second
//! after they are calm (drawn in the style's `sleeping_color`) and leave the solver's tables;
//! the HUD counts what is awake and what sleeps, and what a step costs. Kick a rope (`P`, or drag
//! it with the mouse) and it wakes, swings, and falls asleep again once air drag has calmed it.
//!
//! Keys: `P` kick the next rope, `Z` sleeping on/off (off: every rope computed every step), and
//! the viewer's keys (shown in the HUD); drag a mass with the mouse.
//!
//! `cargo run --example ropes [-- --screenshot ropes.png --frames 120]`

use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

/// Settled ropes on the bar.
const ROPES: usize = 12;
/// Masses a rope.
const MASSES: usize = 24;
/// kg a mass.
const M: f32 = 0.01;
/// Stiffness of a rope's links, N/m.
const K: f32 = 400.0;
/// Rest length of a link, m.
const L0: f32 = 0.02;
const G: f32 = 9.81;
/// The bar's height, m.
const BAR: f32 = 0.55;

fn main() -> AppExit {
    App::new()
        .add_plugins((
            DefaultPlugins.set(WindowPlugin {
                primary_window: Some(Window {
                    title: "bevy_mass_spring — ropes (sleeping)".into(),
                    resolution: (960, 540).into(),
                    ..default()
                }),
                ..default()
            }),
            MassSpringPlugin2d::default().sample_rate(1000.0),
            MassSpringViewerPlugin::<Vec2>::default(),
        ))
        .insert_resource(MassSpringStyle {
            mass_radius: 0.008,
            ..default()
        })
        .insert_resource(HudExtra(format!(
            "ropes: {ROPES} settled + 1 swinging, {MASSES} masses each; sleeping after 0.5 s below \
             1 cm/s  |  P kick a rope  Z sleeping on/off"
        )))
        .insert_resource(Gravity::new(Vec2::new(0.0, -G)))
        // Air drag calms a kicked rope (a rope's own damping does not damp its swing).
        .insert_resource(Drag::new(0.003))
        .insert_resource(SleepSettings::default())
        .init_resource::<NextKick>()
        .add_systems(Startup, setup)
        .add_systems(Update, keys)
        .run()
}

/// The rope `P` kicks next.
#[derive(Resource, Default)]
struct NextKick(usize);

/// The lowest mass of rope `.0`.
#[derive(Component)]
struct RopeEnd(usize);

fn setup(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<ColorMaterial>>,
) {
    commands.spawn((
        Camera2d,
        Projection::Orthographic(OrthographicProjection {
            scaling_mode: bevy::camera::ScalingMode::FixedVertical {
                viewport_height: 1.25,
            },
            ..OrthographicProjection::default_2d()
        }),
        // The HUD covers the top third.
        Transform::from_xyz(-0.3, 0.39, 0.0),
    ));
    // The bar, drawn as an ordinary mesh (the hooks are fixed PMats).
    commands.spawn((
        Mesh2d(meshes.add(Rectangle::new(1.3, 0.012))),
        MeshMaterial2d(materials.add(Color::srgb(0.45, 0.45, 0.5))),
        Transform::from_xyz(0.2, BAR + 0.006, -1.0),
    ));
    for r in 0..ROPES {
        rope(
            &mut commands,
            Vec2::new(-0.35 + 0.1 * r as f32, BAR),
            None,
            r,
        );
    }
    // Out at 60° from the vertical, released from rest.
    let out = Vec2::new(60f32.to_radians().sin(), -60f32.to_radians().cos());
    rope(&mut commands, Vec2::new(-1.0, BAR), Some(out), ROPES);
}

/// A rope hung from a hook: hanging at rest where it would settle (each link stretched by the
/// weight below it) unless `out` is given, straight out along it at rest length.
fn rope(commands: &mut Commands, hook: Vec2, out: Option<Vec2>, index: usize) {
    let mut above = commands.spawn(PMat::fixed(hook)).id();
    let mut p = hook;
    for i in 0..MASSES {
        let (along, stretch) = match out {
            Some(out) => (out, 0.0),
            None => (Vec2::NEG_Y, (MASSES - i) as f32 * M * G / K),
        };
        p += along * (L0 + stretch);
        let mut mass = commands.spawn(PMat::particle(M, p));
        if i + 1 == MASSES {
            mass.insert(RopeEnd(index));
        }
        let mass = mass.id();
        commands.spawn(
            Link::spring_damper(above, mass)
                .stiffness(K)
                .damping(0.05)
                .rest_length(L0),
        );
        above = mass;
    }
}

fn keys(
    input: Res<ButtonInput<KeyCode>>,
    mut commands: Commands,
    settings: Option<Res<SleepSettings>>,
    mut next: ResMut<NextKick>,
    mut ends: Query<(&RopeEnd, &mut PMat<Vec2>)>,
) {
    if input.just_pressed(KeyCode::KeyP) {
        // Editing a sleeping rope's PMat wakes it at the next step.
        for (end, mut p) in &mut ends {
            if end.0 == next.0 {
                p.velocity += Vec2::new(1.5, 0.0);
            }
        }
        next.0 = (next.0 + 1) % ROPES;
    }
    if input.just_pressed(KeyCode::KeyZ) {
        if settings.is_some() {
            commands.remove_resource::<SleepSettings>();
        } else {
            commands.insert_resource(SleepSettings::default());
        }
    }
}
