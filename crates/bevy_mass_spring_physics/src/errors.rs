//! Errors in user data, reported as messages (and logged) instead of panics.

use bevy::prelude::*;
use mass_spring_core::BreakCause;

/// What is wrong with a PMat, Link or Obstacle entity. The entity is left out of the simulation, untouched,
/// until it is fixed; the rest of the model simulates.
#[derive(Clone, Debug, PartialEq)]
pub enum ModelErrorKind {
    /// A PMat's mass is zero, negative or NaN.
    InvalidMass(f32),
    /// A PMat's position or velocity is not finite.
    NonFiniteState,
    /// A PMat's radius is negative or not finite.
    InvalidRadius(f32),
    /// A link end is not a PMat of this world's dimension.
    EndNotAPMat(Entity),
    /// A link whose two ends are the same PMat.
    SelfLink,
    /// A link's end is left out of the simulation (see that PMat's own error).
    EndInvalid(Entity),
    /// A link with neither stiffness nor damping.
    NoLaw,
    /// A link parameter resolves to a negative, NaN or infinite value.
    InvalidParameter(String),
    /// An obstacle's shape, law or transform is unusable (it is left out until fixed).
    InvalidObstacle(String),
}

/// A model error on one entity, written once when it is found.
#[derive(Message, Clone, Debug, PartialEq)]
pub struct ModelError {
    /// The PMat or Link entity at fault.
    pub entity: Entity,
    /// What is wrong.
    pub kind: ModelErrorKind,
}

impl core::fmt::Display for ModelError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let e = self.entity;
        match &self.kind {
            ModelErrorKind::InvalidMass(m) => write!(
                f,
                "PMat {e}: mass {m} is invalid (must be > 0; use PMat::fixed for an immobile point)"
            ),
            ModelErrorKind::InvalidRadius(r) => {
                write!(
                    f,
                    "PMat {e}: radius {r} is invalid (must be finite and >= 0)"
                )
            }
            ModelErrorKind::NonFiniteState => {
                write!(f, "PMat {e}: position or velocity is not finite")
            }
            ModelErrorKind::EndNotAPMat(end) => write!(
                f,
                "Link {e}: end {end} has no PMat component of this world's dimension"
            ),
            ModelErrorKind::SelfLink => write!(f, "Link {e}: both ends are the same PMat"),
            ModelErrorKind::EndInvalid(end) => {
                write!(f, "Link {e}: end {end} is an invalid PMat, left out")
            }
            ModelErrorKind::NoLaw => write!(f, "Link {e}: neither stiffness nor damping is set"),
            ModelErrorKind::InvalidParameter(what) => write!(f, "Link {e}: {what}"),
            ModelErrorKind::InvalidObstacle(what) => write!(f, "Obstacle {e}: {what}"),
        }
    }
}

/// Written when a rupture link breaks. It acts no more from the next step on; it is then
/// despawned or kept, marked `broken`, as its [`Rupture`](crate::link::Rupture) says.
#[derive(Message, Clone, Copy, Debug, PartialEq)]
pub struct LinkBroken {
    /// The link entity.
    pub link: Entity,
    /// Its end `a`.
    pub a: Entity,
    /// Its end `b`.
    pub b: Entity,
    /// The step at which it broke (its length or force at that step passed the threshold).
    pub step: u64,
    /// Length or force, and its value.
    pub cause: BreakCause,
}
