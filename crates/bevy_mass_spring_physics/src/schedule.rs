//! The physics schedule, its ordered stages, and the driver that runs it `Fe` times per second.

use bevy::ecs::schedule::ScheduleLabel;
use bevy::prelude::*;

use crate::clock::{MassSpringClock, SimulationBehind};
use crate::dimension::PhysicsVector;

/// The schedule of one clock step (`h = 1/Fe`). The driver ([`StepSimulation`]) runs it as many
/// times as the clock owes; its stages are [`MassSpringSystems`]: the components reach the
/// solver, [`MassSpringSubstepSchedule`] runs every force pass of every substep, the state goes
/// back to the components. Add systems to it to act once per step:
///
/// ```
/// # use bevy::prelude::*;
/// # use bevy_mass_spring_physics::prelude::*;
/// fn probe() {}
/// App::new().add_systems(MassSpringSchedule, probe.after(MassSpringSystems::Substeps));
/// ```
#[derive(ScheduleLabel, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct MassSpringSchedule;

/// The schedule of one force pass: run by [`MassSpringSystems::Substeps`] once per pass of each
/// substep of a clock step — once for LeapFrog, twice for velocity Verlet, four times for RK4,
/// times the world's substeps. Its stages are [`MassSpringSubstepSystems`]; put your own
/// systems between them to see or add to the forces of each pass:
///
/// ```
/// # use bevy::prelude::*;
/// # use bevy_mass_spring_physics::prelude::*;
/// fn probe() {}
/// App::new().add_systems(
///     MassSpringSubstepSchedule,
///     probe.after(MassSpringSubstepSystems::Links).before(MassSpringSubstepSystems::Integrate),
/// );
/// ```
///
/// Several worlds (one per dimension) share it: each takes part in as many passes as its
/// integrator and substeps need ([`MassSpringSolver::passes`](crate::MassSpringSolver::passes)),
/// and the schedule runs the most any world needs.
#[derive(ScheduleLabel, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct MassSpringSubstepSchedule;

/// The stages of one clock step, run in this order inside [`MassSpringSchedule`]:
/// 1. `SyncIn` — component edits and topology changes reach the solver (at the first step of a
///    run of steps, or every step with
///    [`MassSpringClock::per_step_components`]);
/// 2. `Substeps` — [`MassSpringSubstepSchedule`] runs each force pass of each substep;
/// 3. `Writeback` — state goes back to `PMat` components and `Transform` (at the last step of a
///    run, or every step with `per_step_components`).
///
/// Within a run the solver's tables are the truth: a system in this schedule reads them
/// ([`MassSpringSolver::state`](crate::MassSpringSolver::state)), or sets `per_step_components`
/// to read and write the components themselves.
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MassSpringSystems {
    /// Component edits and topology changes reach the solver.
    SyncIn,
    /// The force passes and integration of every substep.
    Substeps,
    /// State goes back to components.
    Writeback,
}

/// The stages of one force pass, run in this order inside [`MassSpringSubstepSchedule`]:
/// 1. `ClearForces` — every mass's force accumulator starts at what the macro-links of its own
///    state put there: gravity, drag, the ground, the wind on masses (one pass over the
///    masses);
/// 2. `MacroLinks` — the other macro-links (wind on surfaces, contacts, obstacles, external
///    forces) add their forces;
/// 3. `Links` — every link decides whether it acts (conditional links), computes its force, and
///    every mass gathers the forces of its links;
/// 4. `Integrate` — every PMat updates its state;
/// 5. `Topology` — at the end of each substep, rupture links past their threshold break.
///
/// Stage 4 waits for all of stage 3: that barrier is the only ordering explicit schemes need
/// (`docs/theory.md`). While no system but the plugin's is in the schedule and nothing acts in
/// `MacroLinks`, a pass of LeapFrog or symplectic Euler runs stages 1–4 in one call, with the
/// same bits ([`MassSpringSolver::fused_passes`](crate::MassSpringSolver::fused_passes)).
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MassSpringSubstepSystems {
    /// Force accumulators start at gravity's, drag's, the ground's and the wind's on masses.
    ClearForces,
    /// The other macro-links (resources such as [`Contacts`](crate::Contacts), or a
    /// [`Wind`](crate::Wind) on surfaces) add their forces.
    MacroLinks,
    /// Links compute and distribute their forces.
    Links,
    /// Masses integrate.
    Integrate,
    /// Rupture links break.
    Topology,
}

/// The system set, in the host schedule (`FixedUpdate` by default), of the driver that runs
/// [`MassSpringSchedule`] the number of times the clock owes.
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct StepSimulation;

/// Runs the physics schedule as many times as [`MassSpringClock`] owes for the host schedule's
/// last `Time` delta.
pub fn run_simulation(world: &mut World) {
    let delta = world.resource::<Time>().delta_secs_f64();
    let (steps, dropped) = world.resource_mut::<MassSpringClock>().steps_due(delta);
    if dropped > 0 {
        let step = world.resource::<MassSpringClock>().steps();
        world.write_message(SimulationBehind {
            dropped_steps: dropped,
            step,
        });
    }
    run_steps(world, steps);
}

/// Runs exactly `steps` clock steps now, whatever the clock says (headless use: tests, the
/// `mass-spring` command). Stops early if a step diverges (the clock is then paused).
pub fn run_steps(world: &mut World, steps: u32) {
    let start = bevy::platform::time::Instant::now();
    if steps > 0 {
        // Parked since the last frame, a world's helper threads take tens of microseconds to
        // wake: they get up now, while the first step's sync-in runs.
        wake_threads::<f32>(world);
        wake_threads::<Vec2>(world);
        wake_threads::<Vec3>(world);
    }
    let mut done = 0;
    // The schedule taken out of the world's `Schedules` once for the run, not once a step.
    world.schedule_scope(MassSpringSchedule, |world, schedule| {
        for k in 0..steps {
            done += 1;
            let was_paused = {
                let mut clock = world.resource_mut::<MassSpringClock>();
                clock.begin_step(k, steps);
                clock.paused
            };
            schedule.run(world);
            let mut clock = world.resource_mut::<MassSpringClock>();
            clock.end_step();
            if clock.paused && !was_paused {
                break;
            }
        }
    });
    let seconds = start.elapsed().as_secs_f64();
    world
        .resource_mut::<MassSpringClock>()
        .record_run(done, seconds);
}

/// Gets the helper threads of the world of dimension `V` up, if it has any and its steps split.
fn wake_threads<V: PhysicsVector>(world: &World) {
    if let Some(solver) = world.get_resource::<crate::MassSpringSolver<V>>() {
        solver.wake_threads();
    }
}

/// Compiles the components of the world of dimension `V` into its tables now, without stepping
/// (what `SyncIn` does at the start of every step): its solver then reads the model as it will
/// run — [`MassSpringSolver::stability`](crate::MassSpringSolver::stability), its energy, its
/// states — and bad entities are reported ([`ModelError`](crate::ModelError)).
pub fn compile<V: PhysicsVector>(world: &mut World) {
    use bevy::ecs::system::RunSystemOnce;
    if let Err(e) = world.run_system_once(crate::sync::sync_in::<V>) {
        error!("mass-spring: cannot compile the model: {e}");
    }
}

/// `Substeps`: runs [`MassSpringSubstepSchedule`] once per pass the worlds asked for at
/// `SyncIn` (the largest number of passes any world needs this step).
pub(crate) fn run_substeps(world: &mut World) {
    let passes = world.resource::<MassSpringClock>().passes();
    // One look-up of the schedule a step, for the fusion's check and every pass.
    world.schedule_scope(MassSpringSubstepSchedule, |world, schedule| {
        crate::fusion::check_alone(world, schedule);
        for pass in 0..passes {
            world.resource_mut::<MassSpringClock>().set_pass(pass);
            schedule.run(world);
        }
    });
}

/// Resets the per-frame step budget and logs when the simulation falls behind or catches up.
pub(crate) fn start_frame(mut clock: ResMut<MassSpringClock>) {
    match clock.new_frame() {
        Some(true) => warn!(
            "mass-spring: falling behind real time ({} steps dropped so far; max_steps_per_frame = {})",
            clock.dropped_steps(),
            clock.max_steps_per_frame
        ),
        Some(false) => info!("mass-spring: back to real time"),
        None => {}
    }
}
