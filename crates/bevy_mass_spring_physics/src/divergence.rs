//! Divergence diagnosis at run time: a non-finite state, or kinetic energy growing geometrically
//! step after step (an unstable mode), stops the world cleanly, and a [`SimulationDiverged`]
//! message says when and why in the course notes' terms:
//!
//! - *too viscous* — "explodes at once, no oscillation: damping too high" (try `z = 0`, then raise
//!   it);
//! - *too stiff* — "diverges while oscillating: stiffness too high or `Fe` too low";
//! - *non-finite* — a NaN or an infinity appeared (an invalid force from user code, say).
//!
//! The cause is read off the model's highest mode, whose `(Ka, Za)` the stability predictor
//! finds: the scheme's exact amplification analysis of that mode says how it grows
//! ([`Growth`]) and what alone brings it back inside the stable region ([`Fix`]: lower the
//! stiffness, lower the damping, or raise `Fe`, each by its factor).

use bevy::prelude::*;
pub use mass_spring_core::divergence::{DivergenceCause, Fix, GROWTH, Growth, RUNAWAY_STEPS};

/// What to do when a world diverges (a resource; pause by default).
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq, Reflect)]
#[reflect(Resource, Debug)]
pub enum DivergencePolicy {
    /// Pause the clock; components keep the last finite state.
    #[default]
    Pause,
    /// Restore the state from before the runaway began, then pause.
    Reset,
    /// Report and keep going (non-finite values are still never written to components).
    Continue,
    /// Restore the state from before the runaway began and stop this world only: the clock
    /// runs on for the others (two worlds side by side, one diverging). Any edit of one of its
    /// PMats, or a spawn or despawn, thaws it.
    Freeze,
}

/// Written when a world diverges.
#[derive(Message, Clone, Debug, PartialEq)]
pub struct SimulationDiverged {
    /// The step at which it was detected.
    pub step: u64,
    /// The cause, in the course notes' terms.
    pub cause: DivergenceCause,
    /// How the escaped mode grows (or a non-finite state).
    pub growth: Growth,
    /// What alone would make the model stable, from the scheme's amplification analysis of
    /// its highest mode (all `None` when the predictor finds that mode stable: a nonlinear
    /// law, a contact or a user force ran away, not a mode of the linearised model).
    pub fix: Fix,
    /// The fastest-growing masses (at most five), fastest first.
    pub masses: Vec<Entity>,
    /// The links touching them.
    pub links: Vec<Entity>,
}

/// Written when the stability predictor finds a model unstable under its integrator, at the
/// step its topology or parameters changed (see [`mass_spring_core::stability`]).
#[derive(Message, Clone, Debug, PartialEq)]
pub struct StabilityWarning {
    /// The step at which the model was checked.
    pub step: u64,
    /// What the predictor found, with its advice.
    pub report: mass_spring_core::StabilityReport,
}
