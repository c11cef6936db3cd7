//! The scene file, field by field (see `docs/scene-format.md`). Every optional field has a
//! default; an unknown field is an error (a typo must not be silently ignored).

use serde::{Deserialize, Serialize};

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
    /// Steps of `h / substeps` per clock step (default 1): the scene runs at
    /// `sample_rate × substeps` while its clock, its CSV rows and its events count clock steps.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub substeps: u32,
    /// The PMats.
    #[serde(default)]
    pub masses: Vec<MassEntry>,
    /// The links.
    #[serde(default)]
    pub links: Vec<LinkEntry>,
    /// Shapes expanded into more masses and links (after those above).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub builders: Vec<Builder>,
    /// Uniform gravity, a vector: the force `m g` on every mobile mass of `gravity_groups`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity: Option<Coords>,
    /// The groups gravity acts on (a bit mask; default: all).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity_groups: Option<u32>,
    /// Viscous drag `-c v` on every mobile mass of `drag_groups`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drag: Option<f32>,
    /// The groups drag acts on (default: all).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drag_groups: Option<u32>,
    /// Wind on the masses.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wind: Option<WindEntry>,
    /// Contacts between every mass with a radius.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contacts: Option<ContactsEntry>,
    /// The plane `y = height` (`x` in 1D).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ground: Option<GroundEntry>,
    /// Solid shapes the masses with a radius collide with.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obstacles: Vec<ObstacleEntry>,
}

impl SceneFile {
    /// An empty scene of `dimension` at `sample_rate`: LeapFrog, no substep, no mass, link,
    /// builder or macro-link.
    pub fn new(dimension: u32, sample_rate: f32) -> SceneFile {
        SceneFile {
            dimension,
            sample_rate,
            integrator: leapfrog(),
            substeps: 1,
            masses: Vec::new(),
            links: Vec::new(),
            builders: Vec::new(),
            gravity: None,
            gravity_groups: None,
            drag: None,
            drag_groups: None,
            wind: None,
            contacts: None,
            ground: None,
            obstacles: Vec::new(),
        }
    }
}

fn leapfrog() -> String {
    "leapfrog".into()
}

fn one() -> u32 {
    1
}

fn is_one(n: &u32) -> bool {
    *n == 1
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
    /// The macro-link groups it belongs to (a bit mask; default: all).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub groups: Option<u32>,
}

fn yes() -> bool {
    true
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
    /// Instead of `stiffness`/`ka`: the frequency (Hz) at which the mobile end alone on this
    /// spring rings under LeapFrog, exactly at any `Fe` (`Ka = 4 sin²(π f / Fe)`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frequency: Option<f32>,
    /// Instead of `damping`/`za`: the damping ratio `ζ = z / (2 sqrt(k m))` (1: critical).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping_ratio: Option<f32>,
    /// A power-law spring `T = k |d − l0|^p sign(d − l0)` of this exponent `p > 0`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub power: Option<f32>,
    /// A piecewise-linear spring: `stiffness_beyond` past a stretch or compression of `knee`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub piecewise: Option<PiecewiseEntry>,
    /// An attractor (`strength > 0`) or repulsor (`< 0`) `T = a / d²` beyond `limit_distance`,
    /// instead of a spring.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attractor: Option<AttractorEntry>,
    /// `l0` (default: the initial distance).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rest_length: Option<f32>,
    /// Acts only while the ends are closer than this.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub active_below: Option<f32>,
    /// Acts only while the ends are farther apart than this.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub active_above: Option<f32>,
    /// Acts only while stretched past its rest length (a rope segment: it pulls, never pushes).
    #[serde(default, skip_serializing_if = "is_false")]
    pub tension_only: bool,
    /// Breaks for good past this length.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub break_distance: Option<f32>,
    /// Breaks for good past this force.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub break_force: Option<f32>,
    /// A broken link is despawned (instead of kept, marked broken).
    #[serde(default, skip_serializing_if = "is_false")]
    pub despawn_on_break: bool,
}

/// A piecewise-linear spring's second segment.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PiecewiseEntry {
    /// Stretch or compression where the stiffness changes.
    pub knee: f32,
    /// Stiffness past the knee, N/m (0: the force saturates).
    pub stiffness_beyond: f32,
}

/// An attractor or repulsor law.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AttractorEntry {
    /// `a`, N·m²: attracts when positive, repels when negative.
    pub strength: f32,
    /// Within this distance, no force.
    #[serde(default)]
    pub limit_distance: f32,
}

/// Wind on the masses: `F = c (w − v)`, `w` the wind velocity.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindEntry {
    /// `w`, m/s, a vector.
    pub velocity: Coords,
    /// `c`, N·s/m.
    pub coefficient: f32,
    /// Gusts: the speed is scaled by `1 + amplitude sin(2π t / period)`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gust: Option<GustEntry>,
    /// The groups it acts on (default: all).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub groups: Option<u32>,
}

/// Periodic gusts of wind.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GustEntry {
    /// Relative amplitude.
    pub amplitude: f32,
    /// Period, s.
    pub period: f32,
}

/// One more plane of the ground: `normal · x = offset`, free space on the normal's side.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlaneEntry {
    /// The normal, a vector (normalised when used).
    pub normal: Coords,
    /// `normal · x` on the plane.
    #[serde(default)]
    pub offset: f32,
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
    /// Masses joined by a chain of at most this many links do not touch (default 0: every
    /// pair may); a self-colliding cloth uses 2 or 3.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exclude_within_links: Option<u32>,
    /// The groups it acts on (default: all).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub groups: Option<u32>,
}

/// The ground plane.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
    /// Coulomb friction coefficient `μ` (default 0: frictionless).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub friction: f32,
    /// More planes (walls, slopes) with the same law, beside `y = height`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub planes: Vec<PlaneEntry>,
    /// The groups it acts on (default: all).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub groups: Option<u32>,
}

/// A solid shape of the scene (see `docs/scene-format.md`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleEntry {
    /// Name of its entity (default `obstacle/k`, `k` its place in the list).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// The shape, in its own frame.
    pub shape: ShapeEntry,
    /// Where its frame's origin is (default: the origin).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position: Option<Coords>,
    /// How its frame is turned: a quaternion `(x, y, z, w)` in 3D, an angle in radians in 2D.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation: Option<Coords>,
    /// `k`, N/m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<f32>,
    /// `z`, N·s/m (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<f32>,
    /// Instead of `stiffness`: the contact `Ka` of every mass that touches it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ka: Option<f32>,
    /// Instead of `damping`: the contact `Za`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub za: Option<f32>,
    /// Coulomb friction coefficient `μ` (default 0).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub friction: f32,
    /// The groups of masses it touches (default: all).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub groups: Option<u32>,
}

/// An obstacle's shape: `Sphere(radius: r)`, `Box(half_extents: (x, y, z))`,
/// `Capsule(radius: r, half_height: h)` (axis along its own `y`), `Plane(normal: (x, y, z))`
/// (through the obstacle's position; free space on the normal's side).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ShapeEntry {
    /// A ball (a disc in 2D).
    Sphere {
        /// Radius.
        radius: f32,
    },
    /// A box (a rectangle in 2D), as many half-extents as the dimension.
    Box {
        /// Half the size along each axis.
        half_extents: Coords,
    },
    /// A segment of half-length `half_height` along `y`, thickened by `radius`.
    Capsule {
        /// Radius.
        radius: f32,
        /// Half the length of the axis.
        half_height: f32,
    },
    /// A half-space.
    Plane {
        /// The outward normal, as many numbers as the dimension.
        normal: Coords,
    },
}

fn is_zero(v: &f32) -> bool {
    *v == 0.0
}

/// The law of a builder's links (physical or algorithmic, as in a link entry).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LawEntry {
    /// `k`, N/m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<f32>,
    /// `z`, N·s/m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<f32>,
    /// `Ka`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ka: Option<f32>,
    /// `Za`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub za: Option<f32>,
    /// Breaks for good past this relative stretch: each link's `break_distance` is
    /// `(1 + break_stretch) ×` its initial length.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub break_stretch: Option<f32>,
}

/// Which edge of a cloth is pinned.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Pin {
    /// Nothing.
    None,
    /// Row 0.
    #[default]
    Top,
    /// Column 0 (a flag on its pole).
    Left,
    /// The two corners of row 0.
    Corners,
    /// The first and the last columns (a plate clamped at both ends).
    Sides,
}

/// A shape, expanded into masses and links.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Builder {
    /// A rope from `from` to `to`.
    Rope {
        /// Prefix of the mass names: `name/0` … `name/segments`.
        name: String,
        /// First end.
        from: Coords,
        /// Last end.
        to: Coords,
        /// Links (masses = segments + 1).
        segments: u32,
        /// Mass of each mobile mass (default 1).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        mass: Option<f32>,
        /// Both ends fixed (default true).
        #[serde(default = "yes")]
        fixed_ends: bool,
        /// The links' law.
        law: LawEntry,
    },
    /// A cloth in the plane of its two edge vectors.
    Cloth {
        /// Prefix: `name/i_j` (column i, row j).
        name: String,
        /// Position of mass (0, 0).
        origin: Coords,
        /// Step from one column to the next.
        across: Coords,
        /// Step from one row to the next.
        down: Coords,
        /// Columns.
        columns: u32,
        /// Rows.
        rows: u32,
        /// Mass of each mobile mass (default 1).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        mass: Option<f32>,
        /// Radius of every mass (for contacts and the ground; default 0).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        radius: Option<f32>,
        /// Pinned edge.
        #[serde(default)]
        pin: Pin,
        /// Structural links (neighbours).
        law: LawEntry,
        /// Shear links (diagonals), if any.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        shear: Option<LawEntry>,
        /// Bend links (two cells apart), if any.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        bend: Option<LawEntry>,
    },
    /// A regular grid linking every pair of masses within `span` cells (Chebyshev distance).
    Lattice {
        /// Prefix: `name/i_j` or `name/i_j_k`.
        name: String,
        /// Position of mass (0, 0, 0).
        origin: Coords,
        /// Masses along each axis (as many numbers as the dimension).
        counts: Vec<u32>,
        /// Distance between neighbours.
        spacing: f32,
        /// Neighbour span (1: nearest and diagonal neighbours).
        #[serde(default = "one")]
        span: u32,
        /// Mass of each mass (default 1).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        mass: Option<f32>,
        /// The links' law.
        law: LawEntry,
    },
    /// Particles with a radius on a grid filling a box, no links (contacts act between them).
    ParticleBox {
        /// Prefix: `name/n`.
        name: String,
        /// One corner.
        min: Coords,
        /// The opposite corner.
        max: Coords,
        /// Radius of each particle; they are placed `2 radius` apart.
        radius: f32,
        /// Mass of each (default 1).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        mass: Option<f32>,
    },
}
