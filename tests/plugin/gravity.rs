//! Gravity is a macro-link (a resource): free fall follows LeapFrog's exact discrete solution,
//! and a damped rope between two fixed points settles with no net force on any particle.

use crate::common::*;
use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

/// Heights of a ball dropped from rest under gravity, after each step.
fn free_fall(integrator: Integrator, fe: f32) -> Vec<f64> {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        MassSpringPlugin2d::default()
            .sample_rate(fe)
            .threads(1)
            .integrator(integrator),
    ))
    .insert_resource(bevy::time::TimeUpdateStrategy::ManualDuration(FRAME))
    .insert_resource(Gravity::new(Vec2::new(0.0, -9.81)));
    let ball = spawn(&mut app, PMat::particle(0.5, Vec2::ZERO));
    trace::<Vec2>(&mut app, ball);
    run_until(&mut app, 200);
    traced::<Vec2>(&app)
        .iter()
        .map(|p| f64::from(p.y))
        .collect()
}

#[test]
fn free_fall_is_exact_with_leapfrog_and_offset_by_o_h_with_symplectic_euler() {
    let (fe, g) = (100.0_f32, 9.81_f64);
    let h = 1.0 / f64::from(fe);
    let leapfrog = free_fall(Integrator::LeapFrog, fe);
    let euler = free_fall(Integrator::SymplecticEuler, fe);
    for n in (10..=200).step_by(10) {
        let t = n as f64 * h;
        // f32 round-off of n additions x += h v, each within one ulp.
        let rounding = n as f64 * f64::from(f32::EPSILON) * g * t * t / 2.0;
        // LeapFrog starts with the half step v(h/2) = v0 + (h/2) a0: x(n) = g t² / 2 exactly.
        let y = leapfrog[n - 1];
        assert!(
            (y + g * t * t / 2.0).abs() < rounding,
            "LeapFrog step {n}: {y}"
        );
        // Symplectic Euler starts with a full kick: x(n) = g t (t + h) / 2, an O(h) offset
        // g h t / 2 from the continuous solution.
        let y = euler[n - 1];
        assert!(
            (y + g * t * (t + h) / 2.0).abs() < rounding,
            "Euler step {n}: {y}"
        );
        assert!(g * h * t / 2.0 > 20.0 * rounding, "the offset is resolved");
    }
}

#[test]
fn gravity_acts_on_its_groups_only() {
    // The course notes' "gravity on M1…M2": group 1 falls (exactly, under LeapFrog), group 2
    // and a mass in both groups' complement float.
    let (fe, g) = (100.0_f32, 9.81_f64);
    let mut app = headless_app::<Vec2>(fe, 1);
    app.insert_resource(Gravity::new(Vec2::new(0.0, -9.81)).with_groups(0b01));
    let falls = spawn(
        &mut app,
        (PMat::particle(2.0, Vec2::ZERO), MacroLinkGroups(0b01)),
    );
    let floats = spawn(
        &mut app,
        (PMat::particle(2.0, Vec2::X), MacroLinkGroups(0b10)),
    );
    let both = spawn(
        &mut app,
        (PMat::particle(1.0, Vec2::Y), MacroLinkGroups(0b11)),
    );
    run_until(&mut app, 100);
    let y = |e: Entity| f64::from(app.world().get::<PMat<Vec2>>(e).unwrap().position.y);
    let t = steps(&app) as f64 / f64::from(fe);
    assert!((y(falls) + g * t * t / 2.0).abs() < 1e-4, "{}", y(falls));
    assert!(
        (y(both) - 1.0 + g * t * t / 2.0).abs() < 1e-4,
        "{}",
        y(both)
    );
    assert_eq!(
        app.world().get::<PMat<Vec2>>(floats).unwrap().position,
        Vec2::X
    );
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
    app.insert_resource(Gravity::new(Vec3::NEG_Y * 9.81));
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
    // The course notes' corde: 2 fixed points, 7 particles, 8 spring-dampers, under gravity.
    let g = 9.81;
    let mut app = headless_app::<Vec3>(100.0, 1);
    app.insert_resource(Gravity::new(Vec3::NEG_Y * g))
        .init_resource::<NetForces>()
        .add_systems(
            MassSpringSubstepSchedule,
            read_forces
                .after(MassSpringSubstepSystems::Links)
                .before(MassSpringSubstepSystems::Integrate),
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
