//! The test problems of the lab, each with its exact (or reference) solution.

use glam::Vec3;
use mass_spring_core::{Integrator, LinkLaw, Model, Parallelism, Vector};

/// Something to integrate over `[0, duration]` and measure against the truth.
pub trait Problem {
    /// Name for the charts.
    fn name(&self) -> &'static str;
    /// Simulated time.
    fn duration(&self) -> f64;
    /// Runs the problem with `steps` steps; the error at the end (non-finite when it diverged).
    fn error(&self, integrator: Integrator, steps: u32) -> f64;
}

fn oscillator(k: f32, z: f32, x0: f32) -> Model<f32> {
    let mut m = Model::new();
    let a = m.add_fixed(0.0).unwrap();
    let b = m.add_particle(1.0, x0, 0.0).unwrap();
    m.add_link(a, b, LinkLaw::spring_damper(k, z, 0.0)).unwrap();
    m
}

/// A unit mass on a spring-damper to a fixed point: `x'' = -ω² x - 2ζω x'`, `x(0) = 1`,
/// `v(0) = 0`, measured at t = 0.7 s (not at an extremum of the solution).
pub struct DampedOscillator {
    /// Natural frequency, rad/s.
    pub omega: f64,
    /// Damping ratio.
    pub zeta: f64,
}

impl DampedOscillator {
    /// The exact position at `t`.
    pub fn exact(&self, t: f64) -> f64 {
        let (w, z) = (self.omega, self.zeta);
        let wd = w * (1.0 - z * z).sqrt();
        (-z * w * t).exp() * ((wd * t).cos() + z * w / wd * (wd * t).sin())
    }
}

impl Problem for DampedOscillator {
    fn name(&self) -> &'static str {
        if self.zeta == 0.0 {
            "oscillator"
        } else {
            "damped oscillator"
        }
    }
    fn duration(&self) -> f64 {
        0.7
    }
    fn error(&self, integrator: Integrator, steps: u32) -> f64 {
        let h = (self.duration() / f64::from(steps)) as f32;
        let k = (self.omega * self.omega) as f32;
        let z = (2.0 * self.zeta * self.omega) as f32;
        let mut m = oscillator(k, z, 1.0);
        let par = Parallelism::Sequential;
        for _ in 0..steps {
            if !m.step(h, integrator, &par, None) {
                return f64::INFINITY;
            }
        }
        (f64::from(m.masses.state[1].position) - self.exact(self.duration())).abs()
    }
}

/// A fixed–fixed chain of `n` unit masses and springs `k`, started at rest in a mix of its
/// first and third modes; exact modal solution `Σ a_j φ_j cos(ω_j t)`,
/// `ω_j = 2 sqrt(k) sin(j π / (2(n+1)))`. Error: the largest displacement error at t = 0.7 s.
pub struct Chain {
    /// Masses.
    pub n: usize,
    /// Spring stiffness.
    pub k: f64,
}

impl Chain {
    fn mode(&self, j: usize, i: usize) -> f64 {
        (i as f64 * j as f64 * std::f64::consts::PI / (self.n + 1) as f64).sin()
    }
    fn omega(&self, j: usize) -> f64 {
        2.0 * self.k.sqrt() * (j as f64 * std::f64::consts::PI / (2.0 * (self.n + 1) as f64)).sin()
    }
    /// Exact displacement of mass `i` (1-based) at `t`.
    pub fn exact(&self, i: usize, t: f64) -> f64 {
        0.05 * self.mode(1, i) * (self.omega(1) * t).cos()
            + 0.02 * self.mode(3, i) * (self.omega(3) * t).cos()
    }
}

impl Problem for Chain {
    fn name(&self) -> &'static str {
        "fixed-fixed chain (n = 7)"
    }
    fn duration(&self) -> f64 {
        0.7
    }
    fn error(&self, integrator: Integrator, steps: u32) -> f64 {
        let h = (self.duration() / f64::from(steps)) as f32;
        let mut m = Model::<f32>::new();
        m.add_fixed(0.0).unwrap();
        for i in 1..=self.n {
            m.add_particle(1.0, i as f32 + self.exact(i, 0.0) as f32, 0.0)
                .unwrap();
        }
        m.add_fixed((self.n + 1) as f32).unwrap();
        for i in 0..=self.n as u32 {
            m.add_link(i, i + 1, LinkLaw::spring(self.k as f32, 1.0))
                .unwrap();
        }
        let par = Parallelism::Sequential;
        for _ in 0..steps {
            if !m.step(h, integrator, &par, None) {
                return f64::INFINITY;
            }
        }
        (1..=self.n)
            .map(|i| {
                let x = f64::from(m.masses.state[i].position) - i as f64;
                (x - self.exact(i, self.duration())).abs()
            })
            .fold(0.0, f64::max)
    }
}

/// A nonlinear 3D scene: a 6 × 6 cloth pinned by two corners, swinging under gravity, against a
/// reference computed by RK4 with 8 × the finest step.
pub struct HangingCloth {
    /// Reference final positions.
    reference: Vec<Vec3>,
}

const CLOTH: usize = 6;
const CLOTH_K: f32 = 400.0;
const CLOTH_Z: f32 = 0.05;

fn cloth() -> Model<Vec3> {
    let mut m = Model::new();
    for j in 0..CLOTH {
        for i in 0..CLOTH {
            let p = Vec3::new(i as f32 * 0.1, 0.0, j as f32 * 0.1);
            if j == 0 && (i == 0 || i == CLOTH - 1) {
                m.add_fixed(p).unwrap();
            } else {
                m.add_particle(0.05, p, Vec3::ZERO).unwrap();
            }
        }
    }
    let id = |i: usize, j: usize| (j * CLOTH + i) as u32;
    for j in 0..CLOTH {
        for i in 0..CLOTH {
            let mut link = |a: u32, b: u32| {
                let rest = (m.masses.state[b as usize].position
                    - m.masses.state[a as usize].position)
                    .length();
                m.add_link(a, b, LinkLaw::spring_damper(CLOTH_K, CLOTH_Z, rest))
                    .unwrap();
            };
            if i + 1 < CLOTH {
                link(id(i, j), id(i + 1, j));
            }
            if j + 1 < CLOTH {
                link(id(i, j), id(i, j + 1));
            }
            if i + 1 < CLOTH && j + 1 < CLOTH {
                link(id(i, j), id(i + 1, j + 1));
            }
        }
    }
    m
}

fn run_cloth(integrator: Integrator, steps: u32, duration: f64) -> Option<Vec<Vec3>> {
    let h = (duration / f64::from(steps)) as f32;
    let mut m = cloth();
    let par = Parallelism::Sequential;
    for _ in 0..steps {
        if !m.step(h, integrator, &par, Some(Vec3::NEG_Y * 9.81)) {
            return None;
        }
    }
    Some(
        m.masses
            .state
            .iter()
            .map(|s| s.position.to_vec3())
            .collect(),
    )
}

impl HangingCloth {
    /// The scene with its reference, computed with `steps` RK4 steps.
    pub fn new(reference_steps: u32) -> Self {
        let reference =
            run_cloth(Integrator::Rk4, reference_steps, 0.5).expect("the reference is stable");
        HangingCloth { reference }
    }
}

impl Problem for HangingCloth {
    fn name(&self) -> &'static str {
        "hanging cloth 6×6 (3D, nonlinear)"
    }
    fn duration(&self) -> f64 {
        0.5
    }
    fn error(&self, integrator: Integrator, steps: u32) -> f64 {
        match run_cloth(integrator, steps, self.duration()) {
            Some(p) => p
                .iter()
                .zip(&self.reference)
                .map(|(a, b)| f64::from((*a - *b).length()))
                .fold(0.0, f64::max),
            None => f64::INFINITY,
        }
    }
}

/// Relative energy error `|E(t) - E0| / E0` of an undamped oscillator (`Ka`) over `steps`
/// steps, sampled at geometrically spaced steps, with the synchronous-velocity energy
/// `(v² + ω² x²)/2` (LeapFrog's stored velocity is half a step behind: its energy oscillates,
/// bounded). Clamped to `[1e-7, 1e3]`: f32 resolution below, a diverged run above.
pub fn energy_error(integrator: Integrator, ka: f32, steps: u32) -> Vec<(f64, f64)> {
    let h = 1e-3_f32;
    let k = ka / (h * h);
    let mut m = oscillator(k, 0.0, 1.0);
    let par = Parallelism::Sequential;
    let energy = |m: &Model<f32>| {
        let s = m.masses.state[1];
        0.5 * f64::from(s.velocity).powi(2) + 0.5 * f64::from(k) * f64::from(s.position).powi(2)
    };
    let e0 = energy(&m);
    let mut out = Vec::new();
    let mut next = 1.0_f64;
    for n in 1..=steps {
        let finite = m.step(h, integrator, &par, None);
        if f64::from(n) >= next {
            next *= 1.03;
            let e = energy(&m);
            let err = if finite && e.is_finite() {
                ((e - e0) / e0).abs()
            } else {
                f64::INFINITY
            };
            out.push((f64::from(n) * f64::from(h), err.clamp(1e-7, 1e3)));
            if err >= 1e3 {
                break;
            }
        }
    }
    out
}

/// Whether a single oscillator of `(ka, za)` diverges within 2000 steps (1000-fold growth).
pub fn diverges(integrator: Integrator, ka: f32, za: f32) -> bool {
    let h = 1e-3;
    let mut m = oscillator(ka / (h * h), za / h, 1e-3);
    let par = Parallelism::Sequential;
    for _ in 0..2000 {
        if !m.step(h, integrator, &par, None) || m.masses.state[1].position.abs() > 1.0 {
            return true;
        }
    }
    false
}
