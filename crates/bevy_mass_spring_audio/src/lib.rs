//! Hear a mass-interaction model: audio-rate worlds (`Fe` = 44.1 or 48 kHz, one step a
//! sample, `mass_spring_core::audio::AudioWorld`) played through Bevy's audio as
//! [`MassSpringSound`] assets, stepped in blocks on the audio thread — not in `FixedUpdate`.
//! The game talks to a playing world through its `AudioControl` (pluck, strike, drive, scale:
//! each lands on the first sample of the next block) and sees it through lock-free
//! [`AudioStats`] (blocks, underruns, load) and an [`AudioScope`] (the last samples, the
//! masses' positions).
//!
//! Needs bevy's `bevy_audio` feature, which plays through rodio and cpal: on Linux ALSA, whose
//! headers come with the Debian package `libasound2-dev`.
//!
//! ```no_run
//! use bevy::prelude::*;
//! use bevy_mass_spring_audio::{MassSpringAudioPlugin, MassSpringSound};
//! use mass_spring_core::audio::{AudioWorld, Listen, Signal, string};
//! use mass_spring_core::Integrator;
//!
//! fn setup(mut commands: Commands, mut sounds: ResMut<Assets<MassSpringSound>>) {
//!     let model = string(100, 1e-3, 0.01, 2e5, 0.0);
//!     let listen = Listen { signal: Signal::Displacement { mass: 10, axis: 0 }, gain: 100.0 };
//!     let (world, control) =
//!         AudioWorld::new(model, 44_100.0, Integrator::LeapFrog, vec![listen]).unwrap();
//!     let sound = sounds.add(MassSpringSound::new(world).unwrap());
//!     commands.spawn(AudioPlayer(sound));
//!     // Keep `control` (a resource, say) to pluck and strike the string later.
//!     # drop(control);
//! }
//! # App::new().add_plugins((DefaultPlugins, MassSpringAudioPlugin)).add_systems(Startup, setup);
//! ```

mod scope;
mod silent;
mod sound;
mod stats;

use bevy::audio::AddAudioSource;
use bevy::prelude::*;

pub use mass_spring_core::spectrum::Spectrum;
pub use scope::{AudioScope, SCOPE_SAMPLES};
pub use silent::{SilentFallback, SilentStepping, SoundOutput};
pub use sound::{BlockSource, DEFAULT_BLOCK, MassSpringSound, SoundDecoder, SoundError};
pub use stats::AudioStats;

/// Registers [`MassSpringSound`] as an audio source (after Bevy's `AudioPlugin`, which
/// `DefaultPlugins` holds when bevy's `bevy_audio` feature is on), and steps sounds no device
/// plays from the game ([`SilentFallback`]).
pub struct MassSpringAudioPlugin;

impl Plugin for MassSpringAudioPlugin {
    fn build(&self, app: &mut App) {
        app.add_audio_source::<MassSpringSound>()
            .init_resource::<SilentFallback>()
            .add_systems(
                PreUpdate,
                (silent::choose_output, silent::step_silently).chain(),
            );
    }
}
