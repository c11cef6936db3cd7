//! A parsed file checked for one dimension: names resolved, every value finite and in range,
//! every combination meaningful. What it yields is the world's settings — sample rate,
//! integrator, substeps and the macro-link resources themselves; the masses and links become
//! components in [`SceneFile::spawn`](crate::SceneFile::spawn), and the plugin turns those into
//! laws (one conversion, the same as for a game's own components).

use std::collections::HashMap;

use bevy::prelude::{Quat, Transform, Vec3};
use bevy_mass_spring_physics::{
    Contacts, Drag, Gravity, Ground, Gust, Integrator, Obstacle, Param, PhysicsVector, Plane,
    Shape, Wind,
};

use crate::coords::Coords;
use crate::error::SceneError;
use crate::format::{LinkEntry, MassEntry, ObstacleEntry, SceneFile, ShapeEntry};

/// What a scene gives the world of its dimension besides its entities.
#[derive(Clone)]
pub struct WorldSettings<V: PhysicsVector> {
    /// `Fe`, clock steps per simulated second.
    pub sample_rate: f32,
    /// The integrator.
    pub integrator: Integrator,
    /// Steps per clock step (at least 1).
    pub substeps: u32,
    /// Gravity, if any.
    pub gravity: Option<Gravity<V>>,
    /// Drag, if any.
    pub drag: Option<Drag>,
    /// Wind on the masses, if any.
    pub wind: Option<Wind<V>>,
    /// Inter-particle contacts, if any.
    pub contacts: Option<Contacts>,
    /// Ground planes, if any.
    pub ground: Option<Ground<V>>,
}

/// Checks one file, naming it in every error.
pub(crate) struct Checker<'a> {
    file: &'a str,
}

impl Checker<'_> {
    pub(crate) fn new(file: &str) -> Checker<'_> {
        Checker { file }
    }

    fn error(&self, message: impl Into<String>) -> SceneError {
        SceneError::at(self.file, message)
    }

    fn vector<V: PhysicsVector>(&self, what: &str, c: &Coords) -> Result<V, SceneError> {
        if c.0.len() != V::DIM {
            return Err(self.error(format!(
                "{what}: {} numbers for a {}D scene",
                c.0.len(),
                V::DIM
            )));
        }
        if c.0.iter().any(|v| !v.is_finite()) {
            return Err(self.error(format!("{what}: {:?} is not finite", c.0)));
        }
        Ok(c.to_vector())
    }

    fn non_negative(&self, what: &str, v: Option<f32>) -> Result<(), SceneError> {
        match v {
            Some(x) if !(x.is_finite() && x >= 0.0) => {
                Err(self.error(format!("{what} = {x}: must be finite and >= 0")))
            }
            _ => Ok(()),
        }
    }

    fn finite(&self, what: &str, v: f32) -> Result<(), SceneError> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(self.error(format!("{what} = {v}: not finite")))
        }
    }

    fn mass<V: PhysicsVector>(&self, k: usize, m: &MassEntry) -> Result<(), SceneError> {
        let what = format!("mass \"{}\" (#{k})", m.name);
        self.vector::<V>(&format!("{what} position"), &m.position)?;
        if let Some(v) = &m.velocity {
            self.vector::<V>(&format!("{what} velocity"), v)?;
        }
        let mass = m.mass.unwrap_or(1.0);
        if !(m.fixed || mass.is_finite() && mass > 0.0) {
            return Err(self.error(format!(
                "{what}: mass {mass} (must be finite and > 0; use fixed: true for an immobile point)"
            )));
        }
        self.non_negative(&format!("{what} radius"), m.radius)
    }

    fn link(
        &self,
        k: usize,
        l: &LinkEntry,
        names: &HashMap<&str, usize>,
    ) -> Result<(), SceneError> {
        let what = format!("link #{k} (\"{}\" – \"{}\")", l.a, l.b);
        for end in [&l.a, &l.b] {
            if !names.contains_key(end.as_str()) {
                return Err(self.error(format!("{what}: no mass named \"{end}\"")));
            }
        }
        if l.a == l.b {
            return Err(self.error(format!("{what}: a link from a mass to itself")));
        }
        self.link_law(&what, l)?;
        self.link_values(&what, l)
    }

    /// The obstacle entry `k` as the components it spawns (its `Obstacle` and `Transform`).
    pub(crate) fn obstacle<V: PhysicsVector>(
        &self,
        k: usize,
        o: &ObstacleEntry,
    ) -> Result<(Obstacle, Transform), SceneError> {
        let what = match &o.name {
            Some(name) => format!("obstacle \"{name}\" (#{k})"),
            None => format!("obstacle #{k}"),
        };
        let size = |name: &str, v: f32| self.non_negative(&format!("{what} {name}"), Some(v));
        let shape = match &o.shape {
            ShapeEntry::Plane { normal } => {
                let n: V = self.vector(&format!("{what} normal"), normal)?;
                if n.length() == 0.0 {
                    return Err(self.error(format!("{what}: the normal is zero")));
                }
                Shape::Plane {
                    normal: n.to_vec3(),
                }
            }
            _ if V::DIM == 1 => {
                return Err(self.error(format!("{what}: a 1D scene has planes only")));
            }
            ShapeEntry::Sphere { radius } => {
                size("radius", *radius)?;
                Shape::Sphere { radius: *radius }
            }
            ShapeEntry::Box { half_extents } => {
                let e: V = self.vector(&format!("{what} half_extents"), half_extents)?;
                let e = e.to_vec3();
                if e.min_element() < 0.0 {
                    return Err(self.error(format!(
                        "{what} half_extents {:?}: must be >= 0",
                        half_extents.0
                    )));
                }
                Shape::Box { half_extents: e }
            }
            ShapeEntry::Capsule {
                radius,
                half_height,
            } => {
                size("radius", *radius)?;
                size("half_height", *half_height)?;
                Shape::Capsule {
                    radius: *radius,
                    half_height: *half_height,
                }
            }
        };
        let position: V = match &o.position {
            Some(p) => self.vector(&format!("{what} position"), p)?,
            None => V::ZERO,
        };
        let rotation = match (&o.rotation, V::DIM) {
            (None, _) => Quat::IDENTITY,
            (Some(_), 1) => {
                return Err(self.error(format!("{what}: a 1D scene has no rotation")));
            }
            (Some(r), dim) => {
                let (want, form) = if dim == 2 {
                    (1, "an angle in radians")
                } else {
                    (4, "a quaternion (x, y, z, w)")
                };
                if r.0.len() != want || r.0.iter().any(|v| !v.is_finite()) {
                    return Err(self.error(format!("{what} rotation {:?}: must be {form}", r.0)));
                }
                if dim == 2 {
                    Quat::from_rotation_z(r.0[0])
                } else {
                    let q = Quat::from_xyzw(r.0[0], r.0[1], r.0[2], r.0[3]);
                    if q.length() == 0.0 {
                        return Err(self.error(format!("{what} rotation: the quaternion is zero")));
                    }
                    q.normalize()
                }
            }
        };
        let physical = o.stiffness.is_some() || o.damping.is_some();
        let algorithmic = o.ka.is_some() || o.za.is_some();
        let (stiffness, damping) = match (physical, algorithmic) {
            (true, true) => {
                return Err(self.error(format!(
                    "{what}: give stiffness and damping (k, z) or ka and za, not both kinds"
                )));
            }
            (_, true) => (
                o.ka.map(Param::Algorithmic),
                Param::Algorithmic(o.za.unwrap_or(0.0)),
            ),
            _ => (
                o.stiffness.map(Param::Physical),
                Param::Physical(o.damping.unwrap_or(0.0)),
            ),
        };
        let Some(stiffness) = stiffness else {
            return Err(self.error(format!("{what}: no stiffness (give stiffness or ka)")));
        };
        for (name, v) in [
            ("stiffness", o.stiffness),
            ("damping", o.damping),
            ("ka", o.ka),
            ("za", o.za),
            ("friction", Some(o.friction)),
        ] {
            self.non_negative(&format!("{what} {name}"), v)?;
        }
        let mut obstacle = Obstacle::new(shape, 0.0, 0.0).with_friction(o.friction);
        obstacle.stiffness = stiffness;
        obstacle.damping = damping;
        obstacle.groups = o.groups.unwrap_or(u32::MAX);
        let mut translation = Vec3::ZERO;
        position.write_into(&mut translation);
        Ok((
            obstacle,
            Transform::from_translation(translation).with_rotation(rotation),
        ))
    }

    /// At most one form of each parameter, one law, one condition; something that acts.
    fn link_law(&self, what: &str, l: &LinkEntry) -> Result<(), SceneError> {
        let count = |v: &[bool]| v.iter().filter(|&&b| b).count();
        let stiffness = count(&[l.stiffness.is_some(), l.ka.is_some(), l.frequency.is_some()]);
        let damping = count(&[
            l.damping.is_some(),
            l.za.is_some(),
            l.damping_ratio.is_some(),
        ]);
        let shapes = count(&[
            l.power.is_some(),
            l.piecewise.is_some(),
            l.attractor.is_some(),
        ]);
        let conditions = count(&[
            l.active_below.is_some(),
            l.active_above.is_some(),
            l.tension_only,
        ]);
        let wrong = if stiffness > 1 || damping > 1 {
            "give one of stiffness, ka, frequency (and one of damping, za, damping_ratio)"
        } else if shapes > 1 {
            "power, piecewise and attractor are different laws: give one"
        } else if conditions > 1 {
            "active_below, active_above and tension_only together"
        } else if stiffness == 0 && l.attractor.is_none() && damping == 0 {
            "neither stiffness (ka, frequency) nor damping (za, damping_ratio)"
        } else if l.attractor.is_some() && stiffness > 0 {
            "an attractor has a strength, not a stiffness"
        } else if l.damping_ratio.is_some() && stiffness == 0 {
            "damping_ratio needs a stiffness to be a ratio of"
        } else if l.despawn_on_break && l.break_distance.is_none() && l.break_force.is_none() {
            "despawn_on_break without break_distance or break_force"
        } else if l.power == Some(0.0) {
            "power = 0 (the exponent must be > 0)"
        } else {
            return Ok(());
        };
        Err(self.error(format!("{what}: {wrong}")))
    }

    /// Every number finite and, but an attractor's strength, not negative.
    fn link_values(&self, what: &str, l: &LinkEntry) -> Result<(), SceneError> {
        let piecewise = l.piecewise.map(|p| (p.knee, p.stiffness_beyond));
        for (name, v) in [
            ("stiffness", l.stiffness),
            ("damping", l.damping),
            ("ka", l.ka),
            ("za", l.za),
            ("frequency", l.frequency),
            ("damping_ratio", l.damping_ratio),
            ("power", l.power),
            ("piecewise knee", piecewise.map(|p| p.0)),
            ("piecewise stiffness_beyond", piecewise.map(|p| p.1)),
            (
                "attractor limit_distance",
                l.attractor.map(|a| a.limit_distance),
            ),
            ("rest_length", l.rest_length),
            ("active_below", l.active_below),
            ("active_above", l.active_above),
            ("break_distance", l.break_distance),
            ("break_force", l.break_force),
        ] {
            self.non_negative(&format!("{what} {name}"), v)?;
        }
        match l.attractor {
            Some(a) => self.finite(&format!("{what} attractor strength"), a.strength),
            None => Ok(()),
        }
    }
}

/// The most masses a scene may hold: the dense tables index masses with 32 bits, and at the
/// command's ≈ 0.5 kB a mass (`docs/benchmarks.md`) this many fill 8 GB.
pub const MAX_MASSES: u64 = 1 << 24;
/// The most links a scene may hold (the incidence packs a link index and a side in 32 bits).
pub const MAX_LINKS: u64 = 1 << 26;

impl SceneFile {
    /// Refuses, before expanding anything, a scene whose builders would produce more than
    /// [`MAX_MASSES`] masses or [`MAX_LINKS`] links, naming the builder that passes the limit.
    pub fn check_size(&self, file: &str) -> Result<(), SceneError> {
        let check = Checker { file };
        let (mut masses, mut links) = (self.masses.len() as u64, self.links.len() as u64);
        for (i, b) in self.builders.iter().enumerate() {
            let (m, l) = b.size();
            masses = masses.saturating_add(m);
            links = links.saturating_add(l);
            let over = |what: &str, n: u64, max: u64| {
                check.error(format!(
                    "builder #{i} (\"{}\") brings the scene to {n} {what}: a scene holds at \
                     most {max}; make the shape coarser or split the scene",
                    b.name()
                ))
            };
            if masses > MAX_MASSES {
                return Err(over("masses", masses, MAX_MASSES));
            }
            if links > MAX_LINKS {
                return Err(over("links", links, MAX_LINKS));
            }
        }
        if masses > MAX_MASSES || links > MAX_LINKS {
            return Err(check.error(format!(
                "{masses} masses and {links} links: a scene holds at most {MAX_MASSES} masses \
                 and {MAX_LINKS} links"
            )));
        }
        Ok(())
    }

    /// The same scene with its builders expanded into plain masses and links.
    pub fn expanded(&self) -> SceneFile {
        let mut out = self.clone();
        out.builders.clear();
        for b in &self.builders {
            let (masses, links) = b.expand();
            out.masses.extend(masses);
            out.links.extend(links);
        }
        out
    }

    /// Validates the file for dimension `V` (whose `DIM` must be `dimension`): every mass and
    /// link, and the world's settings, which it returns.
    pub fn validate<V: PhysicsVector>(&self, file: &str) -> Result<WorldSettings<V>, SceneError> {
        let check = Checker { file };
        if self.dimension as usize != V::DIM {
            return Err(check.error(format!("dimension {} (must be 1, 2 or 3)", self.dimension)));
        }
        let fe = self.sample_rate;
        if !(fe.is_finite() && fe > 0.0) {
            return Err(check.error(format!("sample_rate = {fe}: must be > 0")));
        }
        if self.substeps == 0 {
            return Err(check.error("substeps = 0: must be at least 1"));
        }
        let integrator = Integrator::from_name(&self.integrator).ok_or_else(|| {
            let known: Vec<&str> = Integrator::ALL.iter().map(|i| i.name()).collect();
            check.error(format!(
                "unknown integrator \"{}\" (one of {})",
                self.integrator,
                known.join(", ")
            ))
        })?;
        self.check_size(file)?;
        let file = self.expanded();
        let mut names = HashMap::new();
        for (k, m) in file.masses.iter().enumerate() {
            if names.insert(m.name.as_str(), k).is_some() {
                return Err(check.error(format!(
                    "mass \"{}\" (#{k}): the name is used twice",
                    m.name
                )));
            }
            check.mass::<V>(k, m)?;
        }
        for (k, l) in file.links.iter().enumerate() {
            check.link(k, l, &names)?;
        }
        self.settings(&check, integrator)
    }

    /// The macro-links and the clock's settings, checked.
    fn settings<V: PhysicsVector>(
        &self,
        check: &Checker,
        integrator: Integrator,
    ) -> Result<WorldSettings<V>, SceneError> {
        let groups = |g: Option<u32>| g.unwrap_or(u32::MAX);
        let gravity = match &self.gravity {
            Some(g) => {
                let g = Gravity::new(check.vector("gravity", g)?);
                Some(g.with_groups(groups(self.gravity_groups)))
            }
            None => None,
        };
        check.non_negative("drag", self.drag)?;
        let drag = self.drag.map(|c| Drag {
            coefficient: c,
            groups: groups(self.drag_groups),
        });
        let wind = match &self.wind {
            Some(w) => {
                check.non_negative("wind coefficient", Some(w.coefficient))?;
                let mut wind =
                    Wind::constant(check.vector("wind velocity", &w.velocity)?, w.coefficient);
                if let Some(g) = w.gust {
                    check.finite("wind gust amplitude", g.amplitude)?;
                    check.non_negative("wind gust period", Some(g.period))?;
                    wind.gust = Some(Gust {
                        amplitude: g.amplitude,
                        period: g.period,
                    });
                }
                wind.groups = groups(w.groups);
                Some(wind)
            }
            None => None,
        };
        let contacts = match self.contacts {
            Some(c) => {
                check.non_negative("contacts stiffness", Some(c.stiffness))?;
                check.non_negative("contacts damping", Some(c.damping))?;
                let mut contacts = Contacts::new(c.stiffness, c.damping)
                    .excluding_within_links(c.exclude_within_links.unwrap_or(0));
                contacts.groups = groups(c.groups);
                Some(contacts)
            }
            None => None,
        };
        let ground = match &self.ground {
            Some(g) => {
                check.finite("ground height", g.height)?;
                check.non_negative("ground stiffness", Some(g.stiffness))?;
                check.non_negative("ground damping", Some(g.damping))?;
                check.non_negative("ground friction", Some(g.friction))?;
                let mut ground =
                    Ground::<V>::floor(g.height, g.stiffness, g.damping).with_friction(g.friction);
                for (k, p) in g.planes.iter().enumerate() {
                    let what = format!("ground plane #{k}");
                    let normal: V = check.vector(&format!("{what} normal"), &p.normal)?;
                    if normal.length() == 0.0 {
                        return Err(check.error(format!("{what}: the normal is zero")));
                    }
                    check.finite(&format!("{what} offset"), p.offset)?;
                    ground.planes.push(Plane {
                        normal,
                        offset: p.offset,
                    });
                }
                ground.groups = groups(g.groups);
                Some(ground)
            }
            None => None,
        };
        for (k, o) in self.obstacles.iter().enumerate() {
            check.obstacle::<V>(k, o)?;
        }
        Ok(WorldSettings {
            sample_rate: self.sample_rate,
            integrator,
            substeps: self.substeps,
            gravity,
            drag,
            wind,
            contacts,
            ground,
        })
    }
}
