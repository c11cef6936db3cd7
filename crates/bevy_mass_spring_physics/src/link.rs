//! `Link`: two PMat entities and a force law (spring, damper, spring-damper).

use bevy::prelude::*;
use mass_spring_core::LinkLaw;
use mass_spring_core::units::{damping_from_za, stiffness_from_ka};

/// A link parameter as the user gave it: physical, or algorithmic (resolved with `h = 1/Fe` and
/// the mass the link drives, so that a model keeps its discrete behaviour when `Fe` changes).
#[derive(Reflect, Clone, Copy, Debug, PartialEq)]
pub enum Param {
    /// `k` in N/m for a stiffness, `z` in N·s/m for a damping.
    Physical(f32),
    /// `Ka = h² k / m` for a stiffness, `Za = h z / m` for a damping.
    Algorithmic(f32),
}

impl Param {
    fn stiffness(self, mass: f32, h: f32) -> f32 {
        match self {
            Param::Physical(k) => k,
            Param::Algorithmic(ka) => stiffness_from_ka(ka, mass, h),
        }
    }

    fn damping(self, mass: f32, h: f32) -> f32 {
        match self {
            Param::Physical(z) => z,
            Param::Algorithmic(za) => damping_from_za(za, mass, h),
        }
    }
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
        }
    }

    /// A kinetic damper (damping `Za = 0.01` until set).
    pub fn damper(a: Entity, b: Entity) -> Self {
        Link {
            a,
            b,
            stiffness: None,
            damping: Some(Param::Algorithmic(DEFAULT_ZA)),
            rest_length: None,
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

    /// Sets the rest length `l0` (instead of the initial distance).
    pub fn rest_length(mut self, rest_length: f32) -> Self {
        self.rest_length = Some(rest_length);
        self
    }

    /// The law in physical units, for step `h`, reference mass `mass` and rest length `l0`.
    /// `None` when the link has neither a stiffness nor a damping.
    pub fn law(&self, mass: f32, h: f32, rest_length: f32) -> Option<LinkLaw> {
        match (self.stiffness, self.damping) {
            (Some(k), None) => Some(LinkLaw::Spring {
                stiffness: k.stiffness(mass, h),
                rest_length,
            }),
            (None, Some(z)) => Some(LinkLaw::Damper {
                damping: z.damping(mass, h),
            }),
            (Some(k), Some(z)) => Some(LinkLaw::SpringDamper {
                stiffness: k.stiffness(mass, h),
                damping: z.damping(mass, h),
                rest_length,
            }),
            (None, None) => None,
        }
    }
}
