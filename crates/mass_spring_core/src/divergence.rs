//! Divergence diagnosis: a non-finite state, or kinetic energy growing geometrically step
//! after step (an unstable mode), is a divergence, whose cause is told in the course notes' terms:
//!
//! - *too viscous* — "explodes at once, no oscillation: damping too high";
//! - *too stiff* — "diverges while oscillating: stiffness too high or `Fe` too low";
//! - *non-finite* — a NaN or an infinity appeared.
//!
//! The cause is read off the links of the fastest-growing masses: LeapFrog's single-oscillator
//! limit is `Ka + 2 Za < 4`, so where `2 Za` outweighs `Ka` the damping is to blame.

use crate::model::{Model, State};
use crate::units::{ka_from_stiffness, reference_mass, za_from_damping};
use crate::vector::Vector;

/// Why a world diverged.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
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

    /// The course notes' advice.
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

/// Consecutive steps of kinetic-energy growth by more than [`GROWTH`] that mean a runaway.
pub const RUNAWAY_STEPS: u32 = 8;
/// Per-step kinetic-energy growth factor counted as runaway (amplitude × 1.41 per step: far
/// beyond any physical transient at a sample rate that resolves the motion).
pub const GROWTH: f32 = 2.0;

/// The watch a world keeps, step after step.
#[derive(Clone, Debug, Default)]
pub struct DivergenceWatch<V> {
    last_kinetic: f32,
    streak: u32,
    /// The state when the current growth streak began: the last good state.
    pub good: Vec<State<V>>,
}

impl<V: Vector> DivergenceWatch<V> {
    /// Feeds one step's kinetic energy; true when it now looks like a runaway. `state` is
    /// saved as the last good state when a streak begins.
    pub fn observe(&mut self, kinetic: f32, state: &[State<V>]) -> bool {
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

    pub fn reset(&mut self) {
        self.last_kinetic = 0.0;
        self.streak = 0;
    }
}

/// The cause of a runaway at the masses `around`: compares, link by link, the algorithmic
/// damping `2 Za` with the stiffness `Ka`.
pub fn classify<V: Vector>(model: &Model<V>, around: &[usize], h: f32) -> DivergenceCause {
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
