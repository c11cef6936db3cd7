//! The solver resource: the dense two-table model compiled from the `PMat` and `Link` components,
//! and the systems that keep both in step.
//!
//! Components are the API and the truth between steps; the hot loops run on the dense tables.
//! Each step, `SyncIn` looks only at what changed: a different number of PMats or Links (a spawn
//! or a despawn), or an edited component of an entity the tables do not know, rebuilds the tables
//! from the components — which loses nothing, since they hold the state. Other edits are copied
//! in place. Every entity carries its dense index ([`MassIndex`], [`LinkIndex`]), so no step
//! looks an entity up by hash. `Writeback` copies the state back.

use bevy::ecs::entity::{Entities, EntityHashMap, EntityHashSet};
use bevy::prelude::*;
use mass_spring_core::units::reference_mass;
use mass_spring_core::{
    Activity, BreakCause, Integrator, LinkLaw, Model, Parallelism, Rupture, StabilityReport, State,
    Vector, validate_mass,
};

use crate::clock::MassSpringClock;
use crate::dimension::PhysicsVector;
use crate::divergence::{DivergenceCause, DivergencePolicy, SimulationDiverged, StabilityWarning};
use crate::errors::{LinkBroken, ModelError, ModelErrorKind};
use crate::link::{Link, LinkIndex, OnBreak};
use crate::macro_links::WindSurface;
use crate::pmat::{MacroLinkGroups, MassIndex, PMat};
use mass_spring_core::divergence::{DivergenceWatch, classify};

/// The PMat query a rebuild reads.
type PMatRow<'a, V> = (
    Entity,
    &'a PMat<V>,
    &'a mut MassIndex,
    Option<&'a MacroLinkGroups>,
);

/// What, beside PMats and Links, shapes the tables: groups and wind surfaces.
#[derive(bevy::ecs::system::SystemParam)]
pub(crate) struct TopologyExtras<'w, 's> {
    groups_changed: Query<'w, 's, (), Changed<MacroLinkGroups>>,
    groups_removed: RemovedComponents<'w, 's, MacroLinkGroups>,
    surfaces: Query<'w, 's, Ref<'static, WindSurface>>,
    surfaces_removed: RemovedComponents<'w, 's, WindSurface>,
}

impl TopologyExtras<'_, '_> {
    fn changed(&mut self) -> bool {
        let groups = !self.groups_changed.is_empty() || self.groups_removed.read().count() > 0;
        let surfaces = self.surfaces.iter().any(|s| s.is_changed())
            || self.surfaces_removed.read().count() > 0;
        groups | surfaces
    }
}

/// A link compiled for the tables.
struct Resolved {
    ends: [u32; 2],
    law: LinkLaw,
    activity: Activity,
    rupture: Option<Rupture>,
    rest_length: f32,
}

/// The compiled model of one world (one per dimension `V`), read-only for users.
#[derive(Resource)]
pub struct MassSpringSolver<V: PhysicsVector> {
    pub(crate) model: Model<V::Dense>,
    pub(crate) par: Parallelism,
    integrator: Integrator,
    /// Steps of this world per clock step (its `Fe` is the clock's times this).
    substeps: u32,
    h: f32,
    /// PMat entity of each mass.
    mass_entities: Vec<Entity>,
    /// Masses left out of the simulation because their component is invalid.
    inert: Vec<bool>,
    /// Entity → mass index, for the API (the hot path uses [`MassIndex`]).
    mass_index: EntityHashMap<u32>,
    /// Link entity of each simulated link.
    link_entities: Vec<Entity>,
    /// Link entities seen at the last rebuild, simulated or not.
    link_count: usize,
    /// Triangles of the wind surfaces, as mass indices.
    pub(crate) surfaces: Vec<[u32; 3]>,
    rebuild: bool,
    reported: EntityHashSet,
    watch: DivergenceWatch<V::Dense>,
    stability: Option<StabilityReport>,
    recheck: bool,
    rebuilds: u64,
    revision: u64,
    frozen: bool,
}

impl<V: PhysicsVector> MassSpringSolver<V> {
    /// An empty solver using `threads` worker threads (1: sequential, 0: one per core).
    pub fn new(threads: usize) -> Self {
        let par = Parallelism::with_threads(threads).unwrap_or_else(|err| {
            warn!("mass-spring: cannot start {threads} threads ({err}); running sequentially");
            Parallelism::Sequential
        });
        MassSpringSolver {
            model: Model::new(),
            par,
            integrator: Integrator::default(),
            substeps: 1,
            h: 0.0,
            mass_entities: Vec::new(),
            inert: Vec::new(),
            mass_index: EntityHashMap::default(),
            link_entities: Vec::new(),
            link_count: 0,
            surfaces: Vec::new(),
            rebuild: true,
            reported: EntityHashSet::default(),
            watch: DivergenceWatch::default(),
            stability: None,
            recheck: true,
            rebuilds: 0,
            revision: 0,
            frozen: false,
        }
    }

    /// The dense model (masses, links, forces of the current step).
    pub fn model(&self) -> &Model<V::Dense> {
        &self.model
    }

    /// Worker threads in use.
    pub fn threads(&self) -> usize {
        self.par.threads()
    }

    /// The integration scheme.
    pub fn integrator(&self) -> Integrator {
        self.integrator
    }

    /// Chooses the integration scheme.
    pub fn set_integrator(&mut self, integrator: Integrator) {
        self.integrator = integrator;
        self.recheck = true;
    }

    /// Steps this world makes per step of the clock: its sample rate is
    /// `MassSpringClock::sample_rate × substeps` and its step `h = 1 / (Fe × substeps)`.
    pub fn substeps(&self) -> u32 {
        self.substeps
    }

    /// Makes this world step `substeps` times (at least once) per clock step: two worlds of one
    /// App at two sample rates (an integer ratio apart).
    pub fn set_substeps(&mut self, substeps: u32) {
        self.substeps = substeps.max(1);
        self.recheck = true;
    }

    /// This world's step `h`, in seconds (the clock's divided by the substeps).
    pub fn h(&self) -> f32 {
        self.h
    }

    /// Force passes this world takes part in per clock step: its integrator's passes times its
    /// substeps (runs of [`MassSpringSubstepSchedule`](crate::MassSpringSubstepSchedule)).
    pub fn passes(&self) -> u32 {
        self.integrator.passes() * self.substeps
    }

    /// The stability predictor's verdict on the model as last built (it runs whenever the
    /// topology, a parameter, `Fe` or the integrator changes).
    pub fn stability(&self) -> Option<&StabilityReport> {
        self.stability.as_ref()
    }

    /// Runs the stability predictor on the model now.
    pub fn predict_stability(&self) -> StabilityReport {
        mass_spring_core::stability::predict(&self.model, self.h, self.integrator)
    }

    /// Dense index of a PMat entity, if it is simulated.
    pub fn index_of(&self, entity: Entity) -> Option<usize> {
        let i = *self.mass_index.get(&entity)? as usize;
        (!self.inert[i]).then_some(i)
    }

    /// The PMat entity of dense mass `i`.
    pub fn mass_entity(&self, i: usize) -> Option<Entity> {
        self.mass_entities.get(i).copied()
    }

    /// The Link entity of dense link `l`.
    pub fn link_entity(&self, l: usize) -> Option<Entity> {
        self.link_entities.get(l).copied()
    }

    /// Solver-side state of a PMat entity at this point of the step.
    pub fn state(&self, entity: Entity) -> Option<State<V>> {
        let s = self.model.masses.state[self.index_of(entity)?];
        Some(State {
            position: V::from_dense(s.position),
            velocity: V::from_dense(s.velocity),
        })
    }

    /// Force accumulated on a PMat entity so far in this step.
    pub fn force(&self, entity: Entity) -> Option<V> {
        Some(V::from_dense(
            self.model.masses.force[self.index_of(entity)?],
        ))
    }

    /// Whether the link with this index acted at the last step (conditional links switch on and
    /// off; a broken link never acts). `None` for a link not in the tables.
    pub fn link_active(&self, index: LinkIndex) -> Option<bool> {
        self.model.links.active.get(index.0 as usize).copied()
    }

    /// Force the link with this index applied to its end `a` at the last step.
    pub fn link_force(&self, index: LinkIndex) -> Option<V> {
        let f = *self.model.links.force.get(index.0 as usize)?;
        Some(V::from_dense(f))
    }

    /// Number of links being simulated.
    pub fn simulated_links(&self) -> usize {
        self.model.links.len()
    }

    /// Total energy of the model: kinetic plus the potential stored in links (with LeapFrog the
    /// velocity is half a step behind the positions, so this is approximate).
    pub fn energy(&self) -> f32 {
        self.model.kinetic_energy() + self.model.link_potential_energy()
    }

    /// Dense indices of the `n` mobile masses with the largest kinetic energy, largest first.
    pub(crate) fn fastest_masses(&self, n: usize) -> Vec<usize> {
        let masses = &self.model.masses;
        let mut order: Vec<(f32, usize)> = (0..masses.len())
            .filter(|&i| masses.inv_mass[i] > 0.0 && !self.inert[i])
            .map(|i| {
                let v2 = masses.state[i].velocity.length_squared();
                (
                    if v2.is_finite() {
                        masses.mass[i] * v2
                    } else {
                        f32::INFINITY
                    },
                    i,
                )
            })
            .collect();
        order.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        order.into_iter().take(n).map(|(_, i)| i).collect()
    }

    /// True while this world is stopped by [`DivergencePolicy::Freeze`].
    pub fn is_frozen(&self) -> bool {
        self.frozen
    }

    /// How many times the dense tables were rebuilt from the components. Dense indices (and
    /// [`MassSpringSolver::mass_entity`]) hold until it changes: renderers cache by it.
    pub fn rebuilds(&self) -> u64 {
        self.rebuilds
    }

    /// Changes whenever the topology, a link or mass parameter, `Fe` or the integrator changes
    /// (each time the stability predictor runs).
    pub fn revision(&self) -> u64 {
        self.revision
    }

    /// Back to the state from before the runaway began, or, if the tables changed shape since,
    /// to the components at the next step.
    fn restore_good_state(&mut self) {
        if self.watch.good.len() == self.model.masses.len() {
            self.model.masses.state.clone_from(&self.watch.good);
        } else {
            self.rebuild = true;
        }
    }

    /// Rebuilds the dense tables from the components at the next step.
    pub fn request_rebuild(&mut self) {
        self.rebuild = true;
    }

    fn report(
        &mut self,
        errors: &mut MessageWriter<ModelError>,
        entity: Entity,
        kind: ModelErrorKind,
    ) {
        if self.reported.insert(entity) {
            let error = ModelError { entity, kind };
            warn!("mass-spring: {error}");
            errors.write(error);
        }
    }

    /// Mass `i` if `index` is a valid, current index of `entity`.
    fn mass_of(&self, entity: Entity, index: MassIndex) -> Option<usize> {
        let i = index.0 as usize;
        (self.mass_entities.get(i) == Some(&entity)).then_some(i)
    }

    /// Copies an edited PMat into mass `i`. Returns `Err` when the tables must be rebuilt,
    /// `Ok(true)` when the mass value changed (algorithmic link parameters depend on it).
    fn apply_mass_edit(&mut self, i: usize, pmat: &PMat<V>) -> Result<bool, ()> {
        let valid = validate_mass(pmat.mass).is_ok()
            && pmat.position.is_finite()
            && pmat.velocity.is_finite()
            && valid_radius(pmat.radius);
        if !valid || self.inert[i] {
            return Err(());
        }
        let masses = &mut self.model.masses;
        masses.radius[i] = pmat.radius;
        // A velocity set by the user is synchronous: LeapFrog restarts with a half step.
        masses.fresh[i] |= masses.state[i].velocity != pmat.velocity.to_dense();
        masses.state[i] = State {
            position: pmat.position.to_dense(),
            velocity: pmat.velocity.to_dense(),
        };
        let changed = masses.mass[i] != pmat.mass;
        if changed {
            masses.mass[i] = pmat.mass;
            masses.inv_mass[i] = 1.0 / pmat.mass;
        }
        Ok(changed)
    }

    /// The dense ends, law and rest length of a link, or what is wrong with it. `end` gives the
    /// current mass index of a PMat entity.
    fn resolve(
        &self,
        link: &Link,
        end: impl Fn(Entity) -> Option<usize>,
    ) -> Result<Resolved, ModelErrorKind> {
        let end = |e: Entity| {
            let i = end(e).ok_or(ModelErrorKind::EndNotAPMat(e))?;
            if self.inert[i] {
                Err(ModelErrorKind::EndInvalid(e))
            } else {
                Ok(i as u32)
            }
        };
        let (a, b) = (end(link.a)?, end(link.b)?);
        if a == b {
            return Err(ModelErrorKind::SelfLink);
        }
        let masses = &self.model.masses;
        let rest_length = link.rest_length.unwrap_or_else(|| {
            (masses.state[b as usize].position - masses.state[a as usize].position).length()
        });
        // Two fixed ends: nothing moves, any finite reference mass will do.
        let m = reference_mass(masses.mass[a as usize], masses.mass[b as usize]).unwrap_or(1.0);
        let law = link
            .law(m, self.h, rest_length)
            .ok_or(ModelErrorKind::NoLaw)?;
        if !law.is_valid() {
            return Err(ModelErrorKind::InvalidParameter(format!(
                "parameters resolve to {law:?} (each must be finite and >= 0)"
            )));
        }
        Ok(Resolved {
            ends: [a, b],
            law,
            activity: link.activity(rest_length),
            rupture: link.core_rupture(),
            rest_length,
        })
    }

    fn rebuild_tables(
        &mut self,
        pmats: &mut Query<PMatRow<V>>,
        surfaces: &Query<Ref<WindSurface>>,
        links: &mut Query<(Entity, &mut Link, &mut LinkIndex)>,
        entities: &Entities,
        commands: &mut Commands,
        errors: &mut MessageWriter<ModelError>,
    ) {
        self.model = Model::new();
        self.mass_entities.clear();
        self.inert.clear();
        self.mass_index.clear();
        for (entity, pmat, mut index, groups) in pmats.iter_mut() {
            let added = if valid_radius(pmat.radius) {
                self.model.add_mass(
                    pmat.mass,
                    pmat.position.to_dense(),
                    pmat.velocity.to_dense(),
                )
            } else {
                Err(mass_spring_core::ModelError::NonFiniteState)
            };
            let i = match added {
                Ok(i) => {
                    self.reported.remove(&entity);
                    self.inert.push(false);
                    // Only a PMat never simulated before gets LeapFrog's half-step start.
                    self.model.masses.fresh[i as usize] = *index == MassIndex::NONE;
                    self.model.masses.radius[i as usize] = pmat.radius;
                    if let Some(groups) = groups {
                        self.model.masses.groups[i as usize] = groups.0;
                    }
                    i
                }
                Err(err) => {
                    let kind = match err {
                        mass_spring_core::ModelError::InvalidMass(m) => {
                            ModelErrorKind::InvalidMass(m)
                        }
                        _ if !valid_radius(pmat.radius) => {
                            ModelErrorKind::InvalidRadius(pmat.radius)
                        }
                        _ => ModelErrorKind::NonFiniteState,
                    };
                    self.report(errors, entity, kind);
                    self.inert.push(true);
                    // A placeholder the integrator never moves and no link touches.
                    self.model
                        .add_mass(f32::INFINITY, V::Dense::ZERO, V::Dense::ZERO)
                        .unwrap_or_default()
                }
            };
            *index = MassIndex(i);
            self.mass_entities.push(entity);
            self.mass_index.insert(entity, i);
        }

        let pmats = pmats.as_readonly();
        let end = |e: Entity| {
            let (_, _, index, _) = pmats.get(e).ok()?;
            self.mass_of(e, *index)
        };
        let surfaces: Vec<[u32; 3]> = surfaces
            .iter()
            .flat_map(|s| s.triangles.clone())
            .filter_map(|t| {
                let [a, b, c] = t.map(end);
                Some([a? as u32, b? as u32, c? as u32])
            })
            .collect();
        self.surfaces = surfaces;

        self.link_entities.clear();
        self.link_count = 0;
        for (entity, mut link, mut index) in links.iter_mut() {
            self.link_count += 1;
            let end = |e: Entity| {
                let (_, _, index, _) = pmats.get(e).ok()?;
                self.mass_of(e, *index)
            };
            if is_foreign(&link, |e| pmats.contains(e), entities) {
                // Both ends belong to another dimension's world: its solver owns the link.
                continue;
            }
            *index = LinkIndex::NONE;
            match self.resolve(&link, end) {
                Ok(r) => match self
                    .model
                    .add_conditional_link(r.ends[0], r.ends[1], r.law, r.activity, r.rupture)
                {
                    Ok(l) => {
                        if link.rest_length.is_none() {
                            link.bypass_change_detection().rest_length = Some(r.rest_length);
                        }
                        self.reported.remove(&entity);
                        self.link_entities.push(entity);
                        *index = LinkIndex(l);
                    }
                    Err(err) => {
                        let kind = ModelErrorKind::InvalidParameter(err.to_string());
                        self.report(errors, entity, kind);
                    }
                },
                Err(ModelErrorKind::EndNotAPMat(end)) if !entities.contains_spawned(end) => {
                    // Its PMat was despawned: the link goes with it.
                    debug!("mass-spring: Link {entity}: end {end} despawned, despawning the link");
                    commands.entity(entity).try_despawn();
                }
                Err(kind) => self.report(errors, entity, kind),
            }
        }
    }
}

/// True for a link whose two ends are live entities but not PMats of this world (they belong to
/// another dimension's world, which simulates the link).
fn is_foreign(link: &Link, is_pmat: impl Fn(Entity) -> bool, entities: &Entities) -> bool {
    [link.a, link.b]
        .iter()
        .all(|&e| !is_pmat(e) && entities.contains_spawned(e))
}

fn valid_radius(radius: f32) -> bool {
    radius.is_finite() && radius >= 0.0
}

/// `SyncIn`: brings component edits and topology changes into the dense tables, re-runs the
/// stability predictor when the model changed, and asks for this world's force passes.
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub(crate) fn sync_in<V: PhysicsVector>(
    mut solver: ResMut<MassSpringSolver<V>>,
    mut clock: ResMut<MassSpringClock>,
    mut pmats: ParamSet<(
        Query<(Entity, &PMat<V>, &MassIndex), Changed<PMat<V>>>,
        Query<PMatRow<V>>,
    )>,
    mut links: ParamSet<(
        Query<(Entity, &LinkIndex), Changed<Link>>,
        Query<(Entity, &mut Link, &mut LinkIndex)>,
    )>,
    mut extras: TopologyExtras,
    entities: &Entities,
    mut commands: Commands,
    mut errors: MessageWriter<ModelError>,
    mut warnings: MessageWriter<StabilityWarning>,
) {
    let solver = &mut *solver;
    clock.request_passes(solver.passes());
    let h = clock.h() / solver.substeps as f32;
    let mut relaw = solver.h != h;
    solver.h = h;
    // A spawn or a despawn changes a count; a spawn also shows as a change of an unknown entity.
    let mut rebuild = core::mem::take(&mut solver.rebuild)
        || pmats.p1().count() != solver.mass_entities.len()
        || links.p1().count() != solver.link_count;
    rebuild |= extras.changed();
    if solver.frozen && (rebuild || !pmats.p0().is_empty()) {
        // Edited after a divergence (a reset, say): it steps again.
        solver.frozen = false;
    }

    if !rebuild {
        for (entity, pmat, &index) in &pmats.p0() {
            let Some(i) = solver.mass_of(entity, index) else {
                rebuild = true;
                break;
            };
            match solver.apply_mass_edit(i, pmat) {
                Ok(mass_changed) => relaw |= mass_changed,
                Err(()) => rebuild = true,
            }
        }
    }

    if !rebuild {
        // Re-resolve the links whose law may have changed (every link when `h` or a mass did).
        // A changed end, a link not in the tables, or an invalid value is a topology change.
        let edited: Vec<(Entity, LinkIndex)> = links.p0().iter().map(|(e, i)| (e, *i)).collect();
        // An edited law may move the stability verdict.
        solver.recheck |= !edited.is_empty();
        let pmats = pmats.p1();
        let links = links.p1();
        let todo: Vec<(Entity, LinkIndex)> = if relaw {
            // Links left out stay out until edited: they were reported.
            let all = links.iter().map(|(e, _, i)| (e, *i));
            all.filter(|(_, i)| *i != LinkIndex::NONE).collect()
        } else {
            edited
        };
        for (entity, index) in todo {
            let link = links.get(entity).ok().map(|(_, link, _)| link);
            if link.is_some_and(|link| is_foreign(link, |e| pmats.contains(e), entities)) {
                continue;
            }
            let l = index.0 as usize;
            let end = |e: Entity| {
                let (_, _, index, _) = pmats.get(e).ok()?;
                solver.mass_of(e, *index)
            };
            let resolved = link.and_then(|link| solver.resolve(link, end).ok());
            let table = &mut solver.model.links;
            match resolved {
                Some(r) if table.ends.get(l) == Some(&r.ends) => {
                    table.law[l] = r.law;
                    table.activity[l] = r.activity;
                    let slot = table
                        .ruptures
                        .binary_search_by_key(&(l as u32), |&(k, _)| k);
                    match (slot, r.rupture) {
                        (Ok(k), Some(rupture)) => table.ruptures[k].1 = rupture,
                        (Err(_), None) => {}
                        // A rupture added or removed: the sparse table changes shape.
                        _ => {
                            rebuild = true;
                            break;
                        }
                    }
                }
                _ => {
                    rebuild = true;
                    break;
                }
            }
        }
    }

    if rebuild {
        solver.rebuild_tables(
            &mut pmats.p1(),
            &extras.surfaces,
            &mut links.p1(),
            entities,
            &mut commands,
            &mut errors,
        );
        solver.rebuilds += 1;
    }
    let recheck = core::mem::take(&mut solver.recheck);
    if rebuild || relaw || recheck {
        // The predictor: Gershgorin first (linear cost), Lanczos only when that is inconclusive.
        let report = solver.predict_stability();
        if !report.stable {
            warn!("mass-spring: {}", report.advice);
            warnings.write(StabilityWarning {
                step: clock.steps(),
                report: report.clone(),
            });
        }
        solver.stability = Some(report);
        solver.revision += 1;
    }
}

/// `ClearForces`: every mass's force accumulator starts the pass at zero.
pub(crate) fn clear_forces<V: PhysicsVector>(mut solver: ResMut<MassSpringSolver<V>>) {
    let solver = &mut *solver;
    solver.model.clear_forces(&solver.par);
}

/// True when this world takes part in the current pass (its integrator and substeps need it,
/// and no divergence froze it).
fn takes_part<V: PhysicsVector>(solver: &MassSpringSolver<V>, clock: &MassSpringClock) -> bool {
    clock.pass() < solver.passes() && !solver.frozen
}

/// Run condition: this world takes part in the current pass.
pub(crate) fn in_pass<V: PhysicsVector>(
    solver: Res<MassSpringSolver<V>>,
    clock: Res<MassSpringClock>,
) -> bool {
    takes_part(&solver, &clock)
}

/// Run condition: the last pass of one of this world's substeps (its state is then a whole
/// step further: ruptures are decided).
pub(crate) fn substep_ends<V: PhysicsVector>(
    solver: Res<MassSpringSolver<V>>,
    clock: Res<MassSpringClock>,
) -> bool {
    let passes = solver.integrator.passes();
    takes_part(&solver, &clock) && clock.pass() % passes + 1 == passes
}

/// `Links`: every link computes its force, every mass gathers those of its links.
pub(crate) fn distribute_link_forces<V: PhysicsVector>(mut solver: ResMut<MassSpringSolver<V>>) {
    let solver = &mut *solver;
    solver.model.distribute_link_forces(&solver.par);
}

/// `Integrate`: every mass updates its state. After the last pass, the divergence watch: a
/// non-finite state or a runaway of the kinetic energy stops the world as
/// [`DivergencePolicy`] says and writes [`SimulationDiverged`].
pub(crate) fn integrate<V: PhysicsVector>(
    mut solver: ResMut<MassSpringSolver<V>>,
    mut clock: ResMut<MassSpringClock>,
    policy: Option<Res<DivergencePolicy>>,
    mut diverged: MessageWriter<SimulationDiverged>,
) {
    let solver = &mut *solver;
    // The pass within this world's current (sub)step.
    let pass = clock.pass() % solver.integrator.passes();
    let finite = solver
        .integrator
        .integrate_pass(&mut solver.model, pass, solver.h, &solver.par);
    // The watch looks at the end of each of this world's (sub)steps, whatever other worlds do.
    if pass + 1 < solver.integrator.passes() {
        return;
    }
    let cause = if !finite {
        Some(DivergenceCause::NonFinite)
    } else {
        let kinetic = solver.model.kinetic_energy();
        let runaway = solver.watch.observe(kinetic, &solver.model.masses.state);
        runaway.then(|| {
            let fastest = solver.fastest_masses(5);
            classify(&solver.model, &fastest, solver.h)
        })
    };
    let Some(cause) = cause else {
        return;
    };
    let step = clock.steps();
    let fastest = solver.fastest_masses(5);
    let masses: Vec<Entity> = fastest
        .iter()
        .filter_map(|&i| solver.mass_entity(i))
        .collect();
    let links: Vec<Entity> = (0..solver.model.links.len())
        .filter(|&l| {
            let [a, b] = solver.model.links.ends[l];
            fastest.contains(&(a as usize)) || fastest.contains(&(b as usize))
        })
        .filter_map(|l| solver.link_entity(l))
        .collect();
    let policy = policy.map(|p| *p).unwrap_or_default();
    error!(
        "mass-spring: diverged at step {step}: {} (masses {masses:?}); {policy:?}",
        cause.advice()
    );
    match policy {
        DivergencePolicy::Pause => {
            clock.pause();
            // Resuming restarts from the components, which hold the last written finite state.
            solver.rebuild = true;
        }
        DivergencePolicy::Reset => {
            clock.pause();
            solver.restore_good_state();
        }
        DivergencePolicy::Continue => {}
        DivergencePolicy::Freeze => {
            solver.restore_good_state();
            solver.frozen = true;
        }
    }
    solver.watch.reset();
    diverged.write(SimulationDiverged {
        step,
        cause,
        masses,
        links,
    });
}

/// `Topology`: rupture links whose length or force passed their threshold break for good; a
/// [`LinkBroken`] message says which, when and why.
pub(crate) fn break_links<V: PhysicsVector>(
    mut solver: ResMut<MassSpringSolver<V>>,
    clock: Res<MassSpringClock>,
    mut links: Query<&mut Link>,
    mut commands: Commands,
    mut messages: MessageWriter<LinkBroken>,
    mut broken: Local<Vec<(u32, BreakCause)>>,
) {
    if solver.model.links.ruptures.is_empty() {
        return;
    }
    broken.clear();
    solver.model.break_links(&mut broken);
    for &(l, cause) in broken.iter() {
        let Some(entity) = solver.link_entity(l as usize) else {
            continue;
        };
        let [a, b] = solver.model.links.ends[l as usize].map(|i| solver.mass_entities[i as usize]);
        messages.write(LinkBroken {
            link: entity,
            a,
            b,
            step: clock.steps(),
            cause,
        });
        if let Ok(mut link) = links.get_mut(entity) {
            match link.rupture.map(|r| r.on_break).unwrap_or_default() {
                OnBreak::Despawn => commands.entity(entity).try_despawn(),
                // The component remembers, so a later rebuild keeps it broken.
                OnBreak::Deactivate => link.bypass_change_detection().broken = true,
            }
        }
    }
}

/// `Writeback`: state goes back to the `PMat` components (bypassing change detection) and, on
/// the last step of a run, to `Transform`. Non-finite values are never written.
pub(crate) fn writeback<V: PhysicsVector>(
    solver: Res<MassSpringSolver<V>>,
    clock: Res<MassSpringClock>,
    mut pmats: Query<(&MassIndex, &mut PMat<V>, Option<&mut Transform>)>,
) {
    let write_transform = clock.is_last_step_of_run();
    let masses = &solver.model.masses;
    for (index, mut pmat, transform) in &mut pmats {
        // Spawned during this step: not in the tables yet.
        let Some(&s) = masses.state.get(index.0 as usize) else {
            continue;
        };
        if solver.inert[index.0 as usize] || !s.position.is_finite() || !s.velocity.is_finite() {
            continue;
        }
        let pmat = pmat.bypass_change_detection();
        pmat.position = V::from_dense(s.position);
        pmat.velocity = V::from_dense(s.velocity);
        if let (true, Some(mut transform)) = (write_transform, transform) {
            let mut translation = transform.translation;
            s.position.write_into(&mut translation);
            if translation != transform.translation {
                transform.translation = translation;
            }
        }
    }
}
