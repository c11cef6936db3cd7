//! The 2D coupling with avian2d, headless: a crate on a rope, a cloth strip thrown at a free box.

use std::time::Duration;

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_mass_spring_avian::avian2d::prelude::*;
use bevy_mass_spring_avian::{AttachedToBody2d, MassSpringAvian2dPlugin};
use bevy_mass_spring_physics::prelude::{
    Drag, Link, LinkIndex, MassSpringPlugin2d, MassSpringSolver, PMat,
};

const G: f32 = 9.81;
const FRAME: Duration = Duration::from_micros(15_625);

fn app(gravity: f32) -> App {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        bevy::transform::TransformPlugin,
        PhysicsPlugins::default(),
        MassSpringPlugin2d::default().sample_rate(1000.0),
        MassSpringAvian2dPlugin::default(),
    ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(FRAME))
    .insert_resource(bevy_mass_spring_avian::avian2d::prelude::Gravity(
        Vec2::NEG_Y * gravity,
    ))
    .insert_resource(bevy_mass_spring_physics::Gravity::new(
        Vec2::NEG_Y * gravity,
    ));
    app.finish();
    app.cleanup();
    app
}

fn frames(app: &mut App, n: usize) {
    for _ in 0..n {
        app.update();
    }
}

#[test]
fn a_crate_hanging_from_a_rope_in_2d_pulls_it_with_its_weight() {
    let (m_crate, n) = (2.0_f32, 8);
    let mut app = app(G);
    let world = app.world_mut();
    let top = world.spawn(PMat::fixed(Vec2::new(0.0, 2.0))).id();
    let crate_body = world
        .spawn((
            RigidBody::Dynamic,
            Collider::rectangle(0.2, 0.2),
            Mass(m_crate),
            LinearDamping(4.0),
            AngularDamping(4.0),
            Transform::from_xyz(0.0, 2.0 - 0.1 * n as f32 - 0.1, 0.0),
        ))
        .id();
    let mut ends = vec![top];
    for i in 1..n {
        ends.push(
            world
                .spawn(PMat::particle(0.01, Vec2::new(0.0, 2.0 - 0.1 * i as f32)))
                .id(),
        );
    }
    let tie = world
        .spawn((
            PMat::fixed(Vec2::new(0.0, 2.0 - 0.1 * n as f32)),
            AttachedToBody2d::new(crate_body, Vec2::new(0.0, 0.1)),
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
    let solver = app.world().resource::<MassSpringSolver<Vec2>>();
    let tension = solver.link_force(index).unwrap().length();
    let weight = m_crate * G;
    assert!(
        (tension - weight).abs() < 0.01 * weight,
        "rope tension {tension} N, crate weight {weight} N"
    );
    let v = app.world().get::<LinearVelocity>(crate_body).unwrap().0;
    assert!(v.length() < 1e-3, "{v}");
    let tied = app.world().get::<AttachedToBody2d>(tie).unwrap();
    assert!(
        (tied.force() - Vec2::Y * weight).length() < 0.01 * weight,
        "{}",
        tied.force()
    );
}

#[test]
fn a_strip_thrown_at_a_free_box_in_2d_exchanges_momentum_without_making_any() {
    let mut app = app(0.0);
    let world = app.world_mut();
    let body = world
        .spawn((
            RigidBody::Dynamic,
            Collider::rectangle(0.4, 0.4),
            Mass(0.5),
            Transform::IDENTITY,
        ))
        .id();
    // A vertical strip of 8 masses flying at 2 m/s towards -x.
    let strip: Vec<Entity> = (0..8)
        .map(|i| {
            let mut m = PMat::particle(0.01, Vec2::new(0.5, -0.175 + 0.05 * i as f32));
            m.velocity = Vec2::new(-2.0, 0.0);
            m.radius = 0.03;
            world.spawn(m).id()
        })
        .collect();
    for w in strip.windows(2) {
        world.spawn(
            Link::spring_damper(w[0], w[1])
                .stiffness(200.0)
                .damping(0.05),
        );
    }
    let momentum = |app: &mut App| {
        let world = app.world_mut();
        let p: Vec2 = world
            .query::<&PMat<Vec2>>()
            .iter(world)
            .map(|m| m.velocity * m.mass)
            .sum();
        p + world.get::<LinearVelocity>(body).unwrap().0 * 0.5
    };
    frames(&mut app, 1);
    let before = momentum(&mut app);
    assert!((before.x + 0.16).abs() < 1e-3, "{before}");
    frames(&mut app, 64);
    let after = momentum(&mut app);
    let v_box = app.world().get::<LinearVelocity>(body).unwrap().0;
    assert!(v_box.x < -0.1, "the box was pushed: {v_box}");
    assert!(
        (after - before).length() < 0.01 * before.length(),
        "momentum {before} before, {after} after"
    );
}
