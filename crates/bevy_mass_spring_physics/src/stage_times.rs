//! `StageTimes`: where a clock step's wall time goes, stage by stage — sync-in, forces
//! (clearing and macro-links), links, integration, topology, write-back — summed over the steps
//! since the last [`StageTimes::reset`]. Opt-in: insert the resource and a lap is taken at each
//! stage's end (two clock reads a stage); absent, nothing is timed. The HUD shows it.

use bevy::platform::time::Instant;
use bevy::prelude::*;

use crate::schedule::{MassSpringSubstepSystems, MassSpringSystems};

/// A stage of a clock step, as [`StageTimes`] counts it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Component edits reaching the solver ([`MassSpringSystems::SyncIn`]).
    SyncIn,
    /// Clearing the forces and the macro-links, every pass.
    MacroLinks,
    /// The links' forces, every pass.
    Links,
    /// The integration, every pass.
    Integrate,
    /// Ruptures, every substep.
    Topology,
    /// Write-back to the components, and whatever else runs after the substeps.
    Writeback,
}

impl Stage {
    /// Every stage, in the order a step runs them.
    pub const ALL: [Stage; 6] = [
        Stage::SyncIn,
        Stage::MacroLinks,
        Stage::Links,
        Stage::Integrate,
        Stage::Topology,
        Stage::Writeback,
    ];

    /// A short name for a reader.
    pub fn name(self) -> &'static str {
        match self {
            Stage::SyncIn => "sync-in",
            Stage::MacroLinks => "macro-links",
            Stage::Links => "links",
            Stage::Integrate => "integration",
            Stage::Topology => "topology",
            Stage::Writeback => "write-back",
        }
    }
}

/// Wall seconds of each stage, summed over the clock steps since the last reset (every world
/// of the app together: they share the schedules).
#[derive(Resource, Clone, Debug, Default)]
pub struct StageTimes {
    seconds: [f64; 6],
    steps: u64,
    mark: Option<Instant>,
}

impl StageTimes {
    /// Seconds spent in `stage` since the last reset.
    pub fn seconds(&self, stage: Stage) -> f64 {
        self.seconds[stage as usize]
    }

    /// Mean seconds a clock step spent in `stage` (0 before any step).
    pub fn per_step(&self, stage: Stage) -> f64 {
        if self.steps == 0 {
            0.0
        } else {
            self.seconds(stage) / self.steps as f64
        }
    }

    /// Clock steps timed since the last reset.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Starts counting again.
    pub fn reset(&mut self) {
        *self = StageTimes::default();
    }

    /// Adds the time since the last lap to `stage`.
    fn lap(&mut self, stage: Stage) {
        let now = Instant::now();
        if let Some(mark) = self.mark {
            self.seconds[stage as usize] += (now - mark).as_secs_f64();
        }
        self.mark = Some(now);
    }
}

fn start_step(mut times: ResMut<StageTimes>) {
    times.steps += 1;
    times.mark = Some(Instant::now());
}

fn end_step(mut times: ResMut<StageTimes>) {
    times.lap(Stage::Writeback);
    times.mark = None;
}

/// The lap systems, in the step schedule and the pass schedule.
pub(crate) fn add_laps(
    step: &mut Schedule,
    pass: &mut Schedule,
    own: &mut crate::fusion::PassSystems,
) {
    let timed = resource_exists::<StageTimes>;
    let lap = |stage: Stage| move |mut t: ResMut<StageTimes>| t.lap(stage);
    // Every lap is one closure type: the pass schedule's laps are the plugin's own.
    own.own(lap(Stage::Links));
    step.add_systems((
        start_step.before(MassSpringSystems::SyncIn).run_if(timed),
        lap(Stage::SyncIn)
            .after(MassSpringSystems::SyncIn)
            .before(MassSpringSystems::Substeps)
            .run_if(timed),
        end_step.after(MassSpringSystems::Writeback).run_if(timed),
    ));
    use MassSpringSubstepSystems as S;
    pass.add_systems((
        lap(Stage::MacroLinks)
            .after(S::MacroLinks)
            .before(S::Links)
            .run_if(timed),
        lap(Stage::Links)
            .after(S::Links)
            .before(S::Integrate)
            .run_if(timed),
        lap(Stage::Integrate)
            .after(S::Integrate)
            .before(S::Topology)
            .run_if(timed),
        lap(Stage::Topology).after(S::Topology).run_if(timed),
    ));
}
