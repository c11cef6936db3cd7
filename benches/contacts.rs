//! Inter-particle contacts in 2D: cost of one contact pass (hash build + gather) for 10k, 100k
//! and 1M particles with the grid, and for up to 20k with brute force, in one run. The grid's
//! cost per particle should stay flat from 10k to 1M.
//!
//! `cargo bench -p bevy_mass_spring --no-default-features --bench contacts`

use std::time::Instant;

use bevy_mass_spring::mass_spring_core::macro_links::{
    ContactGrid, ContactLaw, brute_force_contacts,
};
use bevy_mass_spring::mass_spring_core::{Model, Parallelism};
use glam::Vec2;

/// `n` particles of radius 0.5 on a jittered square lattice of spacing 0.9 (a settled pile: about
/// four contacts each), in a deterministic order.
fn pile(n: usize) -> Model<Vec2> {
    let side = (n as f64).sqrt().ceil() as usize;
    let mut m = Model::new();
    let mut seed = 1u64;
    let mut jitter = || {
        seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
        ((seed >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 0.1
    };
    for k in 0..n {
        let (i, j) = (k % side, k / side);
        let p = Vec2::new(i as f32 * 0.9 + jitter(), j as f32 * 0.9 + jitter());
        let idx = m.add_particle(1.0, p, Vec2::ZERO).unwrap() as usize;
        m.masses.radius[idx] = 0.5;
    }
    m
}

fn median(mut f: impl FnMut() -> f64, reps: usize) -> f64 {
    f();
    let mut t: Vec<f64> = (0..reps).map(|_| f()).collect();
    t.sort_by(f64::total_cmp);
    t[reps / 2]
}

fn main() {
    let law = ContactLaw {
        stiffness: 1e4,
        damping: 1.0,
    };
    println!("| particles | method | threads | ms/step | ns/particle | pairs tested/particle |");
    println!("| ---: | --- | ---: | ---: | ---: | ---: |");
    for n in [10_000usize, 20_000, 100_000, 1_000_000] {
        for threads in [1usize, 2] {
            let par = Parallelism::with_threads(threads).unwrap();
            let mut m = pile(n);
            let mut grid = ContactGrid::new();
            let reps = if n >= 1_000_000 { 5 } else { 15 };
            let t = median(
                || {
                    let start = Instant::now();
                    grid.apply(&mut m.masses, law, u32::MAX, None, &par);
                    start.elapsed().as_secs_f64()
                },
                reps,
            );
            println!(
                "| {n} | grid | {threads} | {:.3} | {:.1} | {:.1} |",
                t * 1e3,
                t * 1e9 / n as f64,
                grid.candidates as f64 / n as f64
            );
            if n <= 20_000 {
                let t = median(
                    || {
                        let start = Instant::now();
                        brute_force_contacts(&mut m.masses, law, u32::MAX, None, &par);
                        start.elapsed().as_secs_f64()
                    },
                    3,
                );
                println!(
                    "| {n} | brute force | {threads} | {:.3} | {:.1} | {} |",
                    t * 1e3,
                    t * 1e9 / n as f64,
                    n - 1
                );
            }
        }
    }
}
