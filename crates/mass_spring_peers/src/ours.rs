//! This project's two paths on the peers' models: the core `Model` stepped directly (what the
//! `mass-spring` command runs) and the plugin, `PMat`/`Link` entities stepped by `App::update`
//! as a game steps them.

use std::time::Duration;

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_mass_spring_physics::prelude::{
    Gravity, Link, MassSpringClock, MassSpringPlugin3d, MassSpringSolver, PMat,
};
use glam::Vec3A;
use mass_spring_core::{Integrator, LinkLaw, Model, Parallelism};

use crate::{Engine, Params, Scene};

/// The core model, LeapFrog, on a team of `threads`.
pub struct Core {
    model: Model<Vec3A>,
    parallelism: Parallelism,
    p: Params,
    scene: Scene,
}

impl Core {
    /// The scene as a core model with `threads` workers.
    pub fn new(scene: &Scene, p: Params, threads: usize) -> Core {
        let mut model = Model::new();
        for (&x, &pin) in scene.positions.iter().zip(&scene.pinned) {
            let added = if pin {
                model.add_fixed(x.into())
            } else {
                model.add_particle(p.mass, x.into(), Vec3A::ZERO)
            };
            added.expect("a scene's mass");
        }
        for &l in &scene.links {
            let law = LinkLaw::spring_damper(p.stiffness(), p.damping(), scene.rest_length(l));
            model.add_link(l[0], l[1], law).expect("a scene's link");
        }
        Core {
            model,
            parallelism: Parallelism::with_threads(threads).expect("the team's threads"),
            p,
            scene: scene.clone(),
        }
    }
}

impl Engine for Core {
    fn step(&mut self, n: u32) {
        let g = Some(Vec3A::new(0.0, -self.p.gravity, 0.0));
        for _ in 0..n {
            self.model
                .step(self.p.h, Integrator::LeapFrog, &self.parallelism, g);
        }
    }

    fn mean_height(&self) -> f32 {
        let states = &self.model.masses.state;
        self.scene.mean_height(states.iter().map(|s| s.position.y))
    }
}

/// Steps a frame in the plugin's app: 1 kHz physics in a 64 Hz game.
pub const STEPS_PER_FRAME: u32 = 16;

/// The plugin: the scene as entities, [`STEPS_PER_FRAME`] steps an `App::update`.
pub struct Plugin {
    app: App,
    masses: Vec<Entity>,
    scene: Scene,
}

impl Plugin {
    /// The scene spawned as `PMat`s and `Link`s, the plugin on `threads` workers.
    pub fn new(scene: &Scene, p: Params, threads: usize) -> Plugin {
        let mut app = App::new();
        app.add_plugins((
            MinimalPlugins,
            MassSpringPlugin3d::default()
                .sample_rate(1.0 / p.h)
                .threads(threads)
                .headless(STEPS_PER_FRAME),
        ))
        // One of Bevy's fixed steps (64 Hz) a frame, which `headless` makes 16 physics steps.
        .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_micros(
            15_625,
        )))
        .insert_resource(Gravity::new(Vec3::NEG_Y * p.gravity));
        let world = app.world_mut();
        let masses: Vec<Entity> = scene
            .positions
            .iter()
            .zip(&scene.pinned)
            .map(|(&x, &pin)| {
                let pmat = if pin {
                    PMat::fixed(x)
                } else {
                    PMat::particle(p.mass, x)
                };
                world.spawn(pmat).id()
            })
            .collect();
        for &[a, b] in &scene.links {
            world.spawn(
                Link::spring_damper(masses[a as usize], masses[b as usize])
                    .stiffness(p.stiffness())
                    .damping(p.damping()),
            );
        }
        app.update(); // Bevy's first frame runs no fixed step
        Plugin {
            app,
            masses,
            scene: scene.clone(),
        }
    }
}

impl Engine for Plugin {
    /// `n` is rounded down to whole frames.
    fn step(&mut self, n: u32) {
        let before = self.app.world().resource::<MassSpringClock>().steps();
        for _ in 0..n / STEPS_PER_FRAME {
            self.app.update();
        }
        let ran = self.app.world().resource::<MassSpringClock>().steps() - before;
        assert_eq!(ran, u64::from(n / STEPS_PER_FRAME * STEPS_PER_FRAME));
    }

    fn mean_height(&self) -> f32 {
        let solver = self.app.world().resource::<MassSpringSolver<Vec3>>();
        let heights = self
            .masses
            .iter()
            .map(|&e| solver.state(e).map_or(f32::NAN, |s| s.position.y));
        self.scene.mean_height(heights)
    }
}
