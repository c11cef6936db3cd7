//! A fixed–fixed chain of n = 7 masses: its lowest mode oscillates at
//! `ω_1 = 2 sqrt(k/m) sin(π / (2(n+1)))`, warped by LeapFrog to `ω_d = (2/h) asin(ω_1 h / 2)`.

use crate::common::*;
use bevy_mass_spring::prelude::*;

#[test]
fn lowest_mode_of_a_fixed_fixed_chain() {
    let n = 7;
    let (fe, ka) = (1000.0_f32, 0.5_f32);
    let mut app = headless_app::<f32>(fe, 1);
    let spacing = 1.0_f32;
    let amplitude = 0.05_f64;
    let mut ends = vec![spawn(&mut app, PMat::fixed(0.0_f32))];
    for i in 1..=n {
        // Start in the shape of the first mode, u_i = A sin(i π / (n + 1)).
        let u = amplitude * (i as f64 * std::f64::consts::PI / (n + 1) as f64).sin();
        ends.push(spawn(
            &mut app,
            PMat::particle(1.0, i as f32 * spacing + u as f32),
        ));
    }
    ends.push(spawn(&mut app, PMat::fixed((n + 1) as f32 * spacing)));
    for w in ends.windows(2) {
        spawn(
            &mut app,
            Link::spring(w[0], w[1]).ka(ka).rest_length(spacing),
        );
    }
    let middle = ends[4];
    trace::<f32>(&mut app, middle);

    let h = 1.0 / f64::from(fe);
    let k = f64::from(ka) / (h * h); // m = 1
    let omega_1 = 2.0 * k.sqrt() * (std::f64::consts::PI / (2.0 * (n + 1) as f64)).sin();
    let omega_d = (2.0 / h) * (omega_1 * h / 2.0).asin();
    let expected = std::f64::consts::TAU / (omega_d * h);
    run_until(&mut app, (expected * 150.0) as u64);
    let x: Vec<f64> = traced::<f32>(&app).iter().map(|&x| f64::from(x)).collect();
    let measured = measured_period(&x, 4.0);
    let rel = (measured - expected).abs() / expected;
    let unwarped = std::f64::consts::TAU / (omega_1 * h);
    assert!(
        rel < 1e-4,
        "period {measured} steps, warped theory {expected}, unwarped {unwarped}, rel {rel:e}"
    );
    // The warping is visible at this Ka: the unwarped period is off by far more than the error.
    assert!((unwarped - expected).abs() / expected > 10.0 * rel);
}
