//! What sleeping saves (issue 14): 50 settled ropes and one swinging, through `App::update`, with
//! [`SleepSettings`] (the 50 asleep) against the same scene all awake, and the swinging rope
//! alone — the floor. Each rope is 100 masses of 10 g on spring-dampers, hung from its own
//! hook in 3D under gravity at 1 kHz, 16 steps a frame, one thread.
//!
//! `cargo bench -p bevy_mass_spring --no-default-features --bench sleep`

mod common;

use common::{Pass, interleaved};

use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

const ROPES: usize = 50;
const MASSES: usize = 100;
const STEPS_PER_FRAME: u32 = 16;
const G: f32 = 9.81;
const M: f32 = 0.01;
const K: f32 = 400.0;
const L0: f32 = 0.02;

fn app(sleeping: bool) -> App {
    let mut app = common::headless_app::<Vec3>(STEPS_PER_FRAME);
    app.insert_resource(Gravity::new(Vec3::NEG_Y * G));
    if sleeping {
        app.insert_resource(SleepSettings::default());
    }
    app
}

/// A rope hung from a hook at `x`: at rest where it hangs (each link stretched by the weight
/// below it), or straight out at 60° to swing.
fn rope(app: &mut App, x: f32, swinging: bool) {
    let world = app.world_mut();
    let mut above = world.spawn(PMat::fixed(Vec3::new(x, 0.0, 0.0))).id();
    let mut p = Vec3::new(x, 0.0, 0.0);
    let along = if swinging {
        Vec3::new(60f32.to_radians().sin(), -60f32.to_radians().cos(), 0.0)
    } else {
        Vec3::NEG_Y
    };
    for i in 0..MASSES {
        let stretch = if swinging {
            0.0
        } else {
            (MASSES - i) as f32 * M * G / K
        };
        p += along * (L0 + stretch);
        let mass = world.spawn(PMat::particle(M, p)).id();
        world.spawn(
            Link::spring_damper(above, mass)
                .stiffness(K)
                .damping(if swinging { 0.0005 } else { 0.05 })
                .rest_length(L0),
        );
        above = mass;
    }
}

fn scene(sleeping: bool, settled: usize) -> App {
    let mut app = app(sleeping);
    for r in 0..settled {
        rope(&mut app, 0.5 * r as f32, false);
    }
    rope(&mut app, -1.0, true);
    // Long enough for the settled ropes to fall asleep (half a second calm).
    for _ in 0..200 {
        app.update();
    }
    app
}

fn main() {
    let mut awake = scene(false, ROPES);
    let mut sleeping = scene(true, ROPES);
    let mut alone = scene(false, 0);
    let solver = sleeping.world().resource::<MassSpringSolver<Vec3>>();
    let (asleep_masses, asleep_links) = solver.sleeping_counts();
    let awake_masses = solver.model().masses.len();
    if asleep_masses != ROPES * MASSES {
        println!("not every settled rope sleeps: {asleep_masses} masses asleep");
    }
    let swinging = alone.world().resource::<MassSpringSolver<Vec3>>();
    let speed = swinging.model().masses.state[MASSES].velocity.length();
    assert!(speed > 0.1, "the free rope swings ({speed} m/s)");
    println!(
        "{ROPES} settled ropes + 1 swinging, {MASSES} masses each: {asleep_masses} masses and \
         {asleep_links} links asleep, {awake_masses} masses in the tables (the hooks and the \
         swinging rope)"
    );
    let mut passes: Vec<Pass> = vec![
        Box::new(move || awake.update()),
        Box::new(move || sleeping.update()),
        Box::new(move || alone.update()),
    ];
    let results = interleaved(&mut passes, 20, 9);
    println!("| variant | µs/step | × all awake |");
    println!("| --- | ---: | ---: |");
    for (label, (seconds, ratio)) in [
        "all awake (no SleepSettings)",
        "50 asleep (SleepSettings::default())",
        "the swinging rope alone",
    ]
    .into_iter()
    .zip(results)
    {
        println!(
            "| {label} | {:.2} | {ratio:.3} |",
            seconds * 1e6 / f64::from(STEPS_PER_FRAME)
        );
    }
}
