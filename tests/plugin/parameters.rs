//! Physical (`k`, `z`) or algorithmic (`Ka`, `Za`) parameters: `k = Ka m / h²`, `z = Za m / h`
//! with `h = 1/Fe` and `m` the mobile end's mass (the course notes' `k = Ka*m*h^2` is a typo).

use crate::common::*;
use bevy::prelude::*;
use bevy_mass_spring::mass_spring_core::LinkLaw;
use bevy_mass_spring::prelude::*;

fn law(app: &App) -> LinkLaw {
    app.world()
        .resource::<MassSpringSolver<Vec2>>()
        .model()
        .links
        .law()[0]
}

#[test]
fn algorithmic_parameters_resolve_with_the_right_formula() {
    let mut app = headless_app::<Vec2>(1000.0, 1);
    let anchor = spawn(&mut app, PMat::fixed(Vec2::ZERO));
    let bob = spawn(&mut app, PMat::particle(2.0, Vec2::X));
    spawn(&mut app, Link::spring_damper(anchor, bob).ka(0.1).za(0.01));
    run_until(&mut app, 1);
    let law0 = law(&app);
    let (stiffness, damping) = (law0.stiffness(), law0.damping());
    let rest_length = law0.rest_length().unwrap();
    // k = 0.1 * 2 / (1e-3)^2 = 2e5 (not 0.1 * 2 * 1e-6); z = 0.01 * 2 / 1e-3 = 20.
    assert!((stiffness - 2.0e5).abs() < 0.5, "k = {stiffness}");
    assert!((damping - 20.0).abs() < 1e-4, "z = {damping}");
    assert_eq!(rest_length, 1.0, "rest length = initial distance");

    // Doubling Fe keeps Ka and Za: k grows 4x, z 2x.
    app.world_mut()
        .resource_mut::<MassSpringClock>()
        .sample_rate = 2000.0;
    run_more(&mut app, 1);
    assert!((law(&app).stiffness() - 8.0e5).abs() < 2.0);
    assert!((law(&app).damping() - 40.0).abs() < 1e-3);

    // Changing the mass re-resolves too.
    app.world_mut().get_mut::<PMat<Vec2>>(bob).unwrap().mass = 4.0;
    run_more(&mut app, 1);
    assert!((law(&app).stiffness() - 1.6e6).abs() < 4.0);
}

#[test]
fn physical_parameters_stay_as_given() {
    let mut app = headless_app::<Vec2>(500.0, 1);
    let a = spawn(&mut app, PMat::particle(3.0, Vec2::ZERO));
    let b = spawn(&mut app, PMat::particle(5.0, Vec2::Y * 2.0));
    let link = spawn(&mut app, Link::spring(a, b).stiffness(400.0).damping(0.2));
    run_until(&mut app, 1);
    assert_eq!(law(&app).stiffness(), 400.0);
    assert_eq!(law(&app).damping(), 0.2);
    assert_eq!(
        app.world().get::<Link>(link).unwrap().rest_length,
        Some(2.0)
    );
    // Editing the component reaches the solver at the next step.
    app.world_mut().get_mut::<Link>(link).unwrap().stiffness = Some(Param::Physical(10.0));
    run_more(&mut app, 1);
    assert_eq!(law(&app).stiffness(), 10.0);
}

#[test]
fn both_mobile_ends_use_the_lighter_mass() {
    let mut app = headless_app::<Vec2>(100.0, 1);
    let a = spawn(&mut app, PMat::particle(3.0, Vec2::ZERO));
    let b = spawn(&mut app, PMat::particle(0.5, Vec2::X));
    spawn(&mut app, Link::spring(a, b).ka(0.2));
    run_until(&mut app, 1);
    // 0.2 * 0.5 / 0.01^2 = 1000.
    assert!((law(&app).stiffness() - 1000.0).abs() < 1e-2);
}

#[test]
fn a_2d_model_stores_two_coordinates() {
    use bevy_mass_spring::mass_spring_core::State;
    assert_eq!(size_of::<State<Vec2>>(), 4 * size_of::<f32>());
    assert_eq!(size_of::<State<f32>>(), 2 * size_of::<f32>());
    // position, velocity, mass, radius
    assert_eq!(size_of::<PMat<Vec2>>(), 6 * size_of::<f32>());
}

#[test]
fn a_link_tuned_to_a_frequency_rings_at_it_whatever_fe() {
    // 40 Hz at Fe = 1000 and at Fe = 300: LeapFrog's warping is compensated exactly.
    for fe in [1000.0_f32, 300.0] {
        let mut app = headless_app::<f32>(fe, 1);
        let anchor = spawn(&mut app, PMat::fixed(0.0_f32));
        let bob = spawn(&mut app, PMat::particle(0.7, 1.05_f32));
        spawn(
            &mut app,
            Link::spring(anchor, bob).frequency(40.0).rest_length(1.0),
        );
        trace::<f32>(&mut app, bob);
        run_until(&mut app, (fe * 2.0) as u64);
        let x: Vec<f64> = traced::<f32>(&app).iter().map(|&x| f64::from(x)).collect();
        let f = f64::from(fe) / measured_period(&x, 1.0);
        assert!((f - 40.0).abs() < 40.0 * 1e-4, "Fe = {fe}: rings at {f} Hz");
    }
}

#[test]
fn a_critically_damped_link_does_not_overshoot() {
    let mut app = headless_app::<f32>(1000.0, 1);
    let anchor = spawn(&mut app, PMat::fixed(0.0_f32));
    let bob = spawn(&mut app, PMat::particle(2.0, 1.2_f32));
    spawn(
        &mut app,
        Link::spring(anchor, bob)
            .frequency(5.0)
            .damping_ratio(1.0)
            .rest_length(1.0),
    );
    trace::<f32>(&mut app, bob);
    run_until(&mut app, 2000);
    let x = traced::<f32>(&app);
    assert!(
        x.iter().all(|&x| x >= 1.0 - 1e-5),
        "no overshoot below the rest length"
    );
    assert!((x.last().unwrap() - 1.0).abs() < 1e-4, "settled");
}
