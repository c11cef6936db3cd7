//! The solver resource of one world: the dense two-table model compiled from the `PMat` and
//! `Link` components, and what a game may read of it between and within steps.
//!
//! Components are the API and the truth between steps; the hot loops run on the dense tables,
//! which `compile.rs` builds from the components, `sync.rs` keeps in step with them, the stage
//! systems (`stages.rs`, `topology.rs`, `watch.rs`) advance, and `writeback.rs` copies back.

use core::time::Duration;

use bevy::ecs::entity::EntityHashMap;
use bevy::prelude::*;
use mass_spring_core::divergence::DivergenceWatch;
use mass_spring_core::energy::GravityField;
use mass_spring_core::stability::ContactSpring;
use mass_spring_core::team::SPIN;
use mass_spring_core::{Integrator, Model, Parallelism, StabilityReport, State, Vector};

use crate::dimension::PhysicsVector;
use crate::link::LinkIndex;
use crate::sleep::{SleepState, SleepingParts};

/// A model's energy by kind, in joules ([`MassSpringSolver::energies`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Energies {
    /// `Σ m v² / 2` over the mobile masses (with LeapFrog, velocities half a step behind).
    pub kinetic: f64,
    /// The potential stored in the links that acted at the last step.
    pub links: f64,
    /// `−Σ m g·x` over the masses gravity acts on (zero at the origin; 0 without gravity).
    pub gravity: f64,
}

impl Energies {
    /// Everything potential: links and gravity.
    pub fn potential(&self) -> f64 {
        self.links + self.gravity
    }

    /// Kinetic plus potential.
    pub fn total(&self) -> f64 {
        self.kinetic + self.potential()
    }
}

/// The work, `(links + masses) × dimension`, from which a world's LeapFrog or symplectic Euler
/// step runs on its threads; below it, on the calling thread. Higher than the core's
/// [`MIN_REGION_WORK`](mass_spring_core::parallel::MIN_REGION_WORK) (steps back to back): a
/// game's frame of 16 steps also pays for getting the helpers up after the rest of its frame.
/// Measured with a team of two in `benches/step.rs`, the rows `plugin, 1/2 threads, frames
/// apart` (1 ms between frames; medians of five runs, one thread's time over two's): 0.54 at
/// 24² (work 8,214), 0.95 at 28², 0.82 at 32² (14,790), 1.18 at 36² (18,798), 1.7 at 40²,
/// 1.25 at 45², 1.30 at 64².
pub const MIN_FRAME_WORK: usize = 20_000;

/// `par` for a step of `model` from [`MIN_FRAME_WORK`], one thread below it.
pub(crate) fn frame_parallelism<'a, D: Vector>(
    par: &'a Parallelism,
    model: &Model<D>,
) -> &'a Parallelism {
    static SEQUENTIAL: Parallelism = Parallelism::Sequential;
    let work = mass_spring_core::parallel::step_work(model.links.len(), model.masses.len(), D::DIM);
    if work >= MIN_FRAME_WORK {
        par
    } else {
        &SEQUENTIAL
    }
}

/// The compiled model of one world (one per dimension `V`), read-only for users.
#[derive(Resource)]
pub struct MassSpringSolver<V: PhysicsVector> {
    pub(crate) model: Model<V::Dense>,
    pub(crate) par: Parallelism,
    pub(crate) integrator: Integrator,
    /// Steps of this world per clock step (its `Fe` is the clock's times this).
    pub(crate) substeps: u32,
    pub(crate) h: f32,
    /// PMat entity of each mass.
    pub(crate) mass_entities: Vec<Entity>,
    /// Masses left out of the simulation because their component is invalid.
    pub(crate) inert: Vec<bool>,
    /// Entity → mass index, for the API (the hot path uses [`MassIndex`]).
    pub(crate) mass_index: EntityHashMap<u32>,
    /// Link entity of each simulated link.
    pub(crate) link_entities: Vec<Entity>,
    /// Link entities seen at the last rebuild, simulated or not.
    pub(crate) link_count: usize,
    /// Triangles of the wind surfaces, as mass indices.
    pub(crate) surfaces: Vec<[u32; 3]>,
    pub(crate) rebuild: bool,
    /// What was last reported of each entity left out: reported again only when it changes.
    pub(crate) reported: EntityHashMap<crate::errors::ModelErrorKind>,
    pub(crate) watch: DivergenceWatch<V::Dense>,
    /// The highest mode (integrator, `Ka`, `Za`) the watch's allowance was computed for.
    pub(crate) allowance_mode: Option<(Integrator, f32, f32)>,
    /// Energy gravity gives each step beyond the potential it spends (explicit Euler only,
    /// which moves a mass with the velocity from before gravity's kick: `Σ m (g h)² / 2`);
    /// set at every sync, added to the watch's budget every step.
    pub(crate) gravity_kick: f64,
    /// Gravity as the watch counts it: its potential is part of the energy budget.
    pub(crate) gravity: Option<GravityField<V::Dense>>,
    /// True when an active macro-link (wind, obstacles, external forces) acted in this pass:
    /// its power then goes into the watch's budget.
    pub(crate) driven: bool,
    /// What starts each pass's forces (gravity, drag, ground), as `ClearForces` found it.
    pub(crate) starting: crate::fusion::StartingForces<V::Dense>,
    /// The wind on masses and the simulated time of this pass, which start the forces with
    /// `starting`: `None` without a wind, or with one on surfaces.
    pub(crate) mass_wind: Option<(crate::macro_links::Wind<V>, f32)>,
    /// True when `ClearForces` left the start of the forces pending for a fused pass: see
    /// [`crate::fusion`].
    pub(crate) pending_clear: bool,
    /// Whether the state stayed finite, when `Links` ran the whole pass fused.
    pub(crate) fused_finite: Option<bool>,
    /// Passes run fused so far.
    pub(crate) fused_passes: u64,
    pub(crate) stability: Option<StabilityReport>,
    pub(crate) recheck: bool,
    pub(crate) rebuilds: u64,
    pub(crate) revision: u64,
    pub(crate) frozen: bool,
    /// Contacts that may press on the masses (obstacles, ground), for the predictor.
    pub(crate) contact_springs: Vec<ContactSpring>,
    /// The parts asleep and how long each mass has been calm (`sleep.rs`).
    pub(crate) sleep: SleepState,
}

impl<V: PhysicsVector> MassSpringSolver<V> {
    /// An empty solver using `threads` worker threads (1: sequential, 0: one per core).
    pub fn new(threads: usize) -> Self {
        MassSpringSolver::with_helper_spin(threads, SPIN)
    }

    /// An empty solver using `threads` worker threads whose helpers spin `spin` for the next
    /// step before they park ([`MassSpringPlugin::helper_spin`](crate::MassSpringPlugin::helper_spin)).
    pub fn with_helper_spin(threads: usize, spin: Duration) -> Self {
        let par = Parallelism::with_threads_and_spin(threads, spin).unwrap_or_else(|err| {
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
            reported: EntityHashMap::default(),
            watch: DivergenceWatch::default(),
            allowance_mode: None,
            gravity_kick: 0.0,
            gravity: None,
            driven: false,
            starting: Default::default(),
            mass_wind: None,
            pending_clear: false,
            fused_finite: None,
            fused_passes: 0,
            stability: None,
            recheck: true,
            rebuilds: 0,
            revision: 0,
            frozen: false,
            contact_springs: Vec::new(),
            sleep: SleepState::default(),
        }
    }

    /// The dense model (masses, links, forces of the current step). Sleeping parts are not in
    /// it ([`MassSpringSolver::sleeping`]).
    pub fn model(&self) -> &Model<V::Dense> {
        &self.model
    }

    /// The sleeping parts ([`SleepSettings`](crate::SleepSettings)): where their masses and
    /// links lie, for drawing beside [`MassSpringSolver::model`].
    pub fn sleeping(&self) -> &SleepingParts {
        self.sleep.drawn()
    }

    /// Where a PMat is drawn: its dense index, or past the tables' masses its place in
    /// [`SleepingParts::positions`] (the order [`MassSpringSolver::drawn_masses`] counts).
    pub fn drawn_index(&self, entity: Entity) -> Option<usize> {
        self.index_of(entity)
            .or_else(|| (self.sleep.drawn_index(entity)).map(|k| self.model.masses.len() + k))
    }

    /// Masses to draw: the tables' and then the sleeping ones.
    pub fn drawn_masses(&self) -> usize {
        self.model.masses.len() + self.sleep.masses()
    }

    /// Masses and links asleep.
    pub fn sleeping_counts(&self) -> (usize, usize) {
        (self.sleep.masses(), self.sleep.links())
    }

    /// Worker threads in use.
    pub fn threads(&self) -> usize {
        self.par.threads()
    }

    /// How long the helper threads spin for the next step before they park; `None` without
    /// helpers.
    pub fn helper_spin(&self) -> Option<Duration> {
        match &self.par {
            Parallelism::Team(team) if team.threads() > 1 => Some(team.spin()),
            _ => None,
        }
    }

    /// The threads a LeapFrog or symplectic Euler step of this world runs on: 1 below
    /// [`MIN_FRAME_WORK`], those of [`MassSpringPlugin::threads`](crate::MassSpringPlugin::threads)
    /// from it. (The other schemes' stages split from
    /// [`MIN_PARALLEL_LINKS`](mass_spring_core::parallel::MIN_PARALLEL_LINKS) links.)
    pub fn step_threads(&self) -> usize {
        self.step_parallelism().threads()
    }

    /// What the fused step runs on: the solver's threads from [`MIN_FRAME_WORK`], the calling
    /// thread below it.
    pub(crate) fn step_parallelism(&self) -> &Parallelism {
        frame_parallelism(&self.par, &self.model)
    }

    /// Gets the helper threads up ahead of a run of steps, when the model's steps split over
    /// them ([`Parallelism::wake`]): a fused step from [`MIN_FRAME_WORK`], the other schemes'
    /// link stages from [`MIN_PARALLEL_LINKS`](mass_spring_core::parallel::MIN_PARALLEL_LINKS).
    pub(crate) fn wake_threads(&self) {
        // Past `MIN_FRAME_WORK`, the core's smaller `MIN_REGION_WORK` is passed too.
        let fused = self.integrator.fuses() && self.step_threads() > 1;
        if fused || self.par.splits_links(self.model.links.len()) {
            self.par.wake();
        }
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

    /// Runs the stability predictor on the model now, with the contacts of its obstacles and
    /// ground planes (each mobile mass with a radius as if touching the stiffest one it may).
    pub fn predict_stability(&self) -> StabilityReport {
        mass_spring_core::stability::predict_with_contacts(
            &self.model,
            self.h,
            self.integrator,
            &self.contact_springs,
        )
    }

    /// The contacts with obstacles and ground planes the predictor counts (each a spring and
    /// damper from a mass with a radius to a wall).
    pub fn contact_springs(&self) -> &[ContactSpring] {
        &self.contact_springs
    }

    /// The contacts the predictor counts; a change re-runs it at this step's sync.
    pub(crate) fn set_contact_springs(&mut self, springs: Vec<ContactSpring>) {
        if springs != self.contact_springs {
            self.contact_springs = springs;
            self.recheck = true;
        }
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

    /// Solver-side state of a PMat entity at this point of the step (a sleeping one's: where it
    /// sleeps, at rest).
    pub fn state(&self, entity: Entity) -> Option<State<V>> {
        let Some(i) = self.index_of(entity) else {
            let k = self.sleep.drawn_index(entity)?;
            let p = self.sleep.drawn().positions[k];
            return Some(State {
                position: V::from_dense(<V::Dense as Vector>::from_vec3(p)),
                velocity: V::ZERO,
            });
        };
        let s = self.model.masses.state[i];
        Some(State {
            position: V::from_dense(s.position),
            velocity: V::from_dense(s.velocity),
        })
    }

    /// Moves a mass in the solver's tables now, within a run of steps (its `PMat` follows at
    /// write-back): a fixed point driven by the game or by another engine's body, from a system
    /// in [`MassSpringSubstepSchedule`](crate::MassSpringSubstepSchedule) before
    /// [`Links`](crate::MassSpringSubstepSystems::Links), so that its links feel it where it is
    /// and as fast as it goes. A mobile mass is moved too (its integrator goes on from there).
    /// False for an entity the solver does not simulate, or a non-finite state.
    pub fn drive(&mut self, entity: Entity, position: V, velocity: V) -> bool {
        let Some(i) = self.index_of(entity) else {
            return false;
        };
        if !(position.is_finite() && velocity.is_finite()) {
            return false;
        }
        // What the drive gives the model (the work of a moving anchor) joins its budget.
        let before = self.model.local_energy(&[i], self.gravity);
        self.model.masses.state[i] = State {
            position: position.to_dense(),
            velocity: velocity.to_dense(),
        };
        let after = self.model.local_energy(&[i], self.gravity);
        self.watch.supply(after - before);
        true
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

    /// Force the link with this index applies to its end `a` at the solver's current state
    /// (between `Links` and `Integrate`: the force of this pass); zero while inactive.
    pub fn link_force(&self, index: LinkIndex) -> Option<V> {
        let l = index.0 as usize;
        (l < self.model.links.len()).then(|| V::from_dense(self.model.link_force(l)))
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

    /// The model's energy by kind, in joules: kinetic, stored in the links, and gravity's
    /// potential (its zero at the origin), for plots and checks.
    pub fn energies(&self) -> Energies {
        let motion = self.model.masses.motion_energy(self.gravity);
        Energies {
            kinetic: motion.kinetic,
            links: f64::from(self.model.link_potential_energy()),
            gravity: motion.gravity_potential,
        }
    }

    /// How near the divergence watch is to calling a runaway on its energy test: the kinetic
    /// energy over `G ×` the budget (the energy the model was given, gravity's potential now
    /// taken off, times the scheme's transient allowance `G`). A run that does not diverge
    /// stays below about 1; the watch stops the world past
    /// [`BUDGET_FACTOR`](mass_spring_core::divergence::BUDGET_FACTOR) (10).
    pub fn energy_budget_ratio(&self) -> f64 {
        let energy = self.model.masses.motion_energy(self.gravity);
        let scale = f64::from(self.watch.allowance) * self.watch.budget(energy);
        if scale > 0.0 {
            energy.kinetic / scale
        } else if energy.kinetic > 0.0 {
            f64::INFINITY
        } else {
            0.0
        }
    }

    /// True while this world is stopped by [`DivergencePolicy::Freeze`](crate::DivergencePolicy::Freeze).
    pub fn is_frozen(&self) -> bool {
        self.frozen
    }

    /// How many force passes ran fused so far — weights, links and integration in one call
    /// (one parallel region, or one sweep on one thread) instead of one system a stage: every
    /// pass of a one-pass integrator while no system but the plugin's runs in
    /// [`MassSpringSubstepSchedule`](crate::MassSpringSubstepSchedule) and gravity is the only
    /// macro-link that acts (the bits are the same either way).
    pub fn fused_passes(&self) -> u64 {
        self.fused_passes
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

    /// Rebuilds the dense tables from the components at the next step.
    pub fn request_rebuild(&mut self) {
        self.rebuild = true;
    }
}
