//! A mass-interaction world as a Bevy audio source: [`MassSpringSound`] is an asset holding an
//! [`AudioWorld`]; `AudioPlayer(handle)` plays it, and Bevy's audio thread pulls its samples
//! from a [`SoundDecoder`], which steps the world one block at a time (one step a sample). The
//! block is rendered whole when its first sample is asked for, so commands sent by the game
//! land on a block's first sample, whatever the device's buffer size.
//!
//! On the audio thread nothing locks, waits or allocates: the world was built before, the block
//! buffer is reused, the [`AudioStats`] and [`AudioScope`] are atomics.

use std::num::NonZero;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use bevy::audio::{ChannelCount, Decodable, SampleRate, Source};
use bevy::platform::cell::SyncCell;
use bevy::prelude::*;
use mass_spring_core::Vector;
use mass_spring_core::audio::AudioWorld;
use mass_spring_core::wav::whole_hertz;

use crate::scope::AudioScope;
use crate::stats::AudioStats;

/// Samples a block by default: a common device buffer at 44.1 or 48 kHz (11.6 or 10.7 ms).
pub const DEFAULT_BLOCK: usize = 512;

/// An audio world of any dimension, as the decoder sees it.
pub trait BlockSource: Send {
    /// Renders `out.len()` samples.
    fn render(&mut self, out: &mut [f32]);
    /// Writes the masses' positions into `scope`.
    fn publish(&self, scope: &AudioScope);
    /// Masses and coordinates per mass.
    fn shape(&self) -> (usize, usize);
    /// `Fe`, Hz.
    fn sample_rate(&self) -> f32;
}

impl<V: Vector> BlockSource for AudioWorld<V> {
    fn render(&mut self, out: &mut [f32]) {
        AudioWorld::render(self, out);
    }

    fn publish(&self, scope: &AudioScope) {
        for (m, s) in self.model().masses.state.iter().enumerate() {
            for axis in 0..V::DIM {
                scope.set_coord(m, axis, s.position.coord(axis));
            }
        }
    }

    fn shape(&self) -> (usize, usize) {
        (self.model().masses.len(), V::DIM)
    }

    fn sample_rate(&self) -> f32 {
        AudioWorld::sample_rate(self)
    }
}

/// Why a world cannot be played.
#[derive(Clone, Debug, PartialEq)]
pub enum SoundError {
    /// A device plays whole hertz: `Fe` must be a whole number of Hz (44100, 48000).
    SampleRate(f32),
    /// A block of no samples.
    Block,
}

impl std::fmt::Display for SoundError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SoundError::SampleRate(fe) => write!(
                f,
                "sample rate {fe} Hz: an audio world plays at a whole number of Hz (44100, 48000)"
            ),
            SoundError::Block => write!(f, "a block must hold at least one sample"),
        }
    }
}

impl std::error::Error for SoundError {}

/// An audio world to play with `AudioPlayer`: an asset, played once (its world moves to the
/// audio thread at the first play; a second play is silent).
#[derive(Asset, TypePath)]
pub struct MassSpringSound {
    world: Mutex<Option<Box<dyn BlockSource>>>,
    sample_rate: SampleRate,
    block: usize,
    stats: Arc<AudioStats>,
    scope: Arc<AudioScope>,
}

impl MassSpringSound {
    /// A sound of `world`, rendered in blocks of [`DEFAULT_BLOCK`] samples.
    pub fn new<V: Vector>(world: AudioWorld<V>) -> Result<Self, SoundError> {
        let fe = world.sample_rate();
        let rate = whole_hertz(fe)
            .and_then(NonZero::new)
            .ok_or(SoundError::SampleRate(fe))?;
        let (masses, dim) = BlockSource::shape(&world);
        let scope = AudioScope::new(masses, dim);
        world.publish(&scope);
        Ok(MassSpringSound {
            world: Mutex::new(Some(Box::new(world))),
            sample_rate: rate,
            block: DEFAULT_BLOCK,
            stats: Arc::default(),
            scope: Arc::new(scope),
        })
    }

    /// Renders in blocks of `samples` (the latency of a command: at most one block).
    pub fn with_block(mut self, samples: usize) -> Result<Self, SoundError> {
        if samples == 0 {
            return Err(SoundError::Block);
        }
        self.block = samples;
        Ok(self)
    }

    /// Samples a block.
    pub fn block(&self) -> usize {
        self.block
    }

    /// `Fe`, Hz.
    pub fn sample_rate(&self) -> u32 {
        self.sample_rate.get()
    }

    /// The audio thread's counters (blocks, underruns, load).
    pub fn stats(&self) -> Arc<AudioStats> {
        self.stats.clone()
    }

    /// The last samples and the masses' positions, as the audio thread left them.
    pub fn scope(&self) -> Arc<AudioScope> {
        self.scope.clone()
    }

    /// True once a decoder has taken the world (it plays, or played).
    pub fn is_taken(&self) -> bool {
        self.world.lock().map_or(true, |w| w.is_none())
    }

    /// The decoder of this sound, with its world if no decoder took it before (otherwise a
    /// decoder that ends at once). Bevy calls this when it plays the sound; a game without an
    /// audio device may call it to step the world itself (the examples do under Xvfb).
    pub fn take_decoder(&self) -> SoundDecoder {
        let world = self.world.lock().ok().and_then(|mut w| w.take());
        SoundDecoder {
            world: world.map(SyncCell::new),
            buffer: vec![0.0; self.block],
            at: self.block,
            channels: NonZero::<u16>::MIN,
            sample_rate: self.sample_rate,
            block_seconds: self.block as f64 / f64::from(self.sample_rate.get()),
            stats: self.stats.clone(),
            scope: self.scope.clone(),
        }
    }
}

impl Decodable for MassSpringSound {
    type Decoder = SoundDecoder;

    fn decoder(&self) -> SoundDecoder {
        self.take_decoder()
    }
}

/// Steps a world block by block as its samples are pulled (an iterator and a rodio `Source`:
/// mono, at `Fe`, endless). `Sync` for a game to keep in a resource: only `&mut` reaches the
/// world.
pub struct SoundDecoder {
    world: Option<SyncCell<Box<dyn BlockSource>>>,
    buffer: Vec<f32>,
    at: usize,
    channels: ChannelCount,
    sample_rate: SampleRate,
    block_seconds: f64,
    stats: Arc<AudioStats>,
    scope: Arc<AudioScope>,
}

impl SoundDecoder {
    /// `Fe`, Hz.
    pub fn sample_rate_hz(&self) -> u32 {
        self.sample_rate.get()
    }

    /// Renders the next block into the buffer, timed.
    fn next_block(&mut self, world: &mut dyn BlockSource) {
        let start = Instant::now();
        world.render(&mut self.buffer);
        world.publish(&self.scope);
        self.scope.push(&self.buffer);
        let took = start.elapsed().as_secs_f64();
        self.stats
            .record(self.buffer.len(), took, self.block_seconds);
        self.at = 0;
    }
}

impl Iterator for SoundDecoder {
    type Item = f32;

    fn next(&mut self) -> Option<f32> {
        if self.at == self.buffer.len() {
            let mut world = self.world.take()?;
            self.next_block(world.get().as_mut());
            self.world = Some(world);
        }
        let sample = self.buffer[self.at];
        self.at += 1;
        Some(sample)
    }
}

impl Source for SoundDecoder {
    fn current_span_len(&self) -> Option<usize> {
        // Endless, one channel at one rate.
        None
    }

    fn channels(&self) -> ChannelCount {
        self.channels
    }

    fn sample_rate(&self) -> SampleRate {
        self.sample_rate
    }

    fn total_duration(&self) -> Option<Duration> {
        None
    }
}
