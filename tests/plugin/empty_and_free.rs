//! A model need not have links (theory.md §1: a model of PMats alone must simulate), and an empty
//! one must not crash; fixed points never move; a particle with no macro-link feels nothing.

use crate::common::*;
use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

#[test]
fn empty_world_simulates_10k_steps() {
    let mut app = headless_app::<Vec3>(1000.0, 1);
    run_until(&mut app, 10_000);
    assert!(steps(&app) >= 10_000);
    assert_eq!(
        app.world()
            .resource::<MassSpringSolver<Vec3>>()
            .model()
            .masses
            .len(),
        0
    );
}

#[test]
fn pmat_only_world_simulates_10k_steps() {
    let mut app = headless_app::<Vec2>(1000.0, 1);
    let fixed = spawn(&mut app, PMat::fixed(Vec2::new(0.25, -3.0)));
    let v = Vec2::new(0.3, -0.4);
    let free = spawn(&mut app, PMat::particle(2.0, Vec2::ZERO).with_velocity(v));
    run_until(&mut app, 10_000);
    let n = steps(&app) as f32;
    let world = app.world();
    let fixed = world.get::<PMat<Vec2>>(fixed).unwrap();
    assert_eq!(
        fixed.position,
        Vec2::new(0.25, -3.0),
        "a fixed point never moves"
    );
    assert_eq!(fixed.velocity, Vec2::ZERO);
    // No link, no gravity resource: uniform motion, x = v t.
    let free = world.get::<PMat<Vec2>>(free).unwrap();
    assert_eq!(free.velocity, v);
    let expected = v * (n / 1000.0);
    assert!(
        (free.position - expected).length() < 1e-4 * expected.length(),
        "{} vs {expected}",
        free.position
    );
}

#[test]
fn fixed_points_stay_put_under_gravity_and_links() {
    let mut app = headless_app::<Vec3>(1000.0, 1);
    app.insert_resource(Gravity::new(Vec3::NEG_Y * 9.81));
    let left = spawn(&mut app, PMat::fixed(Vec3::new(-1.0, 0.0, 0.0)));
    let right = spawn(&mut app, PMat::fixed(Vec3::new(1.0, 0.0, 0.0)));
    let bob = spawn(&mut app, PMat::particle(1.0, Vec3::ZERO));
    spawn(&mut app, Link::spring_damper(left, bob).ka(0.1).za(0.05));
    spawn(&mut app, Link::spring_damper(bob, right).ka(0.1).za(0.05));
    run_until(&mut app, 10_000);
    let world = app.world();
    assert_eq!(
        world.get::<PMat<Vec3>>(left).unwrap().position,
        Vec3::new(-1.0, 0.0, 0.0)
    );
    assert_eq!(
        world.get::<PMat<Vec3>>(right).unwrap().position,
        Vec3::new(1.0, 0.0, 0.0)
    );
    assert!(
        world.get::<PMat<Vec3>>(bob).unwrap().position.y < 0.0,
        "the bob sags"
    );
}
