//! Cost of one step on a pinned cloth, measured in one run and reported as ratios against a naive
//! dense kernel (spring-damper + symplectic Euler on `Vec3A` arrays, one thread: the baseline of
//! DESIGN.md §5):
//!
//! - `core`: `mass_spring_core::Model::step` (per-link force, per-mass gather, LeapFrog);
//! - `plugin`: the same model as `PMat`/`Link` entities stepped by `App::update`, 16 steps a
//!   frame (sync-in and write-back once a frame; and, as a baseline in the same run, at every
//!   step with `per_step_components`).
//!
//! `cargo bench -p bevy_mass_spring --no-default-features --bench step [-- SIDE ...]`

use std::hint::black_box;
use std::time::{Duration, Instant};

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_mass_spring::mass_spring_core::{self, Integrator, LinkLaw, Model, Parallelism, Vector};
use bevy_mass_spring::prelude::*;
use glam::Vec3A;

const H: f32 = 1e-3;
const K: f32 = 100.0;
const Z: f32 = 0.01;

/// A side × side cloth: structural and shear links, top row fixed.
struct Cloth {
    positions: Vec<Vec3>,
    fixed: Vec<bool>,
    links: Vec<[u32; 2]>,
}

fn cloth(side: usize) -> Cloth {
    let mut positions = Vec::new();
    let mut fixed = Vec::new();
    for j in 0..side {
        for i in 0..side {
            positions.push(Vec3::new(i as f32 * 0.01, 0.0, j as f32 * 0.01));
            fixed.push(j == 0);
        }
    }
    let id = |i: usize, j: usize| (j * side + i) as u32;
    let mut links = Vec::new();
    for j in 0..side {
        for i in 0..side {
            if i + 1 < side {
                links.push([id(i, j), id(i + 1, j)]);
            }
            if j + 1 < side {
                links.push([id(i, j), id(i, j + 1)]);
            }
            if i + 1 < side && j + 1 < side {
                links.push([id(i, j), id(i + 1, j + 1)]);
                links.push([id(i + 1, j), id(i, j + 1)]);
            }
        }
    }
    Cloth {
        positions,
        fixed,
        links,
    }
}

/// Median seconds per step of `step` over `reps` batches of `steps`.
fn time_per_step(steps: u32, reps: usize, mut step: impl FnMut(u32)) -> f64 {
    step(steps); // warm-up
    let mut samples: Vec<f64> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            step(steps);
            t.elapsed().as_secs_f64() / f64::from(steps)
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    samples[reps / 2]
}

fn naive(c: &Cloth, steps: u32, reps: usize) -> f64 {
    let mut x: Vec<Vec3A> = c.positions.iter().map(|&p| p.into()).collect();
    let mut v = vec![Vec3A::ZERO; x.len()];
    let mut f = vec![Vec3A::ZERO; x.len()];
    let inv_m: Vec<f32> = c
        .fixed
        .iter()
        .map(|&fx| if fx { 0.0 } else { 1.0 })
        .collect();
    let rest: Vec<f32> = c
        .links
        .iter()
        .map(|&[a, b]| c.positions[a as usize].distance(c.positions[b as usize]))
        .collect();
    let g = Vec3A::new(0.0, -9.81, 0.0);
    time_per_step(steps, reps, |n| {
        for _ in 0..n {
            f.iter_mut().for_each(|f| *f = g);
            for (l, &[a, b]) in c.links.iter().enumerate() {
                let (a, b) = (a as usize, b as usize);
                let d = x[b] - x[a];
                let len = d.length();
                let fl = d * (K * (len - rest[l]) / len) + (v[b] - v[a]) * Z;
                f[a] += fl;
                f[b] -= fl;
            }
            for i in 0..x.len() {
                v[i] += f[i] * (H * inv_m[i]);
                x[i] += v[i] * H;
            }
        }
        black_box(&x);
    })
}

fn core_model<V: Vector>(c: &Cloth) -> Model<V> {
    let mut m = Model::new();
    for (&p, &fx) in c.positions.iter().zip(&c.fixed) {
        if fx {
            m.add_fixed(V::from_vec3(p)).unwrap();
        } else {
            m.add_particle(1.0, V::from_vec3(p), V::ZERO).unwrap();
        }
    }
    for &[a, b] in &c.links {
        let rest_length = c.positions[a as usize].distance(c.positions[b as usize]);
        let law = LinkLaw::spring_damper(K, Z, rest_length);
        m.add_link(a, b, law).unwrap();
    }
    m
}

fn core<V: Vector>(c: &Cloth, threads: usize, steps: u32, reps: usize) -> f64 {
    let mut m = core_model::<V>(c);
    let par = Parallelism::with_threads(threads).unwrap();
    let g = Some(V::from_vec3(Vec3::NEG_Y * 9.81));
    time_per_step(steps, reps, |n| {
        for _ in 0..n {
            m.step(H, Integrator::LeapFrog, &par, g);
        }
    })
}

/// Seconds for one stability prediction: at the cloth's own step (Gershgorin suffices), and at
/// a step 100× larger, where it does not and Lanczos runs.
fn predictor(c: &Cloth) -> (f64, f64) {
    let m = core_model::<Vec3A>(c);
    let time = |h: f32| {
        let start = Instant::now();
        let report = mass_spring_core::stability::predict(&m, h, Integrator::LeapFrog);
        black_box(report);
        start.elapsed().as_secs_f64()
    };
    (time(H), time(H * 100.0))
}

/// Steps per frame in the plugin rows: 1 kHz physics in a 64 Hz game.
const STEPS_PER_FRAME: u32 = 16;

/// The cloth as `PMat`/`Link` entities, stepped by `App::update` as a game does:
/// [`STEPS_PER_FRAME`] steps a frame (sync-in, substeps, write-back, the driver and Bevy's own
/// frame). `per_step_components`: components in and out at every step instead of once a frame.
fn plugin(c: &Cloth, threads: usize, per_step_components: bool, frames: u32, reps: usize) -> f64 {
    let mut plugin = MassSpringPlugin3d::default()
        .sample_rate(1.0 / H)
        .threads(threads)
        .headless(STEPS_PER_FRAME);
    if per_step_components {
        plugin = plugin.per_step_components();
    }
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, plugin))
        .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_micros(
            15_625,
        )))
        .insert_resource(Gravity::new(Vec3::NEG_Y * 9.81));
    let world = app.world_mut();
    let ids: Vec<Entity> = c
        .positions
        .iter()
        .zip(&c.fixed)
        .map(|(&p, &fx)| {
            let pmat = if fx {
                PMat::fixed(p)
            } else {
                PMat::particle(1.0, p)
            };
            world.spawn(pmat).id()
        })
        .collect();
    for &[a, b] in &c.links {
        world.spawn(
            Link::spring_damper(ids[a as usize], ids[b as usize])
                .stiffness(K)
                .damping(Z),
        );
    }
    app.update(); // Bevy's first frame runs no fixed step
    let per_frame = time_per_step(frames, reps, |n| {
        for _ in 0..n {
            app.update();
        }
    });
    let steps = app.world().resource::<MassSpringClock>().steps();
    assert!(
        steps >= u64::from(frames * STEPS_PER_FRAME),
        "{steps} steps"
    );
    per_frame / f64::from(STEPS_PER_FRAME)
}

fn main() {
    let sides: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let sides = if sides.is_empty() {
        vec![32, 128, 316]
    } else {
        sides
    };
    println!("| cloth | masses | links | variant | ns/link-step | × naive |");
    println!("| --- | ---: | ---: | --- | ---: | ---: |");
    for side in sides {
        let c = cloth(side);
        let links = c.links.len() as f64;
        let steps = (2_000_000 / c.links.len()).clamp(16, 2000) as u32;
        let frames = steps.div_ceil(STEPS_PER_FRAME);
        let reps = 7;
        let base = naive(&c, steps, reps);
        let rows = [
            ("naive dense, 1 thread", base),
            ("core Vec3, 1 thread", core::<Vec3>(&c, 1, steps, reps)),
            ("core Vec3, 2 threads", core::<Vec3>(&c, 2, steps, reps)),
            ("core Vec3A, 1 thread", core::<Vec3A>(&c, 1, steps, reps)),
            ("core Vec3A, 2 threads", core::<Vec3A>(&c, 2, steps, reps)),
            ("plugin, 1 thread", plugin(&c, 1, false, frames, reps)),
            ("plugin, 2 threads", plugin(&c, 2, false, frames, reps)),
            (
                "plugin, 1 thread, per-step components",
                plugin(&c, 1, true, frames, reps),
            ),
        ];
        let (gershgorin, lanczos) = predictor(&c);
        let rows = rows.into_iter().chain([
            ("stability predictor, Gershgorin only", gershgorin),
            ("stability predictor, Lanczos (80 iterations)", lanczos),
        ]);
        for (name, t) in rows {
            println!(
                "| {side}×{side} | {} | {} | {name} | {:.2} | {:.2} |",
                c.positions.len(),
                c.links.len(),
                t * 1e9 / links,
                t / base
            );
        }
    }
}
