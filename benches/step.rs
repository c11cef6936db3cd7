//! Cost of one step of a mass-spring net, measured in one run and reported as ratios against a
//! naive dense kernel (spring-damper + symplectic Euler on `Vec3A` arrays, one thread: the
//! baseline of DESIGN.md §5). Three nets (`--scene`): a pinned cloth (the default, with every
//! variant below), a rope pinned at both ends, and a 3D lattice of rupture links (checked at
//! every step; none breaks within the run, so every variant keeps the same model):
//!
//! - `core`: `mass_spring_core::Model::step` (link kernels, scatter or per-mass gather,
//!   LeapFrog), and the same cloth plus one rupture link (a scene pays only for what it uses);
//! - `plugin`: the same model as `PMat`/`Link` entities stepped by `App::update`, 16 steps a
//!   frame (sync-in and write-back once a frame; and, as a baseline in the same run, at every
//!   step with `per_step_components`);
//! - `in wind`: the cloth as a flag in a gusting wind, whose forces start each pass with the
//!   weights (in the core's fused step, the plugin's too);
//! - `+ the watch's energy`: the core step with the divergence watch's energy of motion after it
//!   (what the plugin adds), summed as the step integrates (or, before, in a pass of its own);
//! - `2 threads' ceiling`: the net's two halves as two models stepped at once, one a thread,
//!   sharing nothing — what the host's two cores give, against which the two-thread rows read;
//! - `graph colouring`: the cloth's links by colour, a barrier a colour, the naive loop's force
//!   (`common/colouring.rs`): the other way to split the links over threads.
//!
//! The variants are timed in interleaved rounds (one batch each per round, nine rounds) and each
//! ratio is the median of its per-round ratios: a shared host's drift over a run hits every
//! variant of a round alike.
//!
//! `cargo bench -p bevy_mass_spring --no-default-features --bench step [-- [--scene
//! cloth|rope|lattice] SIZE ... [--csv PATH] [--only TEXT] [--rounds N]]` (SIZE: the cloth's or
//! the lattice's side, the rope's masses; `--only` keeps the variants whose name contains TEXT, or
//! is TEXT without a final `$`, or either for any of several TEXTs between `|`; `--rounds`, nine
//! by default, for a profile)

#[path = "common/colouring.rs"]
mod colouring;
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

/// A net's plain tables, from which every variant builds its own model.
struct Net {
    positions: Vec<Vec3>,
    fixed: Vec<bool>,
    links: Vec<[u32; 2]>,
    /// Every link a rupture link breaking past this length (m), or none.
    break_distance: Option<f32>,
}

impl Net {
    /// The side of a square cloth.
    fn side(&self) -> usize {
        self.positions.len().isqrt()
    }
}

/// Spacing of the nets' masses at rest (m).
const SPACING: f32 = 0.01;

/// A side × side cloth: structural and shear links, top row fixed. Its links run row by row,
/// a kind at a time — along the row, down, both diagonals — so that eight links in a row join
/// eight consecutive masses to eight consecutive masses (a run, read from the state's columns).
fn cloth(side: usize) -> Net {
    let id = |i: usize, j: usize| (j * side + i) as u32;
    let mut links = Vec::new();
    for j in 0..side {
        links.extend((0..side - 1).map(|i| [id(i, j), id(i + 1, j)]));
        if j + 1 < side {
            links.extend((0..side).map(|i| [id(i, j), id(i, j + 1)]));
            links.extend((0..side - 1).map(|i| [id(i, j), id(i + 1, j + 1)]));
            links.extend((0..side - 1).map(|i| [id(i + 1, j), id(i, j + 1)]));
        }
    }
    Net {
        links,
        ..cloth_mass_by_mass(side)
    }
}

/// The same cloth with its links mass by mass (each mass's four links in turn: along the row,
/// down, the diagonal, the anti-diagonal from its neighbour): the order of the bench before the
/// runs, where no eight links form a run.
fn cloth_mass_by_mass(side: usize) -> Net {
    let mut positions = Vec::new();
    let mut fixed = Vec::new();
    for j in 0..side {
        for i in 0..side {
            positions.push(Vec3::new(i as f32, 0.0, j as f32) * SPACING);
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
    Net {
        positions,
        fixed,
        links,
        break_distance: None,
    }
}

/// A rope of `masses` masses along x, both ends fixed.
fn rope(masses: usize) -> Net {
    Net {
        positions: (0..masses)
            .map(|i| Vec3::new(i as f32 * SPACING, 0.0, 0.0))
            .collect(),
        fixed: (0..masses).map(|i| i == 0 || i + 1 == masses).collect(),
        links: (1..masses as u32).map(|i| [i - 1, i]).collect(),
        break_distance: None,
    }
}

/// A side³ lattice hanging from its top face: links along the three axes and both diagonals of
/// each face square, every one a rupture link checked at every step. Its limit, 100 m, is never
/// reached within a run (the bench's springs are soft: the top links stretch by metres), so every
/// variant keeps the same model and pays for the check, not for a changing topology.
fn lattice(side: usize) -> Net {
    let id = |i: usize, j: usize, k: usize| ((k * side + j) * side + i) as u32;
    let (mut positions, mut fixed) = (Vec::new(), Vec::new());
    for k in 0..side {
        for j in 0..side {
            for i in 0..side {
                positions.push(Vec3::new(i as f32, j as f32, k as f32) * SPACING);
                fixed.push(j + 1 == side);
            }
        }
    }
    let mut links = Vec::new();
    for k in 0..side {
        for j in 0..side {
            for i in 0..side {
                let (x, y, z) = (i + 1 < side, j + 1 < side, k + 1 < side);
                if x {
                    links.push([id(i, j, k), id(i + 1, j, k)]);
                }
                if y {
                    links.push([id(i, j, k), id(i, j + 1, k)]);
                }
                if z {
                    links.push([id(i, j, k), id(i, j, k + 1)]);
                }
                if x && y {
                    links.push([id(i, j, k), id(i + 1, j + 1, k)]);
                    links.push([id(i + 1, j, k), id(i, j + 1, k)]);
                }
                if y && z {
                    links.push([id(i, j, k), id(i, j + 1, k + 1)]);
                    links.push([id(i, j + 1, k), id(i, j, k + 1)]);
                }
                if x && z {
                    links.push([id(i, j, k), id(i + 1, j, k + 1)]);
                    links.push([id(i + 1, j, k), id(i, j, k + 1)]);
                }
            }
        }
    }
    Net {
        positions,
        fixed,
        links,
        break_distance: Some(100.0),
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

fn naive(c: &Net) -> Stepper<'_> {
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
    let mut broken = vec![false; c.links.len()];
    Box::new(move |n| {
        for _ in 0..n {
            f.iter_mut().for_each(|f| *f = g);
            if let Some(limit) = c.break_distance {
                // A rupture link: checked first, gone once past its limit.
                for (l, &[a, b]) in c.links.iter().enumerate() {
                    let (a, b) = (a as usize, b as usize);
                    let d = x[b] - x[a];
                    let len = d.length();
                    broken[l] |= len > limit;
                    if broken[l] {
                        continue;
                    }
                    let fl = d * (K * (len - rest[l]) / len) + (v[b] - v[a]) * Z;
                    f[a] += fl;
                    f[b] -= fl;
                }
            } else {
                for (l, &[a, b]) in c.links.iter().enumerate() {
                    let (a, b) = (a as usize, b as usize);
                    let d = x[b] - x[a];
                    let len = d.length();
                    let fl = d * (K * (len - rest[l]) / len) + (v[b] - v[a]) * Z;
                    f[a] += fl;
                    f[b] -= fl;
                }
            }
            for i in 0..x.len() {
                v[i] += f[i] * (H * inv_m[i]);
                x[i] += v[i] * H;
            }
        }
        black_box(&x);
    })
}

/// The naive loop of [`naive`] in 1D: the net laid along x (`f32` positions, the length `|Δ|`,
/// no square root), no gravity (it acts along y). The baseline of the 1D rows.
fn naive_1d(c: &Net) -> Stepper<'_> {
    let mut x: Vec<f32> = c.positions.iter().map(|p| p.x).collect();
    let mut v = vec![0.0_f32; x.len()];
    let mut f = vec![0.0_f32; x.len()];
    let inv_m: Vec<f32> = c
        .fixed
        .iter()
        .map(|&fx| if fx { 0.0 } else { 1.0 })
        .collect();
    let rest: Vec<f32> = c
        .links
        .iter()
        .map(|&[a, b]| (c.positions[b as usize].x - c.positions[a as usize].x).abs())
        .collect();
    Box::new(move |n| {
        for _ in 0..n {
            f.iter_mut().for_each(|f| *f = 0.0);
            for (l, &[a, b]) in c.links.iter().enumerate() {
                let (a, b) = (a as usize, b as usize);
                let d = x[b] - x[a];
                let len = d.abs();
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

fn core_model<V: Vector>(c: &Net) -> Model<V> {
    core_model_placed(c, V::from_vec3)
}

/// The cloth with each position mapped by `place` (the 2D rows lay it in the x-y plane).
fn core_model_placed<V: Vector>(c: &Net, place: impl Fn(Vec3) -> V) -> Model<V> {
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
        match c.break_distance {
            None => m.add_link(a, b, law).unwrap(),
            Some(break_distance) => {
                let thresholds = mass_spring_core::BreakThresholds {
                    break_distance,
                    break_force: f32::INFINITY,
                };
                let always = mass_spring_core::Activity::Always;
                m.add_conditional_link(a, b, law, always, Some(thresholds))
                    .unwrap()
            }
        };
    }
    m
}

fn core<V: Vector>(c: &Net, threads: usize) -> Stepper<'static> {
    core_stepper(core_model::<V>(c), threads)
}

/// The `Vec3A` cloth with the plain groups kept to the four-lane kernel (the same bits).
fn core_four_lanes(c: &Net) -> Stepper<'static> {
    let mut m = core_model::<Vec3A>(c);
    m.links.keep_to_four_lanes();
    core_stepper(m, 1)
}

/// The same cloth with one more link, a rupture link that never breaks (a scene that pays for
/// one rupture should pay for one link, not for all).
fn core_with_rupture(c: &Net) -> Stepper<'static> {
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

/// The same net in 2D (its x-z plane as the model's x-y, hanging in -y: the cloth, or the rope
/// along x): two coordinates a mass.
fn core_2d(c: &Net, threads: usize) -> Stepper<'static> {
    let m = core_model_placed(c, |p| Vec2::new(p.x, p.z));
    core_stepper(m, threads)
}

/// The core on two threads with each member making three passes over its share instead of
/// sweeping it (`Model::keep_region_in_passes`, the same bits).
fn core_region_in_passes<V: Vector>(mut m: Model<V>) -> Stepper<'static> {
    m.keep_region_in_passes();
    core_stepper(m, 2)
}

/// The 2D cloth with the plain groups kept to the four-lane kernel (the same bits).
fn core_2d_four_lanes(c: &Net) -> Stepper<'static> {
    let mut m = core_model_placed(c, |p| Vec2::new(p.x, p.z));
    m.links.keep_to_four_lanes();
    core_stepper(m, 1)
}

/// The `Vec3A` core with its stages apart: the clear and gravity as two passes, one region a
/// stage on several threads (the baseline of the fused step, the same bits).
fn core_apart(c: &Net, threads: usize) -> Stepper<'static> {
    let mut m = core_model::<Vec3A>(c);
    m.keep_stages_apart();
    core_stepper(m, threads)
}

/// The `Vec3A` core on one thread in three passes — weights, links, integration — instead of
/// the sweep (its baseline, the same bits).
fn core_three_passes(c: &Net) -> Stepper<'static> {
    let mut m = core_model::<Vec3A>(c);
    m.keep_to_three_passes();
    core_stepper(m, 1)
}

/// How the forces of drag and a floor are set in [`core_with_drag_and_floor`].
#[derive(Clone, Copy, PartialEq)]
enum FieldRow {
    /// In the sweep, with the weights, eight masses at a time.
    Fused,
    /// In the sweep, mass by mass (before the eight lanes).
    FusedMassByMass,
    /// A pass over the masses for each macro-link (before the fusion).
    PassEach,
}

/// The core on one thread with drag and a floor just under the cloth besides gravity (the
/// cloth's positions mapped by `place`: in 2D, hanging in the x-y plane): their forces set with
/// the weights in the sweep (a `MassField`), eight masses at a time or mass by mass; or, as
/// before, a pass over the masses for each (the clear and gravity, the drag, the floor), then
/// the links and the integration.
fn core_with_drag_and_floor<V: Vector>(
    c: &Net,
    row: FieldRow,
    place: impl Fn(Vec3) -> V,
) -> Stepper<'static> {
    let fused = row != FieldRow::PassEach;
    use mass_spring_core::macro_links::{
        HalfSpace, MassField, PlaneContact, apply_drag, apply_plane_contacts,
        clear_forces_to_gravity,
    };
    let mut m = core_model_placed(c, place);
    if row == FieldRow::FusedMassByMass {
        m.keep_field_mass_by_mass();
    }
    let lowest = m
        .masses
        .state
        .iter()
        .map(|s| s.position.coord(1))
        .fold(f32::INFINITY, f32::min);
    let planes = [HalfSpace {
        normal: V::from_vec3(Vec3::Y),
        offset: lowest - SPACING,
    }];
    let law = PlaneContact {
        stiffness: 1e3,
        damping: 1.0,
        friction: 0.3,
    };
    let (g, drag, all) = (V::from_vec3(Vec3::NEG_Y * 9.81), 0.01, u32::MAX);
    let par = Parallelism::Sequential;
    Box::new(move |n| {
        for _ in 0..n {
            if fused {
                let field = MassField {
                    gravity: Some((g, all)),
                    drag: Some((drag, all)),
                    planes: Some((&planes, law, all)),
                    wind: None,
                };
                m.step_fused(H, Integrator::LeapFrog, &par, &field);
            } else {
                clear_forces_to_gravity(&mut m.masses, g, all, &par);
                apply_drag(&mut m.masses, drag, all, &par);
                apply_plane_contacts(&mut m.masses, &planes, law, all, &par);
                m.distribute_link_forces(&par);
                Integrator::LeapFrog.integrate_pass(&mut m, 0, H, &par);
            }
        }
    })
}

/// The wind of the bench's flags: 2 m/s along z, gusting ±50 % over 2 s, on every mass.
const WIND: Vec3 = Vec3::new(0.0, 0.0, 2.0);
/// The wind's coefficient, N·s/m.
const WIND_C: f32 = 0.002;

/// The wind velocity at simulated time `t`.
fn gusting(t: f32) -> Vec3 {
    WIND * (1.0 + 0.5 * (core::f32::consts::TAU * t / 2.0).sin())
}

/// The `Vec3A` core on one thread with gravity and a gusting wind on the masses (a flag):
/// `fused`, the wind's forces set with the weights in the sweep; otherwise as before, a pass
/// for the clear and gravity and one for the wind, then the links and the integration.
fn core_in_wind(c: &Net, fused: bool) -> Stepper<'static> {
    use mass_spring_core::macro_links::{
        MassField, MassWind, WindVelocity, apply_wind, clear_forces_to_gravity,
    };
    let mut m = core_model::<Vec3A>(c);
    let (g, all) = (Vec3A::NEG_Y * 9.81, u32::MAX);
    let par = Parallelism::Sequential;
    let mut steps = 0_u64;
    Box::new(move |n| {
        for _ in 0..n {
            let w = Vec3A::from(gusting(steps as f32 * H));
            let at = move |_: Vec3A| w;
            if fused {
                let field = MassField {
                    gravity: Some((g, all)),
                    wind: Some(MassWind {
                        velocity: WindVelocity::Uniform(w),
                        coefficient: WIND_C,
                        groups: all,
                    }),
                    ..Default::default()
                };
                m.step_fused(H, Integrator::LeapFrog, &par, &field);
            } else {
                clear_forces_to_gravity(&mut m.masses, g, all, &par);
                apply_wind(&mut m.masses, at, WIND_C, all, &par);
                m.distribute_link_forces(&par);
                Integrator::LeapFrog.integrate_pass(&mut m, 0, H, &par);
            }
            steps += 1;
        }
    })
}

/// The `Vec3A` core on `threads` threads with its runs read from the state's rows (its
/// baseline, the same bits).
fn core_runs_in_rows(c: &Net, threads: usize) -> Stepper<'static> {
    let mut m = core_model::<Vec3A>(c);
    m.links.keep_runs_in_rows();
    // A cloth's sweep reads its rows in one pass of links: in chunks, as the columns were.
    m.keep_sweep_in_chunks();
    core_stepper(m, threads)
}

/// The `Vec3A` core on one thread with a dense net's sweep in chunks between the frontiers, the
/// state's columns read by its runs, as a rope's (its baseline, the same bits).
fn core_sweep_in_chunks(c: &Net) -> Stepper<'static> {
    let mut m = core_model::<Vec3A>(c);
    m.keep_sweep_in_chunks();
    core_stepper(m, 1)
}

/// The `Vec3A` core on two threads with its region's runs read from a copy of the state's
/// columns (its baseline, the same bits).
fn core_region_columns(c: &Net) -> Stepper<'static> {
    let mut m = core_model::<Vec3A>(c);
    m.links.read_region_columns();
    core_stepper(m, 2)
}

/// The `Vec3A` core on one thread with the sweep's state columns for every mass instead of a
/// ring (its baseline, the same bits).
fn core_whole_columns(c: &Net) -> Stepper<'static> {
    let mut m = core_model::<Vec3A>(c);
    m.keep_columns_whole();
    core_stepper(m, 1)
}

/// The `Vec3A` core on two threads with the region's shares kept equal instead of following
/// the members' measured speeds (its baseline, the same bits).
fn core_equal_shares(c: &Net) -> Stepper<'static> {
    let mut m = core_model::<Vec3A>(c);
    m.links.keep_shares_equal();
    core_stepper(m, 2)
}

/// The `Vec3A` core on one thread with stretches of chain through the general eight-lane
/// kernel (its baseline, the same bits).
fn core_chains_general(c: &Net) -> Stepper<'static> {
    let mut m = core_model::<Vec3A>(c);
    m.links.keep_chains_general();
    core_stepper(m, 1)
}

/// The core with every link's `k` and `z` read by the eight-lane kernel (its baseline, the
/// same bits).
fn core_parameters_per_link(c: &Net) -> Stepper<'static> {
    let mut m = core_model::<Vec3A>(c);
    m.links.keep_parameters_per_link();
    core_stepper(m, 1)
}

/// The core on a rayon pool, one job per stage: the baseline the team is measured against.
fn core_rayon(c: &Net, threads: usize) -> Stepper<'static> {
    core_on(core_model::<Vec3A>(c), Parallelism::rayon(threads).unwrap())
}

fn core_stepper<V: Vector>(m: Model<V>, threads: usize) -> Stepper<'static> {
    core_on(m, Parallelism::with_threads(threads).unwrap())
}

fn core_on<V: Vector>(mut m: Model<V>, par: Parallelism) -> Stepper<'static> {
    let g = Some(V::from_vec3(Vec3::NEG_Y * 9.81));
    let mut broken = Vec::new();
    Box::new(move |n| {
        for _ in 0..n {
            m.step(H, Integrator::LeapFrog, &par, g);
            // The rupture links' decision, as the plugin's topology stage makes it.
            if !m.links.ruptures().is_empty() {
                m.break_links_on(&mut broken, &par);
            }
        }
    })
}

/// The two-thread step with the host's second core up to speed when the batch starts
/// ([`common::second_core_up`]): elsewhere the helper parks between two batches (other variants
/// run in between), and on the virtual machines measured a parked helper's core comes back slow
/// for milliseconds — the helpers of every team alike, the ceiling's too.
fn core_helper_up(c: &Net) -> Stepper<'static> {
    let mut step = core_stepper(core_model::<Vec3A>(c), 2);
    Box::new(move |n| common::second_core_up(|| step(n)))
}

/// What two threads of this host give a net split in two that shares nothing: the net's first
/// and second halves of masses as two models (the links between the halves left out, 0.6 % of
/// a 128² cloth's), each stepped on one thread by a member of a team of two, the batch's steps
/// each: the two-thread row's work and wake-ups without its barrier, its bounds' links and its
/// split. Where the host's second core is its own, the batch takes about half the one-thread
/// time; where the two virtual cores share a physical one, or the memory, both halves slow
/// down. The two-thread rows are read against this one.
fn core_halves_at_once(c: &Net) -> Stepper<'static> {
    let n = c.positions.len();
    let half = |range: core::ops::Range<usize>| {
        let links = c
            .links
            .iter()
            .filter(|l| l.iter().all(|&e| range.contains(&(e as usize))));
        let start = range.start as u32;
        Net {
            positions: c.positions[range.clone()].to_vec(),
            fixed: c.fixed[range.clone()].to_vec(),
            links: links.map(|&[a, b]| [a - start, b - start]).collect(),
            break_distance: c.break_distance,
        }
    };
    let models = [half(0..n / 2), half(n / 2..n)].map(|h| std::sync::Mutex::new(core_model(&h)));
    let team = Parallelism::with_threads(2).unwrap();
    let g = Some(Vec3A::NEG_Y * 9.81);
    Box::new(move |steps| {
        team.members(|t, _| {
            let mut m: std::sync::MutexGuard<'_, Model<Vec3A>> = models[t].lock().unwrap();
            let mut broken = Vec::new();
            for _ in 0..steps {
                m.step(H, Integrator::LeapFrog, &Parallelism::Sequential, g);
                // The rupture links' decision, as `core_on`'s.
                if !m.links.ruptures().is_empty() {
                    m.break_links_on(&mut broken, &Parallelism::Sequential);
                }
            }
        })
    })
}

/// The core step with the divergence watch's energy of motion after it: summed by the fused
/// step as it integrates (`tallied`), or by a pass of its own after it (before).
fn core_watched(c: &Net, threads: usize, tallied: bool) -> Stepper<'static> {
    let mut m = core_model::<Vec3A>(c);
    let par = Parallelism::with_threads(threads).unwrap();
    let g = Vec3A::NEG_Y * 9.81;
    let gravity = Some(GravityField {
        acceleration: g,
        groups: u32::MAX,
    });
    if tallied {
        m.tally_motion_energy(gravity);
    }
    Box::new(move |n| {
        for _ in 0..n {
            m.step(H, Integrator::LeapFrog, &par, Some(g));
            let energy = match m.take_step_motion_energy() {
                Some(energy) => energy,
                None => m.masses.motion_energy_on(gravity, &par),
            };
            black_box(energy);
        }
    })
}

/// The core cloth after `steps` steps on one thread, on two, on a rayon pool and with the
/// four-lane kernel: the bits must not depend on the path (issue 10 asks it of the benchmark run
/// too, not only of the tests). Returns the number of masses compared.
fn assert_same_bits(c: &Net, steps: u32) -> usize {
    let run = |mut m: Model<Vec3A>, par: Parallelism| {
        let g = Some(Vec3A::NEG_Y * 9.81);
        for _ in 0..steps {
            m.step(H, Integrator::LeapFrog, &par, g);
        }
        m.masses
            .state
            .iter()
            .flat_map(|s| [s.position.to_array(), s.velocity.to_array()])
            .flatten()
            .map(f32::to_bits)
            .collect::<Vec<u32>>()
    };
    let one = run(core_model(c), Parallelism::Sequential);
    let mut four = core_model::<Vec3A>(c);
    four.links.keep_to_four_lanes();
    for (name, bits) in [
        (
            "2 threads",
            run(core_model(c), Parallelism::with_threads(2).unwrap()),
        ),
        (
            "rayon, 2 threads",
            run(core_model(c), Parallelism::rayon(2).unwrap()),
        ),
        ("four lanes", run(four, Parallelism::Sequential)),
        ("1 thread, three passes", {
            let mut passes = core_model::<Vec3A>(c);
            passes.keep_to_three_passes();
            run(passes, Parallelism::Sequential)
        }),
        ("1 thread, columns for every mass", {
            let mut whole = core_model::<Vec3A>(c);
            whole.keep_columns_whole();
            run(whole, Parallelism::Sequential)
        }),
        ("2 threads, equal shares", {
            let mut equal = core_model::<Vec3A>(c);
            equal.links.keep_shares_equal();
            run(equal, Parallelism::with_threads(2).unwrap())
        }),
        ("2 threads, stages apart", {
            let mut apart = core_model::<Vec3A>(c);
            apart.keep_stages_apart();
            run(apart, Parallelism::with_threads(2).unwrap())
        }),
    ] {
        assert!(
            bits == one,
            "{name}: the state after {steps} steps differs from one thread's"
        );
    }
    c.positions.len()
}

/// Seconds for one stability prediction: at the cloth's own step (Gershgorin suffices), and at
/// a step 100× larger, where it does not and Lanczos runs.
fn predictor(c: &Net) -> (f64, f64) {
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
fn watch_passes(c: &Net, steps: u32) -> Vec<(f64, f64)> {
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
        pass(motion_energy_one_chain),
        pass(|m, g| m.masses.external_work(H, g)),
        pass(|m, _| f64::from(m.kinetic_energy())),
    ];
    interleaved(&mut steppers, steps, 9)
}

/// The watch's energy of motion as it was summed before the coordinate-wise sums: one chain
/// of f32 additions a block of 256 masses, two dot products a mass (the baseline of its row).
fn motion_energy_one_chain(m: &Model<Vec3A>, gravity: Option<GravityField<Vec3A>>) -> f64 {
    let (g, mask) = gravity.map_or((Vec3A::ZERO, 0), |g| (g.acceleration, g.groups));
    let masses = &m.masses;
    let (mut kinetic, mut potential) = (0.0_f64, 0.0_f64);
    for start in (0..masses.len()).step_by(256) {
        let end = (start + 256).min(masses.len());
        let (mut t, mut u) = (0.0_f32, 0.0_f32);
        for i in start..end {
            if masses.inv_mass[i] > 0.0 {
                let s = masses.state[i];
                t += 0.5 * masses.mass[i] * s.velocity.length_squared();
                if masses.groups[i] & mask != 0 {
                    u -= masses.mass[i] * g.dot(s.position);
                }
            }
        }
        kinetic += f64::from(t);
        potential += f64::from(u);
    }
    kinetic + potential
}

/// Steps per frame in the plugin rows: 1 kHz physics in a 64 Hz game.
const STEPS_PER_FRAME: u32 = 16;

/// How a plugin row differs from a game's default app.
#[derive(Clone, Copy, PartialEq)]
enum PluginRow {
    /// The default app: components once a frame, the passes fused.
    Default,
    /// Components in and out at every step instead of once a frame.
    PerStepComponents,
    /// A system of the game's (a no-op) in the pass schedule: the stages run as systems, one
    /// by one, not fused.
    StagesApart,
    /// A gusting [`Wind`] on the masses (a flag).
    Wind,
    /// The default app with [`FRAME_GAP`] between two frames, untimed: the helper threads
    /// park between frames, as in a game.
    FramesApart,
}

/// What a game does between two frames in the `frames apart` rows (its render, the rest of
/// its systems): long enough for the helpers to park.
const FRAME_GAP: Duration = Duration::from_millis(1);

/// A no-op system between the plugin's stages: it keeps the passes from being fused.
fn between_stages() {}

/// The cloth as `PMat`/`Link` entities, stepped by `App::update` as a game does:
/// [`STEPS_PER_FRAME`] steps a frame (sync-in, substeps, write-back, the driver and Bevy's own
/// frame). `n` steps are `n / 16` frames (a multiple of 16 is asked for).
fn plugin(c: &Net, threads: usize, row: PluginRow) -> Stepper<'static> {
    let mut plugin = MassSpringPlugin3d::default()
        .sample_rate(1.0 / H)
        .threads(threads)
        .headless(STEPS_PER_FRAME);
    if row == PluginRow::PerStepComponents {
        plugin = plugin.per_step_components();
    }
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, plugin));
    if row == PluginRow::StagesApart {
        use MassSpringSubstepSystems::*;
        app.add_systems(
            MassSpringSubstepSchedule,
            between_stages.after(Links).before(Integrate),
        );
    }
    app.insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_micros(
        15_625,
    )))
    .insert_resource(Gravity::new(Vec3::NEG_Y * 9.81));
    if row == PluginRow::Wind {
        let mut wind = Wind::constant(WIND, WIND_C);
        wind.gust = Some(Gust {
            amplitude: 0.5,
            period: 2.0,
        });
        app.insert_resource(wind);
    }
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
        let link = Link::spring_damper(ids[a as usize], ids[b as usize])
            .stiffness(K)
            .damping(Z);
        world.spawn(match c.break_distance {
            Some(d) => link.break_distance(d),
            None => link,
        });
    }
    app.update(); // Bevy's first frame runs no fixed step
    Box::new(move |n| {
        let before = app.world().resource::<MassSpringClock>().steps();
        for _ in 0..n / STEPS_PER_FRAME {
            if row == PluginRow::FramesApart {
                common::pause(FRAME_GAP);
            }
            app.update();
        }
        let ran = app.world().resource::<MassSpringClock>().steps() - before;
        assert_eq!(ran, u64::from(n), "one frame, {STEPS_PER_FRAME} steps");
    })
}

/// A net of a size (the cloth's side, the rope's masses, the lattice's side).
type Builder = fn(usize) -> Net;

/// The variants timed on `net`, by name; the first is the baseline of every ratio. The cloth
/// gets them all; the rope and the lattice the naive loop, the core and the plugin on one and two
/// threads.
fn variants(scene: &str, c: &'static Net) -> Vec<(&'static str, Stepper<'static>)> {
    let mut v: Vec<(&'static str, Stepper<'static>)> = vec![
        ("naive dense, 1 thread", naive(c)),
        ("core Vec3A, 1 thread", core::<Vec3A>(c, 1)),
        ("core Vec3A, 2 threads", core::<Vec3A>(c, 2)),
        (
            "core Vec3A, 2 threads' ceiling (the net's two halves at once, one a thread, sharing nothing: the host's)",
            core_halves_at_once(c),
        ),
        (
            "core Vec3A, 2 threads, equal shares (before they followed the members' speeds)",
            core_equal_shares(c),
        ),
        (
            "core Vec3A, 1 thread, three passes (before the sweep)",
            core_three_passes(c),
        ),
        (
            "core Vec3A, 1 thread, chains through the general octet kernel (before the chain kernel)",
            core_chains_general(c),
        ),
        (
            "core Vec3A, 1 thread, a dense net's sweep in chunks (before its links in one pass)",
            core_sweep_in_chunks(c),
        ),
        (
            "core Vec3A, 1 thread, each link's k and z (before the octets' shared ones)",
            core_parameters_per_link(c),
        ),
        (
            "core Vec3A, 1 thread, runs read from the state's rows (before the columns)",
            core_runs_in_rows(c, 1),
        ),
        (
            "core Vec3A, 2 threads, runs read from the region's columns (before the rows on threads)",
            core_region_columns(c),
        ),
        (
            "core Vec3A, 1 thread, columns for every mass (before the ring)",
            core_whole_columns(c),
        ),
        (
            "core Vec3A, 1 thread, stages apart (before the fused passes)",
            core_apart(c, 1),
        ),
        (
            "core Vec3A, 2 threads, stages apart (one region a stage)",
            core_apart(c, 2),
        ),
        (
            "core Vec3A + the watch's energy, 1 thread",
            core_watched(c, 1, true),
        ),
        (
            "core Vec3A + the watch's energy, 1 thread, in a pass after the step (before)",
            core_watched(c, 1, false),
        ),
        (
            "core Vec3A + the watch's energy, 2 threads",
            core_watched(c, 2, true),
        ),
        (
            "core Vec3A + the watch's energy, 2 threads, in a pass after the step (before)",
            core_watched(c, 2, false),
        ),
        ("plugin, 1 thread", plugin(c, 1, PluginRow::Default)),
        ("plugin, 2 threads", plugin(c, 2, PluginRow::Default)),
        (
            "plugin, 1 thread, stages apart (a system of the game's in the pass)",
            plugin(c, 1, PluginRow::StagesApart),
        ),
        (
            "plugin, 2 threads, stages apart (a system of the game's in the pass)",
            plugin(c, 2, PluginRow::StagesApart),
        ),
        (
            "plugin, 1 thread, frames apart (1 ms untimed between frames)",
            plugin(c, 1, PluginRow::FramesApart),
        ),
        (
            "plugin, 2 threads, frames apart (1 ms untimed between frames)",
            plugin(c, 2, PluginRow::FramesApart),
        ),
    ];
    if scene == "rope" {
        v.extend([
            ("core Vec2 (the rope in 2D), 1 thread", core_2d(c, 1)),
            ("core Vec2 (the rope in 2D), 2 threads", core_2d(c, 2)),
            (
                "core Vec3A, 2 threads, each member's share in three passes (before it swept them)",
                core_region_in_passes(core_model::<Vec3A>(c)),
            ),
        ]);
    }
    if scene == "cloth" {
        let more: Vec<(&'static str, Stepper<'static>)> = vec![
            (
                "core Vec3A, 1 thread, links mass by mass (no runs: the cloth's order before)",
                core::<Vec3A>(Box::leak(Box::new(cloth_mass_by_mass(c.side()))), 1),
            ),
            (
                "naive dense, 1 thread, links mass by mass",
                naive(Box::leak(Box::new(cloth_mass_by_mass(c.side())))),
            ),
            ("core Vec3, 1 thread", core::<Vec3>(c, 1)),
            ("core Vec3, 2 threads", core::<Vec3>(c, 2)),
            (
                "graph colouring (Box2D v3's way; the naive loop's force): links by colour, a barrier a colour, 1 thread",
                colouring::coloured(c, 1),
            ),
            (
                "graph colouring (Box2D v3's way; the naive loop's force): links by colour, a barrier a colour, 2 threads",
                colouring::coloured(c, 2),
            ),
            (
                "core Vec3A, 1 thread, four lanes only (the kernel before the eight-lane one)",
                core_four_lanes(c),
            ),
            (
                "core Vec3A, 2 threads, rayon (one job per stage)",
                core_rayon(c, 2),
            ),
            (
                "core Vec3A + 1 rupture link, 1 thread",
                core_with_rupture(c),
            ),
            ("core Vec2 (the cloth in 2D), 1 thread", core_2d(c, 1)),
            (
                "core Vec2 (the cloth in 2D), 1 thread, four lanes only",
                core_2d_four_lanes(c),
            ),
            ("core Vec2 (the cloth in 2D), 2 threads", core_2d(c, 2)),
            (
                "plugin, 1 thread, per-step components",
                plugin(c, 1, PluginRow::PerStepComponents),
            ),
            (
                "core Vec3A + drag and a floor, 1 thread",
                core_with_drag_and_floor(c, FieldRow::Fused, Vec3A::from),
            ),
            (
                "core Vec3A + drag and a floor, 1 thread, mass by mass (before the eight lanes)",
                core_with_drag_and_floor(c, FieldRow::FusedMassByMass, Vec3A::from),
            ),
            (
                "core Vec3A + drag and a floor, 1 thread, a pass a macro-link (before)",
                core_with_drag_and_floor(c, FieldRow::PassEach, Vec3A::from),
            ),
            (
                "core Vec2 + drag and a floor, 1 thread",
                core_with_drag_and_floor(c, FieldRow::Fused, |p| Vec2::new(p.x, p.z)),
            ),
            (
                "core Vec2 + drag and a floor, 1 thread, mass by mass (before the eight lanes)",
                core_with_drag_and_floor(c, FieldRow::FusedMassByMass, |p| Vec2::new(p.x, p.z)),
            ),
            ("core Vec3A in wind, 1 thread", core_in_wind(c, true)),
            (
                "core Vec3A in wind, 1 thread, a pass for the wind (before)",
                core_in_wind(c, false),
            ),
            ("plugin in wind, 1 thread", plugin(c, 1, PluginRow::Wind)),
        ];
        v.extend(more);
    }
    // Last: their warm-ups and cool-downs between the round's other rows.
    v.push((
        "core Vec3A, 2 threads, the host's second core up to speed (20 ms of steps untimed before the batch: as a team whose helpers spin through the gaps)",
        core_helper_up(c),
    ));
    v.push((
        "plugin, 2 threads, the host's second core up to speed (20 ms of frames untimed before the batch: as `helper_spin` through the gaps)",
        {
            let mut frames = plugin(c, 2, PluginRow::Default);
            Box::new(move |n| common::second_core_up(|| frames(n)))
        },
    ));
    v
}

fn main() {
    let args = common::Args::from_env();
    let flag = |name: &str| args.flag(name);
    let scene = flag("--scene").unwrap_or_else(|| "cloth".into());
    let (build, label, defaults): (Builder, fn(usize) -> String, Vec<usize>) = match scene.as_str()
    {
        "cloth" => (cloth, |n| format!("{n}×{n}"), vec![32, 128, 316]),
        "rope" => (rope, |n| format!("{n}"), vec![1_000, 10_000, 100_000]),
        "lattice" => (lattice, |n| format!("{n}³"), vec![10, 24, 48]),
        other => panic!("--scene {other}: expected cloth, rope or lattice"),
    };
    let (rounds, sizes) = (args.rounds(), args.sizes(defaults));
    // `--csv PATH`: the rows also as CSV, for `mass-spring-lab --perf-csv` (`scripts/perf.sh`).
    let csv_path = flag("--csv");
    let mut csv = String::from("scene,size,masses,links,variant,ns_per_link_step,ratio_to_naive\n");
    println!("| {scene} | masses | links | variant | ns/link-step | × naive |");
    println!("| --- | ---: | ---: | --- | ---: | ---: |");
    for size in sizes {
        // Leaked: each variant keeps the net it was built from for the whole run.
        let c: &'static Net = Box::leak(Box::new(build(size)));
        let label = label(size);
        let links = c.links.len() as f64;
        let row = |name: &str, t: f64, ratio: f64| {
            println!(
                "| {label} | {} | {} | {name} | {:.2} | {ratio:.2} |",
                c.positions.len(),
                c.links.len(),
                t * 1e9 / links,
            );
        };
        // A multiple of a frame's steps, ≈ 2M link-steps a batch.
        let steps =
            (2_000_000 / c.links.len()).clamp(16, 2000) as u32 / STEPS_PER_FRAME * STEPS_PER_FRAME;
        // `--only TEXT`: the naive baseline and the variants `common::kept` keeps.
        let only = flag("--only");
        let (names, mut steppers): (Vec<_>, Vec<_>) = variants(&scene, c)
            .into_iter()
            .enumerate()
            .filter(|(i, (name, _))| *i == 0 || common::kept(only.as_deref(), name))
            .map(|(_, v)| v)
            .unzip();
        let measured = interleaved(&mut steppers, steps, rounds);
        drop(steppers);
        // The naive step's median, for the predictor's ratio below.
        let base = measured[0].0;
        let mut record = |names: &[&str], measured: &[(f64, f64)]| {
            for (name, &(t, ratio)) in names.iter().zip(measured) {
                row(name, t, ratio);
                csv.push_str(&format!(
                    "{scene},{size},{},{},\"{name}\",{:.4},{ratio:.4}\n",
                    c.positions.len(),
                    c.links.len(),
                    t * 1e9 / links,
                ));
            }
        };
        record(&names, &measured);
        if scene == "rope" {
            // 1D: the rope along its length (a string), its ratios to the naive loop in 1D.
            let mut one_d: Vec<Stepper<'static>> =
                vec![naive_1d(c), core::<f32>(c, 1), core::<f32>(c, 2)];
            let measured = interleaved(&mut one_d, steps, rounds);
            let names = [
                "naive 1D (the rope along its length), 1 thread",
                "core f32 (the rope in 1D), 1 thread, × naive 1D",
                "core f32 (the rope in 1D), 2 threads, × naive 1D",
            ];
            record(&names, &measured);
        }
        let compared = assert_same_bits(c, steps);
        println!(
            "| {label} | {compared} | {} | same bits after {steps} steps: 1 thread (one sweep and three passes, the columns a ring and for every mass), 2 threads (one region whose shares follow the members' speeds, one with equal shares, stages apart), rayon, four lanes | – | – |",
            c.links.len()
        );
        // Memory, from the core's own tables after a step (the link plan built).
        let mut m = core_model::<Vec3A>(c);
        m.step(H, Integrator::LeapFrog, &Parallelism::Sequential, None);
        let (mass_bytes, link_bytes) = m.table_bytes();
        println!(
            "| {label} | {} | {} | memory (core Vec3A): {:.1} bytes a mass, {:.1} a link | – | – |",
            c.positions.len(),
            c.links.len(),
            mass_bytes as f64 / c.positions.len() as f64,
            link_bytes as f64 / links,
        );
        if scene == "cloth" {
            println!(
                "| {label} | {} | {} | graph colouring: {} colours (greedy, in link order) | – | – |",
                c.positions.len(),
                c.links.len(),
                colouring::colour_count(c),
            );
        }
        let watch = watch_passes(c, steps);
        for (name, &(t, ratio)) in [
            "divergence watch: energy of motion, a step",
            "divergence watch: energy of motion, one chain of dot products (before the coordinate-wise sums), a step",
            "divergence watch: active macro-links' work, a step",
            "divergence watch before the budget: kinetic energy alone, a step",
        ]
        .iter()
        .zip(&watch[1..])
        {
            row(name, t, ratio);
        }
        if scene != "cloth" {
            continue;
        }
        // The predictor, in the same units.
        let (gershgorin, lanczos) = predictor(c);
        for (name, t) in [
            ("stability predictor, Gershgorin only", gershgorin),
            ("stability predictor, Lanczos (80 iterations)", lanczos),
        ] {
            row(name, t, t / base);
        }
    }
    if let Some(path) = csv_path {
        std::fs::write(&path, csv).expect("write the CSV");
        eprintln!("wrote {path}");
    }
}
