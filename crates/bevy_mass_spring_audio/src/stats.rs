//! What the audio thread did, counted without locks: blocks rendered, and *late* blocks — those
//! whose rendering took longer than the sound they hold. A device whose buffer is one block
//! long asks for a block each block period; a block that takes longer than that to make is an
//! underrun (the device plays silence or repeats). So at a buffer of the block's size, late
//! blocks are the underruns; a longer device buffer may hide some of them.

use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};

/// Counters written by the audio thread and read by the game (shared in an `Arc`).
#[derive(Debug, Default)]
pub struct AudioStats {
    blocks: AtomicU64,
    samples: AtomicU64,
    late: AtomicU64,
    /// Bits of the largest load seen (render time over block duration).
    worst_load: AtomicU32,
    /// Bits of the last block's load.
    last_load: AtomicU32,
}

impl AudioStats {
    /// Blocks rendered.
    pub fn blocks(&self) -> u64 {
        self.blocks.load(Ordering::Relaxed)
    }

    /// Samples rendered.
    pub fn samples(&self) -> u64 {
        self.samples.load(Ordering::Relaxed)
    }

    /// Blocks that took longer to render than they last: underruns at a one-block buffer.
    pub fn underruns(&self) -> u64 {
        self.late.load(Ordering::Relaxed)
    }

    /// The largest load seen: a block's render time over its duration (1 is an underrun).
    pub fn worst_load(&self) -> f32 {
        f32::from_bits(self.worst_load.load(Ordering::Relaxed))
    }

    /// The last block's load.
    pub fn last_load(&self) -> f32 {
        f32::from_bits(self.last_load.load(Ordering::Relaxed))
    }

    /// Records a block of `samples` samples lasting `duration` seconds, rendered in `took`.
    pub fn record(&self, samples: usize, took: f64, duration: f64) {
        let load = (took / duration) as f32;
        self.blocks.fetch_add(1, Ordering::Relaxed);
        self.samples.fetch_add(samples as u64, Ordering::Relaxed);
        if load > 1.0 {
            self.late.fetch_add(1, Ordering::Relaxed);
        }
        self.last_load.store(load.to_bits(), Ordering::Relaxed);
        // Only the audio thread writes: a load and a store are enough.
        if load > self.worst_load() {
            self.worst_load.store(load.to_bits(), Ordering::Relaxed);
        }
    }
}
