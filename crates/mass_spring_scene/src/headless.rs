//! A scene run headless through the plugin, in an `App` of its own: what the `mass-spring`
//! command runs, and step for step what a game running the same file runs (same components,
//! same schedule, same bits).

use bevy::ecs::message::Messages;
use bevy::prelude::*;
use bevy_mass_spring_physics::{
    Gravity, MassSpringClock, MassSpringPlugin, MassSpringSolver, PhysicsVector, compile, run_steps,
};
use mass_spring_core::{State, Vector};

use crate::spawn::SpawnedScene;
use crate::{SceneError, SceneFile};

/// A scene file spawned into a headless `App` with the plugin of its dimension.
pub struct HeadlessScene<V: PhysicsVector> {
    app: App,
    spawned: SpawnedScene,
    _dimension: core::marker::PhantomData<fn() -> V>,
}

impl<V: PhysicsVector> HeadlessScene<V> {
    /// Validates `file` (named `name` in errors), spawns it and compiles its tables, with the
    /// solver on `threads` worker threads (1: sequential).
    pub fn new(file: &SceneFile, name: &str, threads: usize) -> Result<Self, SceneError> {
        let settings = file.validate::<V>(name)?;
        let mut app = App::new();
        app.add_plugins(
            MassSpringPlugin::<V>::default()
                .sample_rate(settings.sample_rate)
                .threads(threads),
        );
        let world = app.world_mut();
        // Validated above: spawned without checking the file twice.
        let spawned = file.spawn_valid::<V>(&mut world.commands(), ());
        world.resource_scope(|world, mut clock: Mut<MassSpringClock>| {
            world.resource_scope(|world, mut solver: Mut<MassSpringSolver<V>>| {
                settings.apply(&mut world.commands(), &mut clock, &mut solver);
            });
        });
        world.flush();
        compile::<V>(world);
        Ok(HeadlessScene {
            app,
            spawned,
            _dimension: core::marker::PhantomData,
        })
    }

    /// Runs `steps` clock steps (fewer if the model diverges: the clock then pauses); returns
    /// how many ran.
    pub fn run(&mut self, steps: u32) -> u64 {
        let before = self.clock().steps();
        run_steps(self.app.world_mut(), steps);
        self.clock().steps() - before
    }

    /// The world the scene lives in.
    pub fn world(&self) -> &World {
        self.app.world()
    }

    /// The world, to edit.
    pub fn world_mut(&mut self) -> &mut World {
        self.app.world_mut()
    }

    /// The entities the file made.
    pub fn spawned(&self) -> &SpawnedScene {
        &self.spawned
    }

    /// The clock (steps run, sample rate).
    pub fn clock(&self) -> &MassSpringClock {
        self.app.world().resource::<MassSpringClock>()
    }

    /// The solver of the scene's world.
    pub fn solver(&self) -> &MassSpringSolver<V> {
        self.app.world().resource::<MassSpringSolver<V>>()
    }

    /// The state of each of the file's masses, in file order (`None` for a mass the solver
    /// left out).
    pub fn states(&self) -> impl Iterator<Item = Option<State<V>>> + '_ {
        let solver = self.solver();
        self.spawned.masses.iter().map(|&e| solver.state(e))
    }

    /// Total energy: kinetic, links, and gravity's potential `-m g·x` when gravity acts.
    pub fn energy(&self) -> f64 {
        let solver = self.solver();
        let mut e = f64::from(solver.energy());
        if let Some(g) = self.app.world().get_resource::<Gravity<V>>() {
            let masses = &solver.model().masses;
            let (g, mask) = (g.acceleration.to_dense(), g.groups);
            let weighed = masses.state.iter().zip(&masses.mass).zip(&masses.groups);
            for ((s, &m), &groups) in weighed {
                if m.is_finite() && groups & mask != 0 {
                    e -= f64::from(m * g.dot(s.position));
                }
            }
        }
        e
    }

    /// The messages of type `M` written since the last call: ruptures
    /// ([`LinkBroken`](bevy_mass_spring_physics::LinkBroken)), divergence
    /// ([`SimulationDiverged`](bevy_mass_spring_physics::SimulationDiverged)), what the solver
    /// left out ([`ModelError`](bevy_mass_spring_physics::ModelError)).
    pub fn drain<M: Message>(&mut self) -> Vec<M> {
        let mut messages = self.app.world_mut().resource_mut::<Messages<M>>();
        messages.drain().collect()
    }
}
