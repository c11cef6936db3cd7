//! Divergence diagnosis at run time: a non-finite state, or kinetic energy growing geometrically
//! step after step (an unstable mode), stops the world cleanly, and a [`SimulationDiverged`]
//! message says when and why in the seed's terms:
//!
//! - *too viscous* — "explodes at once, no oscillation: damping too high" (try `z = 0`, then raise
//!   it);
//! - *too stiff* — "diverges while oscillating: stiffness too high or `Fe` too low";
//! - *non-finite* — a NaN or an infinity appeared (an invalid force from user code, say).
//!
//! The cause is read off the links of the fastest-growing masses: LeapFrog's single-oscillator
//! limit is `Ka + 2 Za < 4`, so where `2 Za` outweighs `Ka` the damping is to blame.

use bevy::prelude::*;
use mass_spring_core::units::{ka_from_stiffness, reference_mass, za_from_damping};
use mass_spring_core::{State, Vector};

/// Why a world diverged.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Reflect)]
pub enum DivergenceCause {
    /// Damping too high: "explodes at once, no oscillation".
    TooViscous,
    /// Stiffness too high or `Fe` too low: "diverges while oscillating".
    TooStiff,
    /// A NaN or infinity appeared.
    NonFinite,
}

impl DivergenceCause {
    /// The cause as the command line and the scene tools spell it.
    pub fn name(self) -> &'static str {
        match self {
            DivergenceCause::TooViscous => "too-viscous",
            DivergenceCause::TooStiff => "too-stiff",
            DivergenceCause::NonFinite => "non-finite",
        }
    }

    /// The seed's advice.
    pub fn advice(self) -> &'static str {
        match self {
            DivergenceCause::TooViscous => {
                "explodes at once, no oscillation: damping too high (try z = 0, then raise it)"
            }
            DivergenceCause::TooStiff => {
                "diverges while oscillating: stiffness too high or Fe too low"
            }
            DivergenceCause::NonFinite => "a NaN or an infinity appeared in the state",
        }
    }
}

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
}

/// Written when a world diverges.
#[derive(Message, Clone, Debug, PartialEq)]
pub struct SimulationDiverged {
    /// The step at which it was detected.
    pub step: u64,
    /// The cause, in the seed's terms.
    pub cause: DivergenceCause,
    /// The fastest-growing masses (at most five), fastest first.
    pub masses: Vec<Entity>,
    /// The links touching them.
    pub links: Vec<Entity>,
}

/// Consecutive steps of kinetic-energy growth by more than [`GROWTH`] that mean a runaway.
pub const RUNAWAY_STEPS: u32 = 8;
/// Per-step kinetic-energy growth factor counted as runaway (amplitude × 1.41 per step: far
/// beyond any physical transient at a sample rate that resolves the motion).
pub const GROWTH: f32 = 2.0;

/// The watch each world keeps.
#[derive(Clone, Debug, Default)]
pub(crate) struct DivergenceWatch<V> {
    last_kinetic: f32,
    streak: u32,
    /// The state when the current growth streak began: the last good state.
    pub(crate) good: Vec<State<V>>,
}

impl<V: Vector> DivergenceWatch<V> {
    /// Feeds one step's kinetic energy; true when it now looks like a runaway. `state` is
    /// saved as the last good state when a streak begins.
    pub(crate) fn observe(&mut self, kinetic: f32, state: &[State<V>]) -> bool {
        let growing = self.last_kinetic > 0.0 && kinetic > GROWTH * self.last_kinetic;
        self.last_kinetic = kinetic;
        if !growing {
            self.streak = 0;
            return false;
        }
        if self.streak == 0 {
            self.good.clear();
            self.good.extend_from_slice(state);
        }
        self.streak += 1;
        self.streak >= RUNAWAY_STEPS
    }

    pub(crate) fn reset(&mut self) {
        self.last_kinetic = 0.0;
        self.streak = 0;
    }
}

/// The cause of a runaway at the masses `around`: compares, link by link, the algorithmic
/// damping `2 Za` with the stiffness `Ka`.
pub(crate) fn classify<V: Vector>(
    model: &mass_spring_core::Model<V>,
    around: &[usize],
    h: f32,
) -> DivergenceCause {
    let (mut ka, mut za) = (0.0_f32, 0.0_f32);
    let masses = &model.masses;
    for (l, &[a, b]) in model.links.ends.iter().enumerate() {
        let (a, b) = (a as usize, b as usize);
        if !around.contains(&a) && !around.contains(&b) {
            continue;
        }
        let m = reference_mass(masses.mass[a], masses.mass[b]).unwrap_or(1.0);
        let law = &model.links.law[l];
        ka += ka_from_stiffness(law.stiffness(), m, h);
        za += za_from_damping(law.damping(), m, h);
    }
    if 2.0 * za > ka {
        DivergenceCause::TooViscous
    } else {
        DivergenceCause::TooStiff
    }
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
