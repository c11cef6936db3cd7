//! Real-time factors of audio-rate worlds (issue 15): simulated seconds per wall second of a
//! 100-mass string, a 20 × 20 membrane (3D), a 1,000-mass string and the `membrane` example's
//! 20 × 20 drum (1D) at 44.1 kHz on one core, each
//! rendered by `AudioWorld` in 512-sample blocks (what an audio callback asks for), and, for the
//! 100-mass string, the plugin's path of `mass-spring run --wav` — one `App` clock step a
//! sample — in the same run.
//!
//! `cargo bench -p bevy_mass_spring --no-default-features --bench audio`

mod common;

use std::hint::black_box;

use common::{Pass, interleaved};

use bevy::prelude::*;
use bevy_mass_spring::mass_spring_core::audio::{
    AudioWorld, Listen, Signal, drum, drum_mass, membrane, string,
};
use bevy_mass_spring::mass_spring_core::{Integrator, Vector};
use bevy_mass_spring::prelude::*;

const FE: f32 = 44100.0;
const BLOCK: usize = 512;
/// Blocks a call: about a tenth of a simulated second.
const BLOCKS: usize = 9;
/// `Ka = h² k / m` of every link: a 100-mass string's lowest mode near 110 Hz.
const KA: f32 = 0.25;
const MASS: f32 = 1e-3;

fn k() -> f32 {
    KA * MASS * FE * FE
}

fn world<V: Vector>(
    model: bevy_mass_spring::mass_spring_core::Model<V>,
    listened: u32,
) -> AudioWorld<V> {
    let listen = Listen {
        signal: Signal::Displacement {
            mass: listened,
            axis: V::DIM - 1,
        },
        gain: 1.0,
    };
    let (mut world, control) =
        AudioWorld::new(model, FE, Integrator::LeapFrog, vec![listen]).expect("a valid world");
    // Plucked, and left to ring (the control is dropped: nothing more is sent).
    let by = <V as Vector>::from_vec3(Vec3::new(1e-4, 0.0, 1e-4));
    control.send(bevy_mass_spring::mass_spring_core::audio::Command::Pluck { mass: listened, by });
    let mut first = vec![0.0; 1];
    world.render(&mut first);
    world
}

/// Renders `BLOCKS` blocks of `BLOCK` samples.
fn blocks<V: Vector>(world: &mut AudioWorld<V>) {
    let mut out = [0.0f32; BLOCK];
    for _ in 0..BLOCKS {
        world.render(&mut out);
        black_box(&out);
    }
}

/// The 100-mass string as PMat and Link entities, stepped through the plugin one clock step a
/// sample, its middle mass read after each (the `--wav` path).
fn plugin_string(n: usize) -> (App, Entity) {
    let mut app = App::new();
    app.add_plugins(MassSpringPlugin::<f32>::default().sample_rate(FE));
    let world = app.world_mut();
    let spacing = 0.01;
    let mut previous = world.spawn(PMat::fixed(0.0f32)).id();
    let mut middle = previous;
    for i in 1..=n {
        let x = i as f32 * spacing + if i == n / 2 { 1e-4 } else { 0.0 };
        let p = world.spawn(PMat::particle(MASS, x)).id();
        world.spawn(
            Link::spring_damper(previous, p)
                .stiffness(k())
                .damping(1e-4)
                .rest_length(spacing),
        );
        if i == n / 2 {
            middle = p;
        }
        previous = p;
    }
    let end = world.spawn(PMat::fixed((n + 1) as f32 * spacing)).id();
    world.spawn(
        Link::spring_damper(previous, end)
            .stiffness(k())
            .damping(1e-4)
            .rest_length(spacing),
    );
    world.flush();
    bevy_mass_spring::compile::<f32>(world);
    (app, middle)
}

fn main() {
    let mut string_100 = world(string(100, MASS, 0.01, k(), 1e-4), 50);
    let mut membrane_20 = world(membrane(20, MASS, 0.01, k(), 1e-4), 22 * 10 + 10);
    let mut string_1000 = world(string(1000, MASS, 0.01, k(), 1e-4), 500);
    // The `membrane` example's skin: one coordinate a mass, rest-length-0 springs.
    let mut drum_20 = world(drum(20, MASS, k() / 4.0, 1e-4), drum_mass(20, 4, 7));
    let (mut app, middle) = plugin_string(100);
    let names = [
        "100-mass string, AudioWorld",
        "20 x 20 membrane, AudioWorld",
        "1,000-mass string, AudioWorld",
        "20 x 20 drum (1D, the membrane example), AudioWorld",
        "100-mass string, plugin, one App clock step a sample",
    ];
    let mut passes: Vec<Pass> = vec![
        Box::new(|| blocks(&mut string_100)),
        Box::new(|| blocks(&mut membrane_20)),
        Box::new(|| blocks(&mut string_1000)),
        Box::new(|| blocks(&mut drum_20)),
        Box::new(|| {
            let world = app.world_mut();
            for _ in 0..BLOCKS * BLOCK {
                bevy_mass_spring::run_steps(world, 1);
                let solver = world.resource::<MassSpringSolver<f32>>();
                black_box(solver.state(middle));
            }
        }),
    ];
    let results = interleaved(&mut passes, 3, 9);
    let simulated = (BLOCKS * BLOCK) as f64 / f64::from(FE);
    println!("audio-rate worlds at {FE} Hz, LeapFrog, Ka = {KA}, blocks of {BLOCK}; one core");
    println!(
        "{:<55} {:>14} {:>16}",
        "model", "real-time ×", "µs per sample"
    );
    for (name, (seconds, _)) in names.iter().zip(&results) {
        println!(
            "{name:<55} {:>14.1} {:>16.3}",
            simulated / seconds,
            seconds / (BLOCKS * BLOCK) as f64 * 1e6
        );
    }
    println!(
        "the AudioWorld renders the 100-mass string {:.1}× faster than the plugin's per-sample App path (same run)",
        results[4].1
    );
}
