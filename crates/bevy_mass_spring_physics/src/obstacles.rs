//! Obstacles: the game's solid shapes — an [`Obstacle`] component on any entity with a
//! `Transform`, static or moved by the game — that PMats with a radius touch through a one-sided
//! spring-damper with Coulomb friction, against the obstacle's own velocity.
//!
//! At the first step of each run of steps, every obstacle's pose is read (its `Transform`,
//! composed with its parents' under a parent: always current, even before Bevy propagates the
//! `GlobalTransform`s of a frame); across the run it is swept from the pose of the last run
//! to this one, so a paddle the game moves once a frame pushes the masses at every step. Its
//! velocity — what contact damping and friction measure slip against — is the game's: the
//! motion over the game time between the two reads (`Time<Virtual>`; the run's simulated time
//! when there is none, as in the `mass-spring` command). An [`ObstacleReaction`] on the
//! obstacle receives what the masses put on it (for a game's own rigid bodies, or a sensor).
//! The contacts also enter the stability predictor: a too-stiff obstacle is predicted as a
//! too-stiff link is.

use core::marker::PhantomData;

use bevy::ecs::entity::{EntityHashMap, EntityHashSet};
use bevy::prelude::*;
use mass_spring_core::macro_links::{
    Obstacle as Placed, ObstacleGrid, ObstacleLaw, Reaction, apply_obstacles,
};
use mass_spring_core::model::ALL_GROUPS;
use mass_spring_core::stability::ContactSpring;

pub use mass_spring_core::macro_links::{MeshError, Shape, TriMesh};

use crate::clock::MassSpringClock;
use crate::dimension::PhysicsVector;
use crate::errors::{ModelError, ModelErrorKind};
use crate::link::Param;
use crate::macro_links::Ground;
use crate::solver::MassSpringSolver;

/// A solid shape PMats with a radius collide with, placed by its entity's `Transform` (scale
/// is not applied: sizes are the shape's). In a 2D world the shape is cut by the model's plane
/// (`z` of the position, and turns about any axis but `z`, are ignored); in 1D only `x` counts.
///
/// ```
/// # use bevy::prelude::*;
/// # use bevy_mass_spring_physics::prelude::*;
/// fn setup(mut commands: Commands) {
///     commands.spawn((
///         Obstacle::new(Shape::Sphere { radius: 0.5 }, 1e4, 5.0).with_friction(0.3),
///         Transform::from_xyz(0.0, 1.0, 0.0),
///     ));
/// }
/// ```
#[derive(Component, Clone, Debug, PartialEq)]
#[require(Transform)]
pub struct Obstacle {
    /// The shape, in the entity's frame.
    pub shape: Shape,
    /// `k` (N/m) or `Ka` (every touching mass then has that `Ka`, whatever its mass).
    pub stiffness: Param,
    /// `z` (N·s/m) or `Za`, in the same kind of unit as `stiffness`.
    pub damping: Param,
    /// Coulomb friction coefficient `μ` (0: frictionless).
    pub friction: f32,
    /// The PMat groups it touches ([`MacroLinkGroups`](crate::MacroLinkGroups); default all).
    pub groups: u32,
}

impl Obstacle {
    /// An obstacle of stiffness `k` (N/m) and damping `z` (N·s/m), frictionless.
    pub fn new(shape: Shape, stiffness: f32, damping: f32) -> Obstacle {
        Obstacle {
            shape,
            stiffness: Param::Physical(stiffness),
            damping: Param::Physical(damping),
            friction: 0.0,
            groups: ALL_GROUPS,
        }
    }

    /// An obstacle of contact `Ka` and `Za` (the same for every mass that touches it).
    pub fn algorithmic(shape: Shape, ka: f32, za: f32) -> Obstacle {
        Obstacle {
            stiffness: Param::Algorithmic(ka),
            damping: Param::Algorithmic(za),
            ..Obstacle::new(shape, 0.0, 0.0)
        }
    }

    /// The same obstacle with Coulomb friction `μ`.
    pub fn with_friction(mut self, friction: f32) -> Obstacle {
        self.friction = friction;
        self
    }

    /// The same obstacle touching only the PMats of `groups`.
    pub fn with_groups(mut self, groups: u32) -> Obstacle {
        self.groups = groups;
        self
    }

    /// The core law at step `h`, or what is wrong with the parameters.
    fn law(&self, h: f32) -> Result<ObstacleLaw, String> {
        let (stiffness, damping, per_kg) = match (self.stiffness, self.damping) {
            (Param::Physical(k), Param::Physical(z)) => (k, z, false),
            (Param::Algorithmic(ka), Param::Algorithmic(za)) => (ka / (h * h), za / h, true),
            (s, d) => {
                return Err(format!(
                    "stiffness {s:?} and damping {d:?}: give both physical (k, z) or both algorithmic (Ka, Za)"
                ));
            }
        };
        for (what, v) in [
            ("stiffness", stiffness),
            ("damping", damping),
            ("friction", self.friction),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{what} {v} is invalid (must be finite and >= 0)"));
            }
        }
        if !self.shape.is_valid() {
            return Err(format!(
                "shape {:?} is invalid (sizes finite and >= 0, a plane's normal not zero)",
                self.shape
            ));
        }
        Ok(ObstacleLaw {
            stiffness,
            damping,
            friction: self.friction,
            per_kg,
        })
    }
}

/// Drives an obstacle by its velocity instead of sweeping it between reads: across each run of
/// steps it moves from where its `Transform` is at the run's first step, at this velocity (a
/// rigid body of another engine, whose velocity is known; `bevy_mass_spring_avian` sets it).
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct ObstacleVelocity {
    /// Velocity of the obstacle's origin, m/s.
    pub linear: Vec3,
    /// Angular velocity about its origin, rad/s.
    pub angular: Vec3,
}

/// What the masses' contacts put on this obstacle over the last run of steps (add the
/// component to an obstacle to have it filled; without it, nothing is summed).
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct ObstacleReaction {
    /// Mean force on the obstacle over the run, N.
    pub force: Vec3,
    /// Mean torque about its origin, N·m.
    pub torque: Vec3,
    /// Impulse over the run, `Σ F h`, N·s: what a rigid body should receive.
    pub impulse: Vec3,
    /// Angular impulse about its origin, N·m·s.
    pub angular_impulse: Vec3,
    /// Masses touching it at the run's last step.
    pub contacts: u32,
    /// Simulated seconds the run covered.
    pub seconds: f32,
    /// The clock's step count at the end of that run (a reaction is new when this changes).
    pub at_step: u64,
}

/// One obstacle over the current run: its law and its sweep.
#[derive(Clone, Debug)]
struct Swept {
    entity: Entity,
    placed: Placed,
    from: (Vec3, Quat),
    to: (Vec3, Quat),
    /// The game's velocity and angular velocity of the obstacle.
    velocity: Vec3,
    angular_velocity: Vec3,
    /// Moved by its velocity from `to` (an [`ObstacleVelocity`]) instead of swept `from` → `to`.
    driven: bool,
    /// Radius of a ball about the obstacle's origin holding all of it (`None`: unbounded).
    bound: Option<f32>,
    wants_reaction: bool,
    impulse: Vec3,
    angular_impulse: Vec3,
    contacts: u32,
}

/// The obstacles of one world's current run.
#[derive(Resource)]
pub struct ObstacleTrack<V: PhysicsVector> {
    /// Each obstacle's last pose and velocities.
    previous: EntityHashMap<Sample>,
    /// Game time of the last read.
    read_at: Option<f64>,
    swept: Vec<Swept>,
    grid: ObstacleGrid,
    placed: Vec<Placed>,
    reactions: Vec<Reaction>,
    reported: EntityHashSet,
    seconds: f32,
    _dimension: PhantomData<fn() -> V>,
}

impl<V: PhysicsVector> Default for ObstacleTrack<V> {
    fn default() -> Self {
        ObstacleTrack {
            previous: EntityHashMap::default(),
            read_at: None,
            swept: Vec::new(),
            grid: ObstacleGrid::new(),
            placed: Vec::new(),
            reactions: Vec::new(),
            reported: EntityHashSet::default(),
            seconds: 0.0,
            _dimension: PhantomData,
        }
    }
}

impl<V: PhysicsVector> ObstacleTrack<V> {
    /// Obstacles acting in the current run.
    pub fn len(&self) -> usize {
        self.swept.len()
    }

    /// True when no obstacle acts.
    pub fn is_empty(&self) -> bool {
        self.swept.is_empty()
    }

    /// Where each obstacle that moves in the current run may reach during it: a ball (centre,
    /// radius), or `None` for a shape without a bound (a plane, a mesh). Sleeping parts these
    /// touch wake (`sleep.rs`).
    pub(crate) fn moving_reach(&self) -> impl Iterator<Item = Option<(Vec3, f32)>> + '_ {
        let seconds = self.seconds;
        self.swept.iter().filter_map(move |s| {
            let end = if s.driven {
                s.to.0 + s.velocity * seconds
            } else {
                s.to.0
            };
            let turns = s.from.1 != s.to.1 || (s.driven && s.angular_velocity != Vec3::ZERO);
            if s.from.0 == end && !turns {
                return None;
            }
            let start = s.from.0;
            Some(
                s.bound
                    .map(|r| ((start + end) / 2.0, r + start.distance(end) / 2.0)),
            )
        })
    }
}

/// Radius of a ball about a shape's origin that holds it (`None`: unbounded, or a mesh).
fn bounding_radius(shape: &Shape) -> Option<f32> {
    match shape {
        Shape::Sphere { radius } => Some(*radius),
        Shape::Box { half_extents } => Some(half_extents.length()),
        Shape::Capsule {
            radius,
            half_height,
        } => Some(radius + half_height),
        Shape::Plane { .. } | Shape::Mesh(_) => None,
    }
}

/// An obstacle's pose when last read, and the velocities it had then.
#[derive(Clone, Copy, Debug)]
struct Sample {
    pose: (Vec3, Quat),
    velocity: Vec3,
    angular_velocity: Vec3,
}

/// The velocity and angular velocity that take `from` to `to` in `seconds`.
fn velocities(from: (Vec3, Quat), to: (Vec3, Quat), seconds: f32) -> (Vec3, Vec3) {
    let velocity = (to.0 - from.0) / seconds;
    let (axis, angle) = (to.1 * from.1.inverse()).to_axis_angle();
    // The short way round.
    let angle = if angle > core::f32::consts::PI {
        angle - core::f32::consts::TAU
    } else {
        angle
    };
    let angular = axis * (angle / seconds);
    let finite = |v: Vec3| if v.is_finite() { v } else { Vec3::ZERO };
    (finite(velocity), finite(angular))
}

/// The obstacle entities, with what places them.
type ObstacleRow<'a> = (
    Entity,
    &'a Obstacle,
    &'a Transform,
    Option<&'a ChildOf>,
    Has<ObstacleReaction>,
    Option<&'a ObstacleVelocity>,
);

/// Ancestors deeper than this are ignored (a cycle cannot be built with `ChildOf`, but a bound
/// costs nothing).
const MAX_DEPTH: usize = 64;

/// The world pose of an entity whose own transform is `local`, under `parent`.
fn world_pose(
    local: &Transform,
    mut parent: Option<Entity>,
    ancestors: &Query<(&Transform, Option<&ChildOf>)>,
) -> (Vec3, Quat) {
    let mut pose = *local;
    for _ in 0..MAX_DEPTH {
        let Some(Ok((up, next))) = parent.map(|p| ancestors.get(p)) else {
            break;
        };
        pose = up.mul_transform(pose);
        parent = next.map(ChildOf::parent);
    }
    (pose.translation, pose.rotation)
}

/// At the first step of a run: reads every obstacle's pose and law, sets up its sweep from its
/// last pose, and gives the stability predictor the contacts (obstacles and ground).
#[allow(clippy::too_many_arguments)] // a system's parameters: what it reads and writes
pub(crate) fn gather_obstacles<V: PhysicsVector>(
    clock: Res<MassSpringClock>,
    mut track: ResMut<ObstacleTrack<V>>,
    mut solver: ResMut<MassSpringSolver<V>>,
    ground: Option<Res<Ground<V>>>,
    game_time: Option<Res<Time<Virtual>>>,
    obstacles: Query<ObstacleRow>,
    ancestors: Query<(&Transform, Option<&ChildOf>)>,
    mut errors: MessageWriter<ModelError>,
) {
    if !clock.is_first_step_of_run() {
        return;
    }
    let track = &mut *track;
    let h = clock.h() / solver.substeps() as f32;
    let (_, steps) = clock.step_in_run();
    track.seconds = clock.h() * steps as f32;
    // Game time since the last read: what the game moved the obstacles over (0 when this run
    // follows another in the same frame: the poses cannot have changed, the velocities hold).
    let now = game_time.map(|t| t.elapsed_secs_f64());
    let elapsed = match (now, track.read_at) {
        (Some(now), Some(then)) => (now - then) as f32,
        _ => track.seconds,
    };
    track.read_at = now;
    track.swept.clear();
    let mut springs = Vec::new();
    for (entity, obstacle, transform, parent, wants_reaction, driven) in &obstacles {
        let pose = world_pose(transform, parent.map(ChildOf::parent), &ancestors);
        let checked = obstacle.law(h).and_then(|law| {
            if pose.0.is_finite() && pose.1.is_finite() && pose.1.length_squared() > 0.0 {
                Ok(law)
            } else {
                Err(format!("its transform is not finite ({pose:?})"))
            }
        });
        let law = match checked {
            Ok(law) => {
                track.reported.remove(&entity);
                law
            }
            Err(what) => {
                if track.reported.insert(entity) {
                    let error = ModelError {
                        entity,
                        kind: ModelErrorKind::InvalidObstacle(what),
                    };
                    error!("mass-spring: {error}");
                    errors.write(error);
                }
                continue;
            }
        };
        springs.push(ContactSpring {
            stiffness: law.stiffness,
            damping: law.damping,
            per_kg: law.per_kg,
            groups: obstacle.groups,
        });
        let (from, (velocity, angular_velocity)) = match (driven, track.previous.get(&entity)) {
            (Some(d), _) if d.linear.is_finite() && d.angular.is_finite() => {
                (pose, (d.linear, d.angular))
            }
            (_, None) => (pose, (Vec3::ZERO, Vec3::ZERO)),
            (_, Some(last)) if elapsed > 0.0 => (last.pose, velocities(last.pose, pose, elapsed)),
            (_, Some(last)) => (last.pose, (last.velocity, last.angular_velocity)),
        };
        track.previous.insert(
            entity,
            Sample {
                pose,
                velocity,
                angular_velocity,
            },
        );
        let mut placed = Placed::at_rest(obstacle.shape.clone(), pose.0, law);
        placed.groups = obstacle.groups;
        placed.velocity = velocity;
        placed.angular_velocity = angular_velocity;
        track.swept.push(Swept {
            entity,
            placed,
            from,
            to: pose,
            velocity,
            angular_velocity,
            driven: driven.is_some(),
            bound: bounding_radius(&obstacle.shape),
            wants_reaction,
            impulse: Vec3::ZERO,
            angular_impulse: Vec3::ZERO,
            contacts: 0,
        });
    }
    // Forget the obstacles that are gone.
    if track.previous.len() > track.swept.len() {
        let live: EntityHashSet = track.swept.iter().map(|s| s.entity).collect();
        track.previous.retain(|e, _| live.contains(e));
    }
    if let Some(g) = ground {
        springs.push(ContactSpring {
            stiffness: g.stiffness,
            damping: g.damping,
            per_kg: false,
            groups: g.groups,
        });
    }
    solver.set_contact_springs(springs);
}

/// `MacroLinks`: the obstacles' contact forces at this pass, each obstacle where its sweep has
/// it at this point of the run.
pub(crate) fn apply_obstacles_system<V: PhysicsVector>(
    clock: Res<MassSpringClock>,
    mut track: ResMut<ObstacleTrack<V>>,
    mut solver: ResMut<MassSpringSolver<V>>,
) {
    let track = &mut *track;
    if track.swept.is_empty() {
        return;
    }
    let (k, steps) = clock.step_in_run();
    let per_substep = solver.integrator().passes().max(1);
    let substeps = solver.substeps().max(1);
    let substep = (clock.pass() / per_substep).min(substeps - 1);
    // The start of this substep (where the masses are when their forces are taken), as a
    // fraction of the run and in seconds from its start.
    let alpha = (k as f32 + substep as f32 / substeps as f32) / steps.max(1) as f32;
    let t = alpha * track.seconds;
    track.placed.clear();
    for s in &track.swept {
        let mut placed = s.placed.clone();
        if s.driven {
            placed.position = s.to.0 + s.velocity * t;
            placed.rotation = Quat::from_scaled_axis(s.angular_velocity * t) * s.to.1;
        } else {
            placed.position = s.from.0.lerp(s.to.0, alpha);
            placed.rotation = s.from.1.slerp(s.to.1, alpha);
        }
        placed.velocity = s.velocity;
        placed.angular_velocity = s.angular_velocity;
        track.placed.push(placed);
    }
    let wants = track.swept.iter().any(|s| s.wants_reaction);
    let solver = &mut *solver;
    solver.forces_ready();
    // A moving obstacle does work on what it pushes: the watch counts it.
    solver.driven = true;
    track
        .reactions
        .resize(track.placed.len(), Reaction::default());
    apply_obstacles(
        &mut track.grid,
        &mut solver.model.masses,
        &track.placed,
        wants.then_some(&mut track.reactions[..]),
        &solver.par,
    );
    if wants {
        // Each pass stands for an equal share of its substep.
        let dt = solver.h() / per_substep as f32;
        let last_pass = clock.pass() + 1 == solver.passes();
        for (s, r) in track.swept.iter_mut().zip(&track.reactions) {
            s.impulse += r.force * dt;
            s.angular_impulse += r.torque * dt;
            if last_pass && k + 1 == steps {
                s.contacts = r.contacts;
            }
        }
    }
}

/// `Writeback`: at the last step of a run, the reactions reach their [`ObstacleReaction`]s.
pub(crate) fn write_reactions<V: PhysicsVector>(
    clock: Res<MassSpringClock>,
    mut track: ResMut<ObstacleTrack<V>>,
    mut reactions: Query<&mut ObstacleReaction>,
) {
    if !clock.is_last_step_of_run() {
        return;
    }
    let seconds = track.seconds;
    // This step is counted when it ends: the run then ends at `steps() + 1`.
    let at_step = clock.steps() + 1;
    for s in track.swept.iter_mut().filter(|s| s.wants_reaction) {
        if let Ok(mut r) = reactions.get_mut(s.entity) {
            let mean = if seconds > 0.0 { 1.0 / seconds } else { 0.0 };
            *r = ObstacleReaction {
                force: s.impulse * mean,
                torque: s.angular_impulse * mean,
                impulse: s.impulse,
                angular_impulse: s.angular_impulse,
                contacts: s.contacts,
                seconds,
                at_step,
            };
        }
        s.impulse = Vec3::ZERO;
        s.angular_impulse = Vec3::ZERO;
    }
}
