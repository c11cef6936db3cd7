//! avian3d 0.7 on the same model: a dynamic body of mass `m` for each mobile mass, a static body
//! for each pinned one, and a [`DistanceJoint`] for each link, its limits both at the rest length
//! (a two-sided spring) and its compliance `1/k`; the damper as the joint's [`JointDamping`],
//! whose linear rate `z (1/m₁ + 1/m₂)` makes the same relative-velocity damping as `z`. No
//! colliders (a mass-spring model has none), one substep a step, Bevy's task pool on every core
//! (two here), one fixed step of `h` per `App::update`.

use std::time::Duration;

use avian3d::prelude::*;
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;

use crate::{Engine, Params, Scene};

/// Counts the fixed steps the app ran, so that a batch is known to be `n` of them.
#[derive(Resource, Default)]
struct FixedSteps(u64);

/// The model as avian bodies and joints in a headless app.
pub struct Avian {
    app: App,
    bodies: Vec<Entity>,
    scene: Scene,
}

impl Avian {
    /// The scene as bodies and joints, at rest.
    pub fn new(scene: &Scene, p: Params) -> Avian {
        let step = Duration::from_secs_f32(p.h);
        let mut app = App::new();
        app.add_plugins((
            MinimalPlugins,
            bevy::transform::TransformPlugin,
            PhysicsPlugins::default(),
        ))
        .insert_resource(Time::<Fixed>::from_duration(step))
        .insert_resource(TimeUpdateStrategy::ManualDuration(step))
        .insert_resource(SubstepCount(1))
        .insert_resource(avian3d::prelude::Gravity(Vec3::NEG_Y * p.gravity))
        .init_resource::<FixedSteps>()
        .add_systems(FixedPostUpdate, |mut steps: ResMut<FixedSteps>| {
            steps.0 += 1
        });
        // Avian registers some of its resources when the plugins finish (`App::run` does it).
        app.finish();
        app.cleanup();
        let world = app.world_mut();
        let bodies: Vec<Entity> = scene
            .positions
            .iter()
            .zip(&scene.pinned)
            .map(|(&x, &pin)| {
                let place = Transform::from_translation(x);
                if pin {
                    world.spawn((RigidBody::Static, place)).id()
                } else {
                    world
                        .spawn((
                            RigidBody::Dynamic,
                            Mass(p.mass),
                            // A point mass has none; avian wants one it can invert.
                            AngularInertia::new(Vec3::splat(1e-3 * p.mass)),
                            place,
                        ))
                        .id()
                }
            })
            .collect();
        let inverse_mass = |i: u32| {
            if scene.pinned[i as usize] {
                0.0
            } else {
                1.0 / p.mass
            }
        };
        for &[a, b] in &scene.links {
            let rest = scene.rest_length([a, b]);
            world.spawn((
                DistanceJoint::new(bodies[a as usize], bodies[b as usize])
                    .with_limits(rest, rest)
                    .with_compliance(1.0 / p.stiffness()),
                JointDamping {
                    linear: p.damping() * (inverse_mass(a) + inverse_mass(b)),
                    angular: 0.0,
                },
            ));
        }
        app.update(); // Bevy's first frame runs no fixed step
        Avian {
            app,
            bodies,
            scene: scene.clone(),
        }
    }

    fn fixed_steps(&self) -> u64 {
        self.app.world().resource::<FixedSteps>().0
    }
}

impl Engine for Avian {
    fn step(&mut self, n: u32) {
        let before = self.fixed_steps();
        for _ in 0..n {
            self.app.update();
        }
        assert_eq!(
            self.fixed_steps() - before,
            u64::from(n),
            "one step an update"
        );
    }

    fn mean_height(&self) -> f32 {
        let world = self.app.world();
        let heights = self.bodies.iter().map(|&e| {
            world
                .get::<Position>(e)
                .map_or(f32::NAN, |position| position.0.y)
        });
        self.scene.mean_height(heights)
    }
}
