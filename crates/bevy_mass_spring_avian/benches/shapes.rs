//! The obstacles' geometry against parry's (the library avian is built on), in one run: the
//! time per point query — the nearest surface point within a contact's reach (2 cm), and whether
//! inside a solid — for a ball, a box, a capsule and a 2,048-triangle terrain mesh (a shell for
//! both: parry's `solid: false`), over the same million points in a cube around the shape.
//!
//! `cargo bench -p bevy_mass_spring_avian --bench shapes`

use std::hint::black_box;
use std::sync::Arc;
use std::time::Instant;

use avian3d::parry::query::PointQuery;
use avian3d::parry::shape as parry;
use bevy::math::Vec3;
use bevy_mass_spring_physics::{Shape, TriMesh};

fn lcg(seed: &mut u64) -> f32 {
    *seed = seed
        .wrapping_mul(6_364_136_223_846_793_005)
        .wrapping_add(1_442_695_040_888_963_407);
    ((*seed >> 40) as f32) / (1u64 << 24) as f32
}

/// A bumpy `n × n` height field over [-0.5, 0.5]², as vertices and triangles.
fn terrain(n: u32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut vertices = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let (x, z) = (i as f32 / n as f32 - 0.5, j as f32 / n as f32 - 0.5);
            vertices.push(Vec3::new(x, 0.05 * (9.0 * x).sin() * (7.0 * z).cos(), z));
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
    (vertices, triangles)
}

fn median(mut f: impl FnMut() -> f64) -> f64 {
    f();
    let mut t: Vec<f64> = (0..7).map(|_| f()).collect();
    t.sort_by(f64::total_cmp);
    t[3]
}

fn main() {
    // Points in a cube of side 1.2 around the shapes.
    let mut s = 5;
    let points: Vec<Vec3> = (0..1_000_000)
        .map(|_| Vec3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * 1.2 - 0.6)
        .collect();
    let reach = 0.02;
    let (vertices, triangles) = terrain(32);
    let ours_mesh = TriMesh::new(vertices.clone(), &triangles).unwrap();
    let theirs_mesh = parry::TriMesh::new(vertices, triangles).unwrap();
    let cases: Vec<(&str, Shape, Box<dyn PointQuery>, bool)> = vec![
        (
            "ball",
            Shape::Sphere { radius: 0.4 },
            Box::new(parry::Ball::new(0.4)),
            true,
        ),
        (
            "box",
            Shape::Box {
                half_extents: Vec3::new(0.4, 0.2, 0.3),
            },
            Box::new(parry::Cuboid::new(Vec3::new(0.4, 0.2, 0.3))),
            true,
        ),
        (
            "capsule",
            Shape::Capsule {
                radius: 0.15,
                half_height: 0.3,
            },
            Box::new(parry::Capsule::new_y(0.3, 0.15)),
            true,
        ),
        (
            "terrain mesh (2,048 triangles)",
            Shape::Mesh(Arc::new(ours_mesh)),
            Box::new(theirs_mesh),
            false,
        ),
    ];
    println!("| shape | closed forms + own BVH, ns/query | parry 0.27, ns/query | parry / ours |");
    println!("| --- | ---: | ---: | ---: |");
    for (name, ours, theirs, solid) in &cases {
        let t_ours = median(|| {
            let start = Instant::now();
            let mut hits = 0u32;
            for &q in &points {
                if let Some(s) = ours.surface(black_box(q), reach) {
                    hits += u32::from(s.distance < reach);
                }
            }
            black_box(hits);
            start.elapsed().as_secs_f64()
        });
        let t_theirs = median(|| {
            let start = Instant::now();
            let mut hits = 0u32;
            for &q in &points {
                let p = theirs.project_local_point_with_max_dist(black_box(q), *solid, reach);
                hits += u32::from(p.is_some_and(|p| p.is_inside || (p.point - q).length() < reach));
            }
            black_box(hits);
            start.elapsed().as_secs_f64()
        });
        let per = |t: f64| t * 1e9 / points.len() as f64;
        println!(
            "| {name} | {:.1} | {:.1} | {:.2} |",
            per(t_ours),
            per(t_theirs),
            t_theirs / t_ours
        );
    }
}
