//! Two-way coupling with avian3d, headless: a crate on a rope, a cloth thrown at a free box, a
//! ball on a trampoline — each against what the physics predicts.

use std::time::Duration;

use avian3d::prelude::*;
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_mass_spring_avian::{AttachedToBody, MassSpringAvianPlugin};
use bevy_mass_spring_physics::prelude::{
    Drag, Link, LinkIndex, MassSpringClock, MassSpringPlugin3d, MassSpringSolver, PMat,
};

const G: f32 = 9.81;
/// One fixed timestep (bevy's 64 Hz) per frame.
const FRAME: Duration = Duration::from_micros(15_625);

fn app(gravity: f32) -> App {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        bevy::transform::TransformPlugin,
        PhysicsPlugins::default(),
        MassSpringPlugin3d::default().sample_rate(1000.0),
        MassSpringAvianPlugin::default(),
    ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(FRAME))
    .insert_resource(avian3d::prelude::Gravity(Vec3::NEG_Y * gravity))
    .insert_resource(bevy_mass_spring_physics::Gravity::new(
        Vec3::NEG_Y * gravity,
    ));
    // Avian registers some of its resources when the plugins finish (`App::run` does it).
    app.finish();
    app.cleanup();
    app
}

fn frames(app: &mut App, n: usize) {
    for _ in 0..n {
        app.update();
    }
}

fn steps(app: &App) -> u64 {
    app.world().resource::<MassSpringClock>().steps()
}

#[test]
fn a_crate_hanging_from_a_rope_pulls_it_with_its_weight() {
    let (m_crate, n) = (2.0_f32, 8);
    let mut app = app(G);
    let world = app.world_mut();
    let top = world.spawn(PMat::fixed(Vec3::new(0.0, 2.0, 0.0))).id();
    let crate_body = world
        .spawn((
            RigidBody::Dynamic,
            Collider::cuboid(0.2, 0.2, 0.2),
            Mass(m_crate),
            LinearDamping(4.0),
            AngularDamping(4.0),
            Transform::from_xyz(0.0, 2.0 - 0.1 * n as f32 - 0.2, 0.0),
        ))
        .id();
    // The rope: n - 1 mobile masses of 10 g, 10 cm apart, its last end tied to the crate's top.
    let mut ends = vec![top];
    for i in 1..n {
        let p = Vec3::new(0.0, 2.0 - 0.1 * i as f32, 0.0);
        ends.push(world.spawn(PMat::particle(0.01, p)).id());
    }
    let tie = world
        .spawn((
            PMat::fixed(Vec3::new(0.0, 2.0 - 0.1 * n as f32, 0.0)),
            AttachedToBody::new(crate_body, Vec3::new(0.0, 0.1, 0.0)),
        ))
        .id();
    ends.push(tie);
    let mut last = None;
    for w in ends.windows(2) {
        last = Some(
            world
                .spawn(
                    Link::spring_damper(w[0], w[1])
                        .stiffness(4000.0)
                        .damping(1.0),
                )
                .id(),
        );
    }
    world.insert_resource(Drag::new(0.02));
    frames(&mut app, 64 * 8);
    let index = *app.world().get::<LinkIndex>(last.unwrap()).unwrap();
    let solver = app.world().resource::<MassSpringSolver<Vec3>>();
    let tension = solver.link_force(index).unwrap().length();
    let weight = m_crate * G;
    assert!(
        (tension - weight).abs() < 0.01 * weight,
        "rope tension {tension} N, crate weight {weight} N"
    );
    // The crate hangs still under the rope's end, which follows it, and the force the tie
    // gave the crate over the last run held up its weight.
    let v = app.world().get::<LinearVelocity>(crate_body).unwrap().0;
    assert!(v.length() < 1e-3, "{v}");
    let tied = app.world().get::<AttachedToBody>(tie).unwrap();
    assert!(
        (tied.force() - Vec3::Y * weight).length() < 0.01 * weight,
        "{}",
        tied.force()
    );
}

/// Total momentum of the PMats and of the body.
fn momentum(app: &mut App, body: Entity) -> Vec3 {
    let world = app.world_mut();
    let mut p: Vec3 = world
        .query::<&PMat<Vec3>>()
        .iter(world)
        .filter(|m| !m.is_fixed())
        .map(|m| m.velocity * m.mass)
        .sum();
    let v = world.get::<LinearVelocity>(body).unwrap().0;
    p += v * world.get::<Mass>(body).unwrap().0;
    p
}

#[test]
fn a_cloth_thrown_at_a_free_box_exchanges_momentum_without_making_any() {
    let mut app = app(0.0);
    let world = app.world_mut();
    let body = world
        .spawn((
            RigidBody::Dynamic,
            Collider::cuboid(0.4, 0.4, 0.4),
            Mass(0.5),
            Transform::from_xyz(0.0, 0.0, 0.0),
        ))
        .id();
    // A 6 × 6 cloth of 10 g masses, radius 3 cm, 5 cm apart, flying at 2 m/s towards -x.
    let side = 6;
    let mut grid = Vec::new();
    for j in 0..side {
        for i in 0..side {
            let p = Vec3::new(0.5, -0.125 + 0.05 * i as f32, -0.125 + 0.05 * j as f32);
            let mut m = PMat::particle(0.01, p);
            m.velocity = Vec3::new(-2.0, 0.0, 0.0);
            m.radius = 0.03;
            grid.push(world.spawn(m).id());
        }
    }
    for j in 0..side {
        for i in 0..side {
            let a = grid[j * side + i];
            if i + 1 < side {
                world.spawn(
                    Link::spring_damper(a, grid[j * side + i + 1])
                        .stiffness(200.0)
                        .damping(0.05),
                );
            }
            if j + 1 < side {
                world.spawn(
                    Link::spring_damper(a, grid[(j + 1) * side + i])
                        .stiffness(200.0)
                        .damping(0.05),
                );
            }
        }
    }
    frames(&mut app, 1);
    let before = momentum(&mut app, body);
    assert!((before.x + 0.72).abs() < 1e-3, "{before}");
    frames(&mut app, 64);
    let after = momentum(&mut app, body);
    let v_box = app.world().get::<LinearVelocity>(body).unwrap().0;
    assert!(v_box.x < -0.3, "the box was pushed: {v_box}");
    assert!(
        (after - before).length() < 0.01 * before.length(),
        "momentum {before} before, {after} after"
    );
}

#[test]
fn a_ball_dropped_on_a_trampoline_bounces_and_comes_to_rest_on_it() {
    let mut app = app(G);
    let world = app.world_mut();
    // A 15 × 15 cloth 5 cm apart, pinned all round, its masses of 10 g with a 2.5 cm radius.
    let n = 15;
    let mut grid = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let p = Vec3::new(-0.35 + 0.05 * i as f32, 0.0, -0.35 + 0.05 * j as f32);
            let edge = i == 0 || j == 0 || i == n - 1 || j == n - 1;
            let mut m = if edge {
                PMat::fixed(p)
            } else {
                PMat::particle(0.01, p)
            };
            m.radius = 0.025;
            grid.push(world.spawn(m).id());
        }
    }
    for j in 0..n {
        for i in 0..n {
            let a = grid[j * n + i];
            if i + 1 < n {
                world.spawn(
                    Link::spring_damper(a, grid[j * n + i + 1])
                        .stiffness(300.0)
                        .damping(0.05),
                );
            }
            if j + 1 < n {
                world.spawn(
                    Link::spring_damper(a, grid[(j + 1) * n + i])
                        .stiffness(300.0)
                        .damping(0.05),
                );
            }
        }
    }
    world.insert_resource(Drag::new(0.005));
    let ball = world
        .spawn((
            RigidBody::Dynamic,
            Collider::sphere(0.1),
            Mass(1.0),
            Transform::from_xyz(0.0, 0.5, 0.0),
        ))
        .id();
    let mut lowest = f32::MAX;
    let mut rose = false;
    let mut was_falling = false;
    for _ in 0..64 * 8 {
        frames(&mut app, 1);
        let y = app.world().get::<Transform>(ball).unwrap().translation.y;
        let vy = app.world().get::<LinearVelocity>(ball).unwrap().0.y;
        lowest = lowest.min(y);
        if vy < -0.5 {
            was_falling = true;
        }
        if was_falling && vy > 0.3 {
            rose = true;
        }
    }
    let y = app.world().get::<Transform>(ball).unwrap().translation.y;
    let v = app.world().get::<LinearVelocity>(ball).unwrap().0;
    assert!(rose, "the ball bounced");
    assert!(
        lowest > -0.3,
        "it never went through the cloth (lowest {lowest})"
    );
    assert!(v.length() < 0.05, "it came to rest: {v}");
    // At rest on the sagging cloth: above the cloth's lowest mass by about its radius.
    let world = app.world_mut();
    let cloth_low = world
        .query::<&PMat<Vec3>>()
        .iter(world)
        .map(|m| m.position.y)
        .fold(f32::MAX, f32::min);
    assert!(
        y > cloth_low + 0.1,
        "ball at {y}, cloth down to {cloth_low}"
    );
    assert!(steps(&app) > 7000);
}
