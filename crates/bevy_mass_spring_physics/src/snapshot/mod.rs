//! Save and restore a whole world: every mass's state as the solver holds it (LeapFrog's
//! staggered velocity and its "half step pending" flag included), every link's parameters as
//! the user gave them with its activity and broken flag, the macro-link resources, the clock's
//! phase, the integrator and the substeps, the divergence watch. A restored world continues bit
//! for bit as if it had never been interrupted.
//!
//! [`MassSpringSnapshot::capture`] reads a world between frames (outside the physics schedule):
//! the state the next step would start from, edits to the components included;
//! [`MassSpringSnapshot::restore`] puts it back into a running
//! App, this one or another. Entities are matched by their [`Name`] (unique among the world's
//! PMats), else — in the same world — by the entity itself; links by their `Name`, else by their
//! two ends. A saved PMat or Link with no match is spawned; a PMat or Link of the world that the
//! snapshot does not hold is despawned. Functions (a [`ForceFn`](crate::ForceFn), a wind
//! `field`) are code, not state: they are not saved and restoring keeps the App's own; so are
//! obstacles and [`WindSurface`](crate::WindSurface) components, which belong to the game's
//! objects. `to_bytes`/`save` give a versioned, checksummed file (`codec.rs`, `format.rs`).

mod codec;
mod format;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use bevy::ecs::entity::EntityHashSet;
use bevy::prelude::*;
use mass_spring_core::{Integrator, State};

pub use codec::{FNV_BASIS, SNAPSHOT_VERSION, fnv1a, fnv1a_extend};

use crate::clock::MassSpringClock;
use crate::dimension::PhysicsVector;
use crate::divergence::DivergencePolicy;
use crate::gravity::Gravity;
use crate::link::{Link, LinkIndex};
use crate::macro_links::{Contacts, Drag, ExternalForce, Ground, Gust, Wind};
use crate::pmat::{MacroLinkGroups, MassIndex, PMat};
use crate::schedule::compile;
use crate::solver::MassSpringSolver;

/// One PMat as saved.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct MassRecord<V: PhysicsVector> {
    /// Its `Name`, when unique among the world's PMats.
    pub(crate) name: Option<String>,
    /// Its entity (matches in the same world only).
    pub(crate) entity: Entity,
    /// The component (between frames it holds the solver's state, or a pending edit).
    pub(crate) pmat: PMat<V>,
    pub(crate) groups: Option<u32>,
    pub(crate) external_force: Option<V>,
    /// LeapFrog's half-step start still to come.
    pub(crate) fresh: bool,
}

/// One Link as saved: its ends are indices into the snapshot's masses.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct LinkRecord {
    pub(crate) name: Option<String>,
    pub(crate) entity: Entity,
    pub(crate) ends: [u32; 2],
    /// The component as the user gave it (its entities are rewritten at restore).
    pub(crate) link: Link,
    /// Whether it acted at the last step.
    pub(crate) active: bool,
}

/// Wind without its function field.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct WindRecord<V: PhysicsVector> {
    pub(crate) velocity: V,
    pub(crate) coefficient: f32,
    pub(crate) gust: Option<Gust>,
    pub(crate) surfaces: bool,
    pub(crate) groups: u32,
}

/// The macro-link resources present when saved.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct MacroLinks<V: PhysicsVector> {
    pub(crate) gravity: Option<Gravity<V>>,
    pub(crate) drag: Option<Drag>,
    pub(crate) ground: Option<Ground<V>>,
    pub(crate) wind: Option<WindRecord<V>>,
    pub(crate) contacts: Option<Contacts>,
    pub(crate) policy: Option<DivergencePolicy>,
}

/// The whole simulation of one world (dimension `V`) at one instant: save it to a resource or a
/// file, restore it into a running App (see the module's documentation).
#[derive(Resource, Clone, Debug)]
pub struct MassSpringSnapshot<V: PhysicsVector> {
    pub(crate) clock: MassSpringClock,
    pub(crate) integrator: Integrator,
    pub(crate) substeps: u32,
    pub(crate) frozen: bool,
    /// The solver's masses in dense order, then PMats spawned since its last step.
    pub(crate) masses: Vec<MassRecord<V>>,
    pub(crate) masses_in_tables: usize,
    /// The solver's links in dense order, then the links it does not simulate.
    pub(crate) links: Vec<LinkRecord>,
    pub(crate) links_in_tables: usize,
    pub(crate) watch_kinetic: f64,
    pub(crate) watch_streak: u32,
    /// The watch's energy budget and the steps since its last good state.
    pub(crate) watch_supplied: f64,
    pub(crate) watch_since_good: u32,
    pub(crate) watch_good: Vec<State<V::Dense>>,
    pub(crate) macro_links: MacroLinks<V>,
}

/// Why a snapshot could not be taken, read or restored.
#[derive(Debug)]
pub enum SnapshotError {
    /// The App has no world of this dimension (no `MassSpringPlugin::<V>`).
    NoWorld,
    /// The bytes do not start like a snapshot.
    NotASnapshot,
    /// Written by another version of the format.
    Version {
        /// The file's version.
        found: u32,
        /// The version this build reads.
        expected: u32,
    },
    /// A snapshot of a world of another dimension.
    Dimension {
        /// The file's dimension.
        found: u32,
        /// The world's.
        expected: u32,
    },
    /// Truncated, altered or inconsistent: what is wrong.
    Corrupt(String),
    /// The file could not be read or written.
    Io(PathBuf, std::io::Error),
}

impl core::fmt::Display for SnapshotError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SnapshotError::NoWorld => write!(f, "no mass-spring world of this dimension"),
            SnapshotError::NotASnapshot => write!(f, "not a mass-spring snapshot"),
            SnapshotError::Version { found, expected } => write!(
                f,
                "snapshot format version {found}, this build reads version {expected}"
            ),
            SnapshotError::Dimension { found, expected } => write!(
                f,
                "a snapshot of a {found}D world cannot restore a {expected}D one"
            ),
            SnapshotError::Corrupt(what) => write!(f, "corrupt snapshot: {what}"),
            SnapshotError::Io(path, e) => write!(f, "{}: {e}", path.display()),
        }
    }
}

impl std::error::Error for SnapshotError {}

/// The PMat rows a capture reads.
type PMatRow<'a, V> = (
    Entity,
    &'a PMat<V>,
    Option<&'a Name>,
    Option<&'a MacroLinkGroups>,
    Option<&'a ExternalForce<V>>,
);

impl<V: PhysicsVector> MassSpringSnapshot<V> {
    /// Saves the world of dimension `V` as it is now.
    pub fn capture(world: &mut World) -> Result<Self, SnapshotError> {
        // Sleeping parts are held by their components: awake, the snapshot sees them all.
        crate::sleep::wake_all::<V>(world);
        let mut pmat_query = world.query::<PMatRow<V>>();
        let mut link_query = world.query::<(Entity, &Link, Option<&Name>)>();
        let world = &*world;
        let solver = world
            .get_resource::<MassSpringSolver<V>>()
            .ok_or(SnapshotError::NoWorld)?;
        let clock = world
            .get_resource::<MassSpringClock>()
            .ok_or(SnapshotError::NoWorld)?
            .clone();
        let rows: HashMap<Entity, _> = pmat_query.iter(world).map(|r| (r.0, r)).collect();
        let mut name_uses: HashMap<&str, u32> = HashMap::new();
        for (_, _, name, _, _) in rows.values() {
            if let Some(name) = name {
                *name_uses.entry(name.as_str()).or_default() += 1;
            }
        }
        // The state saved is the one the next step starts from: between frames the components
        // hold the tables' state (written back at the last step of each run), or an edit the
        // next step will take in — or, when the tables are due for a rebuild (a divergence
        // that paused them), the last finite state the rebuild will start from. The tables
        // give the order and LeapFrog's flags, which a rebuild keeps and an edited velocity
        // sets.
        let stale = solver.rebuild;
        let record = |entity: Entity, dense: Option<usize>| {
            let (_, pmat, name, groups, force) = rows[&entity];
            let pmat = *pmat;
            let mut fresh = true;
            if let Some(i) = dense {
                let masses = &solver.model.masses;
                let edited = masses.state[i].velocity != pmat.velocity.to_dense();
                fresh = masses.fresh[i] || (edited && !stale && !solver.inert[i]);
            }
            MassRecord {
                name: name
                    .filter(|n| name_uses[n.as_str()] == 1)
                    .map(|n| n.as_str().to_owned()),
                entity,
                pmat,
                groups: groups.map(|g| g.0),
                external_force: force.map(|f| f.0),
                fresh,
            }
        };
        // The masses of the tables still alive, in dense order (a PMat despawned since the
        // last step leaves the others in theirs at the next rebuild).
        let mut masses = Vec::with_capacity(rows.len());
        let mut record_of: HashMap<Entity, u32> = HashMap::with_capacity(rows.len());
        for (i, &entity) in solver.mass_entities.iter().enumerate() {
            if rows.contains_key(&entity) {
                record_of.insert(entity, masses.len() as u32);
                masses.push(record(entity, Some(i)));
            }
        }
        let masses_in_tables = masses.len();
        let mut later: Vec<Entity> = rows
            .keys()
            .copied()
            .filter(|e| !record_of.contains_key(e))
            .collect();
        later.sort();
        for entity in later {
            record_of.insert(entity, masses.len() as u32);
            masses.push(record(entity, None));
        }

        let link_rows: HashMap<Entity, _> = link_query.iter(world).map(|r| (r.0, r)).collect();
        let mut link_names: HashMap<&str, u32> = HashMap::new();
        for (_, _, name) in link_rows.values() {
            if let Some(name) = name {
                *link_names.entry(name.as_str()).or_default() += 1;
            }
        }
        let link_record = |entity: Entity, active: bool| {
            let (_, link, name) = link_rows[&entity];
            let ends = [record_of.get(&link.a)?, record_of.get(&link.b)?];
            Some(LinkRecord {
                name: name
                    .filter(|n| link_names[n.as_str()] == 1)
                    .map(|n| n.as_str().to_owned()),
                entity,
                ends: ends.map(|&e| e),
                link: *link,
                active,
            })
        };
        let mut links = Vec::with_capacity(link_rows.len());
        let mut saved = EntityHashSet::default();
        for (l, &entity) in solver.link_entities.iter().enumerate() {
            let active = solver.model.links.active[l];
            // Only links whose two ends are valid saved masses of the tables keep their place
            // (an end edited into an invalid PMat drops them at the next rebuild).
            let in_tables = link_rows.get(&entity).is_some_and(|(_, link, _)| {
                [link.a, link.b].iter().all(|e| {
                    record_of.get(e).is_some_and(|&r| {
                        (r as usize) < masses_in_tables && valid_pmat(&masses[r as usize].pmat)
                    })
                })
            });
            if in_tables && let Some(r) = link_record(entity, active) {
                links.push(r);
                saved.insert(entity);
            }
        }
        let links_in_tables = links.len();
        let mut later: Vec<Entity> = link_rows
            .keys()
            .copied()
            .filter(|e| !saved.contains(e))
            .collect();
        later.sort();
        // Links of other worlds (ends not PMats of this one) are theirs to save.
        links.extend(later.into_iter().filter_map(|e| link_record(e, false)));

        let wind = world.get_resource::<Wind<V>>().map(|w| WindRecord {
            velocity: w.velocity,
            coefficient: w.coefficient,
            gust: w.gust,
            surfaces: w.surfaces,
            groups: w.groups,
        });
        Ok(MassSpringSnapshot {
            clock,
            integrator: solver.integrator,
            substeps: solver.substeps,
            frozen: solver.frozen,
            masses,
            masses_in_tables,
            links,
            links_in_tables,
            watch_kinetic: solver.watch.last_kinetic,
            watch_streak: solver.watch.streak,
            watch_supplied: solver.watch.supplied,
            watch_since_good: solver.watch.since_good,
            watch_good: solver.watch.good.clone(),
            macro_links: MacroLinks {
                gravity: world.get_resource::<Gravity<V>>().copied(),
                drag: world.get_resource::<Drag>().copied(),
                ground: world.get_resource::<Ground<V>>().cloned(),
                wind,
                contacts: world.get_resource::<Contacts>().copied(),
                policy: world.get_resource::<DivergencePolicy>().copied(),
            },
        })
    }

    /// Clock steps run when it was saved.
    pub fn steps(&self) -> u64 {
        self.clock.steps()
    }

    /// Number of PMats it holds.
    pub fn masses(&self) -> usize {
        self.masses.len()
    }

    /// Number of its PMats that were in the solver's tables (in dense order, state as the
    /// solver held it, or as the components hold it when the tables were due for a rebuild);
    /// the others — spawned since the last step — enter the tables at the restore, in the
    /// order the next step would have given them.
    pub fn simulated_masses(&self) -> usize {
        self.masses_in_tables
    }

    /// Number of Links it holds.
    pub fn links(&self) -> usize {
        self.links.len()
    }

    /// Puts the saved world back into `world`: components, resources, clock and solver, its
    /// tables compiled now, so that the next step is the one that followed the capture.
    /// Returns the entity of each saved PMat, in the snapshot's order.
    pub fn restore(&self, world: &mut World) -> Result<Vec<Entity>, SnapshotError> {
        crate::sleep::wake_all::<V>(world);
        if !world.contains_resource::<MassSpringSolver<V>>() {
            return Err(SnapshotError::NoWorld);
        }
        let mass_entities = self.match_masses(world);
        let link_entities = self.match_links(world, &mass_entities);
        self.write_components(world, &mass_entities, &link_entities);
        self.write_resources(world);
        {
            let mut solver = world.resource_mut::<MassSpringSolver<V>>();
            solver.mass_entities = mass_entities[..self.masses_in_tables].to_vec();
            solver.link_entities = link_entities[..self.links_in_tables].to_vec();
            solver.integrator = self.integrator;
            solver.substeps = self.substeps.max(1);
            solver.rebuild = true;
        }
        world.insert_resource(self.clock.clone());
        world.flush();
        compile::<V>(world);
        // Compiling asked the clock for passes: the saved clock again, whole.
        world.insert_resource(self.clock.clone());
        let mut solver = world.resource_mut::<MassSpringSolver<V>>();
        let solver = &mut *solver;
        // The saved tables come first, in their order; PMats and links spawned after the
        // last step before the save (not in its tables) follow, as in the saved world's next
        // step.
        let prefix = |have: &[Entity], want: &[Entity]| have.get(..want.len()) == Some(want);
        if !prefix(
            &solver.mass_entities,
            &mass_entities[..self.masses_in_tables],
        ) || !prefix(
            &solver.link_entities,
            &link_entities[..self.links_in_tables],
        ) {
            return Err(SnapshotError::Corrupt(format!(
                "restored tables hold {} masses and {} links, the snapshot {} and {}",
                solver.mass_entities.len(),
                solver.link_entities.len(),
                self.masses_in_tables,
                self.links_in_tables
            )));
        }
        for (i, record) in self.masses[..self.masses_in_tables].iter().enumerate() {
            solver.model.masses.fresh[i] = record.fresh;
        }
        for (l, record) in self.links[..self.links_in_tables].iter().enumerate() {
            solver.model.links.active[l] = record.active;
        }
        solver.watch.last_kinetic = self.watch_kinetic;
        solver.watch.streak = self.watch_streak;
        solver.watch.supplied = self.watch_supplied;
        solver.watch.since_good = self.watch_since_good;
        solver.watch.good.clone_from(&self.watch_good);
        solver.frozen = self.frozen;
        Ok(mass_entities)
    }

    /// The entity of each saved PMat: the world's PMat of the same name, else (no name) the
    /// same entity if it still is a PMat, else a new one. The world's other PMats are despawned.
    fn match_masses(&self, world: &mut World) -> Vec<Entity> {
        let mut query = world.query_filtered::<(Entity, Option<&Name>), With<PMat<V>>>();
        let mut by_name: HashMap<String, Option<Entity>> = HashMap::new();
        let mut present = EntityHashSet::default();
        for (entity, name) in query.iter(world) {
            present.insert(entity);
            if let Some(name) = name {
                by_name
                    .entry(name.as_str().to_owned())
                    .and_modify(|e| *e = None)
                    .or_insert(Some(entity));
            }
        }
        let mut used = EntityHashSet::default();
        let mut out = Vec::with_capacity(self.masses.len());
        for record in &self.masses {
            let found = match &record.name {
                Some(name) => by_name.get(name).copied().flatten(),
                None => present.contains(&record.entity).then_some(record.entity),
            };
            let entity = match found.filter(|e| !used.contains(e)) {
                Some(e) => e,
                None => {
                    let mut spawned = world.spawn(record.pmat);
                    if let Some(name) = &record.name {
                        spawned.insert(Name::new(name.clone()));
                    }
                    spawned.id()
                }
            };
            used.insert(entity);
            out.push(entity);
        }
        for entity in present.difference(&used) {
            world.despawn(*entity);
        }
        out
    }

    /// The entity of each saved Link: the world's Link of the same name, else one between the
    /// same two (restored) ends, else a new one. The world's other links between its PMats are
    /// despawned.
    fn match_links(&self, world: &mut World, masses: &[Entity]) -> Vec<Entity> {
        let ours: EntityHashSet = masses.iter().copied().collect();
        let mut query = world.query::<(Entity, &Link, Option<&Name>)>();
        let mut by_name: HashMap<String, Option<Entity>> = HashMap::new();
        let mut by_ends: HashMap<(Entity, Entity), Vec<Entity>> = HashMap::new();
        let mut present = Vec::new();
        let mut rows: Vec<_> = query
            .iter(world)
            .map(|(e, l, n)| (e, *l, n.cloned()))
            .collect();
        rows.sort_by_key(|r| r.0);
        for (entity, link, name) in rows {
            let pmat = |e: Entity| world.get::<PMat<V>>(e).is_some() || ours.contains(&e);
            if !(pmat(link.a) || pmat(link.b)) {
                continue;
            }
            present.push(entity);
            if let Some(name) = name {
                by_name
                    .entry(name.as_str().to_owned())
                    .and_modify(|e| *e = None)
                    .or_insert(Some(entity));
            }
            by_ends.entry((link.a, link.b)).or_default().push(entity);
        }
        for list in by_ends.values_mut() {
            list.reverse();
        }
        let mut used = EntityHashSet::default();
        let mut out = Vec::with_capacity(self.links.len());
        for record in &self.links {
            let [a, b] = record.ends.map(|i| masses[i as usize]);
            let named = record
                .name
                .as_ref()
                .and_then(|n| by_name.get(n).copied().flatten());
            let found = named.filter(|e| !used.contains(e)).or_else(|| {
                let list = by_ends.get_mut(&(a, b))?;
                while let Some(e) = list.pop() {
                    if !used.contains(&e) {
                        return Some(e);
                    }
                }
                None
            });
            let entity = match found {
                Some(e) => e,
                None => {
                    let mut spawned = world.spawn(Link {
                        a,
                        b,
                        ..record.link
                    });
                    if let Some(name) = &record.name {
                        spawned.insert(Name::new(name.clone()));
                    }
                    spawned.id()
                }
            };
            used.insert(entity);
            out.push(entity);
        }
        for entity in present {
            if !used.contains(&entity) {
                world.despawn(entity);
            }
        }
        out
    }

    /// The saved components, on the matched entities. Values already equal are left alone; the
    /// others are written without change detection where the component exists (the tables are
    /// compiled from them at once, so the next step has nothing to sync).
    fn write_components(&self, world: &mut World, masses: &[Entity], links: &[Entity]) {
        for (i, (record, &entity)) in self.masses.iter().zip(masses).enumerate() {
            let index = if i < self.masses_in_tables {
                MassIndex(i as u32)
            } else {
                MassIndex::NONE
            };
            let mut e = world.entity_mut(entity);
            set(&mut e, record.pmat);
            set(&mut e, index);
            match record.groups {
                Some(g) => set(&mut e, MacroLinkGroups(g)),
                None => {
                    e.remove::<MacroLinkGroups>();
                }
            }
            match record.external_force {
                Some(f) => set(&mut e, ExternalForce(f)),
                None => {
                    e.remove::<ExternalForce<V>>();
                }
            }
        }
        for (l, (record, &entity)) in self.links.iter().zip(links).enumerate() {
            let [a, b] = record.ends.map(|i| masses[i as usize]);
            let index = if l < self.links_in_tables {
                LinkIndex(l as u32)
            } else {
                LinkIndex::NONE
            };
            let mut e = world.entity_mut(entity);
            set(
                &mut e,
                Link {
                    a,
                    b,
                    ..record.link
                },
            );
            set(&mut e, index);
        }
    }

    /// The saved macro-link resources; those absent when saved are removed. A wind's function
    /// field is the App's, kept.
    fn write_resources(&self, world: &mut World) {
        let m = &self.macro_links;
        put(world, m.gravity);
        put(world, m.drag);
        put(world, m.ground.clone());
        put(world, m.contacts);
        put(world, m.policy);
        let field = world
            .get_resource::<Wind<V>>()
            .and_then(|w| w.field.clone());
        put(
            world,
            m.wind.as_ref().map(|w| Wind {
                velocity: w.velocity,
                coefficient: w.coefficient,
                gust: w.gust,
                field: field.clone(),
                surfaces: w.surfaces,
                groups: w.groups,
            }),
        );
    }

    /// Writes the snapshot to `path` atomically: into a temporary file beside it, flushed to
    /// disk, then renamed over it (a crash at any instant leaves the previous file whole).
    pub fn save(&self, path: &Path) -> Result<(), SnapshotError> {
        write_atomically(path, &self.to_bytes())
    }

    /// Reads a snapshot written by [`MassSpringSnapshot::save`].
    pub fn load(path: &Path) -> Result<Self, SnapshotError> {
        let bytes = std::fs::read(path).map_err(|e| SnapshotError::Io(path.to_path_buf(), e))?;
        Self::from_bytes(&bytes)
    }
}

/// A PMat the solver simulates (not an inert placeholder).
fn valid_pmat<V: PhysicsVector>(p: &PMat<V>) -> bool {
    mass_spring_core::validate_mass(p.mass).is_ok()
        && p.position.is_finite()
        && p.velocity.is_finite()
        && crate::compile::valid_radius(p.radius)
}

/// Writes `bytes` to `path` through a temporary file and a rename, so that a reader (or a
/// crash) sees the old file or the new one, whole.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), SnapshotError> {
    use std::io::Write as _;
    let io = |e| SnapshotError::Io(path.to_path_buf(), e);
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let mut file = std::fs::File::create(&tmp).map_err(io)?;
    file.write_all(bytes).map_err(io)?;
    file.sync_all().map_err(io)?;
    drop(file);
    std::fs::rename(&tmp, path).map_err(io)
}

/// Sets a component to `value` unless it already holds it: in place without change detection
/// when present, inserted otherwise.
fn set<C: Component<Mutability = bevy::ecs::component::Mutable> + PartialEq>(
    e: &mut EntityWorldMut,
    value: C,
) {
    match e.get_mut::<C>() {
        Some(mut c) => {
            if *c != value {
                *c.bypass_change_detection() = value;
            }
        }
        None => {
            e.insert(value);
        }
    }
}

/// Inserts `value` as a resource, or removes the resource when `None`.
fn put<R: Resource>(world: &mut World, value: Option<R>) {
    match value {
        Some(v) => world.insert_resource(v),
        None => {
            world.remove_resource::<R>();
        }
    }
}

/// Saves the world of dimension `V` into the [`MassSpringSnapshot`] resource (use with
/// `commands.queue(save_snapshot::<Vec3>)`); logs an error if it cannot.
pub fn save_snapshot<V: PhysicsVector>(world: &mut World) {
    match MassSpringSnapshot::<V>::capture(world) {
        Ok(snapshot) => world.insert_resource(snapshot),
        Err(e) => error!("mass-spring: cannot save a snapshot: {e}"),
    }
}

/// Restores the world of dimension `V` from the [`MassSpringSnapshot`] resource (use with
/// `commands.queue(restore_snapshot::<Vec3>)`); logs an error if there is none or it fails.
pub fn restore_snapshot<V: PhysicsVector>(world: &mut World) {
    let Some(snapshot) = world.get_resource::<MassSpringSnapshot<V>>().cloned() else {
        error!("mass-spring: no snapshot to restore");
        return;
    };
    if let Err(e) = snapshot.restore(world) {
        error!("mass-spring: cannot restore the snapshot: {e}");
    }
}
