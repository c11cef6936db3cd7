//! What the panel plots, recorded as the world runs: its energy by kind over the last seconds
//! (once a frame), and a listened mass's displacement along an axis at every clock step (for
//! its spectrum, up to `Fe / 2`).

use core::marker::PhantomData;
use std::collections::VecDeque;

use bevy::prelude::*;
use bevy_mass_spring_physics::{Energies, MassSpringClock, MassSpringSolver, PhysicsVector};
use mass_spring_core::spectrum::Spectrum;

/// One point of the energy plot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnergySample {
    /// Simulated time, s.
    pub t: f64,
    /// The energies then.
    pub energies: Energies,
}

/// The world's energy over the last [`EnergyHistory::window`] seconds of simulated time.
#[derive(Resource)]
pub struct EnergyHistory<V: PhysicsVector> {
    /// Seconds kept.
    pub window: f64,
    samples: VecDeque<EnergySample>,
    marker: PhantomData<fn() -> V>,
}

impl<V: PhysicsVector> Default for EnergyHistory<V> {
    fn default() -> Self {
        EnergyHistory {
            window: 10.0,
            samples: VecDeque::new(),
            marker: PhantomData,
        }
    }
}

impl<V: PhysicsVector> EnergyHistory<V> {
    /// The samples, oldest first.
    pub fn samples(&self) -> impl ExactSizeIterator<Item = &EnergySample> {
        self.samples.iter()
    }

    /// Adds a sample at `t`, dropping those older than the window; a `t` before the last one
    /// (a reset) starts over.
    pub fn push(&mut self, t: f64, energies: Energies) {
        if self.samples.back().is_some_and(|s| s.t > t) {
            self.samples.clear();
        }
        if self.samples.back().is_some_and(|s| s.t == t) {
            return;
        }
        self.samples.push_back(EnergySample { t, energies });
        while self.samples.front().is_some_and(|s| s.t < t - self.window) {
            self.samples.pop_front();
        }
    }
}

pub(crate) fn record_energy<V: PhysicsVector>(
    solver: Res<MassSpringSolver<V>>,
    clock: Res<MassSpringClock>,
    mut history: ResMut<EnergyHistory<V>>,
) {
    history.push(clock.simulated_seconds(), solver.energies());
}

/// Samples kept of the listened mass: a power of two (a spectrum's length).
pub const LISTENED_SAMPLES: usize = 4096;

/// The mass whose displacement the panel shows the spectrum of (a resource; set `entity`).
#[derive(Resource)]
pub struct ListenedMass<V: PhysicsVector> {
    /// The PMat listened to.
    pub entity: Option<Entity>,
    /// Its axis, 0, 1 or 2.
    pub axis: usize,
    listening: Option<Entity>,
    samples: VecDeque<f32>,
    /// The clock's `Fe` when the samples were taken (a change starts over).
    sample_rate: f32,
    marker: PhantomData<fn() -> V>,
}

impl<V: PhysicsVector> Default for ListenedMass<V> {
    fn default() -> Self {
        ListenedMass {
            entity: None,
            axis: 0,
            listening: None,
            samples: VecDeque::with_capacity(LISTENED_SAMPLES),
            sample_rate: 0.0,
            marker: PhantomData,
        }
    }
}

impl<V: PhysicsVector> ListenedMass<V> {
    /// The samples taken so far (at most [`LISTENED_SAMPLES`]), oldest first: the mass's
    /// coordinate along `axis` after each clock step.
    pub fn samples(&self) -> impl ExactSizeIterator<Item = &f32> {
        self.samples.iter()
    }

    /// The spectrum of the samples, their mean removed (the rest position would swamp the
    /// lowest bins); `None` before 64 samples.
    pub fn spectrum(&self) -> Option<Spectrum> {
        if self.samples.len() < 64 {
            return None;
        }
        let mean = self.samples.iter().sum::<f32>() / self.samples.len() as f32;
        let x: Vec<f32> = self.samples.iter().map(|s| s - mean).collect();
        Some(Spectrum::of(&x, self.sample_rate))
    }
}

/// After each clock step's substeps: the listened mass's coordinate.
pub(crate) fn record_listened<V: PhysicsVector>(
    solver: Res<MassSpringSolver<V>>,
    clock: Res<MassSpringClock>,
    mut listened: ResMut<ListenedMass<V>>,
) {
    let listened = &mut *listened;
    if listened.listening != listened.entity || listened.sample_rate != clock.sample_rate {
        listened.samples.clear();
        listened.listening = listened.entity;
        listened.sample_rate = clock.sample_rate;
    }
    let Some(state) = listened.entity.and_then(|e| solver.state(e)) else {
        return;
    };
    if listened.axis >= V::DIM {
        return;
    }
    if listened.samples.len() == LISTENED_SAMPLES {
        listened.samples.pop_front();
    }
    listened
        .samples
        .push_back(state.position.coord(listened.axis));
}
