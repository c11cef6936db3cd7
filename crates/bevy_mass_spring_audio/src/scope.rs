//! What the game sees of a world that runs on the audio thread, without locks: the last samples
//! it made (a ring, for a live spectrum or an oscilloscope) and where its masses were at the
//! end of the last block (for drawing). The audio thread writes atomics and never waits; the
//! game reads them whenever it likes — a read may mix two blocks, which a picture forgives.

use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};

/// Samples kept for the game: a power of two (a spectrum's length).
pub const SCOPE_SAMPLES: usize = 8192;

/// The audio thread's picture of its world, shared in an `Arc`.
#[derive(Debug)]
pub struct AudioScope {
    ring: Box<[AtomicU32]>,
    written: AtomicU64,
    coords: Box<[AtomicU32]>,
    dim: usize,
}

impl AudioScope {
    /// A scope for `masses` masses of `dim` coordinates.
    pub fn new(masses: usize, dim: usize) -> Self {
        AudioScope {
            ring: (0..SCOPE_SAMPLES).map(|_| AtomicU32::new(0)).collect(),
            written: AtomicU64::new(0),
            coords: (0..masses * dim).map(|_| AtomicU32::new(0)).collect(),
            dim,
        }
    }

    /// Masses it shows.
    pub fn masses(&self) -> usize {
        self.coords.len() / self.dim.max(1)
    }

    /// Samples written since the world started.
    pub fn written(&self) -> u64 {
        self.written.load(Ordering::Acquire)
    }

    /// Appends a block's samples (the audio thread).
    pub fn push(&self, samples: &[f32]) {
        let mut at = self.written.load(Ordering::Relaxed);
        for &s in samples {
            self.ring[at as usize % SCOPE_SAMPLES].store(s.to_bits(), Ordering::Relaxed);
            at += 1;
        }
        self.written.store(at, Ordering::Release);
    }

    /// Sets coordinate `axis` of mass `mass` (the audio thread).
    pub fn set_coord(&self, mass: usize, axis: usize, value: f32) {
        if let Some(c) = self.coords.get(mass * self.dim + axis) {
            c.store(value.to_bits(), Ordering::Relaxed);
        }
    }

    /// Coordinate `axis` of mass `mass` at the end of the last block.
    pub fn coord(&self, mass: usize, axis: usize) -> f32 {
        self.coords
            .get(mass * self.dim + axis)
            .map_or(0.0, |c| f32::from_bits(c.load(Ordering::Relaxed)))
    }

    /// The last `out.len()` samples (at most [`SCOPE_SAMPLES`]), oldest first; zeros before the
    /// world's first sample.
    pub fn last_samples(&self, out: &mut [f32]) {
        let n = out.len().min(SCOPE_SAMPLES);
        let end = self.written();
        for (k, slot) in out[..n].iter_mut().enumerate() {
            let t = end as i64 - n as i64 + k as i64;
            *slot = if t < 0 {
                0.0
            } else {
                f32::from_bits(self.ring[t as usize % SCOPE_SAMPLES].load(Ordering::Relaxed))
            };
        }
    }
}
