//! Where an integration method fails: the same model — a chain of 8 masses between two fixed
//! points, plucked in the middle, `k` chosen so that its highest mode has `Ka = h² λ ≈ 4.35` at
//! `Fe` = 60 Hz — side by side, as two worlds of one App (1D on top, 2D below), so that each has
//! its own integrator and sample rate:
//!
//! - by default, under LeapFrog (top, limit `Ka < 4`) and under RK4 (bottom, limit `Ka < 8`);
//! - with `--two-fe`, both under LeapFrog, the bottom one at twice the rate (2 substeps per step:
//!   `Ka` divided by 4).
//!
//! The stability predictor calls the top chain unstable before the first step and says what to
//! change; the run confirms it: the top chain diverges within a few steps, the divergence watch
//! names the cause (too stiff, not too viscous) and freezes that world only
//! (`DivergencePolicy::Freeze`), while the bottom one runs on.
//!
//! Keys: `I` / `U` next integrator (top / bottom), `F` / `Shift+F` raise / lower `Fe` (the
//! stiffness is physical, so `Ka` follows `1/Fe²`), `K` / `Shift+K` stiffness, `R` reset (thaws a
//! frozen chain), `Space` pause, `S` step.
//!
//! `cargo run --example stability [-- --two-fe] [--screenshot stability.png --frames 90]`

use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

const FE: f32 = 60.0;
const MASSES: usize = 8;
const SPACING: f32 = 0.2;
/// Ka of one link; the chain's highest mode is `Ka 4 sin²(8π/18) ≈ 3.88 Ka`.
const KA: f32 = 1.12;
/// The two chains' heights on screen (the 1D world lies on y = 0).
const BOTTOM_Y: f32 = -0.55;

fn main() -> AppExit {
    let two_fe = std::env::args().any(|a| a == "--two-fe");
    let (bottom, title) = if two_fe {
        (
            MassSpringPlugin2d::default().substeps(2),
            "stability: LeapFrog at 60 Hz (top) and 120 Hz (bottom)",
        )
    } else {
        (
            MassSpringPlugin2d::default().integrator(Integrator::Rk4),
            "stability: LeapFrog (top) and RK4 (bottom) at 60 Hz",
        )
    };
    App::new()
        .add_plugins((
            DefaultPlugins.set(WindowPlugin {
                primary_window: Some(Window {
                    title: "bevy_mass_spring — stability".into(),
                    resolution: (960, 540).into(),
                    ..default()
                }),
                ..default()
            }),
            MassSpringPlugin1d::default()
                .sample_rate(FE)
                .integrator(Integrator::LeapFrog),
            bottom,
            // The top world gets the full viewer (HUD, keys); the bottom one is drawn too.
            MassSpringViewerPlugin::<f32>::default(),
            MassSpringRenderPlugin::<Vec2>::default(),
            MassSpringControlsPlugin::<Vec2>::default(),
        ))
        .insert_resource(DivergencePolicy::Freeze)
        .insert_resource(MassSpringStyle {
            mass_radius: 0.03,
            strain_scale: 0.1,
            // At 60 Hz, interpolation would blur what this example is about: each step.
            interpolate: false,
            ..default()
        })
        .insert_resource(HudExtra(format!(
            "{title}  |  I/U integrator top/bottom  F/Shift+F Fe"
        )))
        .init_resource::<Diagnoses>()
        .add_systems(Startup, setup)
        .add_systems(Update, (keys, diagnose, labels).chain())
        .run()
}

#[derive(Component)]
struct Label(usize);

/// The last divergence of each world (top, bottom).
#[derive(Resource, Default)]
struct Diagnoses([Option<String>; 2]);

/// A chain along x, plucked in the middle: `at(x)` maps a coordinate to the world's vector.
fn chain<V: PhysicsVector>(commands: &mut Commands, at: impl Fn(f32) -> V) {
    let x0 = -SPACING * (MASSES as f32 + 1.0) / 2.0;
    let mut ends = vec![commands.spawn(PMat::fixed(at(x0))).id()];
    for i in 1..=MASSES {
        let x = x0 + SPACING * i as f32 + if i == MASSES / 2 { 0.06 } else { 0.0 };
        ends.push(commands.spawn(PMat::particle(1.0, at(x))).id());
    }
    ends.push(
        commands
            .spawn(PMat::fixed(at(x0 + SPACING * (MASSES as f32 + 1.0))))
            .id(),
    );
    // Physical stiffness: Ka = h² k / m changes with Fe.
    let k = KA * FE * FE;
    for pair in ends.windows(2) {
        commands.spawn(
            Link::spring(pair[0], pair[1])
                .stiffness(k)
                .rest_length(SPACING),
        );
    }
}

fn setup(mut commands: Commands) {
    commands.spawn((
        Camera2d,
        Projection::Orthographic(OrthographicProjection {
            scaling_mode: bevy::camera::ScalingMode::FixedVertical {
                viewport_height: 1.7,
            },
            ..OrthographicProjection::default_2d()
        }),
        Transform::from_xyz(0.0, -0.25, 0.0),
    ));
    chain::<f32>(&mut commands, |x| x);
    chain::<Vec2>(&mut commands, |x| Vec2::new(x, BOTTOM_Y));
    for (k, top) in [(0, 39.0), (1, 72.0)] {
        commands.spawn((
            Label(k),
            Text::new(""),
            TextFont {
                font_size: FontSize::Px(15.0),
                ..default()
            },
            Node {
                position_type: PositionType::Absolute,
                top: Val::Percent(top),
                left: Val::Px(20.0),
                ..default()
            },
        ));
    }
}

fn next(integrator: Integrator) -> Integrator {
    let all = Integrator::ALL;
    let k = all.iter().position(|&i| i == integrator).unwrap_or(0);
    all[(k + 1) % all.len()]
}

fn keys(input: Res<ButtonInput<KeyCode>>, mut bottom: ResMut<MassSpringSolver<Vec2>>) {
    if input.just_pressed(KeyCode::KeyU) {
        let integrator = next(bottom.integrator());
        bottom.set_integrator(integrator);
    }
}

/// Which world each divergence came from.
fn diagnose(
    mut diverged: MessageReader<SimulationDiverged>,
    mut resets: MessageReader<ResetSimulation>,
    top: Query<(), With<PMat<f32>>>,
    mut diagnoses: ResMut<Diagnoses>,
) {
    if resets.read().count() > 0 {
        diagnoses.0 = [None, None];
    }
    for d in diverged.read() {
        let world = if d.masses.iter().any(|&m| top.contains(m)) {
            0
        } else {
            1
        };
        diagnoses.0[world] = Some(format!(
            "DIVERGED at step {}: {} ({}); frozen, R resets",
            d.step,
            d.cause.name(),
            d.cause.advice()
        ));
    }
}

fn verdict(integrator: Integrator, h: f32, report: Option<&StabilityReport>) -> String {
    let name = if h > 0.0 {
        format!("{} at {:.0} Hz", integrator.name(), 1.0 / h)
    } else {
        integrator.name().to_string()
    };
    let Some(r) = report else {
        return name;
    };
    let bound = if r.by_gershgorin { " (bound)" } else { "" };
    let verdict = if r.stable {
        format!(
            "predictor: stable (highest mode Ka {:.2}{bound} < limit {:.2})",
            r.highest_mode_ka, r.limit
        )
    } else {
        // The UI's default font has no '×'.
        format!("predictor: UNSTABLE: {}", r.advice.replace('×', "x"))
    };
    format!("{name}: {verdict}")
}

fn labels(
    top: Res<MassSpringSolver<f32>>,
    bottom: Res<MassSpringSolver<Vec2>>,
    diagnoses: Res<Diagnoses>,
    mut labels: Query<(&Label, &mut Text, &mut TextColor)>,
) {
    for (label, mut text, mut color) in &mut labels {
        let (integrator, h, report) = if label.0 == 0 {
            (top.integrator(), top.h(), top.stability())
        } else {
            (bottom.integrator(), bottom.h(), bottom.stability())
        };
        let mut line = verdict(integrator, h, report);
        if let Some(d) = &diagnoses.0[label.0] {
            line = format!("{line}\n{d}");
        }
        let bad = diagnoses.0[label.0].is_some() || report.is_some_and(|r| !r.stable);
        let tint = if bad {
            Color::srgb(1.0, 0.45, 0.4)
        } else {
            Color::srgb(0.6, 0.95, 0.6)
        };
        if text.0 != line {
            text.0 = line;
        }
        color.set_if_neq(TextColor(tint));
    }
}
