//! Inter-particle contacts in 2D: cost of one contact pass (grid build + forces) on a settled
//! pile of 10k, 100k and 1M particles, as ratios against a naive cell list timed in the same run
//! (what a competent engineer writes first: particles counting-sorted into cells `2 r_max`
//! wide, each particle testing the nine cells around it and summing its own forces, each pair
//! thus computed from both sides). The grid's cost per particle should stay flat from 10k to 1M.
//! Brute force (`O(n²)`) is timed once at 10k, as the reference the grid is tested against.
//!
//! The grid keeps the last pass's order when no participant changed cell (a settled pile, as
//! here); the same pile moved by half a cell every other pass shows the cost of sorting again
//! (a pour).
//!
//! Variants are timed in nine interleaved rounds and each ratio is the median of the per-round
//! ratios (as `benches/step.rs`); the two-thread run is checked to give the one-thread bits.
//!
//! `cargo bench -p bevy_mass_spring --no-default-features --bench contacts [-- N ... [--csv
//! PATH] [--only TEXT] [--rounds N]]` (`--csv`: the rows as `benches/step.rs` writes them, scene
//! `particles`, one particle counted as one "link" of the chart: `scripts/perf.sh`; `--only`
//! keeps the naive baseline and the variants whose name contains TEXT, or is TEXT without a
//! final `$`, or either for any of several TEXTs between `|`; `--rounds`, nine by default, for
//! a profile)

mod common;

use std::hint::black_box;
use std::time::Instant;

use common::{Pass, interleaved};

use bevy_mass_spring::mass_spring_core::macro_links::{
    ContactGrid, ContactLaw, brute_force_contacts,
};
use bevy_mass_spring::mass_spring_core::{Model, Parallelism};
use glam::Vec2;

const LAW: ContactLaw = ContactLaw {
    stiffness: 1e4,
    damping: 1.0,
};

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

/// The naive cell list: cells `2 r_max` wide over the bounding box, particle indices
/// counting-sorted by cell, each particle summing the forces of the particles in its nine cells.
struct NaiveCells {
    start: Vec<u32>,
    sorted: Vec<u32>,
}

impl NaiveCells {
    fn apply(&mut self, x: &[Vec2], v: &[Vec2], r: &[f32], f: &mut [Vec2]) {
        let r_max = r.iter().copied().fold(0.0, f32::max);
        let size = 2.0 * r_max;
        let (lo, hi) = x.iter().fold((Vec2::MAX, Vec2::MIN), |(lo, hi), &p| {
            (lo.min(p), hi.max(p))
        });
        let nx = ((hi.x - lo.x) / size) as usize + 1;
        let ny = ((hi.y - lo.y) / size) as usize + 1;
        let cell = |p: Vec2| {
            let c = ((p - lo) / size).as_uvec2();
            (c.x as usize, c.y as usize)
        };
        self.start.clear();
        self.start.resize(nx * ny + 1, 0);
        for &p in x {
            let (i, j) = cell(p);
            self.start[j * nx + i + 1] += 1;
        }
        for c in 0..nx * ny {
            self.start[c + 1] += self.start[c];
        }
        let mut fill = self.start.clone();
        self.sorted.resize(x.len(), 0);
        for (k, &p) in x.iter().enumerate() {
            let (i, j) = cell(p);
            self.sorted[fill[j * nx + i] as usize] = k as u32;
            fill[j * nx + i] += 1;
        }
        for (a, fa) in f.iter_mut().enumerate() {
            let (i, j) = cell(x[a]);
            let mut acc = Vec2::ZERO;
            for cj in j.saturating_sub(1)..(j + 2).min(ny) {
                for ci in i.saturating_sub(1)..(i + 2).min(nx) {
                    let c = cj * nx + ci;
                    for &b in &self.sorted[self.start[c] as usize..self.start[c + 1] as usize] {
                        let b = b as usize;
                        let d = x[b] - x[a];
                        let reach = r[a] + r[b];
                        let d2 = d.length_squared();
                        if b == a || d2 >= reach * reach {
                            continue;
                        }
                        let len = d2.sqrt();
                        acc +=
                            d * (LAW.stiffness * (len - reach) / len) + (v[b] - v[a]) * LAW.damping;
                    }
                }
            }
            *fa += acc;
        }
    }
}

fn main() {
    let args = common::Args::from_env();
    let (csv_path, only, rounds) = (args.flag("--csv"), args.flag("--only"), args.rounds());
    let mut csv = String::from("scene,size,masses,links,variant,ns_per_link_step,ratio_to_naive\n");
    let sizes = args.sizes(vec![10_000, 100_000, 1_000_000]);
    let one: &'static Parallelism = Box::leak(Box::new(Parallelism::Sequential));
    let two: &'static Parallelism =
        Box::leak(Box::new(Parallelism::with_threads(2).expect("two threads")));
    println!("| particles | variant | ns/particle | × naive | pairs tested/particle |");
    println!("| ---: | --- | ---: | ---: | ---: |");
    for n in sizes {
        let reps = (200_000 / n).max(1);
        let model = pile(n);
        let x: Vec<Vec2> = model.masses.state.iter().map(|s| s.position).collect();
        let v: Vec<Vec2> = model.masses.state.iter().map(|s| s.velocity).collect();
        let r = model.masses.radius.clone();
        let mut naive_force = vec![Vec2::ZERO; n];
        let mut naive = NaiveCells {
            start: Vec::new(),
            sorted: Vec::new(),
        };
        // `in_passes`: a settled pile's order kept through the sort's passes (the baseline of
        // the one pass).
        let grid_pass = |par: &'static Parallelism, in_passes: bool| {
            let (mut m, mut grid) = (model.clone(), ContactGrid::new());
            if in_passes {
                grid.keep_order_in_passes();
            }
            move || {
                m.masses.force.fill(Vec2::ZERO);
                grid.apply(&mut m.masses, LAW, u32::MAX, None, par);
                black_box(&m.masses.force);
            }
        };
        // The same pile moved by half a cell every other pass: no participant is in the cell it
        // was, so the grid sorts again each pass (a pour; a settled pile keeps its order).
        let moving_pass = |par: &'static Parallelism| {
            let mut moved = model.clone();
            for s in &mut moved.masses.state {
                s.position += Vec2::splat(0.5);
            }
            let (mut piles, mut grid) = ([model.clone(), moved], ContactGrid::new());
            let mut turn = 0;
            move || {
                turn ^= 1;
                let m = &mut piles[turn];
                m.masses.force.fill(Vec2::ZERO);
                grid.apply(&mut m.masses, LAW, u32::MAX, None, par);
                assert!(!grid.kept_order, "the pile moved: sorted again");
                black_box(&m.masses.force);
            }
        };
        let variants: Vec<(&str, Pass)> = vec![
            (
                "naive cell list, 1 thread (each pair from both sides)",
                Box::new(|| {
                    naive_force.fill(Vec2::ZERO);
                    naive.apply(&x, &v, &r, &mut naive_force);
                    black_box(&naive_force);
                }),
            ),
            ("grid, 1 thread", Box::new(grid_pass(one, false))),
            ("grid, 2 threads", Box::new(grid_pass(two, false))),
            (
                "grid, 1 thread, order kept through the sort's passes (before the one pass)",
                Box::new(grid_pass(one, true)),
            ),
            (
                "grid, 2 threads, order kept through the sort's passes (before the one pass)",
                Box::new(grid_pass(two, true)),
            ),
            (
                "grid, 1 thread, moving pile (sorted again)",
                Box::new(moving_pass(one)),
            ),
            (
                "grid, 2 threads, moving pile (sorted again)",
                Box::new(moving_pass(two)),
            ),
            // Last: its warm-up and cool-down between the round's other rows.
            (
                "grid, 2 threads, the host's second core up to speed (20 ms of passes untimed before: as a team whose helpers spin through the gaps)",
                {
                    let mut pass = grid_pass(two, false);
                    Box::new(move || common::second_core_up(&mut pass))
                },
            ),
        ];
        // `--only TEXT`: the naive baseline and the variants `common::kept` keeps.
        let (labels, mut passes): (Vec<&str>, Vec<Pass>) = variants
            .into_iter()
            .enumerate()
            .filter(|(i, (label, _))| *i == 0 || common::kept(only.as_deref(), label))
            .map(|(_, v)| v)
            .unzip();
        let results = interleaved(&mut passes, reps, rounds);
        drop(passes);

        // The two-thread pass gives the one-thread bits; the grid matches the naive sum.
        let forces = |par: &Parallelism| {
            let (mut m, mut grid) = (model.clone(), ContactGrid::new());
            grid.apply(&mut m.masses, LAW, u32::MAX, None, par);
            (m.masses.force, grid.candidates)
        };
        let (f1, candidates) = forces(one);
        let (f2, _) = forces(two);
        let same_bits = f1
            .iter()
            .zip(&f2)
            .all(|(a, b)| a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits));
        let worst = f1
            .iter()
            .zip(&naive_force)
            .map(|(a, b)| (*a - *b).length() / (1.0 + b.length()))
            .fold(0.0, f32::max);
        for (label, (seconds, ratio)) in labels.into_iter().zip(results) {
            let tested = if label == "grid, 1 thread" {
                format!("{:.1}", candidates as f64 / n as f64)
            } else {
                "–".to_string()
            };
            println!(
                "| {n} | {label} | {:.1} | {ratio:.2} | {tested} |",
                seconds * 1e9 / n as f64
            );
            csv.push_str(&format!(
                "particles,{n},{n},{n},\"{label}\",{:.4},{ratio:.4}\n",
                seconds * 1e9 / n as f64
            ));
        }
        println!(
            "| {n} | check: two threads give one's bits: {same_bits}; largest relative difference to the naive sum: {worst:.1e} | – | – | – |"
        );
        assert!(same_bits, "two threads changed the bits");
        if n <= 10_000 {
            let mut m = model.clone();
            let t = Instant::now();
            brute_force_contacts(&mut m.masses, LAW, u32::MAX, None, one);
            let seconds = t.elapsed().as_secs_f64();
            println!(
                "| {n} | brute force, 1 thread | {:.1} | – | {} |",
                seconds * 1e9 / n as f64,
                n - 1
            );
        }
    }
    if let Some(path) = csv_path {
        std::fs::write(&path, csv).expect("write the CSV");
        eprintln!("wrote {path}");
    }
}
