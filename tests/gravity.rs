//! Gravity is a macro-link (a resource): free fall follows LeapFrog's exact discrete solution,
//! and a damped rope between two fixed points settles with no net force on any particle.

mod common;

use bevy::prelude::*;
use bevy_mass_spring::prelude::*;
use common::*;

#[test]
fn free_fall_matches_g_t2_over_2_plus_the_leapfrog_offset() {
    let fe = 100.0_f32;
    let g = 9.81_f64;
    let mut app = headless_app::<Vec2>(fe, 1);
    app.insert_resource(Gravity(Vec2::new(0.0, -9.81)));
    let ball = spawn(&mut app, PMat::particle(0.5, Vec2::ZERO));
    trace::<Vec2>(&mut app, ball);
    run_until(&mut app, 200);
    let h = 1.0 / f64::from(fe);
    for (i, p) in traced::<Vec2>(&app).iter().enumerate().skip(9).step_by(10) {
        let n = (i + 1) as f64;
        let t = n * h;
        // v(n+½) = (n+1) g h and x(n) = h Σ v: x = g t (t + h) / 2 — the continuous g t²/2 plus
        // the O(h) offset g h t / 2 of a scheme started with v(−½) = 0.
        let exact_discrete = -g * t * (t + h) / 2.0;
        let continuous = -g * t * t / 2.0;
        let y = f64::from(p.y);
        // f32 round-off of n additions x += h v, each within one ulp.
        let rounding = n * f64::from(f32::EPSILON) * exact_discrete.abs();
        assert!(
            (y - exact_discrete).abs() < rounding,
            "step {n}: y = {y}, discrete {exact_discrete}"
        );
        assert!(
            ((y - continuous) - (-g * h * t / 2.0)).abs() < rounding,
            "the offset from g t²/2 is g h t / 2"
        );
        assert!(g * h * t / 2.0 > 20.0 * rounding, "the offset is resolved");
        assert_eq!(p.x, 0.0);
    }
}

#[test]
fn no_gravity_resource_no_force() {
    let mut app = headless_app::<Vec3>(1000.0, 1);
    let ball = spawn(&mut app, PMat::particle(1.0, Vec3::ONE));
    run_until(&mut app, 500);
    assert_eq!(
        app.world().get::<PMat<Vec3>>(ball).unwrap().position,
        Vec3::ONE
    );
    // Switching it on then off again.
    app.insert_resource(Gravity(Vec3::NEG_Y * 9.81));
    run_until(&mut app, 1000);
    let y = app.world().get::<PMat<Vec3>>(ball).unwrap().position.y;
    assert!(y < 1.0);
    app.world_mut().remove_resource::<Gravity<Vec3>>();
    let v = app.world().get::<PMat<Vec3>>(ball).unwrap().velocity;
    run_until(&mut app, 1500);
    assert_eq!(app.world().get::<PMat<Vec3>>(ball).unwrap().velocity, v);
}

/// Net force on each particle, read between the `Links` and `Integrate` stages.
#[derive(Resource, Default)]
struct NetForces(Vec<(Entity, Vec3)>);

fn read_forces(
    solver: Res<MassSpringSolver<Vec3>>,
    pmats: Query<(Entity, &PMat<Vec3>)>,
    mut out: ResMut<NetForces>,
) {
    out.0 = pmats
        .iter()
        .filter(|(_, p)| !p.is_fixed())
        .map(|(e, _)| (e, solver.force(e).unwrap()))
        .collect();
}

#[test]
fn damped_rope_settles_with_zero_net_force() {
    // The seed's corde: 2 fixed points, 7 particles, 8 spring-dampers, under gravity.
    let g = 9.81;
    let mut app = headless_app::<Vec3>(100.0, 1);
    app.insert_resource(Gravity(Vec3::NEG_Y * g))
        .init_resource::<NetForces>()
        .add_systems(
            MassSpringSchedule,
            read_forces
                .after(MassSpringSystems::Links)
                .before(MassSpringSystems::Integrate),
        );
    let mut chain = vec![spawn(&mut app, PMat::fixed(Vec3::ZERO))];
    for i in 1..=7 {
        chain.push(spawn(
            &mut app,
            PMat::particle(1.0, Vec3::X * i as f32 * 0.25),
        ));
    }
    chain.push(spawn(&mut app, PMat::fixed(Vec3::X * 2.0)));
    for w in chain.windows(2) {
        spawn(&mut app, Link::spring_damper(w[0], w[1]).ka(0.1).za(0.2));
    }
    run_until(&mut app, 20_000);
    let forces = &app.world().resource::<NetForces>().0;
    assert_eq!(forces.len(), 7);
    for (e, f) in forces {
        assert!(f.length() < 1e-3 * g, "{e}: net force {f} at rest");
        let p = app.world().get::<PMat<Vec3>>(*e).unwrap();
        assert!(
            p.velocity.length() < 1e-5,
            "{e} still moves at {}",
            p.velocity
        );
        assert!(p.position.y < 0.0, "the rope sags under gravity");
    }
    // Symmetric about the middle particle.
    let y = |i: usize| app.world().get::<PMat<Vec3>>(chain[i]).unwrap().position.y;
    assert!((y(1) - y(7)).abs() < 1e-5 && (y(3) - y(5)).abs() < 1e-5);
    assert!(y(4) < y(3) && y(3) < y(2) && y(2) < y(1));
}
