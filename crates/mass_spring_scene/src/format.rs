//! The scene file, field by field (see `docs/scene-format.md`). Every optional field has a
//! default; an unknown field is an error (a typo must not be silently ignored).

use serde::{Deserialize, Serialize};

use crate::builders::Builder;
use crate::coords::Coords;

/// A whole scene file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// 1, 2 or 3: every vector has that many numbers.
    pub dimension: u32,
    /// `Fe`, steps per simulated second.
    pub sample_rate: f32,
    /// `"leapfrog"`, `"symplectic-euler"`, `"explicit-euler"`, `"velocity-verlet"`, `"rk4"`,
    /// `"implicit-euler"`.
    #[serde(default = "leapfrog")]
    pub integrator: String,
    /// The PMats.
    #[serde(default)]
    pub masses: Vec<MassEntry>,
    /// The links.
    #[serde(default)]
    pub links: Vec<LinkEntry>,
    /// Shapes expanded into more masses and links (after those above).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub builders: Vec<Builder>,
    /// Uniform gravity, a vector.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity: Option<Coords>,
    /// Viscous drag `-c v` on every mobile mass.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drag: Option<f32>,
    /// Contacts between every mass with a radius.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contacts: Option<ContactsEntry>,
    /// The plane `y = height` (`x` in 1D).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ground: Option<GroundEntry>,
}

fn leapfrog() -> String {
    "leapfrog".into()
}

/// One PMat.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MassEntry {
    /// Unique name, which links refer to.
    pub name: String,
    /// A fixed point (infinite mass).
    #[serde(default, skip_serializing_if = "is_false")]
    pub fixed: bool,
    /// Mass, kg (default 1; ignored for a fixed point).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<f32>,
    /// Position.
    pub position: Coords,
    /// Velocity (default zero).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<Coords>,
    /// Radius for contacts and the ground (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f32>,
}

fn is_false(b: &bool) -> bool {
    !*b
}

/// One link.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkEntry {
    /// End `a`, a mass name.
    pub a: String,
    /// End `b`, a mass name.
    pub b: String,
    /// `k`, N/m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<f32>,
    /// `z`, N·s/m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<f32>,
    /// `Ka = h² k / m` (m of the mobile end, the lighter one when both are mobile).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ka: Option<f32>,
    /// `Za = h z / m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub za: Option<f32>,
    /// `l0` (default: the initial distance).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rest_length: Option<f32>,
    /// Acts only while the ends are closer than this.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub active_below: Option<f32>,
    /// Acts only while the ends are farther apart than this.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub active_above: Option<f32>,
    /// Breaks for good past this length.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub break_distance: Option<f32>,
    /// Breaks for good past this force.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub break_force: Option<f32>,
}

/// Inter-particle contacts.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactsEntry {
    /// `k`, N/m.
    pub stiffness: f32,
    /// `z`, N·s/m.
    #[serde(default)]
    pub damping: f32,
}

/// The ground plane.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroundEntry {
    /// Height of the plane.
    #[serde(default)]
    pub height: f32,
    /// `k`, N/m.
    pub stiffness: f32,
    /// `z`, N·s/m.
    #[serde(default)]
    pub damping: f32,
}
