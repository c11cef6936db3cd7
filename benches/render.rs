//! CPU cost of drawing a large model each frame, against one physics step of the same model,
//! measured in one run: a pinned cloth (structural + shear links) drawn by
//! `MassSpringRenderPlugin` as two dynamic meshes (a glyph per mass, a segment per link) plus its
//! lit surface (`MassSpringSurface`, normals recomputed), in a headless App (no GPU: the meshes
//! are filled, not uploaded). "frame" is one `App::update` with the clock paused, so it holds the
//! renderer's systems and Bevy's per-frame overhead, and no physics.
//!
//! The renderer's crates are optimised in dev builds (see `Cargo.toml`), so this runs in the dev
//! profile, which reuses the examples' build instead of a release build of Bevy's renderer:
//!
//! `cargo bench --profile dev --bench render [-- SIDE ... [--compute-threads N]]`
//!
//! Links are filled in chunks on Bevy's compute task pool when it has more than one thread;
//! on 2 cores Bevy gives that pool one thread (the other serves I/O and async tasks), so
//! `--compute-threads 2` shows what more cores buy.

use std::time::Instant;

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_mass_spring::prelude::*;
use bevy_mass_spring::render::grid_triangles;
use bevy_mass_spring::run_steps;

/// A side × side cloth in the x–y plane, top row fixed, with its triangles.
fn spawn_cloth(app: &mut App, side: usize, surface: bool) -> usize {
    let world = app.world_mut();
    let mut ids = Vec::with_capacity(side * side);
    for j in 0..side {
        for i in 0..side {
            let at = Vec3::new(i as f32 * 0.01, -(j as f32) * 0.01, 0.0);
            let pmat = if j == 0 {
                PMat::fixed(at)
            } else {
                PMat::particle(0.01, at)
            };
            ids.push(world.spawn(pmat).id());
        }
    }
    let id = |i: usize, j: usize| ids[j * side + i];
    let mut links = 0;
    for j in 0..side {
        for i in 0..side {
            let mut link = |a, b| {
                world.spawn(Link::spring_damper(a, b).ka(0.05).za(0.005));
                links += 1;
            };
            if i + 1 < side {
                link(id(i, j), id(i + 1, j));
            }
            if j + 1 < side {
                link(id(i, j), id(i, j + 1));
            }
            if i + 1 < side && j + 1 < side {
                link(id(i, j), id(i + 1, j + 1));
                link(id(i + 1, j), id(i, j + 1));
            }
        }
    }
    if surface {
        let triangles = grid_triangles(side, side, |i, j| Some(id(i, j)));
        world.spawn(MassSpringSurface::<Vec3>::new(triangles));
    }
    links
}

fn app(side: usize, style: Option<MassSpringStyle>, surface: bool) -> (App, usize) {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin::default(),
        MassSpringPlugin3d::default().headless(1),
    ))
    .init_asset::<Mesh>()
    .init_asset::<StandardMaterial>()
    .insert_resource(TimeUpdateStrategy::ManualDuration(
        std::time::Duration::from_micros(15_625),
    ));
    if let Some(style) = style {
        app.insert_resource(style)
            .add_plugins(MassSpringRenderPlugin::<Vec3>::default());
    }
    let links = spawn_cloth(&mut app, side, surface);
    // Build the tables, the meshes and the surface's topology.
    for _ in 0..3 {
        app.update();
    }
    app.world_mut().resource_mut::<MassSpringClock>().pause();
    app.update();
    (app, links)
}

/// Mean seconds of `f`, over enough repetitions for ≈ 1 s.
fn time(mut f: impl FnMut()) -> f64 {
    let start = Instant::now();
    f();
    let once = start.elapsed().as_secs_f64().max(1e-6);
    let reps = ((1.0 / once) as usize).clamp(3, 200);
    let start = Instant::now();
    for _ in 0..reps {
        f();
    }
    start.elapsed().as_secs_f64() / reps as f64
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Some(k) = args.iter().position(|a| a == "--compute-threads") {
        let threads = args.get(k + 1).and_then(|n| n.parse().ok()).unwrap_or(1);
        bevy::tasks::ComputeTaskPool::get_or_init(|| {
            bevy::tasks::TaskPoolBuilder::new()
                .num_threads(threads)
                .build()
        });
    }
    let sides: Vec<usize> = args
        .iter()
        .take_while(|a| *a != "--compute-threads")
        .filter_map(|a| a.parse().ok())
        .collect();
    let sides = if sides.is_empty() {
        vec![100, 316]
    } else {
        sides
    };
    println!(
        "| cloth | masses | links | drawn | vertices filled | frame (ms) | renderer (ms) | one step (ms) | renderer / step |"
    );
    println!("| --- | ---: | ---: | --- | ---: | ---: | ---: | ---: | ---: |");
    let only = |masses: bool, links: bool| MassSpringStyle {
        show_masses: masses,
        show_links: links,
        ..default()
    };
    for side in sides {
        let (mut bare, links) = app(side, None, false);
        let empty = time(|| bare.update());
        let step = time(|| run_steps(bare.world_mut(), 1));
        drop(bare);
        let variants = [
            ("masses", Some(only(true, false)), false),
            ("links", Some(only(false, true)), false),
            ("surface", Some(only(false, false)), true),
            ("all three", Some(only(true, true)), true),
        ];
        for (what, style, surface) in variants {
            let (mut drawn, _) = app(side, style, surface);
            let frame = time(|| drawn.update());
            // What the meshes hold: a glyph per mass, two vertices per link, the surface.
            let world = drawn.world_mut();
            let handles: Vec<_> = world
                .query::<&Mesh3d>()
                .iter(world)
                .map(|m| m.0.clone())
                .collect();
            let meshes = world.resource::<Assets<Mesh>>();
            let vertices: usize = handles
                .iter()
                .filter_map(|h| meshes.get(h))
                .map(Mesh::count_vertices)
                .sum();
            let renderer = frame - empty;
            println!(
                "| {side}×{side} | {} | {links} | {what} | {vertices} | {:.2} | {:.2} | {:.2} | {:.2} |",
                side * side,
                1e3 * frame,
                1e3 * renderer,
                1e3 * step,
                renderer / step
            );
        }
    }
}
