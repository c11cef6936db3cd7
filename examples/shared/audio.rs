//! What the audio examples share: `--wav PATH` (the first seconds of their world, rendered
//! offline, no window and no device), their text panel, the name of who plays the sound, where
//! a click lands, and the tension and damping keys.

use bevy::prelude::*;
use bevy::window::PrimaryWindow;
use bevy_mass_spring::audio::SoundOutput;
use bevy_mass_spring::mass_spring_core::Vector;
use bevy_mass_spring::mass_spring_core::audio::{AudioControl, AudioWorld, Command};
use bevy_mass_spring::mass_spring_core::wav::WavFormat;

/// Seconds `--wav` renders.
const WAV_SECONDS: usize = 3;

/// With `--wav PATH` among `args`: renders `world()`'s first seconds to PATH (16-bit,
/// normalised) and says how it went; `None` without `--wav`.
pub fn wav_if_asked<V: Vector>(
    example: &str,
    args: &[String],
    world: impl FnOnce() -> AudioWorld<V>,
) -> Option<AppExit> {
    let i = args.iter().position(|a| a == "--wav")?;
    let Some(path) = args.get(i + 1).map(std::path::Path::new) else {
        eprintln!("{example}: --wav needs a file path");
        return Some(AppExit::from_code(2));
    };
    let mut world = world();
    let fe = world.sample_rate();
    let format = WavFormat {
        float: false,
        gain: None,
    };
    Some(
        match world.render_wav(path, WAV_SECONDS * fe as usize, format) {
            Ok(written) => {
                println!(
                    "wrote {} ({WAV_SECONDS} s at {fe} Hz, gain {:.3})",
                    path.display(),
                    written.gain
                );
                AppExit::Success
            }
            Err(message) => {
                eprintln!("{example}: {message}");
                AppExit::from_code(1)
            }
        },
    )
}

/// The text panel's marker.
#[derive(Component)]
pub struct HudText;

/// Spawns the text panel at the top left.
pub fn spawn_hud(commands: &mut Commands) {
    commands.spawn((
        HudText,
        Text::new(""),
        TextFont {
            font_size: FontSize::Px(14.0),
            ..default()
        },
        Node {
            position_type: PositionType::Absolute,
            top: Val::Px(8.0),
            left: Val::Px(8.0),
            padding: UiRect::all(Val::Px(6.0)),
            ..default()
        },
        BackgroundColor(Color::srgba(0.0, 0.0, 0.0, 0.45)),
    ));
}

/// Who plays the sound, in words.
pub fn output_words(output: Option<&SoundOutput>) -> &'static str {
    match output.copied().unwrap_or_default() {
        SoundOutput::Waiting => "opening the audio device",
        SoundOutput::Device => "playing on the audio device",
        SoundOutput::Silent => "silent: stepped by the game, in time",
    }
}

/// Where the left button was just pressed, in the 2D camera's world; `None` otherwise.
pub fn clicked(
    buttons: &ButtonInput<MouseButton>,
    window: &Query<&Window, With<PrimaryWindow>>,
    camera: &Query<(&Camera, &GlobalTransform)>,
) -> Option<Vec2> {
    if !buttons.just_pressed(MouseButton::Left) {
        return None;
    }
    let cursor = window.single().ok()?.cursor_position()?;
    let (camera, transform) = camera.single().ok()?;
    camera.viewport_to_world_2d(transform, cursor).ok()
}

/// The factors of every link's stiffness and damping from the world's start, and their bounds.
pub struct Tuning {
    /// Stiffness factor (the tension).
    pub tension: f32,
    /// Damping factor.
    pub damping: f32,
    /// The largest tension factor.
    pub max_tension: f32,
    /// The largest damping factor.
    pub max_damping: f32,
}

impl Tuning {
    /// Factors of 1, bounded by `max_tension` and `max_damping` (and 1/4, 1/20 below).
    pub fn new(max_tension: f32, max_damping: f32) -> Self {
        Tuning {
            tension: 1.0,
            damping: 1.0,
            max_tension,
            max_damping,
        }
    }

    /// `T`/`Shift+T`: tension up/down a semitone of pitch; `D`/`Shift+D`: damping × / ÷ 1.5;
    /// sends the new factors (`Fe` stays) when either changed.
    pub fn keys(&mut self, input: &ButtonInput<KeyCode>, control: &AudioControl<f32>) {
        let shift = input.any_pressed([KeyCode::ShiftLeft, KeyCode::ShiftRight]);
        let mut changed = false;
        if input.just_pressed(KeyCode::KeyT) {
            // A semitone in pitch is 2^(1/12); pitch goes as the square root of the tension.
            let factor = 2f32.powf(if shift { -1.0 / 6.0 } else { 1.0 / 6.0 });
            self.tension = (self.tension * factor).clamp(0.25, self.max_tension);
            changed = true;
        }
        if input.just_pressed(KeyCode::KeyD) {
            let factor = if shift { 1.0 / 1.5 } else { 1.5 };
            self.damping = (self.damping * factor).clamp(0.05, self.max_damping);
            changed = true;
        }
        if changed {
            control.send(Command::Scale {
                stiffness: self.tension,
                damping: self.damping,
            });
        }
    }
}
