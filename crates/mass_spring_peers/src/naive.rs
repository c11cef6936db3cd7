//! The naive dense loop a competent engineer writes first (spring-damper, then symplectic Euler,
//! over `Vec3A` arrays, one thread): the baseline of `benches/step.rs`, here so that the peers'
//! ratios can be read against the rest of `docs/perf/`.

use glam::Vec3A;

use crate::{Engine, Params, Scene};

/// The naive loop's tables.
pub struct Naive {
    x: Vec<Vec3A>,
    v: Vec<Vec3A>,
    f: Vec<Vec3A>,
    inv_m: Vec<f32>,
    links: Vec<[u32; 2]>,
    rest: Vec<f32>,
    p: Params,
    scene: Scene,
}

impl Naive {
    /// The scene's tables, at rest.
    pub fn new(scene: &Scene, p: Params) -> Naive {
        Naive {
            x: scene.positions.iter().map(|&x| x.into()).collect(),
            v: vec![Vec3A::ZERO; scene.positions.len()],
            f: vec![Vec3A::ZERO; scene.positions.len()],
            inv_m: scene
                .pinned
                .iter()
                .map(|&pin| if pin { 0.0 } else { 1.0 / p.mass })
                .collect(),
            links: scene.links.clone(),
            rest: scene.links.iter().map(|&l| scene.rest_length(l)).collect(),
            p,
            scene: scene.clone(),
        }
    }
}

impl Engine for Naive {
    fn step(&mut self, n: u32) {
        let (k, z, h) = (self.p.stiffness(), self.p.damping(), self.p.h);
        let weight = Vec3A::new(0.0, -self.p.gravity * self.p.mass, 0.0);
        for _ in 0..n {
            self.f.iter_mut().for_each(|f| *f = weight);
            for (l, &[a, b]) in self.links.iter().enumerate() {
                let (a, b) = (a as usize, b as usize);
                let d = self.x[b] - self.x[a];
                let len = d.length();
                let fl = d * (k * (len - self.rest[l]) / len) + (self.v[b] - self.v[a]) * z;
                self.f[a] += fl;
                self.f[b] -= fl;
            }
            for i in 0..self.x.len() {
                self.v[i] += self.f[i] * (h * self.inv_m[i]);
                self.x[i] += self.v[i] * h;
            }
        }
    }

    fn mean_height(&self) -> f32 {
        self.scene.mean_height(self.x.iter().map(|x| x.y))
    }
}
