//! A plucked string you hear: 50 masses on springs between two fixed ends, stepped at 44.1 kHz
//! on Bevy's audio thread (one LeapFrog step a sample, in blocks of 512), heard at a mass near
//! one end. Click to pluck where you click (a triangle of the height you click at); the keys
//! change the tension and the damping, sample-accurately at the next block. Drawn live: the
//! string (its displacement across, scaled up), the spectrum of the last 8192 samples, and the
//! frequencies LeapFrog's dispersion predicts for its modes,
//! `cos(ω_j h) = 1 − 2 Ka sin²(jπ / (2(n+1)))` (`docs/theory.md` §10), as ticks.
//!
//! A 1D chain of springs *is* a string: its masses' coordinates are the string's transverse
//! displacements, and each spring of stiffness `k` stands for a tension `T = k · spacing`.
//!
//! Keys: `T`/`Shift+T` tension up/down a semitone, `D`/`Shift+D` damping ×1.5 / ÷1.5, `Space`
//! strike the middle, click to pluck. Without an audio device (or with `--silent`, or when
//! taking a screenshot) the game steps the world itself, in time, and you see what you would
//! hear. `--exit-after S` quits after S seconds and prints the audio thread's counts (blocks,
//! underruns: blocks that took longer to make than they last); `--wav PATH` writes its first
//! three seconds, rendered offline, and exits (`docs/audio/string_example.wav`).
//!
//! `cargo run --example string --features audio [-- --screenshot string.png --frames 40]`

use std::sync::Arc;

#[path = "shared/audio.rs"]
mod shared;

use bevy::prelude::*;
use bevy::window::PrimaryWindow;
use bevy_mass_spring::Integrator;
use bevy_mass_spring::audio::{
    AudioScope, AudioStats, DEFAULT_BLOCK, SCOPE_SAMPLES, SilentFallback, SoundOutput, Spectrum,
};
use bevy_mass_spring::mass_spring_core::audio::{
    AudioControl, AudioWorld, Command, Listen, Signal, string,
};
use bevy_mass_spring::prelude::*;

/// Mobile masses.
const N: usize = 50;
/// kg a mass.
const MASS: f32 = 1e-3;
/// The audio rate, Hz.
const FE: f32 = 44_100.0;
/// The lowest mode's pitch at tension ×1, Hz (A2).
const F1: f32 = 110.0;
/// `Za` of each link at damping ×1: modes decay at `−ln(1 − Za λ_j) / 2h`, the high ones
/// faster (mode 1 in about 3 s, the highest in milliseconds), as a real string's do.
const ZA: f32 = 1e-3;
/// The mass heard (its displacement), near one end where every mode is heard.
const HEARD: usize = 7;
/// Gain of the heard displacement (m): a 5 mm pluck peaks near 0.5.
const GAIN: f32 = 100.0;
/// Largest pluck, m.
const MAX_PLUCK: f32 = 5e-3;

/// Pixels: the string spans ±`HALF_WIDTH` at height `STRING_Y`, 1 mm across is `PX_PER_MM`.
const HALF_WIDTH: f32 = 420.0;
const STRING_Y: f32 = 90.0;
const PX_PER_MM: f32 = 20.0;
/// The spectrum's box: 0 to `MAX_HZ` across, −90 to 0 dB up.
const SPECTRUM_Y: f32 = -250.0;
const SPECTRUM_HEIGHT: f32 = 200.0;
const MAX_HZ: f32 = 4000.0;

fn main() -> AppExit {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let exit_after = match parse_exit_after(&args) {
        Ok(s) => s,
        Err(message) => {
            eprintln!("string: {message}");
            return AppExit::from_code(2);
        }
    };
    if let Some(exit) = shared::wav_if_asked("string", &args, || plucked_string().0) {
        return exit;
    }
    let silent = args.iter().any(|a| a == "--silent") || args.iter().any(|a| a == "--screenshot");
    let mut app = App::new();
    app.add_plugins((
        DefaultPlugins.set(WindowPlugin {
            primary_window: Some(Window {
                title: "bevy_mass_spring — string (hear it)".into(),
                resolution: (960, 540).into(),
                ..default()
            }),
            ..default()
        }),
        MassSpringAudioPlugin,
        ScreenshotPlugin,
    ))
    .insert_resource(Options { exit_after })
    .init_resource::<ScreenshotFocus>()
    .add_systems(Startup, setup)
    .add_systems(
        Update,
        (pluck_on_click, keys, draw, hud, exit_after_seconds).chain(),
    );
    if silent {
        // A screenshot shows the same instant on every machine: frames of one fixed Δt, each
        // stepping the same samples.
        app.insert_resource(SilentFallback::now());
    }
    app.run()
}

/// `--exit-after S`.
fn parse_exit_after(args: &[String]) -> Result<Option<f32>, String> {
    let Some(i) = args.iter().position(|a| a == "--exit-after") else {
        return Ok(None);
    };
    let value = args
        .get(i + 1)
        .ok_or("--exit-after needs a number of seconds")?;
    value
        .parse::<f32>()
        .ok()
        .filter(|s| s.is_finite() && *s > 0.0)
        .map(Some)
        .ok_or_else(|| format!("--exit-after: '{value}' is not a positive number of seconds"))
}

#[derive(Resource)]
struct Options {
    exit_after: Option<f32>,
}

/// The string as the game knows it.
#[derive(Resource)]
struct Voice {
    control: AudioControl<f32>,
    stats: Arc<AudioStats>,
    scope: Arc<AudioScope>,
    /// Where each mass is at rest.
    rest: Vec<f32>,
    /// `Ka` at tension ×1.
    ka: f32,
    tuning: shared::Tuning,
}

/// `Ka` giving the lowest mode `f1` Hz under LeapFrog: the dispersion relation solved for `Ka`.
fn ka_for(f1: f32) -> f32 {
    let s = (std::f32::consts::PI / (2.0 * (N as f32 + 1.0))).sin();
    (1.0 - (2.0 * std::f32::consts::PI * f1 / FE).cos()) / (2.0 * s * s)
}

/// Mode `j`'s frequency under undamped LeapFrog at `ka`, Hz (`None` past Nyquist: unstable).
fn mode_hz(j: usize, ka: f32) -> Option<f32> {
    let s = (j as f32 * std::f32::consts::PI / (2.0 * (N as f32 + 1.0))).sin();
    let c = 1.0 - 2.0 * ka * s * s;
    (c >= -1.0).then(|| c.acos() * FE / (2.0 * std::f32::consts::PI))
}

/// The plucked string: its world (plucked a fifth of the way along), the control, where each
/// mass rests, and `Ka` at tension ×1.
fn plucked_string() -> (AudioWorld<f32>, AudioControl<f32>, Vec<f32>, f32) {
    let ka = ka_for(F1);
    let (k, z) = (ka * MASS * FE * FE, ZA * MASS * FE);
    let model = string(N, MASS, 0.01, k, z);
    let rest = model.masses.state.iter().map(|s| s.position).collect();
    let listen = Listen {
        signal: Signal::Displacement {
            mass: HEARD as u32,
            axis: 0,
        },
        gain: GAIN,
    };
    let (world, control) = AudioWorld::new(model, FE, Integrator::LeapFrog, vec![listen])
        .expect("a valid string and listening point");
    pluck(&control, N / 5, 3e-3);
    (world, control, rest, ka)
}

fn setup(mut commands: Commands, mut sounds: ResMut<Assets<MassSpringSound>>) {
    commands.spawn(Camera2d);
    let (world, control, rest, ka) = plucked_string();
    let sound = MassSpringSound::new(world).expect("44100 Hz is a whole number of Hz");
    let (stats, scope) = (sound.stats(), sound.scope());
    commands.spawn(AudioPlayer(sounds.add(sound)));
    commands.insert_resource(Voice {
        control,
        stats,
        scope,
        rest,
        ka,
        tuning: shared::Tuning::new(8.0, 20.0),
    });
    shared::spawn_hud(&mut commands);
}

/// A pluck at mass `at` (1..=N) of height `height` m: the string pulled into a triangle from
/// the fixed ends, every mass displaced at the same block's first sample.
fn pluck(control: &AudioControl<f32>, at: usize, height: f32) {
    let at = at.clamp(1, N);
    for i in 1..=N {
        let shape = if i <= at {
            i as f32 / at as f32
        } else {
            (N + 1 - i) as f32 / (N + 1 - at) as f32
        };
        control.send(Command::Pluck {
            mass: i as u32,
            by: height * shape,
        });
    }
}

/// Mass index under screen x, and the pluck height at screen y.
fn pluck_on_click(
    buttons: Res<ButtonInput<MouseButton>>,
    window: Query<&Window, With<PrimaryWindow>>,
    camera: Query<(&Camera, &GlobalTransform)>,
    voice: Res<Voice>,
) {
    let Some(at) = shared::clicked(&buttons, &window, &camera) else {
        return;
    };
    let along = (at.x + HALF_WIDTH) / (2.0 * HALF_WIDTH);
    let mass = (along * (N + 1) as f32).round() as usize;
    let height = ((at.y - STRING_Y) / PX_PER_MM * 1e-3).clamp(-MAX_PLUCK, MAX_PLUCK);
    if (1..=N).contains(&mass) && height != 0.0 {
        pluck(&voice.control, mass, height);
    }
}

fn keys(input: Res<ButtonInput<KeyCode>>, mut voice: ResMut<Voice>) {
    let voice = &mut *voice;
    voice.tuning.keys(&input, &voice.control);
    if input.just_pressed(KeyCode::Space) {
        voice.control.send(Command::Strike {
            mass: (N / 2) as u32,
            impulse: 2e-3,
        });
    }
}

/// Screen x of mass `i` (0 and N+1 are the fixed ends).
fn x_of(i: usize) -> f32 {
    -HALF_WIDTH + 2.0 * HALF_WIDTH * i as f32 / (N + 1) as f32
}

fn draw(mut gizmos: Gizmos, voice: Res<Voice>, mut focus: ResMut<ScreenshotFocus>) {
    let scope = &voice.scope;
    // The string, its displacement drawn across; masses are stored fixed end, 1..=N, the
    // other fixed end: in order along x.
    let points: Vec<Vec2> = (0..scope.masses())
        .map(|m| {
            let d = scope.coord(m, 0) - voice.rest[m];
            Vec2::new(x_of(m), STRING_Y + d * 1e3 * PX_PER_MM)
        })
        .collect();
    gizmos.linestrip_2d(points.iter().copied(), Color::srgb(0.95, 0.8, 0.3));
    for p in &points {
        gizmos.circle_2d(
            Isometry2d::from_translation(*p),
            3.0,
            Color::srgb(0.95, 0.8, 0.3),
        );
    }
    let heard = points[HEARD];
    gizmos.circle_2d(
        Isometry2d::from_translation(heard),
        7.0,
        Color::srgb(0.4, 0.8, 1.0),
    );
    focus.0 = points.iter().map(|p| p.extend(0.0)).collect();

    // The spectrum of the last samples, and the modes LeapFrog predicts at this tension.
    let mut samples = vec![0.0; SCOPE_SAMPLES];
    scope.last_samples(&mut samples);
    let view = SpectrumView::new(
        Vec2::new(-HALF_WIDTH, SPECTRUM_Y),
        Vec2::new(2.0 * HALF_WIDTH, SPECTRUM_HEIGHT),
        MAX_HZ,
    );
    let ka = voice.ka * voice.tuning.tension;
    view.draw(
        &mut gizmos,
        &Spectrum::of(&samples, FE),
        (1..=N).map_while(|j| mode_hz(j, ka)),
    );
}

fn hud(
    voice: Res<Voice>,
    output: Query<&SoundOutput>,
    mut text: Query<&mut Text, With<shared::HudText>>,
) {
    let Ok(mut text) = text.single_mut() else {
        return;
    };
    let ka = voice.ka * voice.tuning.tension;
    let f1 = mode_hz(1, ka).unwrap_or(f32::NAN);
    let stats = &voice.stats;
    let output = shared::output_words(output.single().ok());
    **text = format!(
        "string: {N} masses of {} g at Fe {FE} Hz, LeapFrog, one step a sample  |  heard at mass {HEARD}\n\
         tension x{:.2}: Ka {ka:.4}, lowest mode {f1:.1} Hz  |  damping x{:.2}: Za {:.5}\n\
         audio ({output}): {} blocks of {} samples, {} underruns, load {:.0} % (worst {:.0} %)\n\
         spectrum of the last {SCOPE_SAMPLES} samples, 0-{MAX_HZ} Hz; ticks: the modes LeapFrog predicts\n\
         click: pluck there  |  T/Shift+T tension  D/Shift+D damping  Space strike",
        MASS * 1e3,
        voice.tuning.tension,
        voice.tuning.damping,
        ZA * voice.tuning.damping,
        stats.blocks(),
        DEFAULT_BLOCK,
        stats.underruns(),
        100.0 * stats.last_load(),
        100.0 * stats.worst_load(),
    );
}

fn exit_after_seconds(
    options: Res<Options>,
    time: Res<Time<Real>>,
    voice: Res<Voice>,
    mut exit: MessageWriter<AppExit>,
) {
    let Some(seconds) = options.exit_after else {
        return;
    };
    if time.elapsed_secs() >= seconds {
        let stats = &voice.stats;
        println!(
            "{{\"seconds\": {:.1}, \"samples\": {}, \"blocks\": {}, \"underruns\": {}, \"worst_load\": {:.3}}}",
            time.elapsed_secs(),
            stats.samples(),
            stats.blocks(),
            stats.underruns(),
            stats.worst_load()
        );
        exit.write(AppExit::Success);
    }
}
