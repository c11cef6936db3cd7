//! Without an audio device, a sound still runs: its world is stepped by the game, in time, and
//! what it would have played is dropped. Bevy's audio opens no sink when there is no device
//! (a CI machine, a server, Xvfb), so an `AudioPlayer<MassSpringSound>` that has no
//! `AudioSink` after [`SilentFallback::after_frames`] frames gets [`SilentStepping`]: each
//! frame it pulls the samples the frame lasted, `Fe · Δt`, from the sound's decoder — the
//! world, its scope and its counts go on as if heard. With [`SilentFallback::now`] (a
//! screenshot, a test, `--silent`) that happens at once: each frame of a fixed `Δt` then steps
//! the same samples on every machine.

use bevy::audio::{AudioPlayer, AudioSink};
use bevy::prelude::*;

use crate::sound::{MassSpringSound, SoundDecoder};

/// When a sound no device plays is stepped by the game (a resource; the plugin's default waits
/// 10 frames for a device).
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct SilentFallback {
    /// Frames to wait for Bevy's audio to open a sink before stepping silently.
    pub after_frames: u32,
}

impl Default for SilentFallback {
    fn default() -> Self {
        SilentFallback { after_frames: 10 }
    }
}

impl SilentFallback {
    /// Step silently from the first frame, device or not.
    pub fn now() -> Self {
        SilentFallback { after_frames: 0 }
    }
}

/// Who is pulling a sound's samples (on each `AudioPlayer<MassSpringSound>`).
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SoundOutput {
    /// Not known yet: Bevy's audio may be opening a device.
    #[default]
    Waiting,
    /// Bevy's audio thread, playing them.
    Device,
    /// The game, in time, without sound ([`SilentStepping`]).
    Silent,
}

/// A sound stepped by the game because nothing plays it.
#[derive(Component)]
pub struct SilentStepping {
    decoder: SoundDecoder,
    /// Samples owed to the clock, below one.
    owed: f64,
    buffer: Vec<f32>,
}

/// Marks each player's output once known, and falls back to silent stepping.
#[allow(clippy::type_complexity)]
pub(crate) fn choose_output(
    mut commands: Commands,
    fallback: Res<SilentFallback>,
    sounds: Res<Assets<MassSpringSound>>,
    mut frames: Local<u32>,
    players: Query<
        (
            Entity,
            &AudioPlayer<MassSpringSound>,
            Option<&SoundOutput>,
            Has<AudioSink>,
        ),
        Without<SilentStepping>,
    >,
) {
    *frames += 1;
    for (entity, player, output, playing) in &players {
        if output.is_some_and(|o| *o != SoundOutput::Waiting) {
            continue;
        }
        let Some(sound) = sounds.get(&player.0) else {
            continue;
        };
        if fallback.after_frames > 0 && (playing || sound.is_taken()) {
            commands.entity(entity).insert(SoundOutput::Device);
        } else if *frames > fallback.after_frames && !sound.is_taken() {
            if fallback.after_frames > 0 {
                warn!("no audio device plays this sound: its world is stepped silently, in time");
            }
            commands.entity(entity).insert((
                SoundOutput::Silent,
                SilentStepping {
                    decoder: sound.take_decoder(),
                    owed: 0.0,
                    buffer: Vec::new(),
                },
            ));
        } else if output.is_none() {
            commands.entity(entity).insert(SoundOutput::Waiting);
        }
    }
}

/// Pulls the samples each frame lasted.
pub(crate) fn step_silently(time: Res<Time>, mut voices: Query<&mut SilentStepping>) {
    for mut voice in &mut voices {
        let voice = &mut *voice;
        voice.owed += time.delta_secs_f64() * f64::from(voice.decoder.sample_rate_hz());
        let n = voice.owed.floor();
        voice.owed -= n;
        voice.buffer.clear();
        voice.buffer.extend(voice.decoder.by_ref().take(n as usize));
    }
}
