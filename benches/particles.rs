//! The `particles` example's scene without a window: where a plugin step's time goes in a small
//! scene of grains in contact (issue 10 asked why its HUD showed ≈ 860 ns per grain against the
//! ≈ 90 ns per particle of `benches/contacts.rs`).
//!
//! 2D at 1 kHz, 16 steps a frame: 2,000 grains of radius 1.5 cm poured six every 20 ms into a
//! box of three planes, contacts `k = 1000`, `z = 0.3`, gravity. Two phases:
//!
//! 1. **The pour** (6.7 s simulated): the plugin's mean step time and the rebuilds it causes
//!    (every poured row is a topology change);
//! 2. **Settled** (all grains in): the plugin's step through `App::update` against the core's
//!    stages run by hand on the same model — gravity, contacts, ground, LeapFrog — in nine
//!    interleaved rounds, as a ratio, and a 10-mass rope's step: the plugin's fixed cost.
//!
//! `cargo bench -p bevy_mass_spring --no-default-features --bench particles`

mod common;

use std::hint::black_box;
use std::time::Instant;

use common::{Pass, interleaved};

use bevy::prelude::*;
use bevy_mass_spring::mass_spring_core::macro_links::{
    ContactGrid, ContactLaw, HalfSpace, PlaneContact, apply_gravity, apply_plane_contacts,
};
use bevy_mass_spring::mass_spring_core::{Integrator, Model, Parallelism};
use bevy_mass_spring::prelude::*;

const GRAINS: usize = 2000;
const SPOUT_WIDTH: usize = 6;
const RADIUS: f32 = 0.015;
const MASS: f32 = 0.01;
const HALF_WIDTH: f32 = 0.9;
const STEPS_PER_FRAME: u32 = 16;
/// The sample rate of `common::headless_app`.
const FE: f32 = 1000.0;

fn app() -> App {
    common::headless_app::<Vec2>(STEPS_PER_FRAME)
}

/// The example's scene, poured: returns the App, the wall seconds per step of the pour and the
/// rebuilds it caused.
fn poured() -> (App, f64, u64, u64) {
    let mut app = app();
    app.insert_resource(Gravity::new(Vec2::new(0.0, -9.81)))
        .insert_resource(Contacts::new(1000.0, 0.3))
        .insert_resource(
            Ground::floor(0.0, 2000.0, 0.5)
                .with_plane(Vec2::X, -HALF_WIDTH)
                .with_plane(Vec2::NEG_X, -HALF_WIDTH),
        );
    let (mut poured, mut next, mut steps) = (0, 0.0, 0u64);
    let start = Instant::now();
    while poured < GRAINS {
        let t = app
            .world()
            .resource::<MassSpringClock>()
            .simulated_seconds();
        while poured < GRAINS && t >= next {
            for k in 0..SPOUT_WIDTH.min(GRAINS - poured) {
                let x = -0.5 + 2.3 * RADIUS * k as f32;
                app.world_mut().spawn(
                    PMat::particle(MASS, Vec2::new(x, 1.05))
                        .with_velocity(Vec2::new(1.2, -1.5))
                        .with_radius(RADIUS),
                );
                poured += 1;
            }
            next += 0.02;
        }
        app.update();
        steps += u64::from(STEPS_PER_FRAME);
    }
    let seconds = start.elapsed().as_secs_f64() / steps as f64;
    let rebuilds = app.world().resource::<MassSpringSolver<Vec2>>().rebuilds();
    // Let the last rows land.
    for _ in 0..100 {
        app.update();
    }
    (app, seconds, rebuilds, steps)
}

/// The core's stages on `model`, one frame (16 steps): what the plugin runs, by hand.
fn core_frame(mut model: Model<Vec2>) -> Pass<'static> {
    let par = Parallelism::Sequential;
    let mut grid = ContactGrid::new();
    let contact = ContactLaw {
        stiffness: 1000.0,
        damping: 0.3,
    };
    let planes = [
        HalfSpace {
            normal: Vec2::Y,
            offset: 0.0,
        },
        HalfSpace {
            normal: Vec2::X,
            offset: -HALF_WIDTH,
        },
        HalfSpace {
            normal: Vec2::NEG_X,
            offset: -HALF_WIDTH,
        },
    ];
    let ground = PlaneContact {
        stiffness: 2000.0,
        damping: 0.5,
        friction: 0.0,
    };
    let h = 1.0 / FE;
    Box::new(move || {
        for _ in 0..STEPS_PER_FRAME {
            model.clear_forces(&par);
            apply_gravity(&mut model.masses, Vec2::new(0.0, -9.81), u32::MAX, &par);
            grid.apply(&mut model.masses, contact, u32::MAX, None, &par);
            apply_plane_contacts(&mut model.masses, &planes, ground, u32::MAX, &par);
            model.distribute_link_forces(&par);
            Integrator::LeapFrog.integrate_pass(&mut model, 0, h, &par);
        }
        black_box(&model.masses.state);
    })
}

fn main() {
    let (mut app, pour_seconds, rebuilds, pour_steps) = poured();
    let model = app
        .world()
        .resource::<MassSpringSolver<Vec2>>()
        .model()
        .clone();
    assert_eq!(model.masses.len(), GRAINS);
    println!("| phase | variant | µs/step | ns/grain-step | × core |");
    println!("| --- | --- | ---: | ---: | ---: |");
    println!(
        "| pour ({pour_steps} steps, {rebuilds} rebuilds) | plugin, 1 thread | {:.1} | {:.0} | – |",
        pour_seconds * 1e6,
        pour_seconds * 1e9 / GRAINS as f64,
    );

    // The 10-mass rope: the fixed cost of a plugin step.
    let mut rope = app_rope();
    let mut steppers: Vec<Pass> = vec![
        core_frame(model),
        Box::new(move || app.update()),
        Box::new(move || rope.update()),
    ];
    let results = interleaved(&mut steppers, 20, 9);
    let per_step = |s: f64| s / f64::from(STEPS_PER_FRAME);
    for ((label, grains), (seconds, ratio)) in [
        ("core stages by hand, 1 thread", GRAINS),
        ("plugin, 1 thread", GRAINS),
        ("a 10-mass rope, plugin, 1 thread (its fixed cost)", 10),
    ]
    .into_iter()
    .zip(results)
    {
        println!(
            "| settled | {label} | {:.2} | {:.0} | {ratio:.2} |",
            per_step(seconds) * 1e6,
            per_step(seconds) * 1e9 / grains as f64,
        );
    }
}

/// A 10-mass rope hanging from a fixed point, spring-dampers, gravity.
fn app_rope() -> App {
    let mut app = app();
    app.insert_resource(Gravity::new(Vec2::new(0.0, -9.81)));
    let world = app.world_mut();
    let mut prev = world.spawn(PMat::fixed(Vec2::ZERO)).id();
    for i in 1..10 {
        let next = world
            .spawn(PMat::particle(0.01, Vec2::new(0.05 * i as f32, 0.0)))
            .id();
        world.spawn(
            Link::spring_damper(prev, next)
                .stiffness(50.0)
                .damping(0.01),
        );
        prev = next;
    }
    app.update();
    app
}
