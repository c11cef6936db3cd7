//! From a scene file to a Bevy world: PMat and Link entities and macro-link resources, exactly
//! the components a game would spawn by hand. This is the one conversion of a scene: the asset
//! loader (games, examples) and the `mass-spring` command both use it, so a file behaves the same
//! in either.

use bevy::prelude::*;
use bevy_mass_spring_physics::{
    Condition, Contacts, Drag, Gravity, Ground, Link, MacroLinkGroups, MassSpringClock,
    MassSpringSolver, OnBreak, PMat, Param, PhysicsVector, Response, Rupture, Wind,
};

use crate::SceneError;
use crate::coords::Coords;
use crate::format::{AttractorEntry, Builder, LinkEntry, MassEntry, PiecewiseEntry, SceneFile};
use crate::validate::{Checker, WorldSettings};

/// What [`SceneFile::spawn`] made, in file order (builders expanded after the plain masses and
/// links, as [`SceneFile::expanded`] lists them).
#[derive(Clone, Debug, Default)]
pub struct SpawnedScene {
    /// The PMat entity of each mass.
    pub masses: Vec<Entity>,
    /// The name of each mass (also its entity's `Name`).
    pub names: Vec<String>,
    /// The Link entity of each link.
    pub links: Vec<Entity>,
    /// The entity of each obstacle (named after its entry, or `obstacle/k`).
    pub obstacles: Vec<Entity>,
}

impl SpawnedScene {
    /// The PMat entity of the mass named `name` (`"rope/3"`, `"flag/2_5"`).
    pub fn mass(&self, name: &str) -> Option<Entity> {
        let i = self.names.iter().position(|n| n == name)?;
        Some(self.masses[i])
    }
}

impl Builder {
    /// Spawns this shape into a game, each entity with `extra`, exactly as a scene file holding
    /// it would. The masses come in the builder's order, so a shape's entities are found by
    /// index: a `Rope`'s mass `k` at `k`; a `Cloth`'s `(i, j)` at `j × columns + i`; a
    /// `Lattice`'s `(i, j)` or `(i, j, k)` at `(k × ny + j) × nx + i`; a `ParticleBox`'s in
    /// filling order (x fastest).
    ///
    /// ```
    /// # use bevy::prelude::*;
    /// # use mass_spring_scene::{Builder, Coords, LawEntry, Pin};
    /// fn setup(mut commands: Commands) {
    ///     let cloth = Builder::Cloth {
    ///         name: "flag".into(),
    ///         origin: Coords(vec![0.0, 2.0, 0.0]),
    ///         across: Coords(vec![0.1, 0.0, 0.0]),
    ///         down: Coords(vec![0.0, -0.1, 0.0]),
    ///         columns: 20,
    ///         rows: 12,
    ///         mass: None,
    ///         radius: None,
    ///         pin: Pin::Left,
    ///         law: LawEntry { ka: Some(0.1), za: Some(0.01), ..default() },
    ///         shear: None,
    ///         bend: None,
    ///     };
    ///     let flag = cloth.spawn::<Vec3>(&mut commands, ()).unwrap();
    ///     let corner = flag.masses[11 * 20 + 19]; // (i, j) = (19, 11)
    /// }
    /// ```
    pub fn spawn<V: PhysicsVector>(
        &self,
        commands: &mut Commands,
        extra: impl Bundle + Clone,
    ) -> Result<SpawnedScene, SceneError> {
        let file = SceneFile {
            builders: vec![self.clone()],
            ..SceneFile::new(V::DIM as u32, 1000.0)
        };
        file.spawn::<V>(commands, self.name(), extra)
    }

    /// The prefix of its masses' names.
    pub fn name(&self) -> &str {
        match self {
            Builder::Rope { name, .. }
            | Builder::Cloth { name, .. }
            | Builder::Lattice { name, .. }
            | Builder::ParticleBox { name, .. } => name,
        }
    }
}

impl MassEntry {
    /// The PMat this entry describes.
    pub fn pmat<V: PhysicsVector>(&self) -> PMat<V> {
        let position = self.position.to_vector::<V>();
        let mut pmat = if self.fixed {
            PMat::fixed(position)
        } else {
            PMat::particle(self.mass.unwrap_or(1.0), position)
        };
        if let (false, Some(v)) = (self.fixed, &self.velocity) {
            pmat.velocity = v.to_vector::<V>();
        }
        pmat.radius = self.radius.unwrap_or(0.0);
        pmat
    }
}

impl MassEntry {
    /// The entry of a PMat named `name` (the inverse of [`MassEntry::pmat`]).
    pub fn from_pmat<V: PhysicsVector>(
        name: &str,
        pmat: &PMat<V>,
        groups: Option<MacroLinkGroups>,
    ) -> MassEntry {
        let coords = |v: V| {
            let v = v.to_vec3().to_array();
            Coords(v[..V::DIM].to_vec())
        };
        let fixed = pmat.is_fixed();
        MassEntry {
            name: name.into(),
            fixed,
            mass: (!fixed).then_some(pmat.mass),
            position: coords(pmat.position),
            velocity: (!fixed && pmat.velocity != V::ZERO).then(|| coords(pmat.velocity)),
            radius: (pmat.radius != 0.0).then_some(pmat.radius),
            groups: groups.map(|g| g.0),
        }
    }
}

impl LinkEntry {
    /// The entry of a link between the masses named `a` and `b` (the inverse of
    /// [`LinkEntry::link`]: every law, parameter unit, condition and rupture the component can
    /// hold has its field).
    pub fn from_link(link: &Link, a: &str, b: &str) -> LinkEntry {
        let mut entry = LinkEntry {
            a: a.into(),
            b: b.into(),
            rest_length: link.rest_length,
            ..LinkEntry::default()
        };
        match link.stiffness {
            Some(Param::Physical(k)) => entry.stiffness = Some(k),
            Some(Param::Algorithmic(ka)) => entry.ka = Some(ka),
            Some(Param::Frequency(f)) => entry.frequency = Some(f),
            // Not a stiffness: the plugin reports it; the file keeps what the component had.
            Some(Param::DampingRatio(r)) => entry.damping_ratio = Some(r),
            None => {}
        }
        match link.damping {
            Some(Param::Physical(z)) => entry.damping = Some(z),
            Some(Param::Algorithmic(za)) => entry.za = Some(za),
            Some(Param::DampingRatio(r)) => entry.damping_ratio = Some(r),
            Some(Param::Frequency(f)) => entry.frequency = Some(f),
            None => {}
        }
        match link.response {
            Response::Linear => {}
            Response::Power { exponent } => entry.power = Some(exponent),
            Response::Piecewise {
                knee,
                stiffness_beyond,
            } => {
                entry.piecewise = Some(PiecewiseEntry {
                    knee,
                    stiffness_beyond,
                })
            }
            Response::Attractor {
                strength,
                limit_distance,
            } => {
                entry.attractor = Some(AttractorEntry {
                    strength,
                    limit_distance,
                })
            }
        }
        match link.condition {
            Condition::Always => {}
            Condition::Below(d) => entry.active_below = Some(d),
            Condition::Above(d) => entry.active_above = Some(d),
            Condition::TensionOnly => entry.tension_only = true,
        }
        if let Some(r) = link.rupture {
            entry.break_distance = r.break_distance;
            entry.break_force = r.break_force;
            entry.despawn_on_break = r.on_break == OnBreak::Despawn;
        }
        entry
    }

    /// The Link this entry describes, between the PMat entities `a` and `b` of its ends: every
    /// field of the entry has its counterpart in the component.
    pub fn link(&self, a: Entity, b: Entity) -> Link {
        let mut link = Link::spring(a, b);
        link.stiffness = (self.stiffness.map(Param::Physical))
            .or(self.ka.map(Param::Algorithmic))
            .or(self.frequency.map(Param::Frequency));
        link.damping = (self.damping.map(Param::Physical))
            .or(self.za.map(Param::Algorithmic))
            .or(self.damping_ratio.map(Param::DampingRatio));
        link.response = match (self.power, self.piecewise, self.attractor) {
            (Some(exponent), _, _) => Response::Power { exponent },
            (_, Some(p), _) => Response::Piecewise {
                knee: p.knee,
                stiffness_beyond: p.stiffness_beyond,
            },
            (_, _, Some(a)) => Response::Attractor {
                strength: a.strength,
                limit_distance: a.limit_distance,
            },
            _ => Response::Linear,
        };
        link.rest_length = self.rest_length;
        link.condition = match (self.active_below, self.active_above, self.tension_only) {
            (Some(d), _, _) => Condition::Below(d),
            (_, Some(d), _) => Condition::Above(d),
            (_, _, true) => Condition::TensionOnly,
            _ => Condition::Always,
        };
        if self.break_distance.is_some() || self.break_force.is_some() {
            link.rupture = Some(Rupture {
                break_distance: self.break_distance,
                break_force: self.break_force,
                on_break: if self.despawn_on_break {
                    OnBreak::Despawn
                } else {
                    OnBreak::Deactivate
                },
            });
        }
        link
    }
}

impl SceneFile {
    /// Validates the file for dimension `V`, then spawns its masses (each named after its entry)
    /// and links, each with `extra` (a `ChildOf`, a marker). Nothing is spawned when the file
    /// does not validate. Give the world the scene's sample rate, integrator and macro-links
    /// with [`WorldSettings::apply`].
    pub fn spawn<V: PhysicsVector>(
        &self,
        commands: &mut Commands,
        file: &str,
        extra: impl Bundle + Clone,
    ) -> Result<SpawnedScene, SceneError> {
        self.validate::<V>(file)?;
        Ok(self.spawn_valid::<V>(commands, extra))
    }

    /// [`SceneFile::spawn`] for a file already validated for `V`.
    pub(crate) fn spawn_valid<V: PhysicsVector>(
        &self,
        commands: &mut Commands,
        extra: impl Bundle + Clone,
    ) -> SpawnedScene {
        let file = self.expanded();
        let masses: Vec<Entity> = file
            .masses
            .iter()
            .map(|m| {
                let named = (m.pmat::<V>(), Name::new(m.name.clone()));
                let mut entity = commands.spawn((named, extra.clone()));
                if let Some(groups) = m.groups {
                    entity.insert(MacroLinkGroups(groups));
                }
                entity.id()
            })
            .collect();
        let index: std::collections::HashMap<&str, usize> = file
            .masses
            .iter()
            .enumerate()
            .map(|(i, m)| (m.name.as_str(), i))
            .collect();
        let links = file
            .links
            .iter()
            .filter_map(|l| {
                // Validated: both ends exist.
                let (a, b) = (index.get(l.a.as_str())?, index.get(l.b.as_str())?);
                let link = l.link(masses[*a], masses[*b]);
                Some(commands.spawn((link, extra.clone())).id())
            })
            .collect();
        let check = Checker::new("");
        let obstacles = (self.obstacles.iter().enumerate())
            .filter_map(|(k, o)| {
                // Validated: the conversion succeeds.
                let (obstacle, transform) = check.obstacle::<V>(k, o).ok()?;
                let name = o.name.clone().unwrap_or_else(|| format!("obstacle/{k}"));
                Some(
                    commands
                        .spawn((obstacle, transform, Name::new(name), extra.clone()))
                        .id(),
                )
            })
            .collect();
        SpawnedScene {
            masses,
            names: file.masses.into_iter().map(|m| m.name).collect(),
            links,
            obstacles,
        }
    }
}

impl<V: PhysicsVector> WorldSettings<V> {
    /// Gives the world of dimension `V` these settings: sample rate, integrator, substeps and
    /// macro-links (those the scene does not name are removed).
    pub fn apply(
        &self,
        commands: &mut Commands,
        clock: &mut MassSpringClock,
        solver: &mut MassSpringSolver<V>,
    ) {
        clock.sample_rate = self.sample_rate;
        solver.set_integrator(self.integrator);
        solver.set_substeps(self.substeps);
        let s = self.clone();
        set_or_remove::<Gravity<V>>(commands, s.gravity);
        set_or_remove::<Drag>(commands, s.drag);
        set_or_remove::<Wind<V>>(commands, s.wind);
        set_or_remove::<Contacts>(commands, s.contacts);
        set_or_remove::<Ground<V>>(commands, s.ground);
    }
}

/// Inserts the macro-link, or removes it when the scene has none.
fn set_or_remove<R: Resource>(commands: &mut Commands, resource: Option<R>) {
    match resource {
        Some(r) => commands.insert_resource(r),
        None => commands.remove_resource::<R>(),
    }
}
