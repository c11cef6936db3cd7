//! rapier3d 0.36 on the same model: one soft body whose particles are the masses (the pinned
//! ones pinned) and whose structural edges are the links, with no collider and no self-contact
//! (a mass-spring model has none), one solver iteration and no extra PGS pass (one solver pass a
//! step), no sleeping, on a rayon pool of `threads`.
//!
//! Rapier's edges are soft constraints given as a natural frequency and a damping ratio of the
//! constraint's effective mass `m_eff = 1/(1/m₁ + 1/m₂)` (`m/2` here): the spring `k` and the
//! damper `z` are `f = √(k/m_eff) / 2π` and `ζ = z / (2 √(k m_eff))`.

use rapier3d::prelude::*;

use crate::{Engine, Params, Scene};

/// The soft body in a Rapier world, and the pool its parallel solver runs on.
pub struct Rapier {
    world: PhysicsWorld,
    body: SoftBodyHandle,
    pool: rayon::ThreadPool,
    scene: Scene,
}

impl Rapier {
    /// The scene as one soft body, at rest; steps on `threads` rayon workers.
    pub fn new(scene: &Scene, p: Params, threads: usize) -> Rapier {
        let m_eff = p.mass / 2.0;
        let natural_frequency = (p.stiffness() / m_eff).sqrt() / std::f32::consts::TAU;
        let damping_ratio = p.damping() / (2.0 * (p.stiffness() * m_eff).sqrt());
        let positions = scene
            .positions
            .iter()
            .map(|x| Vector::new(x.x, x.y, x.z))
            .collect();
        let pinned = (0..scene.positions.len() as u32).filter(|&i| scene.pinned[i as usize]);
        let settings = SoftBodyParticleSettings {
            additional_pgs_iterations: 0,
            can_sleep: false,
            ..Default::default()
        };
        let builder = SoftBodyBuilder::new(positions)
            .particle_mass(p.mass)
            .pinned_particles(pinned)
            .edges(scene.links.clone())
            .softness(SpringCoefficients::new(natural_frequency, damping_ratio))
            .no_surface_collider()
            .self_contacts(false)
            .particle_settings(settings);
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, -p.gravity, 0.0);
        world.integration_parameters.dt = p.h;
        world.integration_parameters.num_solver_iterations = 1;
        world.integration_parameters.num_internal_pgs_iterations = 1;
        let body = world.insert_soft_body(builder);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("Rapier's rayon pool");
        Rapier {
            world,
            body,
            pool,
            scene: scene.clone(),
        }
    }
}

impl Engine for Rapier {
    fn step(&mut self, n: u32) {
        let world = &mut self.world;
        self.pool.install(|| {
            for _ in 0..n {
                world.step();
            }
        });
    }

    fn mean_height(&self) -> f32 {
        let body = self
            .world
            .soft_bodies
            .get(self.body)
            .expect("the soft body");
        self.scene
            .mean_height(body.particle_positions().map(|x| x.y))
    }
}
