//! The simulation clock: sample rate `Fe`, how many steps each run owes, pause and single-step.

use bevy::prelude::*;

/// How the driver decides how many steps to run each time its schedule runs.
#[derive(Reflect, Clone, Copy, Debug, PartialEq)]
pub enum StepMode {
    /// Exactly `Fe` steps per second of the host schedule's clock (`FixedUpdate`'s by default),
    /// whatever the frame rate, up to [`MassSpringClock::max_steps_per_frame`].
    RealTime,
    /// A fixed number of steps per run, as fast as the machine goes (offline runs, tests).
    Headless {
        /// Steps run each time the host schedule runs.
        steps_per_run: u32,
    },
}

/// The clock of the mass-spring simulation (a resource).
///
/// The sample rate `Fe` (steps per simulated second) is the model's first parameter: `h = 1/Fe`
/// enters every algorithmic parameter (`Ka = h² k/m`, `Za = h z/m`). Change it here at any time;
/// links given in algorithmic units are re-resolved at the next step.
#[derive(Resource, Reflect, Clone, Debug)]
#[reflect(Resource, Debug)]
pub struct MassSpringClock {
    /// `Fe`, steps per simulated second.
    pub sample_rate: f32,
    /// Real time or headless.
    pub mode: StepMode,
    /// At most this many steps in one frame (real-time mode). Past it the owed time is dropped
    /// and [`SimulationBehind`] is written, instead of spiralling.
    pub max_steps_per_frame: u32,
    /// While paused, only steps requested with [`MassSpringClock::single_step`] run.
    pub paused: bool,
    /// Components in and out at every step instead of once per run (default `false`). Within
    /// a run of steps the solver's tables are the truth: edits to `PMat`/`Link` reach them at
    /// the run's first step, and the state reaches `PMat` at its last. Set this when a system
    /// inside [`MassSpringSchedule`](crate::MassSpringSchedule) reads or writes the components
    /// themselves at every step (rather than the solver); it costs a pass over every entity per
    /// step.
    pub per_step_components: bool,
    pending_single_steps: u32,
    owed_steps: f64,
    steps: u64,
    steps_this_frame: u32,
    dropped_steps: u64,
    dropped_this_frame: bool,
    behind: bool,
    first_in_run: bool,
    last_in_run: bool,
    step_in_run: u32,
    run_length: u32,
    pass: u32,
    passes: u32,
    step_seconds: f64,
}

impl MassSpringClock {
    /// A real-time clock at `sample_rate` Hz, allowed to catch up a tenth of a second per frame.
    pub fn new(sample_rate: f32) -> Self {
        MassSpringClock {
            sample_rate,
            mode: StepMode::RealTime,
            max_steps_per_frame: (sample_rate / 10.0).ceil().max(1.0) as u32,
            paused: false,
            per_step_components: false,
            pending_single_steps: 0,
            owed_steps: 0.0,
            steps: 0,
            steps_this_frame: 0,
            dropped_steps: 0,
            dropped_this_frame: false,
            behind: false,
            first_in_run: true,
            last_in_run: true,
            step_in_run: 0,
            run_length: 1,
            pass: 0,
            passes: 1,
            step_seconds: 0.0,
        }
    }

    /// The step `h = 1/Fe`, in seconds.
    pub fn h(&self) -> f32 {
        1.0 / self.sample_rate
    }

    /// Steps run since the start.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Simulated time `steps × h`, in seconds.
    pub fn simulated_seconds(&self) -> f64 {
        self.steps as f64 / f64::from(self.sample_rate)
    }

    /// Steps dropped since the start because a frame would have needed more than
    /// `max_steps_per_frame`.
    pub fn dropped_steps(&self) -> u64 {
        self.dropped_steps
    }

    /// True while the simulation runs slower than real time: the current or the last frame had
    /// to drop steps.
    pub fn is_behind(&self) -> bool {
        self.behind || self.dropped_this_frame
    }

    /// Steps run in the current frame.
    pub fn steps_this_frame(&self) -> u32 {
        self.steps_this_frame
    }

    /// Wall-clock seconds one step took, averaged over the last run that stepped (the HUD's
    /// "ms per step"); 0 before the first.
    pub fn seconds_per_step(&self) -> f64 {
        self.step_seconds
    }

    pub(crate) fn record_run(&mut self, steps: u32, seconds: f64) {
        if steps > 0 {
            self.step_seconds = seconds / f64::from(steps);
        }
    }

    /// True during the last step of a run (write-back to `Transform` happens then only).
    pub fn is_last_step_of_run(&self) -> bool {
        self.last_in_run
    }

    /// True during the first step of a run (edits to the components reach the tables then).
    pub fn is_first_step_of_run(&self) -> bool {
        self.first_in_run
    }

    /// The current step's place in its run (`0` at the first) and the run's length: moving
    /// obstacles are swept across the run from where they were to where the game put them.
    pub fn step_in_run(&self) -> (u32, u32) {
        (self.step_in_run, self.run_length)
    }

    /// True when components are read at this step (`SyncIn` runs): the first step of a run,
    /// or every step with [`MassSpringClock::per_step_components`].
    pub fn syncs_components(&self) -> bool {
        self.first_in_run || self.per_step_components
    }

    /// True when the state is written back to the components at this step: the last of a
    /// run, or every step with [`MassSpringClock::per_step_components`].
    pub fn writes_components(&self) -> bool {
        self.last_in_run || self.per_step_components
    }

    /// Makes the current step the last of its run as far as the components go: its state is
    /// written back (a divergence that pauses the clock ends the run there).
    pub(crate) fn end_run_here(&mut self) {
        self.last_in_run = true;
    }

    /// The force pass within the current clock step, counted over the substeps (`0` for
    /// LeapFrog without substeps; RK4 makes four per substep).
    pub fn pass(&self) -> u32 {
        self.pass
    }

    /// Passes of [`MassSpringSubstepSchedule`](crate::MassSpringSubstepSchedule) in the
    /// current clock step: the most any world asked for.
    pub fn passes(&self) -> u32 {
        self.passes
    }

    /// Asks for at least `passes` force passes in the current step (each world's sync-in asks
    /// for its integrator's passes times its substeps).
    pub(crate) fn request_passes(&mut self, passes: u32) {
        self.passes = self.passes.max(passes);
    }

    pub(crate) fn set_pass(&mut self, pass: u32) {
        self.pass = pass;
    }

    /// Pauses the simulation.
    pub fn pause(&mut self) {
        self.paused = true;
    }

    /// Resumes the simulation (the time spent paused is not owed).
    pub fn resume(&mut self) {
        self.paused = false;
        self.owed_steps = 0.0;
    }

    /// Requests one step at the next run, even while paused.
    pub fn single_step(&mut self) {
        self.pending_single_steps += 1;
    }

    /// True when `sample_rate` is a usable number (finite and positive).
    pub fn is_valid(&self) -> bool {
        self.sample_rate.is_finite() && self.sample_rate > 0.0
    }

    /// How many steps this run owes after `delta` seconds of the host clock; records lag.
    /// Returns `(steps, dropped)`.
    pub(crate) fn steps_due(&mut self, delta: f64) -> (u32, u64) {
        if !self.is_valid() {
            return (0, 0);
        }
        let single = core::mem::take(&mut self.pending_single_steps);
        if self.paused {
            self.owed_steps = 0.0;
            return (single, 0);
        }
        match self.mode {
            StepMode::Headless { steps_per_run } => (steps_per_run.saturating_add(single), 0),
            StepMode::RealTime => {
                self.owed_steps += delta * f64::from(self.sample_rate);
                let due = self.owed_steps.floor();
                self.owed_steps -= due;
                let budget = self
                    .max_steps_per_frame
                    .saturating_sub(self.steps_this_frame);
                let due = due as u64 + u64::from(single);
                if due > u64::from(budget) {
                    let dropped = due - u64::from(budget);
                    self.dropped_steps += dropped;
                    self.dropped_this_frame = true;
                    (budget, dropped)
                } else {
                    (due as u32, 0)
                }
            }
        }
    }

    /// Begins step `k` of a run of `steps`.
    pub(crate) fn begin_step(&mut self, k: u32, steps: u32) {
        self.first_in_run = k == 0;
        self.last_in_run = k + 1 == steps;
        self.step_in_run = k;
        self.run_length = steps;
        self.pass = 0;
        // The worlds ask for their passes when they sync; between syncs the count holds.
        if self.syncs_components() {
            self.passes = 1;
        }
    }

    pub(crate) fn end_step(&mut self) {
        self.steps += 1;
        self.steps_this_frame += 1;
    }

    /// Called at the start of each frame. Returns `Some(true)` when the simulation just fell
    /// behind, `Some(false)` when it just caught up, `None` when nothing changed.
    pub(crate) fn new_frame(&mut self) -> Option<bool> {
        self.steps_this_frame = 0;
        let was = self.behind;
        self.behind = core::mem::take(&mut self.dropped_this_frame);
        (was != self.behind).then_some(self.behind)
    }
}

/// The part of the clock's state that carries from one frame to the next (what a snapshot
/// saves beside the settings; the rest is rebuilt by every run of steps).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ClockPhase {
    pub(crate) pending_single_steps: u32,
    pub(crate) owed_steps: f64,
    pub(crate) steps: u64,
    pub(crate) dropped_steps: u64,
    pub(crate) behind: bool,
    pub(crate) step_seconds: f64,
}

impl MassSpringClock {
    pub(crate) fn phase(&self) -> ClockPhase {
        ClockPhase {
            pending_single_steps: self.pending_single_steps,
            owed_steps: self.owed_steps,
            steps: self.steps,
            dropped_steps: self.dropped_steps,
            behind: self.behind,
            step_seconds: self.step_seconds,
        }
    }

    pub(crate) fn set_phase(&mut self, p: ClockPhase) {
        self.pending_single_steps = p.pending_single_steps;
        self.owed_steps = p.owed_steps;
        self.steps = p.steps;
        self.dropped_steps = p.dropped_steps;
        self.behind = p.behind;
        self.step_seconds = p.step_seconds;
    }
}

impl Default for MassSpringClock {
    fn default() -> Self {
        MassSpringClock::new(1000.0)
    }
}

/// Written when a frame would have needed more steps than
/// [`MassSpringClock::max_steps_per_frame`]: the simulation runs slower than real time.
#[derive(Message, Clone, Copy, Debug, PartialEq)]
pub struct SimulationBehind {
    /// Steps dropped in this frame.
    pub dropped_steps: u64,
    /// Step count when it happened.
    pub step: u64,
}
