//! The test problems of the lab, each with its exact (or reference) solution. The
//! work-precision problems run through the plugin, as scene files in a headless `App`
//! ([`HeadlessScene`]): their timings are the plugin's. The energy and stability sweeps (tens of
//! thousands of tiny runs) use the core's `Model::step`, which gives the plugin's bits (a test
//! below checks it for every integrator).

use std::time::Instant;

use bevy_mass_spring_physics::{PhysicsVector, SimulationDiverged};
use glam::Vec3;
use mass_spring_core::{Integrator, LinkLaw, Model, Parallelism};
use mass_spring_scene::{Coords, HeadlessScene, LinkEntry, MassEntry, SceneFile};

/// Something to integrate over `[0, duration]` and measure against the truth.
pub trait Problem {
    /// Name for the charts.
    fn name(&self) -> &'static str;
    /// Simulated time.
    fn duration(&self) -> f64;
    /// Runs the problem through the plugin with `steps` steps: the wall time of the stepping
    /// (not of building the `App`) and the error at the end (infinite when it diverged).
    fn run(&self, integrator: Integrator, steps: u32) -> (f64, f64);
}

/// A scene of `dimension` running `steps` steps over `duration` under `integrator`.
fn scene(dimension: u32, integrator: Integrator, steps: u32, duration: f64) -> SceneFile {
    SceneFile {
        integrator: integrator.name().into(),
        ..SceneFile::new(dimension, (f64::from(steps) / duration) as f32)
    }
}

fn mass(name: String, position: &[f32], mass: Option<f32>) -> MassEntry {
    MassEntry {
        name,
        fixed: mass.is_none(),
        mass,
        position: Coords(position.to_vec()),
        ..MassEntry::default()
    }
}

fn link(a: String, b: String, k: f32, z: f32, rest_length: Option<f32>) -> LinkEntry {
    LinkEntry {
        a,
        b,
        stiffness: Some(k),
        damping: (z > 0.0).then_some(z),
        rest_length,
        ..LinkEntry::default()
    }
}

/// Steps the scene through the plugin: seconds spent stepping, and the final positions of its
/// masses (`None` when it diverged).
fn stepped<V: PhysicsVector>(file: &SceneFile, steps: u32) -> (f64, Option<Vec<V>>) {
    let mut s = HeadlessScene::<V>::new(file, "lab", 1).expect("the lab's scenes are valid");
    let start = Instant::now();
    let ran = s.run(steps);
    let seconds = start.elapsed().as_secs_f64();
    let diverged = !s.drain::<SimulationDiverged>().is_empty();
    let positions: Option<Vec<V>> = s
        .states()
        .map(|st| st.map(|st| st.position).filter(|p| p.is_finite()))
        .collect();
    let ok = ran == u64::from(steps) && !diverged;
    (seconds, positions.filter(|_| ok))
}

fn oscillator_scene(k: f32, z: f32, x0: f32) -> SceneFile {
    SceneFile {
        masses: vec![
            mass("anchor".into(), &[0.0], None),
            mass("bob".into(), &[x0], Some(1.0)),
        ],
        links: vec![link("anchor".into(), "bob".into(), k, z, Some(0.0))],
        ..SceneFile::new(1, 1000.0)
    }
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
    fn run(&self, integrator: Integrator, steps: u32) -> (f64, f64) {
        let k = (self.omega * self.omega) as f32;
        let z = (2.0 * self.zeta * self.omega) as f32;
        let file = SceneFile {
            sample_rate: (f64::from(steps) / self.duration()) as f32,
            integrator: integrator.name().into(),
            ..oscillator_scene(k, z, 1.0)
        };
        let (seconds, positions) = stepped::<f32>(&file, steps);
        let error = positions.map_or(f64::INFINITY, |p| {
            (f64::from(p[1]) - self.exact(self.duration())).abs()
        });
        (seconds, error)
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
    fn run(&self, integrator: Integrator, steps: u32) -> (f64, f64) {
        let mut file = scene(1, integrator, steps, self.duration());
        let n = self.n;
        for i in 0..=n + 1 {
            let fixed = i == 0 || i == n + 1;
            let x = i as f32
                + if fixed {
                    0.0
                } else {
                    self.exact(i, 0.0) as f32
                };
            file.masses
                .push(mass(format!("m{i}"), &[x], (!fixed).then_some(1.0)));
        }
        for i in 0..=n {
            let l = link(
                format!("m{i}"),
                format!("m{}", i + 1),
                self.k as f32,
                0.0,
                Some(1.0),
            );
            file.links.push(l);
        }
        let (seconds, positions) = stepped::<f32>(&file, steps);
        let error = positions.map_or(f64::INFINITY, |p| {
            (1..=n)
                .map(|i| {
                    let x = f64::from(p[i]) - i as f64;
                    (x - self.exact(i, self.duration())).abs()
                })
                .fold(0.0, f64::max)
        });
        (seconds, error)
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
const CLOTH_DURATION: f64 = 0.5;

fn cloth(integrator: Integrator, steps: u32) -> SceneFile {
    let mut file = scene(3, integrator, steps, CLOTH_DURATION);
    let id = |i: usize, j: usize| format!("c{i}_{j}");
    for j in 0..CLOTH {
        for i in 0..CLOTH {
            let p = [i as f32 * 0.1, 0.0, j as f32 * 0.1];
            let pinned = j == 0 && (i == 0 || i == CLOTH - 1);
            file.masses
                .push(mass(id(i, j), &p, (!pinned).then_some(0.05)));
        }
    }
    for j in 0..CLOTH {
        for i in 0..CLOTH {
            let mut to = |a: (usize, usize)| {
                let l = link(id(i, j), id(a.0, a.1), CLOTH_K, CLOTH_Z, None);
                file.links.push(l);
            };
            if i + 1 < CLOTH {
                to((i + 1, j));
            }
            if j + 1 < CLOTH {
                to((i, j + 1));
            }
            if i + 1 < CLOTH && j + 1 < CLOTH {
                to((i + 1, j + 1));
            }
        }
    }
    file.gravity = Some(Coords(vec![0.0, -9.81, 0.0]));
    file
}

impl HangingCloth {
    /// The scene with its reference, computed with `steps` RK4 steps.
    pub fn new(reference_steps: u32) -> Self {
        let file = cloth(Integrator::Rk4, reference_steps);
        let (_, reference) = stepped::<Vec3>(&file, reference_steps);
        HangingCloth {
            reference: reference.expect("the reference is stable"),
        }
    }
}

impl Problem for HangingCloth {
    fn name(&self) -> &'static str {
        "hanging cloth 6×6 (3D, nonlinear)"
    }
    fn duration(&self) -> f64 {
        CLOTH_DURATION
    }
    fn run(&self, integrator: Integrator, steps: u32) -> (f64, f64) {
        let (seconds, positions) = stepped::<Vec3>(&cloth(integrator, steps), steps);
        let error = positions.map_or(f64::INFINITY, |p| {
            p.iter()
                .zip(&self.reference)
                .map(|(a, b)| f64::from((*a - *b).length()))
                .fold(0.0, f64::max)
        });
        (seconds, error)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The sweeps run on the core because the plugin gives its bits: one oscillator, every
    /// integrator, 500 steps, at two damped points where every scheme is stable (explicit Euler
    /// needs `Ka < Za`).
    #[test]
    fn the_core_sweeps_give_the_plugins_bits() {
        for integrator in Integrator::ALL {
            for (ka, za) in [(0.02_f32, 0.05_f32), (0.1, 0.2)] {
                let h = 1e-3_f32;
                let (k, z) = (ka / (h * h), za / h);
                let mut core = oscillator(k, z, 1e-2);
                let par = Parallelism::Sequential;
                for _ in 0..500 {
                    core.step(h, integrator, &par, None);
                }
                let file = SceneFile {
                    integrator: integrator.name().into(),
                    ..oscillator_scene(k, z, 1e-2)
                };
                let (_, plugin) = stepped::<f32>(&file, 500);
                assert_eq!(
                    plugin.map(|p| p[1].to_bits()),
                    Some(core.masses.state[1].position.to_bits()),
                    "{integrator:?} at Ka = {ka}, Za = {za}"
                );
            }
        }
    }
}
