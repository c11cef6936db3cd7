//! Obstacle contacts against their closed forms, the grid against every obstacle tested, and
//! the reactions against the forces on the masses.

use std::sync::Arc;

use glam::{Quat, Vec2, Vec3};

use super::*;
use crate::model::Model;

const LAW: ObstacleLaw = ObstacleLaw {
    stiffness: 1000.0,
    damping: 0.0,
    friction: 0.0,
    per_kg: false,
};

/// A model of one mass of `mass` kg and `radius` at `p` moving at `v`.
fn one<V: Vector>(mass: f32, radius: f32, p: V, v: V) -> Model<V> {
    let mut m = Model::new();
    m.add_particle(mass, p, v).unwrap();
    m.masses.radius[0] = radius;
    m
}

fn force_on<V: Vector>(m: &mut Model<V>, obstacles: &[Obstacle]) -> Vec3 {
    m.masses.force.iter_mut().for_each(|f| *f = V::ZERO);
    apply_obstacles(
        &mut ObstacleGrid::new(),
        &mut m.masses,
        obstacles,
        None,
        &Parallelism::Sequential,
    );
    m.masses.force[0].to_vec3()
}

#[test]
fn penetration_times_stiffness_along_the_normal_of_each_shape() {
    let r = 0.1;
    let turned = Quat::from_rotation_z(0.3) * Quat::from_rotation_x(-0.7);
    let cases = [
        (Shape::Sphere { radius: 0.5 }, Vec3::new(0.0, 1.0, 0.0)),
        (
            Shape::Box {
                half_extents: Vec3::new(0.4, 0.2, 0.3),
            },
            Vec3::new(0.0, 0.0, 1.0),
        ),
        (
            Shape::Capsule {
                radius: 0.2,
                half_height: 0.6,
            },
            Vec3::new(1.0, 0.0, 0.0),
        ),
        (Shape::Plane { normal: Vec3::Y }, Vec3::Y),
    ];
    for (shape, local_normal) in cases {
        let centre = Vec3::new(0.3, -0.2, 0.5);
        // The surface point along `local_normal` from the centre, in the shape's frame.
        let on_surface = match &shape {
            Shape::Sphere { radius } => local_normal * *radius,
            Shape::Box { half_extents } => local_normal * half_extents.dot(local_normal),
            Shape::Capsule { radius, .. } => local_normal * *radius,
            _ => Vec3::ZERO,
        };
        let depth = 0.03;
        let world_normal = turned * local_normal;
        let p = centre + turned * on_surface + world_normal * (r - depth);
        let mut m = one(2.0, r, p, Vec3::ZERO);
        let o = Obstacle {
            rotation: turned,
            ..Obstacle::at_rest(shape.clone(), centre, LAW)
        };
        let f = force_on(&mut m, &[o]);
        let expected = world_normal * (LAW.stiffness * depth);
        assert!(
            (f - expected).length() < 1e-3,
            "{shape:?}: {f} instead of {expected}"
        );
    }
}

#[test]
fn algorithmic_units_give_every_mass_the_same_ka() {
    let h = 1e-3_f32;
    let law = ObstacleLaw {
        stiffness: 0.1 / (h * h),
        damping: 0.0,
        friction: 0.0,
        per_kg: true,
    };
    let floor = Obstacle::at_rest(Shape::Plane { normal: Vec3::Y }, Vec3::ZERO, law);
    for mass in [0.01_f32, 1.0, 50.0] {
        let mut m = one(mass, 0.1, Vec3::new(0.0, 0.09, 0.0), Vec3::ZERO);
        let f = force_on(&mut m, std::slice::from_ref(&floor));
        // Ka = h² F / (m δ).
        let ka = h * h * f.y / (mass * 0.01);
        assert!((ka - 0.1).abs() < 1e-3, "m = {mass}: Ka = {ka}");
    }
}

#[test]
fn a_moving_obstacle_pushes_and_drags_by_its_own_velocity() {
    let law = ObstacleLaw {
        stiffness: 0.0,
        damping: 4.0,
        friction: 0.5,
        per_kg: false,
    };
    // A paddle (a box) rising at 2 m/s under a resting mass, and sliding along x at 3 m/s.
    let mut paddle = Obstacle::at_rest(
        Shape::Box {
            half_extents: Vec3::new(1.0, 0.1, 1.0),
        },
        Vec3::ZERO,
        law,
    );
    paddle.velocity = Vec3::new(3.0, 2.0, 0.0);
    let mut m = one(1.0, 0.05, Vec3::new(0.0, 0.14, 0.0), Vec3::ZERO);
    let f = force_on(&mut m, &[paddle]);
    // Normal: z (v_obstacle - v) · n = 4 × 2 = 8 N; friction: μ N = 4 N along the slip.
    assert!((f - Vec3::new(4.0, 8.0, 0.0)).length() < 1e-4, "{f}");
    // A spinning wheel (a sphere) drags a mass resting on its top by ω × r.
    let mut wheel = Obstacle::at_rest(Shape::Sphere { radius: 0.5 }, Vec3::ZERO, law);
    wheel.angular_velocity = Vec3::new(0.0, 0.0, -2.0);
    let mut n = one(
        1.0,
        0.05,
        Vec3::new(0.0, 0.54, 0.0),
        Vec3::new(0.0, -0.25, 0.0),
    );
    let f = force_on(&mut n, &[wheel]);
    // Surface speed at the top: (0, 0, -2) × (0, 0.5, 0) = (1, 0, 0); N = 4 × 0.25 = 1 N.
    assert!((f - Vec3::new(0.5, 1.0, 0.0)).length() < 1e-4, "{f}");
}

#[test]
fn a_mass_away_from_every_obstacle_feels_nothing() {
    let o = Obstacle::at_rest(Shape::Sphere { radius: 0.5 }, Vec3::ZERO, LAW);
    let mut m = one(1.0, 0.1, Vec3::new(0.0, 0.61, 0.0), Vec3::ZERO);
    assert_eq!(force_on(&mut m, std::slice::from_ref(&o)), Vec3::ZERO);
    // Nor does a point mass, or a fixed one.
    let mut point = one(1.0, 0.0, Vec3::new(0.0, 0.3, 0.0), Vec3::ZERO);
    assert_eq!(force_on(&mut point, std::slice::from_ref(&o)), Vec3::ZERO);
    let mut fixed = Model::<Vec3>::new();
    fixed.add_fixed(Vec3::new(0.0, 0.3, 0.0)).unwrap();
    fixed.masses.radius[0] = 0.1;
    assert_eq!(force_on(&mut fixed, &[o]), Vec3::ZERO);
}

#[test]
fn a_flat_mesh_pushes_as_a_plane_does() {
    let mesh = TriMesh::new(
        vec![
            Vec3::new(-1.0, 0.0, -1.0),
            Vec3::new(1.0, 0.0, -1.0),
            Vec3::new(1.0, 0.0, 1.0),
            Vec3::new(-1.0, 0.0, 1.0),
        ],
        &[[0, 2, 1], [0, 3, 2]],
    )
    .unwrap();
    let at = Vec3::new(0.2, 0.5, 0.1);
    let mesh = Obstacle::at_rest(Shape::Mesh(Arc::new(mesh)), at, LAW);
    let plane = Obstacle::at_rest(Shape::Plane { normal: Vec3::Y }, at, LAW);
    for p in [Vec3::new(0.4, 0.58, 0.3), Vec3::new(-0.5, 0.53, 0.8)] {
        let (mut a, mut b) = (one(1.0, 0.1, p, Vec3::ZERO), one(1.0, 0.1, p, Vec3::ZERO));
        let (fm, fp) = (
            force_on(&mut a, std::slice::from_ref(&mesh)),
            force_on(&mut b, std::slice::from_ref(&plane)),
        );
        assert!(fp.y > 10.0 && (fm - fp).length() < 1e-3, "{fm} vs {fp}");
    }
}

/// A deterministic pseudo-random number in [0, 1).
fn lcg(seed: &mut u64) -> f32 {
    *seed = seed
        .wrapping_mul(6_364_136_223_846_793_005)
        .wrapping_add(1_442_695_040_888_963_407);
    ((*seed >> 40) as f32) / (1u64 << 24) as f32
}

/// `n` obstacles of every bounded shape scattered in a cube of `side`, then two planes.
fn scattered(n: usize, side: f32, seed: u64) -> Vec<Obstacle> {
    let mut s = seed;
    let mut out: Vec<Obstacle> = (0..n)
        .map(|k| {
            let size = 0.02 + 0.05 * lcg(&mut s);
            let shape = match k % 3 {
                0 => Shape::Sphere { radius: size },
                1 => Shape::Box {
                    half_extents: Vec3::new(size, 0.5 * size, 0.8 * size),
                },
                _ => Shape::Capsule {
                    radius: 0.5 * size,
                    half_height: size,
                },
            };
            let p = Vec3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * side;
            let mut o = Obstacle::at_rest(shape, p, LAW);
            o.rotation = Quat::from_euler(glam::EulerRot::XYZ, lcg(&mut s), lcg(&mut s), 3.0);
            o.velocity = Vec3::new(lcg(&mut s), 0.0, -lcg(&mut s));
            o.law.damping = 2.0;
            o.law.friction = 0.3;
            o
        })
        .collect();
    out.push(Obstacle::at_rest(
        Shape::Plane { normal: Vec3::Y },
        Vec3::ZERO,
        LAW,
    ));
    out.push(Obstacle::at_rest(
        Shape::Plane {
            normal: Vec3::NEG_X,
        },
        Vec3::splat(side),
        LAW,
    ));
    out
}

fn particles<V: Vector>(n: usize, side: f32, seed: u64) -> Model<V> {
    let mut s = seed;
    let mut m = Model::new();
    for _ in 0..n {
        let p = V::from_vec3(Vec3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * side);
        let v = V::from_vec3(Vec3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s)) - 0.5);
        let i = m.add_particle(1.0, p, v).unwrap() as usize;
        m.masses.radius[i] = 0.01 + 0.02 * lcg(&mut s);
    }
    m
}

/// Every obstacle tested against every mass, in obstacle order (the planes come last, as in
/// the grid's lists).
fn brute_force<V: Vector>(m: &mut Model<V>, obstacles: &[Obstacle]) {
    let mut grid = ObstacleGrid::new();
    let r_max = m.masses.radius.iter().copied().fold(0.0, f32::max);
    grid.build(obstacles, r_max, V::DIM);
    for i in 0..m.masses.len() {
        let s = m.masses.state[i];
        let (p, v) = (s.position.to_vec3(), s.velocity.to_vec3());
        let mut sum = Vec3::ZERO;
        for o in &grid.placed {
            if let Some((n, depth, point)) = o.contact(p, m.masses.radius[i]) {
                let law = o.law.for_mass(m.masses.inv_mass[i]);
                sum += contact_force(n, depth, v - o.velocity_at(point), law);
            }
        }
        if sum != Vec3::ZERO {
            m.masses.force[i] += V::from_vec3(sum);
        }
    }
}

fn same_bits<V: Vector>(a: &[V], b: &[V]) -> bool {
    a.iter()
        .zip(b)
        .all(|(x, y)| (0..V::DIM).all(|d| x.coord(d).to_bits() == y.coord(d).to_bits()))
}

fn grid_matches_brute_force<V: Vector>(obstacles: usize) {
    let side = 2.0;
    let obstacles = scattered(obstacles, side, 5);
    let mut a = particles::<V>(5000, side, 9);
    let mut b = a.clone();
    apply_obstacles(
        &mut ObstacleGrid::new(),
        &mut a.masses,
        &obstacles,
        None,
        &Parallelism::Sequential,
    );
    brute_force(&mut b, &obstacles);
    let touching = b.masses.force.iter().filter(|f| **f != V::ZERO).count();
    assert!(touching > 50, "the test has contacts ({touching})");
    assert!(same_bits(&a.masses.force, &b.masses.force));
}

#[test]
fn grid_gives_the_bits_of_testing_every_obstacle_3d() {
    for n in [1, 30, 1000] {
        grid_matches_brute_force::<Vec3>(n);
    }
}

#[test]
fn grid_gives_the_bits_of_testing_every_obstacle_2d() {
    for n in [1, 300] {
        grid_matches_brute_force::<Vec2>(n);
    }
}

#[test]
fn thread_count_does_not_change_the_bits() {
    let obstacles = scattered(200, 4.0, 1);
    let run = |par: Parallelism| {
        let mut m = particles::<Vec3>(40_000, 4.0, 2);
        apply_obstacles(
            &mut ObstacleGrid::new(),
            &mut m.masses,
            &obstacles,
            None,
            &par,
        );
        m.masses.force
    };
    let one = run(Parallelism::Sequential);
    let two = run(Parallelism::with_threads(2).unwrap());
    assert!(same_bits(&one, &two));
}

#[test]
fn reactions_are_the_opposite_of_the_forces_on_the_masses() {
    let obstacles = scattered(40, 1.0, 3);
    let mut m = particles::<Vec3>(3000, 1.0, 4);
    let mut reactions = vec![Reaction::default(); obstacles.len()];
    apply_obstacles(
        &mut ObstacleGrid::new(),
        &mut m.masses,
        &obstacles,
        Some(&mut reactions),
        &Parallelism::Sequential,
    );
    let on_masses: Vec3 = m.masses.force.iter().copied().sum();
    let on_obstacles: Vec3 = reactions.iter().map(|r| r.force).sum();
    assert!(on_masses.length() > 1.0);
    assert!((on_masses + on_obstacles).length() < 1e-3 * on_masses.length());
    // One mass on the rim of a lone sphere: the torque is the arm × the force.
    let ball = Obstacle::at_rest(
        Shape::Sphere { radius: 0.5 },
        Vec3::ZERO,
        ObstacleLaw {
            friction: 0.5,
            ..LAW
        },
    );
    let mut m = one(
        1.0,
        0.1,
        Vec3::new(0.55, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
    );
    let mut r = [Reaction::default()];
    apply_obstacles(
        &mut ObstacleGrid::new(),
        &mut m.masses,
        &[ball],
        Some(&mut r),
        &Parallelism::Sequential,
    );
    let f = m.masses.force[0];
    assert_eq!(r[0].contacts, 1);
    // Normal 50 N along +x, friction 25 N along -y; the arm is (0.5, 0, 0).
    assert!((f - Vec3::new(50.0, -25.0, 0.0)).length() < 1e-3, "{f}");
    assert!(
        (r[0].torque - Vec3::new(0.0, 0.0, 12.5)).length() < 1e-3,
        "{}",
        r[0].torque
    );
}

#[test]
fn in_2d_the_plane_of_the_model_cuts_the_obstacle() {
    // A box turned 90° about z, drawn at z = 3 (a sprite's layer), touches a 2D mass.
    let mut o = Obstacle::at_rest(
        Shape::Box {
            half_extents: Vec3::new(0.5, 0.1, 0.0),
        },
        Vec3::new(0.0, 0.0, 3.0),
        LAW,
    );
    o.rotation = Quat::from_rotation_z(core::f32::consts::FRAC_PI_2);
    // Turned, the box is 0.2 wide along x and 1 tall along y.
    let mut m = one(1.0, 0.05, Vec2::new(0.14, 0.3), Vec2::ZERO);
    let f = force_on(&mut m, &[o]);
    assert!((f - Vec3::new(10.0, 0.0, 0.0)).length() < 1e-3, "{f}");
}
