//! Shared helpers for the headless tests: an `App` with `MinimalPlugins`, the plugin, and a
//! manual clock, plus a probe that records a PMat's position after every step.
#![allow(dead_code)]

use std::time::Duration;

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_mass_spring::prelude::*;

/// Host frame length used by the tests: one `FixedUpdate` tick at bevy's default 64 Hz.
pub const FRAME: Duration = Duration::from_micros(15_625);

/// A headless app at `sample_rate` Hz on `threads` threads, stepping from `FixedUpdate`.
pub fn headless_app<V: PhysicsVector>(sample_rate: f32, threads: usize) -> App {
    headless_app_of(
        MassSpringPlugin::<V>::default()
            .sample_rate(sample_rate)
            .threads(threads),
    )
}

/// A headless App with `plugin`, its clock advanced by hand as [`headless_app`]'s.
pub fn headless_app_of<V: PhysicsVector>(plugin: MassSpringPlugin<V>) -> App {
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, plugin))
        .insert_resource(TimeUpdateStrategy::ManualDuration(FRAME));
    app
}

/// Spawns a bundle now and returns its entity.
pub fn spawn(app: &mut App, bundle: impl Bundle) -> Entity {
    app.world_mut().spawn(bundle).id()
}

/// Steps run so far.
pub fn steps(app: &App) -> u64 {
    app.world().resource::<MassSpringClock>().steps()
}

/// Calls `app.update()` until at least `n` physics steps have run.
pub fn run_until(app: &mut App, n: u64) {
    let mut guard = 0;
    while steps(app) < n {
        app.update();
        guard += 1;
        assert!(guard < 10_000_000, "the clock does not advance");
    }
}

/// The positions of one PMat after every step, in step order.
#[derive(Resource)]
pub struct Trace<V: PhysicsVector> {
    pub entity: Entity,
    pub positions: Vec<V>,
}

fn record<V: PhysicsVector>(mut trace: ResMut<Trace<V>>, solver: Res<MassSpringSolver<V>>) {
    if let Some(s) = solver.state(trace.entity) {
        trace.positions.push(s.position);
    }
}

/// Records `entity`'s position after each step (the solver's: within a run of steps the
/// components are written back at its last step only).
pub fn trace<V: PhysicsVector>(app: &mut App, entity: Entity) {
    app.insert_resource(Trace::<V> {
        entity,
        positions: Vec::new(),
    })
    .add_systems(
        MassSpringSchedule,
        record::<V>.after(MassSpringSystems::Substeps),
    );
}

/// The recorded positions.
pub fn traced<V: PhysicsVector>(app: &App) -> &[V] {
    &app.world().resource::<Trace<V>>().positions
}

/// Period, in samples, of an oscillating signal around `center`: the mean spacing of its upward
/// zero crossings, located by linear interpolation.
pub fn measured_period(samples: &[f64], center: f64) -> f64 {
    let mut crossings = Vec::new();
    for i in 0..samples.len() - 1 {
        let (u0, u1) = (samples[i] - center, samples[i + 1] - center);
        if u0 < 0.0 && u1 >= 0.0 {
            crossings.push(i as f64 + u0 / (u0 - u1));
        }
    }
    assert!(
        crossings.len() >= 3,
        "too few oscillations to measure a period"
    );
    (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64
}

/// A hash of every PMat's position and velocity bits, in entity order.
pub fn state_hash<V: PhysicsVector>(app: &mut App) -> u64 {
    let world = app.world_mut();
    let mut states: Vec<(Entity, PMat<V>)> = world
        .query::<(Entity, &PMat<V>)>()
        .iter(world)
        .map(|(e, p)| (e, *p))
        .collect();
    states.sort_by_key(|(e, _)| *e);
    // FNV-1a over the raw bits: stable across runs and platforms.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for (_, p) in states {
        for v in [p.position, p.velocity] {
            for i in 0..V::DIM {
                for byte in v.coord(i).to_bits().to_le_bytes() {
                    h ^= u64::from(byte);
                    h = h.wrapping_mul(0x0100_0000_01b3);
                }
            }
        }
    }
    h
}

/// Runs at least `n` more physics steps.
pub fn run_more(app: &mut App, n: u64) {
    let target = steps(app) + n;
    run_until(app, target);
}

/// Every message of type `M` written so far (messages only live two frames; this keeps them).
#[derive(Resource)]
pub struct Collected<M: Message>(pub Vec<M>);

fn collect<M: Message + Clone>(mut reader: MessageReader<M>, mut out: ResMut<Collected<M>>) {
    out.0.extend(reader.read().cloned());
}

/// Starts collecting messages of type `M` at the end of every frame.
pub fn collect_messages<M: Message + Clone>(app: &mut App) {
    app.insert_resource(Collected::<M>(Vec::new()))
        .add_systems(Last, collect::<M>);
}

/// The messages of type `M` collected so far.
pub fn collected<M: Message + Clone>(app: &App) -> Vec<M> {
    app.world().resource::<Collected<M>>().0.clone()
}

/// Appends the bits of `v`'s coordinates (little-endian): hashes of exact states.
pub fn push_bits<D: bevy_mass_spring::mass_spring_core::Vector>(bytes: &mut Vec<u8>, v: D) {
    for i in 0..D::DIM {
        bytes.extend_from_slice(&v.coord(i).to_bits().to_le_bytes());
    }
}

/// The bits of the solver's first `n` dense states (position, then velocity), in dense order.
pub fn dense_state_bytes<V: PhysicsVector>(app: &App, n: usize) -> Vec<u8> {
    let solver = app.world().resource::<MassSpringSolver<V>>();
    let mut bytes = Vec::new();
    for s in solver.model().masses.state.iter().take(n) {
        push_bits(&mut bytes, s.position);
        push_bits(&mut bytes, s.velocity);
    }
    bytes
}
