//! The course notes' rope ("corde"): two fixed points, seven particles and eight spring-dampers, loaded
//! from `assets/scenes/rope.ron` (2D, under gravity), `rope_1d.ron` (on a line: longitudinal
//! waves) or `rope_3d.ron`. Edit the file while the example runs: the rope is rebuilt from it.
//! The rope is plucked at the start and swings until damping settles it; links are coloured by
//! strain (red stretched, blue compressed).
//!
//! Keys: `P` pluck, `G` gravity on/off, `L` reload the scene file, and the viewer's keys (shown
//! in the HUD): `Space` pause, `S` step, `R` reset, `K`/`D`/`F` (+`Shift`) stiffness, damping
//! and `Fe` up (down), `I` integrator, `H` hide the HUD; drag a mass with the mouse.
//!
//! `cargo run --example rope [-- --dim 1|2|3] [--screenshot rope.png --frames 120]`

use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

fn main() -> AppExit {
    let dim = match parse_dim(std::env::args().skip(1)) {
        Ok(dim) => dim,
        Err(message) => {
            eprintln!("rope: {message}");
            return AppExit::from_code(2);
        }
    };
    match dim {
        1 => run::<f32>(),
        2 => run::<Vec2>(),
        _ => run::<Vec3>(),
    }
}

/// `--dim N`, 2 by default.
fn parse_dim(args: impl Iterator<Item = String>) -> Result<u32, String> {
    let mut args = args.peekable();
    while let Some(arg) = args.next() {
        if arg == "--dim" {
            let n = args.next().ok_or("--dim needs 1, 2 or 3")?;
            return match n.as_str() {
                "1" => Ok(1),
                "2" => Ok(2),
                "3" => Ok(3),
                _ => Err(format!("--dim: '{n}' is not 1, 2 or 3")),
            };
        }
    }
    Ok(2)
}

/// What differs between the three ropes.
trait RopeWorld: PhysicsVector {
    const SCENE: &'static str;
    /// The pluck: a velocity kick.
    const KICK: Self;
    /// Gravity, if the dimension has an up.
    const GRAVITY: Option<Self>;
    fn camera(commands: &mut Commands);
}

impl RopeWorld for f32 {
    const SCENE: &'static str = "scenes/rope_1d.ron";
    const KICK: f32 = 1.5;
    const GRAVITY: Option<f32> = None;
    fn camera(commands: &mut Commands) {
        commands.spawn((Camera2d, ortho(1.4), Transform::from_xyz(0.0, 0.2, 0.0)));
    }
}

impl RopeWorld for Vec2 {
    const SCENE: &'static str = "scenes/rope.ron";
    const KICK: Vec2 = Vec2::new(0.0, 3.0);
    const GRAVITY: Option<Vec2> = Some(Vec2::new(0.0, -9.81));
    fn camera(commands: &mut Commands) {
        commands.spawn((Camera2d, ortho(1.8), Transform::from_xyz(0.0, 0.05, 0.0)));
    }
}

impl RopeWorld for Vec3 {
    const SCENE: &'static str = "scenes/rope_3d.ron";
    const KICK: Vec3 = Vec3::new(0.0, 2.0, 2.5);
    const GRAVITY: Option<Vec3> = Some(Vec3::new(0.0, -9.81, 0.0));
    fn camera(commands: &mut Commands) {
        commands.spawn((
            Camera3d::default(),
            Transform::from_xyz(0.9, 0.35, 2.0).looking_at(Vec3::new(0.0, -0.05, 0.0), Vec3::Y),
        ));
        commands.spawn((
            DirectionalLight {
                illuminance: 8000.0,
                ..default()
            },
            Transform::from_xyz(2.0, 4.0, 3.0).looking_at(Vec3::ZERO, Vec3::Y),
        ));
    }
}

fn ortho(height: f32) -> Projection {
    Projection::Orthographic(OrthographicProjection {
        scaling_mode: bevy::camera::ScalingMode::FixedVertical {
            viewport_height: height,
        },
        ..OrthographicProjection::default_2d()
    })
}

fn run<V: RopeWorld>() -> AppExit {
    App::new()
        .add_plugins((
            DefaultPlugins.set(WindowPlugin {
                primary_window: Some(Window {
                    title: format!("bevy_mass_spring — rope ({}D)", V::DIM),
                    resolution: (960, 540).into(),
                    ..default()
                }),
                ..default()
            }),
            MassSpringPlugin::<V>::default(),
            MassSpringScenePlugin::<V>::default(),
            MassSpringViewerPlugin::<V>::default(),
        ))
        .insert_resource(MassSpringStyle {
            mass_radius: 0.035,
            strain_scale: 0.02,
            ..default()
        })
        .insert_resource(HudExtra(format!(
            "rope ({}D) from assets/{} (edit it while this runs)  |  P pluck  G gravity  L reload",
            V::DIM,
            V::SCENE
        )))
        .add_systems(Startup, setup::<V>)
        .add_systems(Update, (pluck_when_loaded::<V>, keys::<V>))
        .run()
}

/// Plucks the rope once after each (re)load.
#[derive(Resource, Default)]
struct Plucked(bool);

fn setup<V: RopeWorld>(mut commands: Commands, assets: Res<AssetServer>) {
    V::camera(&mut commands);
    commands.spawn(MassSpringScene(assets.load(V::SCENE)));
    commands.init_resource::<Plucked>();
}

/// Kicks the third particle.
fn pluck<V: RopeWorld>(pmats: &mut Query<(&Name, &mut PMat<V>)>) {
    for (name, mut p) in pmats.iter_mut() {
        if name.as_str() == "p3" {
            p.velocity += V::KICK;
        }
    }
}

fn pluck_when_loaded<V: RopeWorld>(
    mut plucked: ResMut<Plucked>,
    mut pmats: Query<(&Name, &mut PMat<V>)>,
) {
    // Reading `is_added` through `Mut` does not mark the component changed.
    if pmats.iter_mut().any(|(_, p)| p.is_added()) {
        plucked.0 = false;
    } else if !plucked.0 && !pmats.is_empty() {
        pluck(&mut pmats);
        plucked.0 = true;
    }
}

fn keys<V: RopeWorld>(
    input: Res<ButtonInput<KeyCode>>,
    mut commands: Commands,
    gravity: Option<Res<Gravity<V>>>,
    assets: Res<AssetServer>,
    mut pmats: Query<(&Name, &mut PMat<V>)>,
) {
    if input.just_pressed(KeyCode::KeyP) {
        pluck(&mut pmats);
    }
    if input.just_pressed(KeyCode::KeyG)
        && let Some(g) = V::GRAVITY
    {
        if gravity.is_some() {
            commands.remove_resource::<Gravity<V>>();
        } else {
            commands.insert_resource(Gravity::new(g));
        }
    }
    if input.just_pressed(KeyCode::KeyL) {
        assets.reload(V::SCENE);
    }
}
