//! The peers in the same run (issue 10, item 6): the same cloth (128×128, structural + shear,
//! two top corners pinned) and the same 10,000-mass rope (both ends pinned), `Ka = 0.1`,
//! `Za = 0.001`, 1 kg masses, 1 kHz, gravity — stepped by this project's naive loop, its core and
//! its plugin, by avian3d 0.7 (distance joints) and by rapier3d 0.36 (a soft body), timed in
//! interleaved rounds and reported as ratios of the same run.
//!
//! `cargo bench --manifest-path crates/mass_spring_peers/Cargo.toml --bench peers [-- --cloth SIDE,...] [--rope
//! MASSES,...] [--csv PATH]` (by default the issue's sizes: `--cloth 128 --rope 10000`)

use std::time::Instant;

use mass_spring_peers::avian::Avian;
use mass_spring_peers::naive::Naive;
use mass_spring_peers::ours::{Core, Plugin, STEPS_PER_FRAME};
use mass_spring_peers::rapier::Rapier;
use mass_spring_peers::{Engine, Params, Scene};

/// Each variant's batch is sized to about this long, so that a slow peer and a fast kernel are
/// timed over comparable stretches of the host's drift.
const BATCH_SECONDS: f64 = 0.04;
/// Interleaved rounds; each figure is the median over them.
const ROUNDS: usize = 7;
/// Steps every engine runs before timing; their models are compared after them.
const WARM_UP_STEPS: u32 = 96;

struct Variant {
    name: &'static str,
    engine: Box<dyn Engine>,
    /// Steps a batch; a multiple of a plugin frame.
    steps: u32,
}

fn variants(scene: &Scene, p: Params) -> Vec<Variant> {
    let v = |name, engine: Box<dyn Engine>| Variant {
        name,
        engine,
        steps: STEPS_PER_FRAME,
    };
    vec![
        v(
            "peers run: naive dense, 1 thread",
            Box::new(Naive::new(scene, p)),
        ),
        v(
            "peers run: core, 1 thread",
            Box::new(Core::new(scene, p, 1)),
        ),
        v(
            "peers run: core, 2 threads",
            Box::new(Core::new(scene, p, 2)),
        ),
        v(
            "peers run: plugin, 1 thread",
            Box::new(Plugin::new(scene, p, 1)),
        ),
        v(
            "peers run: plugin, 2 threads",
            Box::new(Plugin::new(scene, p, 2)),
        ),
        v(
            "avian3d 0.7 distance joints, 2 threads",
            Box::new(Avian::new(scene, p)),
        ),
        v(
            "rapier3d 0.36 soft body, 2 threads",
            Box::new(Rapier::new(scene, p, 2)),
        ),
    ]
}

/// Seconds a step for each variant, median over interleaved rounds, and the median over rounds
/// of its ratio to variant 0's time a step in the same round.
fn time(variants: &mut [Variant]) -> Vec<(f64, f64)> {
    for v in variants.iter_mut() {
        let start = Instant::now();
        v.engine.step(STEPS_PER_FRAME);
        let per_step = start.elapsed().as_secs_f64() / f64::from(STEPS_PER_FRAME);
        let frames = (BATCH_SECONDS / per_step / f64::from(STEPS_PER_FRAME)).max(1.0);
        v.steps = (frames as u32).min(4096) * STEPS_PER_FRAME;
    }
    let mut per_step = vec![Vec::with_capacity(ROUNDS); variants.len()];
    for _ in 0..ROUNDS {
        for (i, v) in variants.iter_mut().enumerate() {
            let start = Instant::now();
            v.engine.step(v.steps);
            per_step[i].push(start.elapsed().as_secs_f64() / f64::from(v.steps));
        }
    }
    let median = |mut x: Vec<f64>| {
        x.sort_by(f64::total_cmp);
        x[x.len() / 2]
    };
    (0..variants.len())
        .map(|i| {
            let ratios = (0..ROUNDS)
                .map(|r| per_step[i][r] / per_step[0][r])
                .collect();
            (median(per_step[i].clone()), median(ratios))
        })
        .collect()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let flag = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let sizes = |name: &str, default: &str| -> Vec<usize> {
        let list = flag(name).unwrap_or_else(|| default.into());
        list.split(',')
            .map(|s| {
                s.parse()
                    .unwrap_or_else(|_| panic!("{name} {list}: expected sizes like 32,128"))
            })
            .collect()
    };
    let cloths = sizes("--cloth", "128").into_iter().map(Scene::cloth);
    let scenes: Vec<Scene> = cloths
        .chain(sizes("--rope", "10000").into_iter().map(Scene::rope))
        .collect();
    let p = Params::ISSUE_10;
    // The columns of `benches/step.rs`, then this run's own.
    let mut csv = String::from(
        "scene,size,masses,links,variant,ns_per_link_step,ratio_to_naive,core_2_threads_speedup,mean_height_m\n",
    );
    println!(
        "| scene | links | variant | ns/link-step | × naive | core (2 threads) is × faster | mean height after {WARM_UP_STEPS} steps (m) |"
    );
    println!("| --- | ---: | --- | ---: | ---: | ---: | ---: |");
    for scene in &scenes {
        let mut variants = variants(scene, p);
        let heights: Vec<f32> = variants
            .iter_mut()
            .map(|v| {
                v.engine.step(WARM_UP_STEPS);
                v.engine.mean_height()
            })
            .collect();
        let measured = time(&mut variants);
        let links = scene.links.len() as f64;
        let core_2 = measured[2].1;
        for ((v, &(seconds, ratio)), height) in variants.iter().zip(&measured).zip(&heights) {
            let ns = seconds * 1e9 / links;
            let speedup = ratio / core_2;
            println!(
                "| {} | {} | {} | {ns:.2} | {ratio:.2} | {speedup:.1} | {height:.4} |",
                scene.name,
                scene.links.len(),
                v.name
            );
            csv.push_str(&format!(
                "{},{},{},{},\"{}\",{ns:.4},{ratio:.4},{speedup:.3},{height:.5}\n",
                scene.kind,
                scene.size,
                scene.positions.len(),
                scene.links.len(),
                v.name
            ));
        }
    }
    if let Some(path) = flag("--csv") {
        std::fs::write(&path, csv).expect("write the CSV");
        eprintln!("wrote {path}");
    }
}
