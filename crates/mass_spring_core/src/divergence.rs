//! Divergence diagnosis: a non-finite state, or kinetic energy growing geometrically step
//! after step (an unstable mode), is a divergence, whose cause is told in the course notes' terms:
//!
//! - *too viscous* — "explodes at once, no oscillation: damping too high";
//! - *too stiff* — "diverges while oscillating: stiffness too high or `Fe` too low";
//! - *non-finite* — a NaN or an infinity appeared.
//!
//! The cause is read off the links of the fastest-growing masses: LeapFrog's single-oscillator
//! limit is `Ka + 2 Za < 4`, so where `2 Za` outweighs `Ka` the damping is to blame.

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
pub const GROWTH: f32 = 2.0;

/// The watch a world keeps, step after step.
#[derive(Clone, Debug, Default)]
pub struct DivergenceWatch<V> {
    /// The kinetic energy at the last step observed.
    pub last_kinetic: f32,
    /// Consecutive steps of runaway growth so far.
    pub streak: u32,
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
