//! Obstacle contacts in 3D: the cost of one obstacle pass (grid build + every mass's tests) per
//! mass, from 1,000 to 1,000,000 masses against 1 to 1,000 obstacles (spheres, turned boxes and
//! capsules scattered among the masses, filling the same fraction of the volume whatever their
//! number), then the same with a floor plane (tested by every mass) and with a 2,048-triangle
//! terrain mesh across the whole volume, in one run. The cost per mass should stay flat along
//! both axes.
//!
//! `cargo bench -p bevy_mass_spring --no-default-features --bench obstacles`

use std::sync::Arc;
use std::time::Instant;

use bevy_mass_spring::mass_spring_core::macro_links::{
    Obstacle, ObstacleGrid, ObstacleLaw, Shape, TriMesh, apply_obstacles,
};
use bevy_mass_spring::mass_spring_core::{Model, Parallelism};
use glam::{Quat, Vec3};

fn lcg(seed: &mut u64) -> f32 {
    *seed = seed
        .wrapping_mul(6_364_136_223_846_793_005)
        .wrapping_add(1_442_695_040_888_963_407);
    ((*seed >> 40) as f32) / (1u64 << 24) as f32
}

/// `n` masses of radius 1 cm scattered in a cube whose side gives them a constant density
/// (one per 8 cm³: 2 cm apart on average), so that the same fraction touches an obstacle
/// whatever `n`.
fn masses(n: usize, side: f32) -> Model<Vec3> {
    let mut s = 3;
    let mut m = Model::new();
    for _ in 0..n {
        let p = Vec3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * side;
        let i = m.add_particle(0.01, p, Vec3::ZERO).unwrap() as usize;
        m.masses.radius[i] = 0.01;
    }
    m
}

/// What is added to the scattered shapes.
#[derive(Clone, Copy, PartialEq)]
enum Extra {
    None,
    Floor,
    Terrain,
}

/// `count` obstacles in the same cube, each a quarter of its side over the cube root of the
/// count (they fill the same fraction of the volume whatever their number), and `extra`.
fn obstacles(count: usize, side: f32, extra: Extra) -> Vec<Obstacle> {
    let law = ObstacleLaw {
        stiffness: 1e3,
        damping: 1.0,
        friction: 0.3,
        per_kg: false,
    };
    let size = 0.25 * side / (count as f32).cbrt();
    let mut s = 7;
    let mut out = Vec::new();
    if extra == Extra::Floor {
        out.push(Obstacle::at_rest(
            Shape::Plane { normal: Vec3::Y },
            Vec3::ZERO,
            law,
        ));
    }
    for k in 0..count {
        let shape = match k % 3 {
            0 => Shape::Sphere { radius: size },
            1 => Shape::Box {
                half_extents: Vec3::new(size, 0.6 * size, 0.8 * size),
            },
            _ => Shape::Capsule {
                radius: 0.5 * size,
                half_height: size,
            },
        };
        let p = Vec3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * side;
        let mut o = Obstacle::at_rest(shape, p, law);
        o.rotation = Quat::from_euler(glam::EulerRot::XYZ, lcg(&mut s), lcg(&mut s), 0.0);
        out.push(o);
    }
    if extra == Extra::Terrain {
        out.push(Obstacle::at_rest(
            Shape::Mesh(Arc::new(terrain(32, side))),
            Vec3::new(0.0, 0.2 * side, 0.0),
            law,
        ));
    }
    out
}

/// A bumpy height field of `n × n` quads across the cube.
fn terrain(n: u32, side: f32) -> TriMesh {
    let mut vertices = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let (x, z) = (i as f32 / n as f32, j as f32 / n as f32);
            vertices.push(Vec3::new(x, 0.05 * (9.0 * x).sin() * (7.0 * z).cos(), z) * side);
        }
    }
    let at = |i: u32, j: u32| j * (n + 1) + i;
    let mut triangles = Vec::new();
    for j in 0..n {
        for i in 0..n {
            triangles.push([at(i, j), at(i, j + 1), at(i + 1, j)]);
            triangles.push([at(i + 1, j), at(i, j + 1), at(i + 1, j + 1)]);
        }
    }
    TriMesh::new(vertices, &triangles).unwrap()
}

fn median(mut f: impl FnMut() -> f64, reps: usize) -> f64 {
    f();
    let mut t: Vec<f64> = (0..reps).map(|_| f()).collect();
    t.sort_by(f64::total_cmp);
    t[reps / 2]
}

fn main() {
    println!("| masses | obstacles | threads | ms/pass | ns/mass | touching |");
    println!("| ---: | --- | ---: | ---: | ---: | ---: |");
    let cases = [
        (1usize, Extra::None),
        (10, Extra::None),
        (100, Extra::None),
        (1000, Extra::None),
        (100, Extra::Floor),
        (100, Extra::Terrain),
    ];
    for n in [1_000usize, 10_000, 100_000, 1_000_000] {
        // 2 cm apart on average: the cube's side grows with the cube root of the count.
        let side = 0.02 * (n as f32).cbrt();
        for (count, extra) in cases {
            let obstacles = obstacles(count, side, extra);
            let what = match extra {
                Extra::None => format!("{count}"),
                Extra::Floor => format!("{count} + floor plane"),
                Extra::Terrain => format!("{count} + terrain mesh"),
            };
            for threads in [1usize, 2] {
                if threads == 2 && n < 100_000 {
                    continue;
                }
                let par = Parallelism::with_threads(threads).unwrap();
                let mut m = masses(n, side);
                let mut grid = ObstacleGrid::new();
                let reps = if n >= 1_000_000 { 5 } else { 21 };
                let t = median(
                    || {
                        let start = Instant::now();
                        apply_obstacles(&mut grid, &mut m.masses, &obstacles, None, &par);
                        start.elapsed().as_secs_f64()
                    },
                    reps,
                );
                m.masses.force.iter_mut().for_each(|f| *f = Vec3::ZERO);
                apply_obstacles(&mut grid, &mut m.masses, &obstacles, None, &par);
                let touching = m.masses.force.iter().filter(|f| **f != Vec3::ZERO).count();
                println!(
                    "| {n} | {what} | {threads} | {:.3} | {:.1} | {:.1} % |",
                    t * 1e3,
                    t * 1e9 / n as f64,
                    100.0 * touching as f64 / n as f64
                );
            }
        }
    }
}
