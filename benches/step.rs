//! Cost of one step on a pinned cloth, measured in one run and reported as ratios against a naive
//! dense kernel (spring-damper + symplectic Euler on `Vec3A` arrays, one thread: the baseline of
//! DESIGN.md §5):
//!
//! - `core`: `mass_spring_core::Model::step` (link kernels, scatter or per-mass gather,
//!   LeapFrog), and the same cloth plus one rupture link (a scene pays only for what it uses);
//! - `plugin`: the same model as `PMat`/`Link` entities stepped by `App::update`, 16 steps a
//!   frame (sync-in and write-back once a frame; and, as a baseline in the same run, at every
//!   step with `per_step_components`).
//!
//! The variants are timed in interleaved rounds (one batch each per round, nine rounds) and each
//! ratio is the median of its per-round ratios: a shared host's drift over a run hits every
//! variant of a round alike.
//!
//! `cargo bench -p bevy_mass_spring --no-default-features --bench step [-- SIDE ...]`

mod common;

use std::hint::black_box;
use std::time::{Duration, Instant};

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_mass_spring::mass_spring_core::energy::GravityField;
use bevy_mass_spring::mass_spring_core::{self, Integrator, LinkLaw, Model, Parallelism, Vector};
use bevy_mass_spring::prelude::*;
use glam::{Vec2, Vec3A};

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

/// Advances a variant by `n` steps.
type Stepper<'a> = Box<dyn FnMut(u32) + 'a>;

/// Times every variant in `rounds` interleaved rounds, one batch of `steps` each per round
/// ([`common::interleaved`]); returns, per variant, the median seconds per step and the median
/// ratio to variant 0.
fn interleaved(steppers: &mut [Stepper], steps: u32, rounds: usize) -> Vec<(f64, f64)> {
    let mut passes: Vec<common::Pass> = steppers
        .iter_mut()
        .map(|step| Box::new(move || step(steps)) as common::Pass)
        .collect();
    common::interleaved(&mut passes, 1, rounds)
        .into_iter()
        .map(|(seconds, ratio)| (seconds / f64::from(steps), ratio))
        .collect()
}

fn naive(c: &Cloth) -> Stepper<'_> {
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
    Box::new(move |n| {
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
    core_model_placed(c, V::from_vec3)
}

/// The cloth with each position mapped by `place` (the 2D rows lay it in the x-y plane).
fn core_model_placed<V: Vector>(c: &Cloth, place: impl Fn(Vec3) -> V) -> Model<V> {
    let mut m = Model::new();
    for (&p, &fx) in c.positions.iter().zip(&c.fixed) {
        if fx {
            m.add_fixed(place(p)).unwrap();
        } else {
            m.add_particle(1.0, place(p), V::ZERO).unwrap();
        }
    }
    for &[a, b] in &c.links {
        let rest_length = c.positions[a as usize].distance(c.positions[b as usize]);
        let law = LinkLaw::spring_damper(K, Z, rest_length);
        m.add_link(a, b, law).unwrap();
    }
    m
}

fn core<V: Vector>(c: &Cloth, threads: usize) -> Stepper<'static> {
    core_stepper(core_model::<V>(c), threads)
}

/// The `Vec3A` cloth with the plain groups kept to the four-lane kernel (the same bits).
fn core_four_lanes(c: &Cloth) -> Stepper<'static> {
    let mut m = core_model::<Vec3A>(c);
    m.links.keep_to_four_lanes();
    core_stepper(m, 1)
}

/// The same cloth with one more link, a rupture link that never breaks (a scene that pays for
/// one rupture should pay for one link, not for all).
fn core_with_rupture(c: &Cloth) -> Stepper<'static> {
    let mut m = core_model::<Vec3A>(c);
    let [a, b] = c.links[c.links.len() / 2];
    let rest_length = c.positions[a as usize].distance(c.positions[b as usize]);
    let never = mass_spring_core::BreakThresholds {
        break_distance: 1e6,
        break_force: f32::INFINITY,
    };
    let law = LinkLaw::spring_damper(K, Z, rest_length);
    m.add_conditional_link(a, b, law, mass_spring_core::Activity::Always, Some(never))
        .unwrap();
    core_stepper(m, 1)
}

/// The same cloth in 2D (its x-z plane as the model's x-y, hanging in -y): two coordinates a
/// mass.
fn core_2d(c: &Cloth, threads: usize) -> Stepper<'static> {
    let m = core_model_placed(c, |p| Vec2::new(p.x, p.z));
    core_stepper(m, threads)
}

/// The 2D cloth with the plain groups kept to the four-lane kernel (the same bits).
fn core_2d_four_lanes(c: &Cloth) -> Stepper<'static> {
    let mut m = core_model_placed(c, |p| Vec2::new(p.x, p.z));
    m.links.keep_to_four_lanes();
    core_stepper(m, 1)
}

/// The core on a rayon pool, one job per stage: the baseline the team is measured against.
fn core_rayon(c: &Cloth, threads: usize) -> Stepper<'static> {
    core_on(core_model::<Vec3A>(c), Parallelism::rayon(threads).unwrap())
}

fn core_stepper<V: Vector>(m: Model<V>, threads: usize) -> Stepper<'static> {
    core_on(m, Parallelism::with_threads(threads).unwrap())
}

fn core_on<V: Vector>(mut m: Model<V>, par: Parallelism) -> Stepper<'static> {
    let g = Some(V::from_vec3(Vec3::NEG_Y * 9.81));
    Box::new(move |n| {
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

/// The divergence watch's passes over the masses (`theory.md` §8), timed interleaved with the
/// naive step as the others are: the energy of motion (kinetic and gravity's potential, every
/// step), the work of the active macro-links (only in a step where wind, obstacles or external
/// forces acted), and the kinetic energy alone (the watch before the energy budget).
fn watch_passes(c: &Cloth, steps: u32) -> Vec<(f64, f64)> {
    let g = Some(GravityField {
        acceleration: Vec3A::NEG_Y * 9.81,
        groups: u32::MAX,
    });
    let pass = |f: fn(&Model<Vec3A>, Option<GravityField<Vec3A>>) -> f64| -> Stepper<'static> {
        let m = core_model::<Vec3A>(c);
        Box::new(move |n| {
            for _ in 0..n {
                black_box(f(black_box(&m), g));
            }
        })
    };
    let mut steppers = vec![
        naive(c),
        pass(|m, g| m.masses.motion_energy(g).kinetic),
        pass(|m, g| m.masses.external_work(H, g)),
        pass(|m, _| f64::from(m.kinetic_energy())),
    ];
    interleaved(&mut steppers, steps, 9)
}

/// Steps per frame in the plugin rows: 1 kHz physics in a 64 Hz game.
const STEPS_PER_FRAME: u32 = 16;

/// The cloth as `PMat`/`Link` entities, stepped by `App::update` as a game does:
/// [`STEPS_PER_FRAME`] steps a frame (sync-in, substeps, write-back, the driver and Bevy's own
/// frame). `per_step_components`: components in and out at every step instead of once a frame.
/// `n` steps are `n / 16` frames (a multiple of 16 is asked for).
fn plugin(c: &Cloth, threads: usize, per_step_components: bool) -> Stepper<'static> {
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
    Box::new(move |n| {
        let before = app.world().resource::<MassSpringClock>().steps();
        for _ in 0..n / STEPS_PER_FRAME {
            app.update();
        }
        let ran = app.world().resource::<MassSpringClock>().steps() - before;
        assert_eq!(ran, u64::from(n), "one frame, {STEPS_PER_FRAME} steps");
    })
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let sides: Vec<usize> = args.iter().filter_map(|a| a.parse().ok()).collect();
    // `--csv PATH`: the rows also as CSV, for `mass-spring-lab --perf-csv` (`scripts/perf.sh`).
    let csv_path = args
        .iter()
        .position(|a| a == "--csv")
        .and_then(|i| args.get(i + 1))
        .cloned();
    let mut csv = String::from("side,masses,links,variant,ns_per_link_step,ratio_to_naive\n");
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
        // A multiple of a frame's steps, ≈ 2M link-steps a batch.
        let steps =
            (2_000_000 / c.links.len()).clamp(16, 2000) as u32 / STEPS_PER_FRAME * STEPS_PER_FRAME;
        let names = [
            "naive dense, 1 thread",
            "core Vec3, 1 thread",
            "core Vec3, 2 threads",
            "core Vec3A, 1 thread",
            "core Vec3A, 1 thread, four lanes only (the kernel before the eight-lane one)",
            "core Vec3A, 2 threads",
            "core Vec3A, 2 threads, rayon (one job per stage)",
            "core Vec3A + 1 rupture link, 1 thread",
            "core Vec2 (the cloth in 2D), 1 thread",
            "core Vec2 (the cloth in 2D), 1 thread, four lanes only",
            "core Vec2 (the cloth in 2D), 2 threads",
            "plugin, 1 thread",
            "plugin, 2 threads",
            "plugin, 1 thread, per-step components",
        ];
        let mut steppers: Vec<Stepper> = vec![
            naive(&c),
            core::<Vec3>(&c, 1),
            core::<Vec3>(&c, 2),
            core::<Vec3A>(&c, 1),
            core_four_lanes(&c),
            core::<Vec3A>(&c, 2),
            core_rayon(&c, 2),
            core_with_rupture(&c),
            core_2d(&c, 1),
            core_2d_four_lanes(&c),
            core_2d(&c, 2),
            plugin(&c, 1, false),
            plugin(&c, 2, false),
            plugin(&c, 1, true),
        ];
        let measured = interleaved(&mut steppers, steps, 9);
        drop(steppers);
        // The naive step's median, for the predictor's ratio below.
        let base = measured[0].0;
        for (name, &(t, ratio)) in names.iter().zip(&measured) {
            println!(
                "| {side}×{side} | {} | {} | {name} | {:.2} | {ratio:.2} |",
                c.positions.len(),
                c.links.len(),
                t * 1e9 / links,
            );
            csv.push_str(&format!(
                "{side},{},{},\"{name}\",{:.4},{ratio:.4}\n",
                c.positions.len(),
                c.links.len(),
                t * 1e9 / links,
            ));
        }
        // Memory, from the core's own tables after a step (the link plan built).
        let mut m = core_model::<Vec3A>(&c);
        m.step(H, Integrator::LeapFrog, &Parallelism::Sequential, None);
        let (mass_bytes, link_bytes) = m.table_bytes();
        println!(
            "| {side}×{side} | {} | {} | memory (core Vec3A): {:.1} bytes a mass, {:.1} a link | – | – |",
            c.positions.len(),
            c.links.len(),
            mass_bytes as f64 / c.positions.len() as f64,
            link_bytes as f64 / links,
        );
        // The predictor, in the same units.
        let (gershgorin, lanczos) = predictor(&c);
        for (name, t) in [
            ("stability predictor, Gershgorin only", gershgorin),
            ("stability predictor, Lanczos (80 iterations)", lanczos),
        ] {
            println!(
                "| {side}×{side} | {} | {} | {name} | {:.2} | {:.2} |",
                c.positions.len(),
                c.links.len(),
                t * 1e9 / links,
                t / base
            );
        }
        let watch = watch_passes(&c, steps);
        for (name, &(t, ratio)) in [
            "divergence watch: energy of motion, a step",
            "divergence watch: active macro-links' work, a step",
            "divergence watch before the budget: kinetic energy alone, a step",
        ]
        .iter()
        .zip(&watch[1..])
        {
            println!(
                "| {side}×{side} | {} | {} | {name} | {:.2} | {ratio:.2} |",
                c.positions.len(),
                c.links.len(),
                t * 1e9 / links,
            );
        }
    }
    if let Some(path) = csv_path {
        std::fs::write(&path, csv).expect("write the CSV");
        eprintln!("wrote {path}");
    }
}
