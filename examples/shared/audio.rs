//! What the audio examples share: `--wav PATH` (the first seconds of their world, rendered
//! offline, no window and no device), their text panel, and the name of who plays the sound.

use bevy::prelude::*;
use bevy_mass_spring::audio::SoundOutput;
use bevy_mass_spring::mass_spring_core::Vector;
use bevy_mass_spring::mass_spring_core::audio::AudioWorld;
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
