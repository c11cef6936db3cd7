//! The solver resource: the dense two-table model compiled from the `PMat` and `Link` components,
//! and the systems that keep both in step.
//!
//! Components are the API and the truth between steps; the hot loops run on the dense tables.
//! Each step, `SyncIn` walks the components in query order: if the entities are the ones (and in
//! the order) the tables were built from, only edited components are copied in; any spawn,
//! despawn or archetype move rebuilds the tables from the components, which loses nothing since
//! they hold the state. `Writeback` copies the state back.

use bevy::ecs::entity::{Entities, EntityHashMap, EntityHashSet};
use bevy::prelude::*;
use mass_spring_core::units::reference_mass;
use mass_spring_core::{Integrator, LinkLaw, Model, Parallelism, State, validate_mass};

use crate::clock::MassSpringClock;
use crate::dimension::PhysicsVector;
use crate::errors::{ModelError, ModelErrorKind, SimulationDiverged};
use crate::link::Link;
use crate::pmat::PMat;

const NO_SLOT: u32 = u32::MAX;

/// The compiled model of one world (one per dimension `V`), read-only for users.
#[derive(Resource)]
pub struct MassSpringSolver<V: PhysicsVector> {
    pub(crate) model: Model<V>,
    pub(crate) par: Parallelism,
    integrator: Integrator,
    h: f32,
    /// PMat entity of each mass, in query order.
    mass_entities: Vec<Entity>,
    /// Masses left out of the simulation because their component is invalid.
    inert: Vec<bool>,
    mass_index: EntityHashMap<u32>,
    /// Every Link entity, in query order, and its dense index (`NO_SLOT` when left out).
    link_entities: Vec<Entity>,
    link_slot: Vec<u32>,
    rebuild: bool,
    reported: EntityHashSet,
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
            h: 0.0,
            mass_entities: Vec::new(),
            inert: Vec::new(),
            mass_index: EntityHashMap::default(),
            link_entities: Vec::new(),
            link_slot: Vec::new(),
            rebuild: true,
            reported: EntityHashSet::default(),
        }
    }

    /// The dense model (masses, links, forces of the current step).
    pub fn model(&self) -> &Model<V> {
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
    }

    /// Dense index of a PMat entity, if it is simulated.
    pub fn index_of(&self, entity: Entity) -> Option<usize> {
        let i = *self.mass_index.get(&entity)? as usize;
        (!self.inert[i]).then_some(i)
    }

    /// Solver-side state of a PMat entity at this point of the step.
    pub fn state(&self, entity: Entity) -> Option<State<V>> {
        Some(self.model.masses.state[self.index_of(entity)?])
    }

    /// Force accumulated on a PMat entity so far in this step.
    pub fn force(&self, entity: Entity) -> Option<V> {
        Some(self.model.masses.force[self.index_of(entity)?])
    }

    /// Number of links being simulated.
    pub fn simulated_links(&self) -> usize {
        self.model.links.len()
    }

    /// Total energy of the model: kinetic plus the potential stored in links.
    pub fn energy(&self) -> f32 {
        self.model.kinetic_energy() + self.model.link_potential_energy()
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

    /// Copies an edited PMat into mass `i`. Returns `Err` when the tables must be rebuilt,
    /// `Ok(true)` when the mass value changed (algorithmic link parameters depend on it).
    fn apply_mass_edit(&mut self, i: usize, pmat: &PMat<V>) -> Result<bool, ()> {
        let valid = validate_mass(pmat.mass).is_ok()
            && pmat.position.is_finite()
            && pmat.velocity.is_finite();
        if !valid || self.inert[i] {
            return Err(());
        }
        let masses = &mut self.model.masses;
        masses.state[i] = State {
            position: pmat.position,
            velocity: pmat.velocity,
        };
        let changed = masses.mass[i] != pmat.mass;
        if changed {
            masses.mass[i] = pmat.mass;
            masses.inv_mass[i] = 1.0 / pmat.mass;
        }
        Ok(changed)
    }

    /// The dense ends, law and rest length of a link, or what is wrong with it.
    fn resolve(&self, link: &Link) -> Result<([u32; 2], LinkLaw, f32), ModelErrorKind> {
        let end = |e: Entity| {
            let i = *self
                .mass_index
                .get(&e)
                .ok_or(ModelErrorKind::EndNotAPMat(e))?;
            if self.inert[i as usize] {
                Err(ModelErrorKind::EndInvalid(e))
            } else {
                Ok(i)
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
        Ok(([a, b], law, rest_length))
    }

    fn rebuild_tables(
        &mut self,
        pmats: &Query<(Entity, Ref<PMat<V>>)>,
        links: &mut Query<(Entity, &mut Link)>,
        entities: &Entities,
        commands: &mut Commands,
        errors: &mut MessageWriter<ModelError>,
    ) {
        self.model = Model::new();
        self.mass_entities.clear();
        self.inert.clear();
        self.mass_index.clear();
        for (entity, pmat) in pmats {
            let index = match self.model.add_mass(pmat.mass, pmat.position, pmat.velocity) {
                Ok(i) => {
                    self.reported.remove(&entity);
                    self.inert.push(false);
                    i
                }
                Err(err) => {
                    let kind = match err {
                        mass_spring_core::ModelError::InvalidMass(m) => {
                            ModelErrorKind::InvalidMass(m)
                        }
                        _ => ModelErrorKind::NonFiniteState,
                    };
                    self.report(errors, entity, kind);
                    self.inert.push(true);
                    // A placeholder the integrator never moves and no link touches.
                    self.model
                        .add_mass(f32::INFINITY, V::ZERO, V::ZERO)
                        .unwrap_or_default()
                }
            };
            self.mass_entities.push(entity);
            self.mass_index.insert(entity, index);
        }

        self.link_entities.clear();
        self.link_slot.clear();
        for (entity, mut link) in links.iter_mut() {
            self.link_entities.push(entity);
            let slot = match self.resolve(&link) {
                Ok(([a, b], law, rest_length)) => match self.model.add_link(a, b, law) {
                    Ok(l) => {
                        if link.rest_length.is_none() {
                            link.bypass_change_detection().rest_length = Some(rest_length);
                        }
                        self.reported.remove(&entity);
                        l
                    }
                    Err(err) => {
                        let kind = ModelErrorKind::InvalidParameter(err.to_string());
                        self.report(errors, entity, kind);
                        NO_SLOT
                    }
                },
                Err(ModelErrorKind::EndNotAPMat(end)) if !entities.contains_spawned(end) => {
                    // Its PMat was despawned: the link goes with it.
                    debug!("mass-spring: Link {entity}: end {end} despawned, despawning the link");
                    commands.entity(entity).try_despawn();
                    NO_SLOT
                }
                Err(kind) => {
                    self.report(errors, entity, kind);
                    NO_SLOT
                }
            };
            self.link_slot.push(slot);
        }
    }
}

/// `SyncIn`: brings component edits and topology changes into the dense tables, then clears the
/// force accumulators.
#[allow(clippy::too_many_arguments)]
pub(crate) fn sync_in<V: PhysicsVector>(
    mut solver: ResMut<MassSpringSolver<V>>,
    clock: Res<MassSpringClock>,
    pmats: Query<(Entity, Ref<PMat<V>>)>,
    mut links: Query<(Entity, &mut Link)>,
    entities: &Entities,
    mut commands: Commands,
    mut errors: MessageWriter<ModelError>,
) {
    let solver = &mut *solver;
    let h = clock.h();
    let mut relaw = solver.h != h;
    solver.h = h;
    let mut rebuild = core::mem::take(&mut solver.rebuild);

    let mut seen = 0;
    for (entity, pmat) in &pmats {
        if rebuild || solver.mass_entities.get(seen) != Some(&entity) {
            rebuild = true;
            break;
        }
        if pmat.is_changed() {
            match solver.apply_mass_edit(seen, &pmat) {
                Ok(mass_changed) => relaw |= mass_changed,
                Err(()) => rebuild = true,
            }
        }
        seen += 1;
    }
    rebuild |= seen != solver.mass_entities.len();

    let mut edited = Vec::new();
    let mut seen = 0;
    for (entity, link) in links.iter_mut() {
        if rebuild || solver.link_entities.get(seen) != Some(&entity) {
            rebuild = true;
            break;
        }
        if link.is_changed() {
            edited.push(seen);
        }
        seen += 1;
    }
    rebuild |= seen != solver.link_entities.len();

    if !rebuild {
        // Re-resolve the links whose law may have changed; a changed end or an invalid value
        // is a topology change.
        let all: Vec<usize>;
        let todo = if relaw {
            all = (0..solver.link_entities.len()).collect();
            &all
        } else {
            &edited
        };
        for &k in todo {
            let Ok((_, link)) = links.get(solver.link_entities[k]) else {
                rebuild = true;
                break;
            };
            let slot = solver.link_slot[k];
            match solver.resolve(link) {
                Ok((ends, law, _))
                    if slot != NO_SLOT && solver.model.links.ends[slot as usize] == ends =>
                {
                    solver.model.links.law[slot as usize] = law;
                }
                _ => {
                    rebuild = true;
                    break;
                }
            }
        }
    }

    if rebuild {
        solver.rebuild_tables(&pmats, &mut links, entities, &mut commands, &mut errors);
    }
    let solver = &mut *solver;
    solver.model.clear_forces(&solver.par);
}

/// `Links`: every link computes its force, every mass gathers those of its links.
pub(crate) fn distribute_link_forces<V: PhysicsVector>(mut solver: ResMut<MassSpringSolver<V>>) {
    let solver = &mut *solver;
    solver.model.distribute_link_forces(&solver.par);
}

/// `Integrate`: every mass updates its state. A non-finite result pauses the simulation.
pub(crate) fn integrate<V: PhysicsVector>(
    mut solver: ResMut<MassSpringSolver<V>>,
    mut clock: ResMut<MassSpringClock>,
    mut diverged: MessageWriter<SimulationDiverged>,
) {
    let solver = &mut *solver;
    let finite = solver
        .integrator
        .integrate(&mut solver.model.masses, solver.h, &solver.par);
    if !finite {
        let step = clock.steps();
        error!(
            "mass-spring: the state became non-finite at step {step}; simulation paused, \
             components keep the last finite state"
        );
        clock.pause();
        // Resuming restarts from the components, which hold the last finite state.
        solver.rebuild = true;
        diverged.write(SimulationDiverged { step });
    }
}

/// `Writeback`: state goes back to the `PMat` components (bypassing change detection) and, on
/// the last step of a run, to `Transform`. Non-finite values are never written.
pub(crate) fn writeback<V: PhysicsVector>(
    solver: Res<MassSpringSolver<V>>,
    clock: Res<MassSpringClock>,
    mut pmats: Query<(Entity, &mut PMat<V>, Option<&mut Transform>)>,
) {
    let write_transform = clock.is_last_step_of_run();
    let write = |i: usize, mut pmat: Mut<PMat<V>>, transform: Option<Mut<Transform>>| {
        let s = solver.model.masses.state[i];
        if solver.inert[i] || !s.position.is_finite() || !s.velocity.is_finite() {
            return;
        }
        let pmat = pmat.bypass_change_detection();
        pmat.position = s.position;
        pmat.velocity = s.velocity;
        if let (true, Some(mut transform)) = (write_transform, transform) {
            let mut translation = transform.translation;
            s.position.write_into(&mut translation);
            if translation != transform.translation {
                transform.translation = translation;
            }
        }
    };
    let mut in_order = true;
    for (i, (entity, pmat, transform)) in pmats.iter_mut().enumerate() {
        if solver.mass_entities.get(i) != Some(&entity) {
            in_order = false;
            break;
        }
        write(i, pmat, transform);
    }
    if !in_order {
        // A structural change happened inside the step: look each entity up instead.
        for (i, &entity) in solver.mass_entities.iter().enumerate() {
            if let Ok((_, pmat, transform)) = pmats.get_mut(entity) {
                write(i, pmat, transform);
            }
        }
    }
}
