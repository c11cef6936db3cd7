//! One mass on a spring to a fixed point: the measured period is LeapFrog's exact discrete
//! period, `cos(ω_d h) = 1 - Ka/2` (frequency warping), not the continuous `2π sqrt(m/k)`.

use crate::common::*;
use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

/// Displacement 0.2 from rest: at Ka = 3 the discrete amplitude is 0.2 / cos(ω_d h / 2) = 0.4,
/// short of the anchor (the 1D spring acts on the distance |x_b - x_a|).
/// Period in steps measured on `periods` oscillations of a 1D oscillator with stiffness `ka`.
fn period_1d(ka: f32, periods: f64) -> (f64, f64) {
    let mut app = headless_app::<f32>(1000.0, 1);
    let anchor = spawn(&mut app, PMat::fixed(0.0_f32));
    let bob = spawn(&mut app, PMat::particle(1.0, 1.2_f32));
    spawn(&mut app, Link::spring(anchor, bob).ka(ka).rest_length(1.0));
    trace::<f32>(&mut app, bob);
    let expected = std::f64::consts::TAU / (1.0 - f64::from(ka) / 2.0).acos();
    run_until(&mut app, (expected * periods) as u64 + 2);
    let x: Vec<f64> = traced::<f32>(&app).iter().map(|&x| f64::from(x)).collect();
    (measured_period(&x, 1.0), expected)
}

#[test]
fn period_matches_the_discrete_leapfrog_period() {
    for ka in [0.01_f32, 0.1, 1.0, 3.0] {
        let (measured, expected) = period_1d(ka, 200.0);
        let continuous = std::f64::consts::TAU / f64::from(ka).sqrt();
        let rel = (measured - expected).abs() / expected;
        assert!(
            rel < 1e-4,
            "Ka = {ka}: period {measured} steps, discrete theory {expected} (continuous {continuous}), rel {rel:e}"
        );
    }
}

#[test]
fn warping_is_measurable_at_high_stiffness() {
    // At Ka = 1 the continuous period (2π = 6.283 steps) and the discrete one (6 steps) differ
    // by 4.5 %: the measurement must side with the discrete one.
    let (measured, expected) = period_1d(1.0, 100.0);
    assert!((expected - 6.0).abs() < 1e-9);
    assert!((measured - 6.0).abs() < 1e-4, "measured {measured}");
}

#[test]
fn the_same_oscillator_in_3d_has_the_same_period() {
    let mut app = headless_app::<Vec3>(1000.0, 1);
    let dir = Vec3::new(1.0, 2.0, -2.0) / 3.0;
    let anchor = spawn(&mut app, PMat::fixed(Vec3::new(0.5, -1.0, 2.0)));
    let bob = spawn(
        &mut app,
        PMat::particle(1.0, Vec3::new(0.5, -1.0, 2.0) + dir * 1.5),
    );
    spawn(&mut app, Link::spring(anchor, bob).ka(0.1).rest_length(1.0));
    trace::<Vec3>(&mut app, bob);
    let expected = std::f64::consts::TAU / (1.0_f64 - 0.05).acos();
    run_until(&mut app, (expected * 200.0) as u64);
    let d: Vec<f64> = traced::<Vec3>(&app)
        .iter()
        .map(|&p| f64::from((p - Vec3::new(0.5, -1.0, 2.0)).length()))
        .collect();
    let measured = measured_period(&d, 1.0);
    assert!(
        (measured - expected).abs() / expected < 1e-4,
        "3D period {measured}, expected {expected}"
    );
}
