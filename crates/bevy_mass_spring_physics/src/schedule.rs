//! The physics schedule, its ordered stages, and the driver that runs it `Fe` times per second.

use bevy::ecs::schedule::ScheduleLabel;
use bevy::prelude::*;

use crate::clock::{MassSpringClock, SimulationBehind};

/// The schedule that runs one physics step. The driver ([`StepSimulation`]) runs it as many
/// times as the clock owes; add systems to it to act inside a step:
///
/// ```
/// # use bevy::prelude::*;
/// # use bevy_mass_spring_physics::prelude::*;
/// fn probe() {}
/// App::new().add_systems(MassSpringSchedule, probe.after(MassSpringSystems::Integrate));
/// ```
#[derive(ScheduleLabel, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct MassSpringSchedule;

/// The stages of one physics step, run in this order inside [`MassSpringSchedule`]:
/// 1. `SyncIn` — component edits and topology changes reach the solver; forces are cleared;
/// 2. `MacroLinks` — gravity and the other macro-links add their forces;
/// 3. `Links` — every link computes its force and every mass gathers the forces of its links;
/// 4. `Integrate` — every PMat updates its state;
/// 5. `Topology` — rupture and conditional activity are decided;
/// 6. `Writeback` — state goes back to `PMat` components, and to `Transform` on the last step of
///    a run.
///
/// Stage 4 waits for all of stage 3: that barrier is the only ordering the seed's explicit
/// schemes need. Put your own systems between stages with `.after(…)` / `.before(…)`.
///
/// Schemes that evaluate forces more than once per step (RK4: 4, velocity Verlet: 2) run the
/// schedule once per pass ([`MassSpringClock::pass`]): stages 2–4 run every pass, `SyncIn` takes
/// edits on the first pass only, and `Topology` and `Writeback` run on the last.
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MassSpringSystems {
    /// Component edits and topology changes reach the solver.
    SyncIn,
    /// Macro-links (resources such as [`Gravity`](crate::Gravity)) add their forces.
    MacroLinks,
    /// Links compute and distribute their forces.
    Links,
    /// Masses integrate.
    Integrate,
    /// Rupture and conditional activity are decided.
    Topology,
    /// State goes back to components.
    Writeback,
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

/// Runs exactly `steps` physics steps now, whatever the clock says (headless use: tests,
/// offline runs). Stops early if a step diverges (the clock is then paused).
pub fn run_steps(world: &mut World, steps: u32) {
    let start = bevy::platform::time::Instant::now();
    let mut done = 0;
    for k in 0..steps {
        done += 1;
        let was_paused = {
            let mut clock = world.resource_mut::<MassSpringClock>();
            clock.begin_step(k + 1 == steps);
            clock.paused
        };
        // One pass per force evaluation the integrators need (RK4: four).
        loop {
            world.run_schedule(MassSpringSchedule);
            if !world.resource_mut::<MassSpringClock>().next_pass() {
                break;
            }
        }
        let mut clock = world.resource_mut::<MassSpringClock>();
        clock.end_step();
        if clock.paused && !was_paused {
            break;
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    world
        .resource_mut::<MassSpringClock>()
        .record_run(done, seconds);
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
