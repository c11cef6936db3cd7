//! A struck drum skin you hear: 20 × 20 masses inside a fixed rim, each pulled by its four
//! neighbours (`mass_spring_core::audio::drum`: the discrete wave equation, one coordinate a
//! mass — its displacement across the skin), stepped at 44.1 kHz on Bevy's audio thread. Click
//! the skin to strike it there; the keys change the tension and the damping. Drawn live: the
//! skin in an oblique view (its displacement up, scaled), the spectrum of the last 8192
//! samples, and under it a tick at each mode `(p, q)` LeapFrog predicts,
//! `cos(ω h) = 1 − 2 Ka (sin²(pπ/(2(n+1))) + sin²(qπ/(2(n+1))))` — inharmonic, as a drum's are.
//!
//! Keys: `T`/`Shift+T` tension up/down a semitone, `D`/`Shift+D` damping ×1.5 / ÷1.5, `Space`
//! strike the middle, click to strike. Without an audio device (or with `--silent`, or when
//! taking a screenshot) the game steps the world itself, in time. `--wav PATH` writes its
//! first three seconds, rendered offline, and exits (`docs/audio/membrane.wav`).
//!
//! `cargo run --example membrane --features audio [-- --screenshot membrane.png --frames 20]`

use std::sync::Arc;

#[path = "shared/audio.rs"]
mod shared;

use bevy::prelude::*;
use bevy::window::PrimaryWindow;
use bevy_mass_spring::Integrator;
use bevy_mass_spring::audio::{
    AudioScope, AudioStats, SCOPE_SAMPLES, SilentFallback, SoundOutput, Spectrum,
};
use bevy_mass_spring::mass_spring_core::audio::{
    AudioControl, AudioWorld, Command, Listen, Signal, drum, drum_mass,
};
use bevy_mass_spring::prelude::*;

/// Masses along a side of the skin.
const N: usize = 20;
/// kg a mass.
const MASS: f32 = 1e-3;
/// The audio rate, Hz.
const FE: f32 = 44_100.0;
/// The lowest mode's pitch, (1, 1), at tension ×1, Hz.
const F11: f32 = 120.0;
/// `Za` of each link at damping ×1.
const ZA: f32 = 2e-4;
/// The mass heard: off the skin's axes of symmetry, so that most modes sound there.
const HEARD: (usize, usize) = (4, 7);
/// Gain of the heard displacement (m).
const GAIN: f32 = 2e4;
/// The strike's impulse, N·s (the model is linear — springs of rest length 0 — so this only
/// sets the loudness).
const IMPULSE: f32 = 1e-3;

/// Pixels: a cell of the skin, the displacement's scale, the skin's centre.
const CELL: f32 = 17.0;
const PX_PER_M: f32 = 1.5e6;
const SKIN: Vec2 = Vec2::new(-40.0, 60.0);
/// The spectrum's box.
const SPECTRUM: Vec2 = Vec2::new(-420.0, -255.0);
const SPECTRUM_SIZE: Vec2 = Vec2::new(840.0, 110.0);
const MAX_HZ: f32 = 2000.0;

fn main() -> AppExit {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Some(exit) = shared::wav_if_asked("membrane", &args, || struck_drum().0) {
        return exit;
    }
    let silent = args.iter().any(|a| a == "--silent" || a == "--screenshot");
    let mut app = App::new();
    app.add_plugins((
        DefaultPlugins.set(WindowPlugin {
            primary_window: Some(Window {
                title: "bevy_mass_spring — membrane (hear it)".into(),
                resolution: (960, 540).into(),
                ..default()
            }),
            ..default()
        }),
        MassSpringAudioPlugin,
        ScreenshotPlugin,
    ))
    .init_resource::<ScreenshotFocus>()
    .add_systems(Startup, setup)
    .add_systems(Update, (strike_on_click, keys, draw, hud).chain());
    if silent {
        app.insert_resource(SilentFallback::now());
    }
    app.run()
}

/// The drum as the game knows it.
#[derive(Resource)]
struct Drum {
    control: AudioControl<f32>,
    stats: Arc<AudioStats>,
    scope: Arc<AudioScope>,
    /// `Ka` at tension ×1.
    ka: f32,
    tuning: shared::Tuning,
}

/// `sin²(pπ / (2(N+1)))`.
fn s2(p: usize) -> f32 {
    (p as f32 * std::f32::consts::PI / (2.0 * (N as f32 + 1.0)))
        .sin()
        .powi(2)
}

/// Mode `(p, q)`'s frequency under undamped LeapFrog at `ka`, Hz (`None` past Nyquist).
fn mode_hz(p: usize, q: usize, ka: f32) -> Option<f32> {
    let c = 1.0 - 2.0 * ka * (s2(p) + s2(q));
    (c >= -1.0).then(|| c.acos() * FE / std::f32::consts::TAU)
}

/// The struck drum: its world (struck once off-centre), the control, and `Ka` at tension ×1.
fn struck_drum() -> (AudioWorld<f32>, AudioControl<f32>, f32) {
    // Ka putting mode (1, 1) at F11: the dispersion relation solved for Ka.
    let ka = (1.0 - (std::f32::consts::TAU * F11 / FE).cos()) / (4.0 * s2(1));
    let (k, z) = (ka * MASS * FE * FE, ZA * MASS * FE);
    let listen = Listen {
        signal: Signal::Displacement {
            mass: drum_mass(N, HEARD.0, HEARD.1),
            axis: 0,
        },
        gain: GAIN,
    };
    let (world, control) =
        AudioWorld::new(drum(N, MASS, k, z), FE, Integrator::LeapFrog, vec![listen])
            .expect("a valid drum and listening point");
    strike(&control, 6, 13);
    (world, control, ka)
}

fn setup(mut commands: Commands, mut sounds: ResMut<Assets<MassSpringSound>>) {
    commands.spawn(Camera2d);
    let (world, control, ka) = struck_drum();
    let sound = MassSpringSound::new(world).expect("44100 Hz is a whole number of Hz");
    let (stats, scope) = (sound.stats(), sound.scope());
    commands.spawn(AudioPlayer(sounds.add(sound)));
    commands.insert_resource(Drum {
        control,
        stats,
        scope,
        ka,
        tuning: shared::Tuning::new(4.0, 50.0),
    });
    shared::spawn_hud(&mut commands);
}

fn strike(control: &AudioControl<f32>, i: usize, j: usize) {
    control.send(Command::Strike {
        mass: drum_mass(N, i.min(N - 1), j.min(N - 1)),
        impulse: IMPULSE,
    });
}

/// Screen position of grid point `(i, j)` (0 and N+1 on the rim) displaced by `u` metres: an
/// oblique view, rows receding up and to the right.
fn screen(i: f32, j: f32, u: f32) -> Vec2 {
    let c = (N as f32 + 1.0) / 2.0;
    SKIN + Vec2::new(
        (i - c) * CELL + (j - c) * CELL * 0.5,
        (j - c) * CELL * 0.35 + u * PX_PER_M,
    )
}

fn strike_on_click(
    buttons: Res<ButtonInput<MouseButton>>,
    window: Query<&Window, With<PrimaryWindow>>,
    camera: Query<(&Camera, &GlobalTransform)>,
    drum: Res<Drum>,
) {
    let Some(at) = shared::clicked(&buttons, &window, &camera) else {
        return;
    };
    // The inverse of `screen` at rest.
    let c = (N as f32 + 1.0) / 2.0;
    let d = at - SKIN;
    let j = d.y / (CELL * 0.35) + c;
    let i = (d.x - (j - c) * CELL * 0.5) / CELL + c;
    let (i, j) = (i.round() as i64, j.round() as i64);
    if (1..=N as i64).contains(&i) && (1..=N as i64).contains(&j) {
        strike(&drum.control, i as usize - 1, j as usize - 1);
    }
}

fn keys(input: Res<ButtonInput<KeyCode>>, mut drum: ResMut<Drum>) {
    let drum = &mut *drum;
    drum.tuning.keys(&input, &drum.control);
    if input.just_pressed(KeyCode::Space) {
        strike(&drum.control, N / 2, N / 2);
    }
}

fn draw(mut gizmos: Gizmos, drum: Res<Drum>, mut focus: ResMut<ScreenshotFocus>) {
    let scope = &drum.scope;
    let side = N + 2;
    // Displacement at grid point (i, j): zero on the rim.
    let u = |i: usize, j: usize| {
        if i == 0 || j == 0 || i == side - 1 || j == side - 1 {
            0.0
        } else {
            scope.coord(drum_mass(N, i - 1, j - 1) as usize, 0)
        }
    };
    let skin = Color::srgb(0.95, 0.8, 0.3);
    for j in 0..side {
        gizmos.linestrip_2d((0..side).map(|i| screen(i as f32, j as f32, u(i, j))), skin);
    }
    for i in 0..side {
        gizmos.linestrip_2d((0..side).map(|j| screen(i as f32, j as f32, u(i, j))), skin);
    }
    let (hi, hj) = (HEARD.0 + 1, HEARD.1 + 1);
    gizmos.circle_2d(
        Isometry2d::from_translation(screen(hi as f32, hj as f32, u(hi, hj))),
        6.0,
        Color::srgb(0.4, 0.8, 1.0),
    );
    focus.0 = [(0, 0), (side - 1, 0), (0, side - 1), (side - 1, side - 1)]
        .into_iter()
        .map(|(i, j)| screen(i as f32, j as f32, 0.0).extend(0.0))
        .collect();

    let mut samples = vec![0.0; SCOPE_SAMPLES];
    scope.last_samples(&mut samples);
    let ka = drum.ka * drum.tuning.tension;
    // The modes up to (8, 8): past them the ticks would fill the box.
    let modes = (1..=8).flat_map(|p| (p..=8).filter_map(move |q| mode_hz(p, q, ka)));
    SpectrumView::new(SPECTRUM, SPECTRUM_SIZE, MAX_HZ).draw(
        &mut gizmos,
        &Spectrum::of(&samples, FE),
        modes,
    );
}

fn hud(
    drum: Res<Drum>,
    output: Query<&SoundOutput>,
    mut text: Query<&mut Text, With<shared::HudText>>,
) {
    let Ok(mut text) = text.single_mut() else {
        return;
    };
    let ka = drum.ka * drum.tuning.tension;
    let f = |p, q| mode_hz(p, q, ka).unwrap_or(f32::NAN);
    let stats = &drum.stats;
    let output = shared::output_words(output.single().ok());
    **text = format!(
        "membrane: {N} x {N} masses of {} g in a fixed rim, Fe {FE} Hz, LeapFrog  |  heard at the blue mass\n\
         tension x{:.2}: Ka {ka:.4}, modes (1,1) {:.1} Hz, (1,2) {:.1}, (2,2) {:.1}, (1,3) {:.1}  |  damping x{:.2}\n\
         audio ({output}): {} blocks, {} underruns, load {:.0} % (worst {:.0} %)\n\
         spectrum 0-{MAX_HZ} Hz; ticks: the modes (p, q) up to (8, 8) LeapFrog predicts\n\
         click the skin: strike there  |  T/Shift+T tension  D/Shift+D damping  Space strike the middle",
        MASS * 1e3,
        drum.tuning.tension,
        f(1, 1),
        f(1, 2),
        f(2, 2),
        f(1, 3),
        drum.tuning.damping,
        stats.blocks(),
        stats.underruns(),
        100.0 * stats.last_load(),
        100.0 * stats.worst_load(),
    );
}
