//! From a parsed file to a validated model: names resolved, units converted, every value checked.

use mass_spring_core::macro_links::ContactLaw;
use mass_spring_core::units::{damping_from_za, reference_mass, stiffness_from_ka};
use mass_spring_core::{Activity, Elastic, Integrator, LinkLaw, Model, Rupture, Vector};

use crate::coords::Coords;
use crate::error::SceneError;
use crate::format::SceneFile;

/// The ground plane of a scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ground {
    /// The plane `y = height` (`x` in 1D).
    pub height: f32,
    /// `k`, N/m.
    pub stiffness: f32,
    /// `z`, N·s/m.
    pub damping: f32,
}

/// A scene built for the solver in dimension `V`.
#[derive(Clone, Debug)]
pub struct Scene<V> {
    /// Masses and links.
    pub model: Model<V>,
    /// Name of each mass, by index.
    pub names: Vec<String>,
    /// `Fe`.
    pub sample_rate: f32,
    /// The integrator.
    pub integrator: Integrator,
    /// Gravity, if any.
    pub gravity: Option<V>,
    /// Drag coefficient, if any.
    pub drag: Option<f32>,
    /// Contacts, if any.
    pub contacts: Option<ContactLaw>,
    /// The ground, if any.
    pub ground: Option<Ground>,
}

fn vector<V: Vector>(file: &str, what: &str, c: &Coords) -> Result<V, SceneError> {
    if c.0.len() != V::DIM {
        return Err(SceneError::at(
            file,
            format!("{what}: {} numbers for a {}D scene", c.0.len(), V::DIM),
        ));
    }
    if c.0.iter().any(|v| !v.is_finite()) {
        return Err(SceneError::at(
            file,
            format!("{what}: {:?} is not finite", c.0),
        ));
    }
    let mut v = [0.0_f32; 3];
    v[..V::DIM].copy_from_slice(&c.0);
    Ok(V::from_vec3(v.into()))
}

fn finite_non_negative(file: &str, what: &str, v: Option<f32>) -> Result<Option<f32>, SceneError> {
    match v {
        Some(x) if !(x.is_finite() && x >= 0.0) => Err(SceneError::at(
            file,
            format!("{what} = {x}: must be finite and >= 0"),
        )),
        _ => Ok(v),
    }
}

impl SceneFile {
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

    /// Validates the file and builds it for dimension `V` (whose `DIM` must be `dimension`).
    pub fn build<V: Vector>(&self, file: &str) -> Result<Scene<V>, SceneError> {
        if !self.builders.is_empty() {
            return self.expanded().build(file);
        }
        if self.dimension as usize != V::DIM {
            return Err(SceneError::at(
                file,
                format!("dimension {} (must be 1, 2 or 3)", self.dimension),
            ));
        }
        let fe = self.sample_rate;
        if !(fe.is_finite() && fe > 0.0) {
            return Err(SceneError::at(
                file,
                format!("sample_rate = {fe}: must be > 0"),
            ));
        }
        let h = 1.0 / fe;
        let integrator = Integrator::from_name(&self.integrator).ok_or_else(|| {
            let known: Vec<&str> = Integrator::ALL.iter().map(|i| i.name()).collect();
            SceneError::at(
                file,
                format!(
                    "unknown integrator \"{}\" (one of {})",
                    self.integrator,
                    known.join(", ")
                ),
            )
        })?;

        let mut model = Model::new();
        let mut names: Vec<String> = Vec::new();
        let mut index = std::collections::HashMap::new();
        for (k, m) in self.masses.iter().enumerate() {
            let what = format!("mass \"{}\" (#{k})", m.name);
            if index.insert(m.name.clone(), k as u32).is_some() {
                return Err(SceneError::at(
                    file,
                    format!("{what}: the name is used twice"),
                ));
            }
            let position: V = vector(file, &format!("{what} position"), &m.position)?;
            let velocity: V = match &m.velocity {
                Some(v) => vector(file, &format!("{what} velocity"), v)?,
                None => V::ZERO,
            };
            let mass = if m.fixed {
                f32::INFINITY
            } else {
                m.mass.unwrap_or(1.0)
            };
            let valid = m.fixed || mass.is_finite() && mass > 0.0;
            if !valid {
                return Err(SceneError::at(
                    file,
                    format!(
                        "{what}: mass {mass} (must be finite and > 0; use fixed: true for an immobile point)"
                    ),
                ));
            }
            let radius = finite_non_negative(file, &format!("{what} radius"), m.radius)?;
            let i = model
                .add_mass(mass, position, if m.fixed { V::ZERO } else { velocity })
                .map_err(|e| SceneError::at(file, format!("{what}: {e}")))?;
            model.masses.radius[i as usize] = radius.unwrap_or(0.0);
            names.push(m.name.clone());
        }

        for (k, l) in self.links.iter().enumerate() {
            let what = format!("link #{k} (\"{}\" – \"{}\")", l.a, l.b);
            let end = |name: &str| {
                index.get(name).copied().ok_or_else(|| {
                    SceneError::at(file, format!("{what}: no mass named \"{name}\""))
                })
            };
            let (a, b) = (end(&l.a)?, end(&l.b)?);
            if a == b {
                return Err(SceneError::at(
                    file,
                    format!("{what}: a link from a mass to itself"),
                ));
            }
            if l.stiffness.is_some() && l.ka.is_some() || l.damping.is_some() && l.za.is_some() {
                return Err(SceneError::at(
                    file,
                    format!("{what}: give stiffness or ka (damping or za), not both"),
                ));
            }
            for (name, v) in [
                ("stiffness", l.stiffness),
                ("damping", l.damping),
                ("ka", l.ka),
                ("za", l.za),
                ("rest_length", l.rest_length),
                ("active_below", l.active_below),
                ("active_above", l.active_above),
                ("break_distance", l.break_distance),
                ("break_force", l.break_force),
            ] {
                finite_non_negative(file, &format!("{what} {name}"), v)?;
            }
            let m = reference_mass(model.masses.mass[a as usize], model.masses.mass[b as usize])
                .unwrap_or(1.0);
            let k_phys = l.stiffness.or(l.ka.map(|ka| stiffness_from_ka(ka, m, h)));
            let z = l.damping.or(l.za.map(|za| damping_from_za(za, m, h)));
            if k_phys.is_none() && z.is_none() {
                return Err(SceneError::at(
                    file,
                    format!("{what}: neither stiffness (ka) nor damping (za)"),
                ));
            }
            let rest_length = l.rest_length.unwrap_or_else(|| {
                let s = &model.masses.state;
                (s[b as usize].position - s[a as usize].position).length()
            });
            let law = LinkLaw {
                elastic: k_phys.map_or(Elastic::None, |stiffness| Elastic::Hooke {
                    stiffness,
                    rest_length,
                }),
                damping: z.unwrap_or(0.0),
            };
            let activity = match (l.active_below, l.active_above) {
                (Some(_), Some(_)) => {
                    return Err(SceneError::at(
                        file,
                        format!("{what}: active_below and active_above together"),
                    ));
                }
                (Some(d), None) => Activity::Below(d),
                (None, Some(d)) => Activity::Above(d),
                (None, None) => Activity::Always,
            };
            let rupture =
                (l.break_distance.is_some() || l.break_force.is_some()).then(|| Rupture {
                    max_distance: l.break_distance.unwrap_or(f32::INFINITY),
                    max_force: l.break_force.unwrap_or(f32::INFINITY),
                });
            model
                .add_conditional_link(a, b, law, activity, rupture)
                .map_err(|e| SceneError::at(file, format!("{what}: {e}")))?;
        }

        let gravity = match &self.gravity {
            Some(g) => Some(vector(file, "gravity", g)?),
            None => None,
        };
        let drag = finite_non_negative(file, "drag", self.drag)?;
        let contacts = match self.contacts {
            Some(c) => {
                finite_non_negative(file, "contacts stiffness", Some(c.stiffness))?;
                finite_non_negative(file, "contacts damping", Some(c.damping))?;
                Some(ContactLaw {
                    stiffness: c.stiffness,
                    damping: c.damping,
                })
            }
            None => None,
        };
        let ground = match self.ground {
            Some(g) => {
                if !g.height.is_finite() {
                    return Err(SceneError::at(
                        file,
                        format!("ground height = {}: not finite", g.height),
                    ));
                }
                finite_non_negative(file, "ground stiffness", Some(g.stiffness))?;
                finite_non_negative(file, "ground damping", Some(g.damping))?;
                Some(Ground {
                    height: g.height,
                    stiffness: g.stiffness,
                    damping: g.damping,
                })
            }
            None => None,
        };
        Ok(Scene {
            model,
            names,
            sample_rate: fe,
            integrator,
            gravity,
            drag,
            contacts,
            ground,
        })
    }
}

/// What one step of a scene reported.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepOutcome {
    /// The state stayed finite.
    pub finite: bool,
    /// Rupture links that broke during the step.
    pub broken: usize,
}

impl<V: Vector> Scene<V> {
    /// One step without Bevy, with the scene's macro-links, in the plugin's order: gravity,
    /// drag, ground, contacts, links, integration (once per pass), then ruptures.
    pub fn step(
        &mut self,
        grid: &mut mass_spring_core::macro_links::ContactGrid,
        par: &mass_spring_core::Parallelism,
        broken: &mut Vec<(u32, mass_spring_core::BreakCause)>,
    ) -> StepOutcome {
        use mass_spring_core::macro_links::{
            Plane, PlaneContact, apply_drag, apply_gravity, apply_plane_contacts,
        };
        use mass_spring_core::model::ALL_GROUPS;
        let h = 1.0 / self.sample_rate;
        let mut finite = true;
        for pass in 0..self.integrator.passes() {
            let model = &mut self.model;
            model.clear_forces(par);
            if let Some(g) = self.gravity {
                apply_gravity(&mut model.masses, g, par);
            }
            if let Some(c) = self.drag {
                apply_drag(&mut model.masses, c, ALL_GROUPS, par);
            }
            if let Some(g) = self.ground {
                let up = if V::DIM == 1 {
                    glam::Vec3::X
                } else {
                    glam::Vec3::Y
                };
                let plane = Plane {
                    normal: V::from_vec3(up),
                    offset: g.height,
                };
                let law = PlaneContact {
                    stiffness: g.stiffness,
                    damping: g.damping,
                    friction: 0.0,
                };
                apply_plane_contacts(&mut model.masses, &[plane], law, ALL_GROUPS, par);
            }
            if let Some(law) = self.contacts {
                grid.apply(&mut model.masses, law, ALL_GROUPS, None, par);
            }
            model.distribute_link_forces(par);
            finite &= self.integrator.integrate_pass(model, pass, h, par);
        }
        let before = broken.len();
        self.model.break_links(broken);
        StepOutcome {
            finite,
            broken: broken.len() - before,
        }
    }

    /// Total energy: kinetic, links, and gravity's potential `-m g·x`.
    pub fn energy(&self) -> f64 {
        let m = &self.model;
        let mut e = f64::from(m.kinetic_energy()) + f64::from(m.link_potential_energy());
        if let Some(g) = self.gravity {
            for (s, &mass) in m.masses.state.iter().zip(&m.masses.mass) {
                if mass.is_finite() {
                    e -= f64::from(mass * g.dot(s.position));
                }
            }
        }
        e
    }
}
