//! Property tests of models and edits: random models in 1D, 2D and 3D (random laws,
//! conditions, ruptures, fixed points, coincident masses, huge and tiny parameters) under
//! random edit sequences applied between steps (spawn and despawn PMats and links, edit
//! parameters and masses, insert and remove macro-links, change `Fe`, the integrator, the
//! substeps, pause and single-step, save and restore). After every step:
//!
//! - nothing panicked, and every state is finite or the divergence watch stopped the world
//!   with a message; no component ever holds a NaN;
//! - without macro-links, fixed points or external forces, internal links conserve momentum to
//!   round-off (explicit schemes; implicit Euler's conjugate gradients stop at a tolerance);
//! - fixed points have not moved; the tables hold exactly the masses and links the edits leave;
//! - 1 and 2 threads give the same bits; a restore gives back the bits that were saved.
//!
//! `MASS_SPRING_PROPERTY_CASES` sets the number of cases per dimension (default 700: ≥ 2,000 in
//! the normal `cargo test` run); see `docs/reliability.md` for the longer run.

use bevy::ecs::message::Messages;
use bevy::prelude::*;
use bevy_mass_spring::mass_spring_core::Vector;
use bevy_mass_spring::prelude::*;
use bevy_mass_spring::run_steps;
use bevy_mass_spring::snapshot::fnv1a;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRng, TestRunner};

use crate::common::{dense_state_bytes, headless_app, push_bits};

/// One PMat of a random model.
#[derive(Clone, Debug)]
struct MassSpec {
    fixed: bool,
    mass: f32,
    position: [f32; 3],
    /// Placed on the previous mass (coincident masses).
    coincident: bool,
    velocity: [f32; 3],
    radius: f32,
}

/// One Link of a random model.
#[derive(Clone, Debug)]
struct LinkSpec {
    a: usize,
    b: usize,
    kind: u8,
    stiffness: Param,
    damping: Param,
    condition: u8,
    rupture: Option<f32>,
}

/// An edit applied between steps.
#[derive(Clone, Debug)]
enum Edit {
    Steps(u32),
    Update,
    SpawnMass(MassSpec),
    DespawnMass(usize),
    SpawnLink(LinkSpec),
    DespawnLink(usize),
    SetStiffness(usize, Param),
    SetMass(usize, f32),
    PushMass(usize, [f32; 3]),
    ToggleGravity,
    ToggleDrag,
    ToggleContacts,
    ToggleWind,
    ExternalForce(usize, [f32; 3]),
    SampleRate(f32),
    Integrator(u8),
    Substeps(u32),
    Pause,
    Resume,
    SingleStep,
    Save,
    Restore,
}

#[derive(Clone, Debug)]
struct Case {
    masses: Vec<MassSpec>,
    links: Vec<LinkSpec>,
    integrator: u8,
    edits: Vec<Edit>,
}

/// A parameter from tiny to huge, in physical or algorithmic units.
fn param() -> impl Strategy<Value = Param> {
    prop_oneof![
        (-6.0f32..6.0).prop_map(|e| Param::Physical(10f32.powf(e))),
        (0.0f32..5.0).prop_map(Param::Algorithmic),
        Just(Param::Physical(0.0)),
    ]
}

fn mass_spec() -> impl Strategy<Value = MassSpec> {
    (
        prop::bool::weighted(0.2),
        (-6.0f32..6.0).prop_map(|e| 10f32.powf(e)),
        prop::array::uniform3(-1.0f32..1.0),
        prop::bool::weighted(0.1),
        prop::array::uniform3(-1.0f32..1.0),
        prop_oneof![Just(0.0f32), 0.01f32..0.2],
    )
        .prop_map(
            |(fixed, mass, position, coincident, velocity, radius)| MassSpec {
                fixed,
                mass,
                position,
                coincident,
                velocity,
                radius,
            },
        )
}

fn link_spec() -> impl Strategy<Value = LinkSpec> {
    (
        0usize..16,
        0usize..16,
        0u8..4,
        param(),
        param(),
        0u8..4,
        prop::option::weighted(0.2, 0.01f32..3.0),
    )
        .prop_map(
            |(a, b, kind, stiffness, damping, condition, rupture)| LinkSpec {
                a,
                b,
                kind,
                stiffness,
                damping,
                condition,
                rupture,
            },
        )
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        6 => (1u32..6).prop_map(Edit::Steps),
        1 => Just(Edit::Update),
        1 => mass_spec().prop_map(Edit::SpawnMass),
        1 => (0usize..16).prop_map(Edit::DespawnMass),
        1 => link_spec().prop_map(Edit::SpawnLink),
        1 => (0usize..24).prop_map(Edit::DespawnLink),
        1 => ((0usize..24), param()).prop_map(|(l, p)| Edit::SetStiffness(l, p)),
        1 => ((0usize..16), prop_oneof![(-6.0f32..6.0).prop_map(|e| 10f32.powf(e)), Just(0.0), Just(f32::NAN), Just(f32::INFINITY)])
            .prop_map(|(i, m)| Edit::SetMass(i, m)),
        1 => ((0usize..16), prop::array::uniform3(-2.0f32..2.0)).prop_map(|(i, v)| Edit::PushMass(i, v)),
        1 => Just(Edit::ToggleGravity),
        1 => Just(Edit::ToggleDrag),
        1 => Just(Edit::ToggleContacts),
        1 => Just(Edit::ToggleWind),
        1 => ((0usize..16), prop::array::uniform3(-10.0f32..10.0)).prop_map(|(i, f)| Edit::ExternalForce(i, f)),
        1 => prop_oneof![Just(250.0f32), Just(1000.0), Just(4000.0)].prop_map(Edit::SampleRate),
        1 => (0u8..6).prop_map(Edit::Integrator),
        1 => (1u32..4).prop_map(Edit::Substeps),
        1 => Just(Edit::Pause),
        1 => Just(Edit::Resume),
        1 => Just(Edit::SingleStep),
        1 => Just(Edit::Save),
        1 => Just(Edit::Restore),
    ]
}

fn case() -> impl Strategy<Value = Case> {
    (
        prop::collection::vec(mass_spec(), 1..10),
        prop::collection::vec(link_spec(), 0..16),
        0u8..6,
        prop::collection::vec(edit(), 1..14),
    )
        .prop_map(|(masses, links, integrator, edits)| Case {
            masses,
            links,
            integrator,
            edits,
        })
}

fn integrator(i: u8) -> Integrator {
    Integrator::ALL[i as usize % Integrator::ALL.len()]
}

fn vector<V: PhysicsVector>(c: [f32; 3]) -> V {
    V::from_dense(V::Dense::from_vec3(Vec3::from_array(c)))
}

/// The App under test, the entities it spawned (despawned ones stay listed), and what the
/// edits make of the model.
struct Subject<V: PhysicsVector> {
    app: App,
    masses: Vec<Entity>,
    links: Vec<Entity>,
    /// The last snapshot, the hash of the tables then, and their length.
    saved: Option<(MassSpringSnapshot<V>, u64, usize)>,
    /// Positions of the fixed points, as spawned.
    fixed: Vec<(Entity, V)>,
    /// The divergence watch stopped the world and no step ran since.
    stopped: bool,
    /// Links refused with a `ModelError` for their parameters: a rest length measured while
    /// the ends were `1e19` apart overflows; such a link stays out until edited.
    refused: Vec<Entity>,
}

impl<V: PhysicsVector> Subject<V> {
    fn new(case: &Case, threads: usize) -> Self {
        let mut app = headless_app::<V>(1000.0, threads);
        app.world_mut()
            .resource_mut::<MassSpringSolver<V>>()
            .set_integrator(integrator(case.integrator));
        let mut w = Subject {
            app,
            masses: Vec::new(),
            links: Vec::new(),
            saved: None,
            fixed: Vec::new(),
            stopped: false,
            refused: Vec::new(),
        };
        for m in &case.masses {
            w.spawn_mass(m);
        }
        for l in &case.links {
            w.spawn_link(l);
        }
        w
    }

    fn world(&mut self) -> &mut World {
        self.app.world_mut()
    }

    fn spawn_mass(&mut self, m: &MassSpec) {
        let position = match (m.coincident, self.masses.last()) {
            (true, Some(&prev)) => self
                .app
                .world()
                .get::<PMat<V>>(prev)
                .map_or(vector(m.position), |p| p.position),
            _ => vector(m.position),
        };
        let pmat = if m.fixed {
            PMat::fixed(position)
        } else {
            PMat::particle(m.mass, position).with_velocity(vector(m.velocity))
        }
        .with_radius(m.radius);
        let e = self.world().spawn(pmat).id();
        if m.fixed {
            self.fixed.push((e, position));
        }
        self.masses.push(e);
    }

    fn spawn_link(&mut self, l: &LinkSpec) {
        let n = self.masses.len();
        let (a, b) = (self.masses[l.a % n], self.masses[l.b % n]);
        let link = match l.kind {
            0 => Link::spring(a, b),
            1 => Link::damper(a, b),
            2 => Link::spring_damper(a, b),
            _ => Link::spring_damper(a, b).power(1.5),
        };
        let mut link = Link {
            stiffness: link.stiffness.map(|_| l.stiffness),
            damping: link.damping.map(|_| l.damping),
            ..link
        };
        link = match l.condition {
            1 => link.active_below(0.5),
            2 => link.active_above(0.2),
            3 => link.tension_only(),
            _ => link,
        };
        if let Some(d) = l.rupture {
            link = link.break_distance(d);
        }
        let e = self.world().spawn(link).id();
        self.links.push(e);
    }

    fn alive(&self, e: Entity) -> bool {
        self.app.world().get_entity(e).is_ok()
    }

    fn toggle<R: Resource>(&mut self, make: impl FnOnce() -> R) {
        if self.world().remove_resource::<R>().is_none() {
            let r = make();
            self.world().insert_resource(r);
        }
    }

    fn apply(&mut self, edit: &Edit) {
        let nm = self.masses.len();
        let nl = self.links.len().max(1);
        match edit {
            Edit::Steps(n) => run_steps(self.world(), *n),
            Edit::Update => self.app.update(),
            Edit::SpawnMass(m) => self.spawn_mass(m),
            Edit::DespawnMass(i) => {
                let e = self.masses[i % nm];
                if self.alive(e) {
                    self.world().despawn(e);
                }
            }
            Edit::SpawnLink(l) => self.spawn_link(l),
            Edit::DespawnLink(l) => {
                if let Some(&e) = self.links.get(l % nl)
                    && self.alive(e)
                {
                    self.world().despawn(e);
                }
            }
            Edit::SetStiffness(l, p) => {
                if let Some(&e) = self.links.get(l % nl)
                    && let Some(mut link) = self.world().get_mut::<Link>(e)
                    && link.stiffness.is_some()
                {
                    link.stiffness = Some(*p);
                }
            }
            Edit::SetMass(i, m) => {
                let e = self.masses[i % nm];
                if let Some(mut p) = self.world().get_mut::<PMat<V>>(e)
                    && p.mass.is_finite()
                {
                    p.mass = *m;
                }
            }
            Edit::PushMass(i, v) => {
                let e = self.masses[i % nm];
                if let Some(mut p) = self.world().get_mut::<PMat<V>>(e)
                    && p.mass.is_finite()
                {
                    p.velocity = vector(*v);
                }
            }
            Edit::ToggleGravity => self.toggle(|| Gravity::new(vector::<V>([0.0, -9.81, 0.0]))),
            Edit::ToggleDrag => self.toggle(|| Drag::new(0.01)),
            Edit::ToggleContacts => self.toggle(|| Contacts::new(100.0, 0.1)),
            Edit::ToggleWind => self.toggle(|| Wind::constant(vector::<V>([1.0, 0.0, 0.5]), 0.01)),
            Edit::ExternalForce(i, f) => {
                let e = self.masses[i % nm];
                if self.alive(e) {
                    let force = ExternalForce(vector::<V>(*f));
                    self.world().entity_mut(e).insert(force);
                }
            }
            Edit::SampleRate(fe) => {
                self.world().resource_mut::<MassSpringClock>().sample_rate = *fe
            }
            Edit::Integrator(i) => self
                .world()
                .resource_mut::<MassSpringSolver<V>>()
                .set_integrator(integrator(*i)),
            Edit::Substeps(n) => self
                .world()
                .resource_mut::<MassSpringSolver<V>>()
                .set_substeps(*n),
            Edit::Pause => self.world().resource_mut::<MassSpringClock>().pause(),
            Edit::Resume => self.world().resource_mut::<MassSpringClock>().resume(),
            Edit::SingleStep => self.world().resource_mut::<MassSpringClock>().single_step(),
            Edit::Save => {
                let s = MassSpringSnapshot::<V>::capture(self.world()).expect("capture");
                let bytes = s.to_bytes();
                let s = MassSpringSnapshot::<V>::from_bytes(&bytes).expect("read back");
                let n = s.simulated_masses();
                self.saved = Some((s, next_step_hash::<V>(&self.app, n), n));
            }
            Edit::Restore => {
                if let Some((s, _, _)) = self.saved.clone() {
                    s.restore(self.world()).expect("restore");
                    // Entities spawned by the restore are the model's from now on.
                    let world = self.app.world_mut();
                    let mut q = world.query_filtered::<Entity, With<PMat<V>>>();
                    for e in q.iter(world) {
                        if !self.masses.contains(&e) {
                            self.masses.push(e);
                        }
                    }
                    let mut q = world.query_filtered::<Entity, With<Link>>();
                    for e in q.iter(world) {
                        if !self.links.contains(&e) {
                            self.links.push(e);
                        }
                    }
                }
            }
        }
    }
}

/// FNV-1a of the solver's dense state (positions and velocities, in dense order).
fn dense_hash<V: PhysicsVector>(app: &App) -> u64 {
    dense_hash_of::<V>(app, usize::MAX)
}

/// [`dense_hash`] of the first `n` masses.
fn dense_hash_of<V: PhysicsVector>(app: &App, n: usize) -> u64 {
    fnv1a(&dense_state_bytes::<V>(app, n))
}

/// The hash [`dense_hash_of`] the tables will have at the next step's start: the components
/// of the masses still alive, in the tables' order (what a snapshot saves).
fn next_step_hash<V: PhysicsVector>(app: &App, n: usize) -> u64 {
    let solver = app.world().resource::<MassSpringSolver<V>>();
    let mut bytes = Vec::new();
    let alive = (0..solver.model().masses.len())
        .filter_map(|i| solver.mass_entity(i))
        .filter_map(|e| app.world().get::<PMat<V>>(e));
    for p in alive.take(n) {
        // An invalid PMat is an inert placeholder at the origin in the tables.
        let valid = p.mass > 0.0 && p.position.is_finite() && p.velocity.is_finite();
        let state = if valid {
            [p.position.to_dense(), p.velocity.to_dense()]
        } else {
            [V::Dense::ZERO; 2]
        };
        for v in state {
            push_bits(&mut bytes, v);
        }
    }
    fnv1a(&bytes)
}

/// Σ m v of the simulated mobile masses and Σ m |v| (the scale of its round-off).
fn momentum<V: PhysicsVector>(app: &App) -> (Vec3, f32) {
    let solver = app.world().resource::<MassSpringSolver<V>>();
    let m = solver.model();
    let (mut p, mut scale) = (Vec3::ZERO, 0.0);
    for (i, s) in m.masses.state.iter().enumerate() {
        if m.masses.inv_mass[i] > 0.0 {
            let v = s.velocity.to_vec3();
            p += v * m.masses.mass[i];
            scale += m.masses.mass[i] * v.length();
        }
    }
    (p, scale)
}

fn no_external_action<V: PhysicsVector>(app: &mut App) -> bool {
    let world = app.world_mut();
    let macro_links = world.contains_resource::<Gravity<V>>()
        || world.contains_resource::<Drag>()
        || world.contains_resource::<Contacts>()
        || world.contains_resource::<Wind<V>>()
        || world.contains_resource::<Ground<V>>();
    let forced = world
        .query::<&ExternalForce<V>>()
        .iter(world)
        .next()
        .is_some();
    let fixed = world.query::<&PMat<V>>().iter(world).any(|p| p.is_fixed());
    let implicit = matches!(
        world.resource::<MassSpringSolver<V>>().integrator(),
        Integrator::ImplicitEuler { .. }
    );
    !(macro_links || forced || fixed || implicit)
}

/// Checks the invariants after an edit; `before` is the momentum after the previous step when
/// nothing but steps happened since.
fn check<V: PhysicsVector>(
    w: &mut Subject<V>,
    stepped: bool,
    before: Option<(Vec3, f32)>,
) -> Result<(), TestCaseError> {
    let diverged = {
        let mut m = w.world().resource_mut::<Messages<SimulationDiverged>>();
        m.drain().count() > 0
    };
    // Stopped by the watch: the tables keep the diverged state until the next step rebuilds
    // them from the components (which hold the last finite one).
    w.stopped = diverged || (w.stopped && !stepped);
    let errors: Vec<ModelError> = {
        let mut m = w.world().resource_mut::<Messages<ModelError>>();
        m.drain().collect()
    };
    for e in errors {
        if matches!(e.kind, ModelErrorKind::InvalidParameter(_)) {
            w.refused.push(e.entity);
        }
    }
    let refused = w.refused.clone();
    let stopped = w.stopped;
    let world = w.app.world_mut();
    // No component ever holds a NaN.
    for (p, t) in world.query::<(&PMat<V>, Option<&Transform>)>().iter(world) {
        prop_assert!(
            !p.mass.is_finite() || p.position.is_finite() && p.velocity.is_finite(),
            "PMat {p:?}"
        );
        if let Some(t) = t {
            prop_assert!(t.translation.is_finite(), "Transform {t:?}");
        }
    }
    let masses = world.query::<&PMat<V>>().iter(world).count();
    let links: Vec<(Entity, Link)> = world
        .query::<(Entity, &Link)>()
        .iter(world)
        .map(|(e, l)| (e, *l))
        .collect();
    let solver = world.resource::<MassSpringSolver<V>>();
    let finite = solver
        .model()
        .masses
        .state
        .iter()
        .all(|s| s.position.is_finite() && s.velocity.is_finite());
    prop_assert!(
        finite || stopped,
        "a non-finite state without a divergence message"
    );
    if !stepped {
        return Ok(());
    }
    // The tables hold every PMat (an invalid one as an inert placeholder) and exactly the
    // links that can act.
    prop_assert_eq!(solver.model().masses.len(), masses);
    // (A link first seen while its ends are 1e19 apart has an infinite rest length in 2D and
    // 3D, `|Δ|²` overflowing: it is refused with a ModelError, as it should be. Counted only
    // while the state is below that.)
    let huge = solver
        .model()
        .masses
        .state
        .iter()
        .any(|s| s.position.length_squared() > 1e36);
    let expected_links = links
        .iter()
        .filter(|(e, l)| {
            let valid = |e: Entity| solver.index_of(e).is_some();
            l.a != l.b && valid(l.a) && valid(l.b) && !refused.contains(e)
        })
        .count();
    if !huge {
        // A refused link may come in at a later rebuild (its rest length measured again):
        // refused links are left out of both counts.
        let simulated = (0..solver.simulated_links())
            .filter_map(|l| solver.link_entity(l))
            .filter(|e| !refused.contains(e))
            .count();
        prop_assert_eq!(simulated, expected_links);
    }
    // Fixed points stay where they were put.
    for (e, x) in &w.fixed {
        if let Some(s) = solver.state(*e) {
            prop_assert!(s.position == *x, "a fixed point moved");
        }
    }
    if let Some((p0, s0)) = before
        && !diverged
    {
        let (p1, s1) = momentum::<V>(&w.app);
        let tol = 1e-4 * (s0 + s1) + 1e-20;
        prop_assert!(
            (p1 - p0).length() <= tol,
            "momentum {p0} → {p1} (tolerance {tol})"
        );
    }
    Ok(())
}

fn run_case<V: PhysicsVector>(case: &Case) -> Result<(), TestCaseError> {
    let mut one = Subject::<V>::new(case, 1);
    let mut two = Subject::<V>::new(case, 2);
    let mut before = None;
    let clock_steps = |w: &Subject<V>| w.app.world().resource::<MassSpringClock>().steps();
    for edit in &case.edits {
        let start = clock_steps(&one);
        one.apply(edit);
        two.apply(edit);
        // The tables follow the components at each step's sync (a paused update runs none).
        let restored = matches!(edit, Edit::Restore) && one.saved.is_some();
        let stepped = clock_steps(&one) != start || restored;
        // Momentum is compared across steps with nothing else in between.
        let conserving = matches!(edit, Edit::Steps(_)) && no_external_action::<V>(&mut one.app);
        check(&mut one, stepped, if conserving { before } else { None })?;
        prop_assert_eq!(
            dense_hash::<V>(&one.app),
            dense_hash::<V>(&two.app),
            "1 and 2 threads differ after {:?}",
            edit
        );
        if let (Edit::Restore, Some((_, saved, n))) = (edit, &one.saved) {
            // The saved tables, then the PMats spawned before the save but not yet stepped.
            prop_assert_eq!(dense_hash_of::<V>(&one.app, *n), *saved, "restored bits");
        }
        // An edit changes momentum at the next step's sync: the comparison starts after it.
        // (After a divergence, the next step starts again from the components.)
        before = (matches!(edit, Edit::Steps(_)) && !one.stopped).then(|| momentum::<V>(&one.app));
    }
    Ok(())
}

fn cases() -> u32 {
    std::env::var("MASS_SPRING_PROPERTY_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(700)
}

fn run_property<V: PhysicsVector>() {
    let config = Config {
        cases: cases(),
        failure_persistence: None,
        ..Config::default()
    };
    // The same cases on every run (CI must not find a new case by chance); more cases explore
    // further.
    let rng = TestRng::deterministic_rng(config.rng_algorithm);
    let mut runner = TestRunner::new_with_rng(config, rng);
    if let Err(e) = runner.run(&case(), |c| run_case::<V>(&c)) {
        panic!("{e}");
    }
}

#[test]
fn random_1d_models_and_edits_keep_every_invariant() {
    run_property::<f32>();
}

#[test]
fn random_2d_models_and_edits_keep_every_invariant() {
    run_property::<Vec2>();
}

#[test]
fn random_3d_models_and_edits_keep_every_invariant() {
    run_property::<Vec3>();
}

/// A shrunk failure kept as a regression test: a link first left out because an end was
/// edited invalid, then restored with its end valid again, is refused for its own break
/// distance (below its rest length) — and that new reason is reported, not swallowed as
/// "already reported".
#[test]
fn regression_a_restored_end_reveals_its_links_own_bad_parameter() {
    let at = |x: f32, coincident| MassSpec {
        fixed: false,
        mass: 1.0,
        position: [x, 0.0, 0.0],
        coincident,
        velocity: [0.0; 3],
        radius: 0.0,
    };
    let mut masses = vec![at(0.0, false); 8];
    masses[2] = at(0.7185669, false);
    masses[6] = at(-0.7755656, false);
    masses[7] = at(0.0, true);
    let case = Case {
        masses,
        links: vec![LinkSpec {
            a: 10,
            b: 7,
            kind: 0,
            stiffness: Param::Physical(1.0),
            damping: Param::Physical(1.0),
            condition: 0,
            rupture: Some(0.01),
        }],
        integrator: 0,
        edits: vec![
            Edit::Save,
            Edit::SetMass(7, 0.0),
            Edit::Steps(1),
            Edit::Restore,
        ],
    };
    run_case::<f32>(&case).unwrap();
}
