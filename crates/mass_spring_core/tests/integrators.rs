//! The integrators against the facts of DESIGN.md §2: stability limits of a single oscillator,
//! convergence orders, LeapFrog's discrete energy invariant, implicit Euler's energy decay.

use mass_spring_core::{Integrator, LinkLaw, Model, Parallelism};

/// One unit mass on a spring-damper (rest length 0) to a fixed point at the origin, in 1D:
/// `x'' = -ω² x - (z/m) x'`, with `Ka = h² k`, `Za = h z`.
fn oscillator(ka: f32, za: f32, h: f32, x0: f32) -> Model<f32> {
    let mut m = Model::new();
    let anchor = m.add_fixed(0.0).unwrap();
    let bob = m.add_particle(1.0, x0, 0.0).unwrap();
    let law = LinkLaw::spring_damper(ka / (h * h), za / h, 0.0);
    m.add_link(anchor, bob, law).unwrap();
    m
}

/// True when the oscillator grows past 1000 × its start within `steps`.
fn diverges(integrator: Integrator, ka: f32, za: f32, steps: u32) -> bool {
    let h = 1e-3;
    let mut m = oscillator(ka, za, h, 1e-3);
    let par = Parallelism::Sequential;
    for _ in 0..steps {
        let finite = m.step(h, integrator, &par, None);
        let x = m.masses.state[1].position;
        if !finite || x.abs() > 1.0 {
            return true;
        }
    }
    false
}

/// The divergence boundary in `Ka` at damping `za`, by bisection.
fn measured_limit(integrator: Integrator, za: f32) -> f32 {
    let (mut stable, mut unstable) = (1e-3_f32, 20.0_f32);
    assert!(
        diverges(integrator, unstable, za, 20_000),
        "{integrator:?} diverges at Ka = 20"
    );
    for _ in 0..30 {
        let mid = 0.5 * (stable + unstable);
        if diverges(integrator, mid, za, 20_000) {
            unstable = mid;
        } else {
            stable = mid;
        }
    }
    0.5 * (stable + unstable)
}

#[test]
fn stability_limits_match_theory_within_one_percent() {
    // (scheme, Za, theoretical limit on Ka)
    let cases = [
        (Integrator::LeapFrog, 0.0, 4.0),
        (Integrator::LeapFrog, 0.5, 4.0 - 2.0 * 0.5), // Ka + 2 Za < 4
        (Integrator::SymplecticEuler, 0.0, 4.0),
        (Integrator::VelocityVerlet, 0.0, 4.0),
        (Integrator::Rk4, 0.0, 8.0),           // ω h ≤ 2√2
        (Integrator::ExplicitEuler, 0.2, 0.2), // Ka < Za
    ];
    for (integrator, za, theory) in cases {
        let limit = measured_limit(integrator, za);
        let rel = (limit - theory).abs() / theory;
        eprintln!("{integrator:?} Za = {za}: Ka limit {limit:.4} (theory {theory}, {rel:.2e})");
        assert!(
            rel < 0.01,
            "{integrator:?} at Za = {za}: measured Ka limit {limit}, theory {theory}"
        );
    }
    // Explicit Euler undamped diverges at any Ka (|r|² = 1 + Ka).
    assert!(diverges(Integrator::ExplicitEuler, 0.01, 0.0, 20_000));
}

#[test]
fn implicit_euler_is_unconditionally_stable_and_loses_energy_by_1_over_1_plus_ka() {
    let (ka, h) = (100.0_f32, 1e-3_f32);
    let mut m = oscillator(ka, 0.0, h, 1.0);
    let par = Parallelism::Sequential;
    let k = ka / (h * h);
    let energy = |m: &Model<f32>| {
        let s = m.masses.state[1];
        f64::from(0.5 * s.velocity * s.velocity + 0.5 * k * s.position * s.position)
    };
    let mut e = energy(&m);
    for n in 0..6 {
        assert!(m.step(h, Integrator::IMPLICIT_EULER, &par, None));
        let e1 = energy(&m);
        let ratio = e1 / e;
        let theory = 1.0 / (1.0 + f64::from(ka));
        assert!(
            (ratio - theory).abs() < 1e-3 * theory,
            "step {n}: ratio {ratio}, theory {theory}"
        );
        e = e1;
    }
    // And it stays bounded over a long run at that stiffness.
    for _ in 0..10_000 {
        assert!(m.step(h, Integrator::IMPLICIT_EULER, &par, None));
    }
    assert!(m.masses.state[1].position.abs() < 1.0);
}

/// Time at which errors are measured: not a multiple of the half period, where a phase error
/// would hide at an extremum of `cos`.
const T: f64 = 0.7;

/// Error at t = T of an undamped 1 Hz oscillator (x0 = 1) integrated with `n` steps.
fn error_at_t(integrator: Integrator, n: u32) -> f64 {
    let omega = std::f64::consts::TAU;
    let h = (T / f64::from(n)) as f32;
    let ka = (omega * omega) as f32 * h * h;
    let mut m = oscillator(ka, 0.0, h, 1.0);
    let par = Parallelism::Sequential;
    for _ in 0..n {
        m.step(h, integrator, &par, None);
    }
    (f64::from(m.masses.state[1].position) - (omega * T).cos()).abs()
}

/// Slope of log(error) against log(h) by least squares.
fn measured_order(integrator: Integrator, steps: &[u32]) -> f64 {
    let pts: Vec<(f64, f64)> = steps
        .iter()
        .map(|&n| ((T / n as f64).ln(), error_at_t(integrator, n).ln()))
        .collect();
    let k = pts.len() as f64;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |(a, b), p| (a + p.0, b + p.1));
    let (mx, my) = (sx / k, sy / k);
    let num: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let den: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    num / den
}

#[test]
fn convergence_orders_on_the_oscillator() {
    // Step counts where the error is well above f32 round-off (≈ 1e-6 after 1e3 steps).
    let first = [100, 200, 400, 800, 1600];
    let second = [20, 40, 80, 160, 320];
    // RK4's error reaches 1e-6 at 64 steps; fewer than 16 is not yet asymptotic.
    let fourth = [16, 22, 32, 45, 64];
    let cases = [
        (Integrator::LeapFrog, 2.0, &second[..]),
        (Integrator::SymplecticEuler, 1.0, &first[..]),
        (Integrator::ExplicitEuler, 1.0, &first[..]),
        (Integrator::VelocityVerlet, 2.0, &second[..]),
        (Integrator::Rk4, 4.0, &fourth[..]),
        (Integrator::IMPLICIT_EULER, 1.0, &first[..]),
    ];
    for (integrator, expected, steps) in cases {
        let order = measured_order(integrator, steps);
        eprintln!("{integrator:?}: order {order:.3} (expected {expected})");
        assert!(
            (order - expected).abs() <= 0.15,
            "{integrator:?}: measured order {order:.3}, expected {expected}"
        );
    }
}

#[test]
fn leapfrog_keeps_its_discrete_energy_invariant_over_a_million_steps() {
    // E = m/2 ((x(n+1) - x(n))/h)² + k/2 x(n) x(n+1) is exactly conserved by the recurrence;
    // in f32 only round-off moves it.
    let (ka, h) = (0.3_f32, 1e-3_f32);
    let k = f64::from(ka / (h * h));
    let mut m = oscillator(ka, 0.0, h, 0.5);
    let par = Parallelism::Sequential;
    let mut x_prev = f64::from(m.masses.state[1].position);
    let mut e0 = None;
    let mut worst = 0.0_f64;
    for _ in 0..1_000_000 {
        m.step(h, Integrator::LeapFrog, &par, None);
        let x = f64::from(m.masses.state[1].position);
        let v = (x - x_prev) / f64::from(h);
        let e = 0.5 * v * v + 0.5 * k * x_prev * x;
        let e0 = *e0.get_or_insert(e);
        worst = worst.max((e - e0).abs() / e0);
        x_prev = x;
    }
    eprintln!("LeapFrog invariant drift over 1e6 steps: {worst:e}");
    // A random walk of 1e6 roundings of relative size 2^-24 stays within ≈ 1e-4.
    assert!(worst < 1e-4, "relative drift of the invariant {worst:e}");
}
