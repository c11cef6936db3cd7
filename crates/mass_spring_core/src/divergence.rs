//! Divergence diagnosis: a non-finite state, or kinetic energy growing geometrically step
//! after step (an unstable mode), is a divergence, whose cause is told in the course notes' terms:
//!
//! - *too viscous* — "explodes at once, no oscillation: damping too high";
//! - *too stiff* — "diverges while oscillating: stiffness too high or `Fe` too low";
//! - *non-finite* — a NaN or an infinity appeared.
//!
//! A runaway is found by [`DivergenceWatch`]: fast growth, or a kinetic energy far above all
//! the energy the model was ever given ([`crate::energy`]).
//!
//! What to change is read from the scheme's exact amplification analysis of the model's highest
//! mode ([`fix`], [`growth`], [`cause_of`]); [`classify`]'s rule of thumb on the fastest masses'
//! links (`2 Za` against `Ka`) names a cause only when the linearised model is stable and a
//! nonlinearity ran away.

use crate::energy::MotionEnergy;
use crate::integrator::Integrator;
use crate::model::{Model, State};
use crate::stability::{dominant_eigenvalue, oscillator_stable};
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
pub const GROWTH: f64 = 2.0;
/// A model whose kinetic energy exceeds this many times its energy budget (times the scheme's
/// [`energy_allowance`](crate::stability::energy_allowance)) is diverging.
pub const BUDGET_FACTOR: f64 = 10.0;
/// Steps between two refreshes of the last good state while the energy is within budget.
pub const GOOD_EVERY: u32 = 64;

/// Which test of the watch found the runaway.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Runaway {
    /// The kinetic energy grew by more than [`GROWTH`] a step for [`RUNAWAY_STEPS`] steps.
    Fast,
    /// The kinetic energy exceeds [`BUDGET_FACTOR`] times all the energy the model was ever
    /// given (times the scheme's allowance): a divergence of any rate, found once it is that
    /// far.
    OverBudget,
}

/// The watch a world keeps, step after step (`theory.md` §8).
///
/// Two tests, either of which stops the world:
/// - *fast*: kinetic energy ×[`GROWTH`] per step for [`RUNAWAY_STEPS`] steps;
/// - *over budget*: the kinetic energy `T` exceeds [`BUDGET_FACTOR`] × `G` × (`supplied` −
///   `U_g`), where `supplied` is the energy the model was given — what it held when the watch
///   started plus the work done on it since (active macro-links' power, the game's edits) —
///   `U_g` gravity's potential now, and `G` the scheme's transient growth allowance. Without
///   a divergence `T ≤ supplied − U_g − U_links ≤ supplied − U_g` (links and passive
///   macro-links only store or dissipate), so the test raises no false alarm on driven or
///   conservative runs, and it catches a growth of any rate — ×1.01 a step within
///   `ln(10 G) / ln 1.01` steps (231 at `G = 1`) of starting from the budget.
#[derive(Clone, Debug)]
pub struct DivergenceWatch<V> {
    /// The kinetic energy at the last step observed.
    pub last_kinetic: f64,
    /// Consecutive steps of runaway growth so far.
    pub streak: u32,
    /// The energy the model was given, in the same reference as gravity's potential.
    pub supplied: f64,
    /// The scheme's transient growth allowance `G` for the model as it is.
    pub allowance: f32,
    /// Steps since the last good state was saved.
    pub since_good: u32,
    /// The last good state: where a growth streak began, or the last state within budget.
    pub good: Vec<State<V>>,
}

impl<V> Default for DivergenceWatch<V> {
    fn default() -> Self {
        DivergenceWatch {
            last_kinetic: 0.0,
            streak: 0,
            supplied: 0.0,
            allowance: 1.0,
            since_good: 0,
            good: Vec::new(),
        }
    }
}

impl<V: Vector> DivergenceWatch<V> {
    /// Feeds one step's energy of motion; `Some` when it now looks like a runaway. `state` is
    /// saved as the last good state when a fast-growth streak begins, and every
    /// [`GOOD_EVERY`] steps while within budget.
    pub fn observe(&mut self, energy: MotionEnergy, state: &[State<V>]) -> Option<Runaway> {
        let kinetic = energy.kinetic;
        let growing = self.last_kinetic > 0.0 && kinetic > GROWTH * self.last_kinetic;
        self.last_kinetic = kinetic;
        let budget = self.budget(energy);
        let limit = BUDGET_FACTOR * f64::from(self.allowance) * budget;
        // Below f32's smallest normal number, energy is round-off, not motion.
        let floor = f64::from(f32::MIN_POSITIVE);
        if kinetic > limit && kinetic > floor {
            self.streak = 0;
            return Some(Runaway::OverBudget);
        }
        if !growing {
            self.streak = 0;
            self.since_good += 1;
            if self.since_good >= GOOD_EVERY && kinetic <= f64::from(self.allowance) * budget {
                self.save_good(state);
            }
            return None;
        }
        if self.streak == 0 {
            self.save_good(state);
        }
        self.streak += 1;
        (self.streak >= RUNAWAY_STEPS).then_some(Runaway::Fast)
    }

    /// The budget left for motion: what was supplied less gravity's potential now. Energies
    /// are summed from f32 terms, so it is known to about 1e-6 of the energies it is the
    /// difference of; that much is added.
    pub fn budget(&self, energy: MotionEnergy) -> f64 {
        let slack = 1e-6 * (self.supplied.abs() + energy.gravity_potential.abs());
        (self.supplied - energy.gravity_potential).max(0.0) + slack
    }

    /// Keeps `state` as the last good state (the tables were just built from it, say).
    pub fn save_good(&mut self, state: &[State<V>]) {
        self.good.clear();
        self.good.extend_from_slice(state);
        self.since_good = 0;
    }

    /// Energy put in from outside: work done on the model (`J`).
    pub fn supply(&mut self, work: f64) {
        self.supplied += work;
    }

    /// The model now holds `held` (its [`Model::total_energy`]): the budget is at least that.
    /// After an edit that changed the model, what it holds is what it was given.
    pub fn hold(&mut self, held: f64) {
        if held.is_finite() {
            self.supplied = self.supplied.max(held);
        }
    }

    /// Forgets the growth streak and starts the budget again from what the model holds.
    pub fn reset(&mut self, held: f64) {
        self.last_kinetic = 0.0;
        self.streak = 0;
        self.since_good = 0;
        self.supplied = if held.is_finite() { held } else { 0.0 };
    }
}

/// How the mode that escaped grows, from the dominant eigenvalue of the scheme's amplification
/// matrix on it ([`dominant_eigenvalue`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Growth {
    /// The eigenvalue is complex, or real and negative: the mode grows while oscillating (at
    /// worst flipping sign every step, at the Nyquist frequency).
    Oscillating,
    /// The eigenvalue is real and positive: the mode grows without oscillating.
    Monotone,
    /// A NaN or an infinity appeared: no mode to analyse.
    NonFinite,
}

impl Growth {
    /// As the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            Growth::Oscillating => "oscillating",
            Growth::Monotone => "monotone",
            Growth::NonFinite => "non-finite",
        }
    }
}

/// What alone would make a diverging model stable: each factor brings the highest mode back
/// inside the scheme's stable region with a margin of [`FIX_MARGIN`], `None` where that change
/// alone cannot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fix {
    /// Multiply every stiffness by this (≤ 1).
    pub stiffness: Option<f32>,
    /// Multiply every damping by this (≤ 1).
    pub damping: Option<f32>,
    /// Multiply `Fe` by this (≥ 1; with physical parameters, `Ka` then scales by `1/c²` and
    /// `Za` by `1/c`).
    pub sample_rate: Option<f32>,
}

impl Fix {
    /// No change alone helps (or none is known).
    pub const NONE: Fix = Fix {
        stiffness: None,
        damping: None,
        sample_rate: None,
    };
}

/// The fix's margin: 10 % further than the stability boundary in the factor itself.
pub const FIX_MARGIN: f32 = 0.1;

/// The first band of factors `s` where `stable(s)`, met walking from `s = 1` in steps of
/// `ratio` (below 1: downwards, above 1: upwards), its ends refined by bisection; the factor
/// `margin` past its near end, or its middle when the band is narrower than that. `None` if
/// the walk ends at `end` without meeting stability.
fn walk_to_stability(
    stable: impl Fn(f32) -> bool,
    ratio: f32,
    end: f32,
    margin: f32,
) -> Option<f32> {
    let mut prev = 1.0_f32;
    let mut s = 1.0_f32;
    while !stable(s) {
        prev = s;
        s *= ratio;
        if (ratio < 1.0 && s < end) || (ratio > 1.0 && s > end) {
            return None;
        }
    }
    let boundary = |mut good: f32, mut bad: f32| {
        for _ in 0..40 {
            let mid = 0.5 * (good + bad);
            if stable(mid) {
                good = mid;
            } else {
                bad = mid;
            }
        }
        good
    };
    // stable(s), !stable(prev): the near end of the stable band, then its far end.
    let near = boundary(s, prev);
    let mut far = s;
    while stable(far * ratio)
        && (ratio < 1.0 && far * ratio >= end || ratio > 1.0 && far * ratio <= end)
    {
        far *= ratio;
    }
    let far = if stable(far * ratio) {
        far
    } else {
        boundary(far, far * ratio)
    };
    let pushed = if ratio < 1.0 {
        near * (1.0 - margin)
    } else {
        near * (1.0 + margin)
    };
    // Inside the band by the margin, or — a band narrower than the margin — at its middle.
    let inside = |x: f32| if ratio < 1.0 { x >= far } else { x <= far };
    let choice = if inside(pushed) && stable(pushed) {
        pushed
    } else {
        (near * far).sqrt()
    };
    stable(choice).then_some(choice)
}

/// What alone brings a mode of `(ka, za)` under `integrator` back inside the stable region:
/// the scheme's exact amplification analysis of that mode, one parameter at a time.
pub fn fix(integrator: Integrator, ka: f32, za: f32) -> Fix {
    let ok = |k: f32, z: f32| oscillator_stable(integrator, k, z);
    let finite = ka.is_finite() && za.is_finite();
    let stiffness = (finite && ka > 0.0)
        .then(|| walk_to_stability(|a| ok(ka * a, za), 0.995, 1e-6, FIX_MARGIN))
        .flatten();
    let damping = (finite && za > 0.0)
        .then(|| walk_to_stability(|b| ok(ka, za * b), 0.995, 1e-6, FIX_MARGIN))
        .flatten();
    let sample_rate = finite
        .then(|| walk_to_stability(|c| ok(ka / (c * c), za / c), 1.005, 1e4, FIX_MARGIN))
        .flatten();
    Fix {
        stiffness,
        damping,
        sample_rate,
    }
}

/// How a mode of `(ka, za)` grows under `integrator`.
pub fn growth(integrator: Integrator, ka: f32, za: f32) -> Growth {
    if !(ka.is_finite() && za.is_finite()) {
        return Growth::NonFinite;
    }
    let (re, im) = dominant_eigenvalue(integrator, ka, za);
    if im != 0.0 || re < 0.0 {
        Growth::Oscillating
    } else {
        Growth::Monotone
    }
}

/// The cause, in the course notes' terms, of a mode of `(ka, za)` escaping under `integrator`:
/// the parameter whose fix is the smaller change — stiffness (or `Fe`, which scales it) for
/// *too stiff*, damping for *too viscous*; when only one of them can fix it, that one.
pub fn cause_of(integrator: Integrator, ka: f32, za: f32) -> DivergenceCause {
    let f = fix(integrator, ka, za);
    // How far each factor is from 1, in the same (logarithmic) measure.
    let stiff = f.stiffness.map(|a| -a.ln());
    let viscous = f.damping.map(|b| -b.ln());
    match (stiff, viscous) {
        (_, None) => DivergenceCause::TooStiff,
        (None, Some(_)) => DivergenceCause::TooViscous,
        (Some(s), Some(v)) if v < s => DivergenceCause::TooViscous,
        _ => DivergenceCause::TooStiff,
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
