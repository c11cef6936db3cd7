//! The stability predictor against measured divergence on random networks: chains, random graphs
//! (1D) and pinned grids (2D), undamped or with proportional damping, under LeapFrog and RK4.
//! Outside a band of ±5 % around the predicted boundary, prediction and measurement must agree.

use glam::Vec2;
use mass_spring_core::stability::predict;
use mass_spring_core::{Integrator, LinkLaw, Model, Parallelism, Vector};

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
    fn range(&mut self, a: f32, b: f32) -> f32 {
        a + (b - a) * self.next()
    }
    fn int(&mut self, a: usize, b: usize) -> usize {
        a + (self.next() * (b - a + 1) as f32) as usize % (b - a + 1)
    }
}

/// A network as (masses: position, mass or None for fixed; links: a, b, k), the vector type
/// chosen by the kind.
struct Net<V> {
    masses: Vec<(V, Option<f32>)>,
    links: Vec<(u32, u32, f32)>,
}

fn chain(r: &mut Rng) -> Net<f32> {
    let n = r.int(2, 30);
    let mut masses = vec![(0.0, None)];
    for i in 1..=n {
        masses.push((i as f32, Some(r.range(0.5, 2.0))));
    }
    let fixed_end = r.next() < 0.5;
    if fixed_end {
        masses.push(((n + 1) as f32, None));
    }
    let links = (0..masses.len() - 1)
        .map(|i| (i as u32, i as u32 + 1, r.range(0.5, 2.0)))
        .collect();
    Net { masses, links }
}

fn random_graph(r: &mut Rng) -> Net<f32> {
    let n = r.int(3, 20);
    let mut masses = vec![(0.0, None)];
    for i in 1..=n {
        masses.push((i as f32 + r.range(-0.2, 0.2), Some(r.range(0.5, 2.0))));
    }
    let mut links = vec![(0, 1, r.range(0.5, 2.0))];
    for i in 1..=n as u32 {
        if i > 1 {
            links.push((i - 1, i, r.range(0.5, 2.0)));
        }
        for _ in 0..r.int(0, 2) {
            let j = r.int(1, n) as u32;
            if j != i {
                links.push((i, j, r.range(0.5, 2.0)));
            }
        }
    }
    Net { masses, links }
}

fn grid(r: &mut Rng) -> Net<Vec2> {
    let (w, h) = (r.int(2, 7), r.int(2, 7));
    let id = |i: usize, j: usize| (j * w + i) as u32;
    let mut masses = Vec::new();
    for j in 0..h {
        for i in 0..w {
            let m = if j == 0 {
                None
            } else {
                Some(r.range(0.5, 2.0))
            };
            masses.push((Vec2::new(i as f32, -(j as f32)), m));
        }
    }
    let mut links = Vec::new();
    for j in 0..h {
        for i in 0..w {
            if i + 1 < w {
                links.push((id(i, j), id(i + 1, j), r.range(0.5, 2.0)));
            }
            if j + 1 < h {
                links.push((id(i, j), id(i, j + 1), r.range(0.5, 2.0)));
            }
            if i + 1 < w && j + 1 < h && r.next() < 0.7 {
                links.push((id(i, j), id(i + 1, j + 1), r.range(0.5, 2.0)));
            }
        }
    }
    Net { masses, links }
}

/// Builds the model with stiffness × `scale` and damping `beta × k` (proportional).
fn build<V: Vector>(net: &Net<V>, scale: f32, beta: f32) -> Model<V> {
    let mut m = Model::new();
    for &(x, mass) in &net.masses {
        match mass {
            Some(mass) => m.add_particle(mass, x, V::ZERO).unwrap(),
            None => m.add_fixed(x).unwrap(),
        };
    }
    for &(a, b, k) in &net.links {
        let rest = (net.masses[b as usize].0 - net.masses[a as usize].0).length();
        let k = k * scale;
        m.add_link(a, b, LinkLaw::spring_damper(k, beta * k, rest))
            .unwrap();
    }
    m
}

/// True when a small random perturbation grows 1000-fold within 3000 steps.
fn diverges<V: Vector>(
    net: &Net<V>,
    scale: f32,
    beta: f32,
    integrator: Integrator,
    r: &mut Rng,
) -> bool {
    let mut m = build(net, scale, beta);
    let rest: Vec<V> = m.masses.state.iter().map(|s| s.position).collect();
    let amp = 1e-4;
    for (i, s) in m.masses.state.iter_mut().enumerate() {
        if m.masses.inv_mass[i] > 0.0 {
            let d = glam::Vec3::new(r.range(-1.0, 1.0), r.range(-1.0, 1.0), 0.0) * amp;
            s.position += V::from_vec3(d);
        }
    }
    let par = Parallelism::Sequential;
    for _ in 0..3000 {
        let finite = m.step(1.0, integrator, &par, None);
        let worst = m
            .masses
            .state
            .iter()
            .zip(&rest)
            .map(|(s, x)| (s.position - *x).length())
            .fold(0.0, f32::max);
        if !finite || worst > 1000.0 * amp {
            return true;
        }
    }
    false
}

/// Chooses the stiffness scale that puts the predicted highest mode at `target` × its limit.
fn scale_for<V: Vector>(net: &Net<V>, beta: f32, integrator: Integrator, target: f32) -> f32 {
    let mut s = 1.0;
    for _ in 0..6 {
        let rep = predict(&build(net, s, beta), 1.0, integrator);
        if rep.highest_mode_ka <= 0.0 || rep.limit <= 0.0 {
            break;
        }
        s *= target * rep.limit / rep.highest_mode_ka;
    }
    s
}

fn check<V: Vector>(net: &Net<V>, r: &mut Rng, tally: &mut (usize, usize, usize), label: &str) {
    let integrator = if r.next() < 0.25 {
        Integrator::Rk4
    } else {
        Integrator::LeapFrog
    };
    // Proportional damping: z = β k, with h = 1 (Za = β Ka).
    let beta = if r.next() < 0.5 {
        0.0
    } else {
        r.range(0.01, 0.3)
    };
    let target = r.range(0.5, 1.5);
    let scale = scale_for(net, beta, integrator, target);
    let report = predict(&build(net, scale, beta), 1.0, integrator);
    let ratio = report.highest_mode_ka / report.limit;
    if (ratio - 1.0).abs() < 0.05 {
        tally.2 += 1;
        return;
    }
    let measured = diverges(net, scale, beta, integrator, r);
    tally.0 += 1;
    if measured == report.stable {
        tally.1 += 1;
        eprintln!(
            "DISAGREE {label} {integrator:?} β {beta}: ratio {ratio}, predicted stable {}, measured divergence {measured}",
            report.stable
        );
    }
}

#[test]
fn predictor_agrees_with_measured_divergence_on_random_networks() {
    let mut r = Rng(42);
    // (tested, disagreements, skipped near the boundary)
    let mut tally = (0, 0, 0);
    for k in 0..240 {
        match k % 3 {
            0 => check(&chain(&mut r), &mut r, &mut tally, "chain"),
            1 => check(&random_graph(&mut r), &mut r, &mut tally, "graph"),
            _ => check(&grid(&mut r), &mut r, &mut tally, "grid"),
        }
    }
    let (tested, disagree, skipped) = tally;
    eprintln!(
        "{tested} networks tested, {disagree} disagreements, {skipped} within 5 % of the boundary"
    );
    assert!(tested >= 200, "{tested} tested");
    assert_eq!(disagree, 0);
}

#[test]
fn advice_names_what_to_change_and_it_works() {
    // A chain of 10 at Ka = 1.2 per link: the highest mode is near 4 × 1.2 > 4.
    let mut r = Rng(7);
    let net = Net::<f32> {
        masses: (0..12)
            .map(|i| (i as f32, if i == 0 || i == 11 { None } else { Some(1.0) }))
            .collect(),
        links: (0..11).map(|i| (i, i + 1, 1.2)).collect(),
    };
    let report = predict(&build(&net, 1.0, 0.0), 1.0, Integrator::LeapFrog);
    assert!(!report.stable);
    assert!(
        report.advice.contains("lower the stiffness") && report.advice.contains("raise Fe"),
        "{}",
        report.advice
    );
    // Its highest mode: 4 Ka sin²(10π/22) for a fixed-fixed chain of 10.
    let theory = 4.0 * 1.2 * (10.0 * std::f32::consts::PI / 22.0).sin().powi(2);
    assert!(
        (report.highest_mode_ka - theory).abs() < 1e-3 * theory,
        "{} vs {theory}",
        report.highest_mode_ka
    );
    // Following the first piece of advice makes it stable, measured.
    let factor = report.limit / report.highest_mode_ka * 0.97;
    assert!(!diverges(&net, factor, 0.0, Integrator::LeapFrog, &mut r));
    assert!(diverges(&net, 1.0, 0.0, Integrator::LeapFrog, &mut r));
}
