//! `Link`: two PMat entities and a force law (spring, damper, spring-damper, nonlinear springs,
//! attractor), optionally conditional (active below or above a length) or breakable (rupture).

use bevy::prelude::*;
use mass_spring_core::units::{damping_from_za, ka_for_frequency, stiffness_from_ka};
use mass_spring_core::{Activity, BreakThresholds, Elastic, LinkLaw};

/// A link parameter as the user gave it: physical, or algorithmic (resolved with `h = 1/Fe` and
/// the mass the link drives, so that a model keeps its discrete behaviour when `Fe` changes).
#[derive(Reflect, Clone, Copy, Debug, PartialEq)]
pub enum Param {
    /// `k` in N/m for a stiffness, `z` in N·s/m for a damping.
    Physical(f32),
    /// `Ka = h² k / m` for a stiffness, `Za = h z / m` for a damping.
    Algorithmic(f32),
    /// For a stiffness: the LeapFrog oscillation frequency (Hz) of the mass on this spring alone,
    /// exact whatever `Fe` (`Ka = 4 sin²(π f / Fe)`).
    Frequency(f32),
    /// For a damping: the damping ratio `ζ = z / (2 sqrt(k m))` against this link's stiffness.
    DampingRatio(f32),
}

impl Param {
    /// The parameter with its stiffness or damping multiplied by `factor`, in the unit it was
    /// given in: `k`, `Ka`, `z`, `Za` and `ζ` scale linearly; a frequency by `sqrt(factor)`
    /// (exact for a spring well below the LeapFrog limit, where `k ∝ f²`).
    pub fn scaled(self, factor: f32) -> Param {
        match self {
            Param::Physical(v) => Param::Physical(v * factor),
            Param::Algorithmic(v) => Param::Algorithmic(v * factor),
            Param::Frequency(f) => Param::Frequency(f * factor.sqrt()),
            Param::DampingRatio(r) => Param::DampingRatio(r * factor),
        }
    }

    /// `k`; NaN for a parameter that is not a stiffness (reported as invalid).
    fn stiffness(self, mass: f32, h: f32) -> f32 {
        match self {
            Param::Physical(k) => k,
            Param::Algorithmic(ka) => stiffness_from_ka(ka, mass, h),
            Param::Frequency(f) => stiffness_from_ka(ka_for_frequency(f, 1.0 / h), mass, h),
            Param::DampingRatio(_) => f32::NAN,
        }
    }

    /// `z`, for a link of stiffness `k`; NaN for a parameter that is not a damping.
    fn damping(self, mass: f32, h: f32, k: f32) -> f32 {
        match self {
            Param::Physical(z) => z,
            Param::Algorithmic(za) => damping_from_za(za, mass, h),
            Param::DampingRatio(ratio) => 2.0 * ratio * (k * mass).sqrt(),
            Param::Frequency(_) => f32::NAN,
        }
    }
}

/// The shape of a link's elastic response (the spring's `k` is the link's `stiffness`).
#[derive(Reflect, Clone, Copy, Debug, Default, PartialEq)]
pub enum Response {
    /// Hooke: `T = k (d - l0)`.
    #[default]
    Linear,
    /// Power law: `T = k |d - l0|^p sign(d - l0)`.
    Power {
        /// `p > 0`.
        exponent: f32,
    },
    /// Stiffness `k` up to a stretch or compression of `knee`, `stiffness_beyond` past it.
    Piecewise {
        /// Where the stiffness changes.
        knee: f32,
        /// Stiffness past the knee, N/m.
        stiffness_beyond: f32,
    },
    /// Attractor (`strength > 0`) or repulsor (`< 0`): `T = a / d²` beyond `limit_distance`.
    /// Ignores `stiffness` and `rest_length`.
    Attractor {
        /// `a`, N·m².
        strength: f32,
        /// Within it, no force.
        limit_distance: f32,
    },
}

/// When a link acts (the course notes' conditional links).
#[derive(Reflect, Clone, Copy, Debug, Default, PartialEq)]
pub enum Condition {
    /// Always.
    #[default]
    Always,
    /// While the ends are closer than this (inter-particle contact, a "butée").
    Below(f32),
    /// While the ends are farther apart than this.
    Above(f32),
    /// While stretched past the rest length (rope segment, bubble).
    TensionOnly,
}

/// What happens to a rupture link when it breaks.
#[derive(Reflect, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum OnBreak {
    /// The link stays, marked `broken` and inactive for good.
    #[default]
    Deactivate,
    /// The link entity is despawned.
    Despawn,
}

/// Thresholds past which a link breaks for good (the elementary fracture model).
#[derive(Reflect, Clone, Copy, Debug, Default, PartialEq)]
pub struct Rupture {
    /// Breaks when its length exceeds this.
    pub break_distance: Option<f32>,
    /// Breaks when the magnitude of its force exceeds this.
    pub break_force: Option<f32>,
    /// Deactivate or despawn.
    pub on_break: OnBreak,
}

/// Stiffness of a link built without one: `Ka = 0.1` (stable at any `Fe`).
pub const DEFAULT_KA: f32 = 0.1;
/// Damping of a link built without one: `Za = 0.01`.
pub const DEFAULT_ZA: f32 = 0.01;

/// A link between two PMat entities `a` and `b`: it reads their states, computes one force `F`
/// and applies `+F` to `a`, `-F` to `b`.
///
/// - Hooke spring (`stiffness` only): `F = k (d - l0) u`, `u = (x_b - x_a)/d`;
/// - kinetic damper (`damping` only): `F = z (v_b - v_a)`;
/// - spring-damper: both in parallel.
///
/// Algorithmic parameters (`ka`, `za`) use the mass of the mobile end, or of the lighter end when
/// both are mobile. The rest length `l0` defaults to the distance between the ends when the link
/// first enters the simulation, and is then written here.
///
/// ```
/// # use bevy::prelude::*;
/// # use bevy_mass_spring_physics::prelude::*;
/// # let (a, b) = (Entity::PLACEHOLDER, Entity::PLACEHOLDER);
/// let spring = Link::spring(a, b).stiffness(400.0);
/// let both = Link::spring_damper(a, b).ka(0.1).za(0.01).rest_length(0.5);
/// ```
#[derive(Component, Reflect, Clone, Copy, Debug, PartialEq)]
#[reflect(Component, Debug)]
#[require(LinkIndex)]
pub struct Link {
    /// End `a` (receives `+F`).
    pub a: Entity,
    /// End `b` (receives `-F`).
    pub b: Entity,
    /// Spring stiffness; `None` for a pure damper.
    pub stiffness: Option<Param>,
    /// Damping; `None` for a pure spring.
    pub damping: Option<Param>,
    /// Rest length `l0`; `None` until the link first enters the simulation.
    pub rest_length: Option<f32>,
    /// Shape of the elastic response (linear by default).
    pub response: Response,
    /// When the link acts (always by default).
    pub condition: Condition,
    /// When the link breaks (never by default).
    pub rupture: Option<Rupture>,
    /// True once a rupture link has broken: it no longer acts.
    pub broken: bool,
}

/// Index of a Link in its world's dense link table, set each time the tables are rebuilt;
/// [`LinkIndex::NONE`] while the link is not simulated (invalid, or not yet seen). Added
/// automatically with [`Link`].
#[derive(Component, Reflect, Clone, Copy, Debug, PartialEq, Eq)]
#[reflect(Component, Debug)]
pub struct LinkIndex(pub u32);

impl LinkIndex {
    /// Not in the tables.
    pub const NONE: LinkIndex = LinkIndex(u32::MAX);
}

impl Default for LinkIndex {
    fn default() -> Self {
        LinkIndex::NONE
    }
}

impl Link {
    /// A Hooke spring (stiffness `Ka = 0.1` until set).
    pub fn spring(a: Entity, b: Entity) -> Self {
        Link {
            a,
            b,
            stiffness: Some(Param::Algorithmic(DEFAULT_KA)),
            damping: None,
            rest_length: None,
            response: Response::Linear,
            condition: Condition::Always,
            rupture: None,
            broken: false,
        }
    }

    /// A kinetic damper (damping `Za = 0.01` until set).
    pub fn damper(a: Entity, b: Entity) -> Self {
        Link {
            stiffness: None,
            damping: Some(Param::Algorithmic(DEFAULT_ZA)),
            ..Link::spring(a, b)
        }
    }

    /// An attractor (`strength > 0`) or repulsor (`< 0`): `F = a / d²` beyond `limit_distance`.
    pub fn attractor(a: Entity, b: Entity, strength: f32, limit_distance: f32) -> Self {
        Link {
            stiffness: None,
            response: Response::Attractor {
                strength,
                limit_distance,
            },
            ..Link::spring(a, b)
        }
    }

    /// A spring and a damper in parallel (`Ka = 0.1`, `Za = 0.01` until set).
    pub fn spring_damper(a: Entity, b: Entity) -> Self {
        Link {
            damping: Some(Param::Algorithmic(DEFAULT_ZA)),
            ..Link::spring(a, b)
        }
    }

    /// Sets the stiffness `k` in N/m (adds a spring to a damper).
    pub fn stiffness(mut self, k: f32) -> Self {
        self.stiffness = Some(Param::Physical(k));
        self
    }

    /// Sets the algorithmic stiffness `Ka = h² k / m`.
    pub fn ka(mut self, ka: f32) -> Self {
        self.stiffness = Some(Param::Algorithmic(ka));
        self
    }

    /// Sets the damping `z` in N·s/m (adds a damper to a spring).
    pub fn damping(mut self, z: f32) -> Self {
        self.damping = Some(Param::Physical(z));
        self
    }

    /// Sets the algorithmic damping `Za = h z / m`.
    pub fn za(mut self, za: f32) -> Self {
        self.damping = Some(Param::Algorithmic(za));
        self
    }

    /// Sets the stiffness so that the mass alone on this spring oscillates at `frequency` Hz
    /// under LeapFrog, exactly, at any `Fe` (`Ka = 4 sin²(π f / Fe)`).
    pub fn frequency(mut self, frequency: f32) -> Self {
        self.stiffness = Some(Param::Frequency(frequency));
        self
    }

    /// Sets the damping from the damping ratio `ζ = z / (2 sqrt(k m))` (1: critical).
    pub fn damping_ratio(mut self, ratio: f32) -> Self {
        self.damping = Some(Param::DampingRatio(ratio));
        self
    }

    /// Sets the rest length `l0` (instead of the initial distance).
    pub fn rest_length(mut self, rest_length: f32) -> Self {
        self.rest_length = Some(rest_length);
        self
    }

    /// Makes the spring a power law `T = k |d - l0|^p sign(d - l0)`.
    pub fn power(mut self, exponent: f32) -> Self {
        self.response = Response::Power { exponent };
        self
    }

    /// Makes the spring piecewise-linear: `stiffness_beyond` past a stretch of `knee`.
    pub fn piecewise(mut self, knee: f32, stiffness_beyond: f32) -> Self {
        self.response = Response::Piecewise {
            knee,
            stiffness_beyond,
        };
        self
    }

    /// Acts only while the ends are closer than `distance`.
    pub fn active_below(mut self, distance: f32) -> Self {
        self.condition = Condition::Below(distance);
        self
    }

    /// Acts only while the ends are farther apart than `distance`.
    pub fn active_above(mut self, distance: f32) -> Self {
        self.condition = Condition::Above(distance);
        self
    }

    /// Acts only while stretched past its rest length (a rope segment: it pulls, never pushes).
    pub fn tension_only(mut self) -> Self {
        self.condition = Condition::TensionOnly;
        self
    }

    /// Breaks for good when its length exceeds `distance`.
    pub fn break_distance(mut self, distance: f32) -> Self {
        self.rupture.get_or_insert_default().break_distance = Some(distance);
        self
    }

    /// Breaks for good when the magnitude of its force exceeds `force`.
    pub fn break_force(mut self, force: f32) -> Self {
        self.rupture.get_or_insert_default().break_force = Some(force);
        self
    }

    /// Despawns the link when it breaks (instead of keeping it, marked `broken`).
    pub fn despawn_on_break(mut self) -> Self {
        self.rupture.get_or_insert_default().on_break = OnBreak::Despawn;
        self
    }

    /// The law in physical units, for step `h`, reference mass `mass` and rest length `l0`.
    /// `None` when the link has neither an elastic part nor a damping.
    pub fn law(&self, mass: f32, h: f32, rest_length: f32) -> Option<LinkLaw> {
        let k = self.stiffness.map(|k| k.stiffness(mass, h));
        let elastic = match (self.response, k) {
            (
                Response::Attractor {
                    strength,
                    limit_distance,
                },
                _,
            ) => Elastic::Attractor {
                strength,
                limit_distance,
            },
            (_, None) => Elastic::None,
            (Response::Linear, Some(stiffness)) => Elastic::Hooke {
                stiffness,
                rest_length,
            },
            (Response::Power { exponent }, Some(stiffness)) => Elastic::Power {
                stiffness,
                exponent,
                rest_length,
            },
            (
                Response::Piecewise {
                    knee,
                    stiffness_beyond,
                },
                Some(stiffness),
            ) => Elastic::Piecewise {
                stiffness,
                stiffness_beyond,
                knee,
                rest_length,
            },
        };
        let damping = self.damping.map(|z| z.damping(mass, h, k.unwrap_or(0.0)));
        if elastic == Elastic::None && damping.is_none() {
            return None;
        }
        Some(LinkLaw {
            elastic,
            damping: damping.unwrap_or(0.0),
        })
    }

    /// The activity test, for rest length `l0`.
    pub fn activity(&self, rest_length: f32) -> Activity {
        if self.broken {
            return Activity::Broken;
        }
        match self.condition {
            Condition::Always => Activity::Always,
            Condition::Below(d) => Activity::Below(d),
            Condition::Above(d) => Activity::Above(d),
            Condition::TensionOnly => Activity::Above(rest_length),
        }
    }

    /// The rupture thresholds, if any.
    pub fn break_thresholds(&self) -> Option<BreakThresholds> {
        self.rupture.map(|r| BreakThresholds {
            break_distance: r.break_distance.unwrap_or(f32::INFINITY),
            break_force: r.break_force.unwrap_or(f32::INFINITY),
        })
    }
}
