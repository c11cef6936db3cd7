//! `MassSpringPlugin`: adds the clock, the physics schedule and its stages, and the systems of
//! one world's dimension.

use core::marker::PhantomData;
use core::time::Duration;

use bevy::app::FixedUpdate;
use bevy::ecs::schedule::{InternedScheduleLabel, ScheduleLabel, SingleThreadedExecutor};
use bevy::prelude::*;
use mass_spring_core::Integrator;
use mass_spring_core::team::SPIN;

use crate::clock::{MassSpringClock, SimulationBehind, StepMode};
use crate::dimension::PhysicsVector;
use crate::divergence::{DivergencePolicy, SimulationDiverged, StabilityWarning};
use crate::errors::{LinkBroken, ModelError};
use crate::gravity::Gravity;
use crate::link::{Condition, Link, LinkIndex, OnBreak, Param, Response, Rupture};
use crate::macro_links::{
    Contacts, Drag, ExternalForce, Ground, Wind, apply_contacts_system, apply_external_forces,
    apply_wind_system,
};
use crate::obstacles::{ObstacleTrack, apply_obstacles_system, gather_obstacles, write_reactions};
use crate::pmat::{MacroLinkGroups, MassIndex, PMat};
use crate::schedule::{
    MassSpringSchedule, MassSpringSubstepSchedule, MassSpringSubstepSystems, MassSpringSystems,
    StepSimulation, run_simulation, run_substeps, start_frame,
};
use crate::solver::MassSpringSolver;
use crate::stages::{clear_forces, distribute_link_forces, in_pass, integrate, substep_ends};
use crate::sync::sync_in;
use crate::topology::break_links;
use crate::writeback::writeback;

/// The mass-spring physics of one dimension `V` (`f32`, `Vec2` or `Vec3`).
///
/// ```
/// # use bevy::prelude::*;
/// # use bevy_mass_spring_physics::prelude::*;
/// App::new().add_plugins((
///     MinimalPlugins,
///     MassSpringPlugin3d::default().sample_rate(2000.0).threads(2),
/// ));
/// ```
pub struct MassSpringPlugin<V: PhysicsVector> {
    schedule: InternedScheduleLabel,
    sample_rate: f32,
    threads: usize,
    helper_spin: Duration,
    mode: StepMode,
    max_steps_per_frame: Option<u32>,
    integrator: Integrator,
    substeps: u32,
    per_step_components: bool,
    _dimension: PhantomData<fn() -> V>,
}

/// The plugin for 1D models (`f32` coordinates).
pub type MassSpringPlugin1d = MassSpringPlugin<f32>;
/// The plugin for 2D models (`Vec2` coordinates).
pub type MassSpringPlugin2d = MassSpringPlugin<Vec2>;
/// The plugin for 3D models (`Vec3` coordinates).
pub type MassSpringPlugin3d = MassSpringPlugin<Vec3>;

impl<V: PhysicsVector> MassSpringPlugin<V> {
    /// The plugin with its driver in `schedule` (whose `Time` clocks the simulation).
    pub fn new(schedule: impl ScheduleLabel) -> Self {
        MassSpringPlugin {
            schedule: schedule.intern(),
            sample_rate: 1000.0,
            threads: 1,
            helper_spin: SPIN,
            mode: StepMode::RealTime,
            max_steps_per_frame: None,
            integrator: Integrator::LeapFrog,
            substeps: 1,
            per_step_components: false,
            _dimension: PhantomData,
        }
    }

    /// Sets the sample rate `Fe` (steps per simulated second; default 1000).
    pub fn sample_rate(mut self, sample_rate: f32) -> Self {
        self.sample_rate = sample_rate;
        self
    }

    /// Worker threads for the link and mass stages (default 1: sequential; 0: one per core).
    /// Threads pay only on large models: measure yours with `benches/step.rs`
    /// (`docs/benchmarks.md`) before raising it. Results are the same bits for any count. A
    /// LeapFrog or symplectic Euler step splits from
    /// [`MIN_FRAME_WORK`](crate::solver::MIN_FRAME_WORK) (a rope of about 3,300 masses in 3D,
    /// a 38 × 38 cloth with both diagonals; [`MassSpringSolver::step_threads`] says which);
    /// the other schemes' stages from
    /// [`MIN_PARALLEL_LINKS`](mass_spring_core::parallel::MIN_PARALLEL_LINKS) links and
    /// [`MIN_PARALLEL_LEN`](mass_spring_core::parallel::MIN_PARALLEL_LEN) masses. Between
    /// frames the helpers park; [`MassSpringPlugin::helper_spin`] keeps them up instead.
    pub fn threads(mut self, threads: usize) -> Self {
        self.threads = threads;
        self
    }

    /// How long the helper threads spin for the next step before they park (default
    /// [`SPIN`], 50 µs: between two frames they park, and a paused game burns no core). A
    /// spin longer than the gap between frames keeps them up through it, a core kept busy,
    /// for a host where a parked thread comes back slowly: on the virtual machines
    /// `docs/perf` was measured on, the core's 128² cloth stepped 1.4–1.6× faster on two
    /// threads than on one with the helpers parking between batches, 1.6–1.9× with the host's
    /// second core kept up; the plugin's, which already wakes its helpers as a frame starts,
    /// gained less from it (1.51 → 1.59×, 1.83 → 1.89× in two runs of `benches/step.rs`).
    pub fn helper_spin(mut self, spin: Duration) -> Self {
        self.helper_spin = spin;
        self
    }

    /// Runs `steps_per_run` steps each time the host schedule runs, as fast as possible,
    /// instead of following its clock.
    pub fn headless(mut self, steps_per_run: u32) -> Self {
        self.mode = StepMode::Headless { steps_per_run };
        self
    }

    /// Steps this world `substeps` times per clock step, at `h / substeps`: a world at an integer
    /// multiple of the App's sample rate, beside others at the base rate (change it later with
    /// [`MassSpringSolver::set_substeps`]).
    pub fn substeps(mut self, substeps: u32) -> Self {
        self.substeps = substeps.max(1);
        self
    }

    /// Chooses the integration scheme (LeapFrog by default; change it later with
    /// [`MassSpringSolver::set_integrator`]).
    pub fn integrator(mut self, integrator: Integrator) -> Self {
        self.integrator = integrator;
        self
    }

    /// Reads and writes the components at every step instead of once per run of steps (see
    /// [`MassSpringClock::per_step_components`]): for systems inside the physics schedule that
    /// use `PMat`/`Link` rather than the solver.
    pub fn per_step_components(mut self) -> Self {
        self.per_step_components = true;
        self
    }

    /// Caps the steps run in one frame (default: `Fe / 10`, a tenth of a second).
    pub fn max_steps_per_frame(mut self, steps: u32) -> Self {
        self.max_steps_per_frame = Some(steps);
        self
    }
}

impl<V: PhysicsVector> Default for MassSpringPlugin<V> {
    /// Driven from `FixedUpdate`, at 1000 Hz, on one thread.
    fn default() -> Self {
        MassSpringPlugin::new(FixedUpdate)
    }
}

impl<V: PhysicsVector> Plugin for MassSpringPlugin<V> {
    fn build(&self, app: &mut App) {
        // The clock and the schedules are shared by every dimension's plugin.
        if !app.world().contains_resource::<MassSpringClock>() {
            self.add_clock_and_schedules(app);
        }
        self.add_world(app);
    }
}

impl<V: PhysicsVector> MassSpringPlugin<V> {
    /// The clock, the two schedules and their stages, the messages, and the driver.
    fn add_clock_and_schedules(&self, app: &mut App) {
        if !(self.sample_rate.is_finite() && self.sample_rate > 0.0) {
            error!(
                "mass-spring: sample rate {} is not a positive number; the simulation will not step until MassSpringClock::sample_rate is set",
                self.sample_rate
            );
        }
        let mut clock = MassSpringClock::new(self.sample_rate);
        clock.mode = self.mode;
        clock.per_step_components = self.per_step_components;
        if let Some(cap) = self.max_steps_per_frame {
            clock.max_steps_per_frame = cap;
        }
        // A game may have added its systems to the two schedules before the plugin: they are
        // kept (a new schedule under the same label would drop them).
        let mut schedules = app.world_mut().resource_mut::<Schedules>();
        let mut step = schedules
            .remove(MassSpringSchedule)
            .unwrap_or_else(|| Schedule::new(MassSpringSchedule));
        let mut pass = schedules
            .remove(MassSpringSubstepSchedule)
            .unwrap_or_else(|| Schedule::new(MassSpringSubstepSchedule));
        // The stages run one after the other; parallelism lives inside them (a team of threads).
        step.set_executor(SingleThreadedExecutor::new());
        step.configure_sets(
            (
                MassSpringSystems::SyncIn,
                MassSpringSystems::Substeps,
                MassSpringSystems::Writeback,
            )
                .chain(),
        );
        step.add_systems(run_substeps.in_set(MassSpringSystems::Substeps));
        pass.set_executor(SingleThreadedExecutor::new());
        pass.configure_sets(
            (
                MassSpringSubstepSystems::ClearForces,
                MassSpringSubstepSystems::MacroLinks,
                MassSpringSubstepSystems::Links,
                MassSpringSubstepSystems::Integrate,
                MassSpringSubstepSystems::Topology,
            )
                .chain(),
        );
        let mut own = crate::fusion::PassSystems::default();
        crate::stage_times::add_laps(&mut step, &mut pass, &mut own);
        app.insert_resource(clock)
            .insert_resource(own)
            .add_schedule(step)
            .add_schedule(pass)
            .add_message::<ModelError>()
            .add_message::<SimulationBehind>()
            .add_message::<SimulationDiverged>()
            .add_message::<LinkBroken>()
            .add_message::<StabilityWarning>()
            .register_type::<MassSpringClock>()
            .register_type::<Link>()
            .register_type::<Param>()
            .register_type::<LinkIndex>()
            .register_type::<Response>()
            .register_type::<Condition>()
            .register_type::<Rupture>()
            .register_type::<OnBreak>()
            .register_type::<MacroLinkGroups>()
            .register_type::<Drag>()
            .register_type::<Contacts>()
            .register_type::<DivergencePolicy>()
            .register_type::<crate::sleep::SleepSettings>()
            .register_type::<crate::sleep::Sleeping>()
            .register_type::<crate::sleep::SleepingDisabled>()
            .add_systems(First, start_frame)
            .add_systems(self.schedule, run_simulation.in_set(StepSimulation));
    }

    /// This dimension's solver and its stage systems.
    fn add_world(&self, app: &mut App) {
        // This world's systems of the pass schedule, by type: while they are alone there, its
        // passes may run fused (`crate::fusion`).
        {
            let mut own = app
                .world_mut()
                .get_resource_or_init::<crate::fusion::PassSystems>();
            own.own(clear_forces::<V>);
            own.own(apply_wind_system::<V>);
            own.own(apply_contacts_system::<V>);
            own.own(apply_obstacles_system::<V>);
            own.own(apply_external_forces::<V>);
            own.own(distribute_link_forces::<V>);
            own.own(integrate::<V>);
            own.own(break_links::<V>);
        }
        let mut solver = MassSpringSolver::<V>::with_helper_spin(self.threads, self.helper_spin);
        solver.set_integrator(self.integrator);
        solver.set_substeps(self.substeps);
        app.insert_resource(solver)
            .init_resource::<ObstacleTrack<V>>()
            .register_type::<PMat<V>>()
            .register_type::<MassIndex>()
            .register_type::<Ground<V>>()
            .register_type::<ExternalForce<V>>()
            .register_type::<Gravity<V>>()
            .add_systems(
                MassSpringSchedule,
                (
                    // Before the sync: the predictor then sees this run's contacts.
                    gather_obstacles::<V>
                        .in_set(MassSpringSystems::SyncIn)
                        .before(sync_in::<V>),
                    sync_in::<V>
                        .in_set(MassSpringSystems::SyncIn)
                        .run_if(|clock: Res<MassSpringClock>| clock.syncs_components()),
                    write_reactions::<V>.in_set(MassSpringSystems::Writeback),
                    crate::report::gather_report::<V>
                        .after(MassSpringSystems::Substeps)
                        .before(MassSpringSystems::Writeback)
                        .run_if(resource_exists::<crate::report::ModelReport<V>>),
                    writeback::<V>
                        .in_set(MassSpringSystems::Writeback)
                        .run_if(|clock: Res<MassSpringClock>| clock.writes_components()),
                    // Before the sync, which then puts the woken parts back in the tables.
                    crate::sleep::wake_parts::<V>
                        .in_set(MassSpringSystems::SyncIn)
                        .after(gather_obstacles::<V>)
                        .before(sync_in::<V>)
                        .run_if(|clock: Res<MassSpringClock>| clock.syncs_components()),
                    crate::sleep::fall_asleep::<V>
                        .in_set(MassSpringSystems::Writeback)
                        .after(writeback::<V>)
                        .run_if(resource_exists::<crate::sleep::SleepSettings>)
                        .run_if(|clock: Res<MassSpringClock>| clock.writes_components()),
                ),
            )
            .add_systems(
                MassSpringSubstepSchedule,
                (
                    clear_forces::<V>
                        .in_set(MassSpringSubstepSystems::ClearForces)
                        .run_if(in_pass::<V>),
                    // Chained: forces add up in the same order every step.
                    (
                        // Gravity, drag and the ground start the forces (`ClearForces`).
                        apply_wind_system::<V>.run_if(resource_exists::<Wind<V>>),
                        apply_contacts_system::<V>.run_if(resource_exists::<Contacts>),
                        apply_obstacles_system::<V>,
                        apply_external_forces::<V>,
                    )
                        .chain()
                        .in_set(MassSpringSubstepSystems::MacroLinks)
                        .run_if(in_pass::<V>),
                    distribute_link_forces::<V>
                        .in_set(MassSpringSubstepSystems::Links)
                        .run_if(in_pass::<V>),
                    integrate::<V>
                        .in_set(MassSpringSubstepSystems::Integrate)
                        .run_if(in_pass::<V>),
                    break_links::<V>
                        .in_set(MassSpringSubstepSystems::Topology)
                        .run_if(substep_ends::<V>),
                ),
            );
    }
}
