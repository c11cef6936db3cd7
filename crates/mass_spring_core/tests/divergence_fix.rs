//! The divergence fix over the whole stability map of each integrator: wherever a single
//! oscillator of `(Ka, Za)` is unstable, each factor the fix gives, applied alone, makes the run
//! stable; a factor is `None` only where that change alone cannot help. The same on a chain,
//! whose highest mode the predictor finds.

use mass_spring_core::divergence::{DivergenceCause, Growth, cause_of, fix, growth};
use mass_spring_core::stability::oscillator_stable;
use mass_spring_core::{Integrator, LinkLaw, Model, Parallelism, predict};

const H: f32 = 1e-3;

/// A chain of `n` unit masses from a fixed point, each link of `(ka, za)` scaled by `s` and
/// `d`, at a step `H / c` (physical parameters: `Fe` × `c`). True when it stays bounded (under
/// 1000 × its start) for `steps`.
fn runs_stable(
    integrator: Integrator,
    links: &[(f32, f32)],
    (s, d, c): (f32, f32, f32),
    steps: u32,
) -> bool {
    let mut m = chain(links, s, d);
    let h = H / c;
    let par = Parallelism::Sequential;
    for _ in 0..(steps as f32 * c) as u32 {
        if !m.step(h, integrator, &par, None) {
            return false;
        }
        if m.masses.state.iter().any(|s| s.position.abs() > 1.0) {
            return false;
        }
    }
    true
}

/// The chain of [`runs_stable`], its stiffnesses × `s` and dampings × `d`.
fn chain(links: &[(f32, f32)], s: f32, d: f32) -> Model<f32> {
    let mut m = Model::<f32>::new();
    let mut prev = m.add_fixed(0.0).unwrap();
    for (i, &(ka, za)) in links.iter().enumerate() {
        // Alternating start, so the highest mode is excited from the first step.
        let x0 = 1e-3 * if i % 2 == 0 { 1.0 } else { -1.0 };
        let bob = m.add_particle(1.0, x0, 0.0).unwrap();
        let law = LinkLaw::spring_damper(s * ka / (H * H), d * za / H, 0.0);
        m.add_link(prev, bob, law).unwrap();
        prev = bob;
    }
    m
}

#[test]
fn each_fix_alone_makes_every_unstable_oscillator_stable() {
    let kas = [0.05, 0.3, 1.0, 2.0, 3.0, 3.9, 4.5, 6.0, 10.0, 40.0];
    let zas = [0.0, 0.02, 0.2, 0.6, 1.0, 1.5, 2.2, 3.0, 6.0];
    let mut checked = 0;
    for integrator in Integrator::ALL {
        for &ka in &kas {
            for &za in &zas {
                if oscillator_stable(integrator, ka, za) {
                    continue;
                }
                let one = [(ka, za)];
                assert!(!runs_stable(integrator, &one, (1.0, 1.0, 1.0), 4000));
                let f = fix(integrator, ka, za);
                let cell = format!("{integrator:?} Ka = {ka}, Za = {za}: {f:?}");
                if let Some(a) = f.stiffness {
                    assert!(a < 1.0, "{cell}");
                    assert!(
                        runs_stable(integrator, &one, (a, 1.0, 1.0), 20_000),
                        "{cell}"
                    );
                    checked += 1;
                }
                if let Some(b) = f.damping {
                    assert!(b < 1.0, "{cell}");
                    assert!(
                        runs_stable(integrator, &one, (1.0, b, 1.0), 20_000),
                        "{cell}"
                    );
                    checked += 1;
                }
                if let Some(c) = f.sample_rate {
                    assert!(c > 1.0, "{cell}");
                    assert!(
                        runs_stable(integrator, &one, (1.0, 1.0, c), 20_000),
                        "{cell}"
                    );
                    checked += 1;
                }
                // A None is a change that cannot help: the boundary is never met by that
                // factor alone (checked on a fine ladder, far past the margin).
                let ladder = (1..400).map(|k| 0.985_f32.powi(k));
                if f.stiffness.is_none() {
                    assert!(
                        ladder
                            .clone()
                            .all(|a| !oscillator_stable(integrator, ka * a, za)),
                        "{cell}"
                    );
                }
                if f.damping.is_none() && za > 0.0 {
                    assert!(
                        ladder
                            .clone()
                            .all(|b| !oscillator_stable(integrator, ka, za * b)),
                        "{cell}"
                    );
                }
                if f.sample_rate.is_none() {
                    assert!(
                        ladder.map(|a| 1.0 / a).all(|c| !oscillator_stable(
                            integrator,
                            ka / (c * c),
                            za / c
                        )),
                        "{cell}"
                    );
                }
            }
        }
    }
    assert!(checked > 150, "{checked} factors checked");
}

#[test]
fn lowering_the_damping_alone_fixes_leapfrog_at_ka_3_za_0_6() {
    // Ka + 2 Za = 4.2 > 4. The old rule (2 Za < Ka: "too stiff") missed that Za < 0.5 is enough.
    let f = fix(Integrator::LeapFrog, 3.0, 0.6);
    let b = f.damping.expect("damping alone helps");
    // The boundary is Za = 0.5 (× 0.8333), then the 10 % margin.
    assert!((b - 0.5 / 0.6 * 0.9).abs() < 1e-3, "{f:?}");
    let a = f.stiffness.expect("stiffness alone helps");
    assert!((a - 2.8 / 3.0 * 0.9).abs() < 1e-3, "{f:?}");
    assert!(f.sample_rate.unwrap() > 1.0);
    // Its dominant root is real and below -1: the mode flips sign every step.
    assert_eq!(growth(Integrator::LeapFrog, 3.0, 0.6), Growth::Oscillating);
    // Za = 2.5 > 2 under LeapFrog: no stiffness can help, less damping does.
    let f = fix(Integrator::LeapFrog, 0.01, 2.5);
    assert_eq!(f.stiffness, None);
    assert!(f.damping.unwrap() < 2.0 / 2.5);
    assert_eq!(
        cause_of(Integrator::LeapFrog, 0.01, 2.5),
        DivergenceCause::TooViscous
    );
    // Ka = 6 undamped: no damping to lower.
    let f = fix(Integrator::LeapFrog, 6.0, 0.0);
    assert_eq!(f.damping, None);
    assert!((f.stiffness.unwrap() - 4.0 / 6.0 * 0.9).abs() < 1e-3);
    assert_eq!(
        cause_of(Integrator::LeapFrog, 6.0, 0.0),
        DivergenceCause::TooStiff
    );
    // Explicit Euler undamped is unstable at any Fe and any stiffness.
    let f = fix(Integrator::ExplicitEuler, 0.3, 0.0);
    assert_eq!((f.stiffness, f.damping, f.sample_rate), (None, None, None));
    // With positive parameters no scheme has a real root above 1; a negative stiffness (an
    // attractor, say) does: r² - 2.1 r + 1 = 0 has r = 1.37, growth without oscillation.
    assert_eq!(growth(Integrator::LeapFrog, -0.1, 0.0), Growth::Monotone);
    assert_eq!(
        growth(Integrator::LeapFrog, f32::NAN, 0.0),
        Growth::NonFinite
    );
}

#[test]
fn the_fix_of_the_highest_mode_makes_a_whole_chain_stable() {
    // Eight masses, links of mixed stiffness and damping: several modes, the highest found by
    // the predictor. Its (Ka, Za) decides every scheme's stability but explicit Euler's, whose
    // lightly damped low modes are unstable on their own (Ka < Za for each): there the single
    // mode is exact only for proportional damping (z = β k: one Za/Ka for every mode).
    let mixed: Vec<(f32, f32)> = (0..8)
        .map(|i| (0.4 + 0.25 * i as f32, 0.05 + 0.04 * (i % 3) as f32))
        .collect();
    let proportional: Vec<(f32, f32)> = mixed.iter().map(|&(ka, _)| (ka, 0.3 * ka)).collect();
    for integrator in Integrator::ALL {
        let links = if integrator == Integrator::ExplicitEuler {
            &proportional
        } else {
            &mixed
        };
        let r = predict(&chain(links, 1.0, 1.0), H, integrator);
        let unstable = !runs_stable(integrator, links, (1.0, 1.0, 1.0), 4000);
        assert_eq!(!r.stable, unstable, "{integrator:?}: {r:?}");
        if r.stable {
            continue;
        }
        let f = fix(integrator, r.highest_mode_ka, r.highest_mode_za);
        let mut any = false;
        for (factor, which) in [(f.stiffness, 0), (f.damping, 1), (f.sample_rate, 2)] {
            if let Some(x) = factor {
                any = true;
                let mut scales = [1.0; 3];
                scales[which] = x;
                let [s, d, c] = scales;
                assert!(
                    runs_stable(integrator, links, (s, d, c), 20_000),
                    "{integrator:?}: {f:?} ({r:?})"
                );
            }
        }
        assert!(any, "{integrator:?}: some change helps");
    }
}
