//! Macro-links beyond gravity, each a resource whose system runs only while it exists: viscous
//! `Drag`, `Wind` (on masses or on surfaces), `Ground` planes, inter-particle `Contacts`; and the
//! per-mass external-force components (`ExternalForce`, `ForceFn`).
//!
//! Each resource has a `groups` mask: it acts on the mobile PMats whose [`MacroLinkGroups`]
//! (all groups by default) meet it.

use std::sync::Arc;

use bevy::prelude::*;
use mass_spring_core::State;
use mass_spring_core::macro_links::{ContactGrid, ContactLaw, Exclusion, apply_surface_wind};
use mass_spring_core::model::ALL_GROUPS;

use crate::clock::MassSpringClock;
use crate::dimension::PhysicsVector;
use crate::pmat::MassIndex;
use crate::solver::MassSpringSolver;

#[cfg(doc)]
use crate::pmat::MacroLinkGroups;

/// Viscous friction against the medium: `F = -c v` on every mobile PMat in `groups`. A free
/// particle under gravity reaches the terminal velocity `m g / c`.
#[derive(Resource, Reflect, Clone, Copy, Debug, PartialEq)]
#[reflect(Resource, Debug)]
pub struct Drag {
    /// `c`, N·s/m.
    pub coefficient: f32,
    /// Groups it acts on.
    pub groups: u32,
}

impl Drag {
    /// Drag of coefficient `c` on every mobile PMat.
    pub fn new(coefficient: f32) -> Self {
        Drag {
            coefficient,
            groups: ALL_GROUPS,
        }
    }
}

/// A plane `normal · x = offset`, free space on the side the normal points to.
#[derive(Reflect, Clone, Copy, Debug, PartialEq)]
pub struct Plane<V: PhysicsVector> {
    /// Normal (normalised when used).
    pub normal: V,
    /// `normal · x` on the plane.
    pub offset: f32,
}

/// Contact with planes (the ground, walls): a one-sided spring-damper along the normal while a
/// PMat's centre, offset by its radius, is past the plane, with Coulomb friction. A resting mass
/// sinks by `m g / k`.
#[derive(Resource, Reflect, Clone, Debug, PartialEq)]
#[reflect(Resource, Debug)]
pub struct Ground<V: PhysicsVector> {
    /// The planes.
    pub planes: Vec<Plane<V>>,
    /// `k`, N/m.
    pub stiffness: f32,
    /// `z`, N·s/m.
    pub damping: f32,
    /// Coulomb coefficient `μ` (0: frictionless).
    pub friction: f32,
    /// Groups it acts on.
    pub groups: u32,
}

impl<V: PhysicsVector> Ground<V> {
    /// The floor `up · x = height` (`up` is `+y`, or `+x` in 1D), frictionless.
    pub fn floor(height: f32, stiffness: f32, damping: f32) -> Self {
        let up = if V::DIM == 1 { Vec3::X } else { Vec3::Y };
        Ground {
            planes: vec![Plane {
                normal: V::from_vec3(up),
                offset: height,
            }],
            stiffness,
            damping,
            friction: 0.0,
            groups: ALL_GROUPS,
        }
    }

    /// The same ground with Coulomb friction `μ`.
    pub fn with_friction(mut self, friction: f32) -> Self {
        self.friction = friction;
        self
    }

    /// The same ground with one more plane.
    pub fn with_plane(mut self, normal: V, offset: f32) -> Self {
        self.planes.push(Plane { normal, offset });
        self
    }
}

/// A wind velocity field of position and time (seconds of simulated time).
pub type WindField<V> = Arc<dyn Fn(V, f32) -> V + Send + Sync>;

/// Periodic gusts: the wind speed is scaled by `1 + amplitude sin(2π t / period)`.
#[derive(Reflect, Clone, Copy, Debug, PartialEq)]
pub struct Gust {
    /// Relative amplitude.
    pub amplitude: f32,
    /// Period, s.
    pub period: f32,
}

/// Wind: a velocity field `w(x, t)` (constant `velocity`, with optional gusts, or a user
/// function). On masses it drags them towards `w`: `F = c (w - v)`. With `surfaces`, it acts
/// instead on the triangles of [`WindSurface`] components (3D), as a pressure along their normal:
/// `F = c A ((w - v) · n) n`, a third to each corner.
#[derive(Resource, Clone)]
pub struct Wind<V: PhysicsVector> {
    /// Wind velocity, m/s (when `field` is `None`).
    pub velocity: V,
    /// `c`, N·s/m on masses, N·s/m³ on surfaces.
    pub coefficient: f32,
    /// Optional gusts.
    pub gust: Option<Gust>,
    /// A user field, used instead of `velocity` and `gust`.
    pub field: Option<WindField<V>>,
    /// Act on surfaces ([`WindSurface`]) rather than on masses.
    pub surfaces: bool,
    /// Groups it acts on.
    pub groups: u32,
}

impl<V: PhysicsVector> Wind<V> {
    /// A constant wind on masses.
    pub fn constant(velocity: V, coefficient: f32) -> Self {
        Wind {
            velocity,
            coefficient,
            gust: None,
            field: None,
            surfaces: false,
            groups: ALL_GROUPS,
        }
    }

    /// The wind velocity at `x` and time `t`.
    pub fn at(&self, x: V, t: f32) -> V {
        if let Some(field) = &self.field {
            return field(x, t);
        }
        match self.gust {
            Some(g) if g.period > 0.0 => {
                self.velocity * (1.0 + g.amplitude * (core::f32::consts::TAU * t / g.period).sin())
            }
            _ => self.velocity,
        }
    }
}

/// Triangles of PMats (a cloth, a sail) that [`Wind`] with `surfaces` pushes on.
#[derive(Component, Clone, Debug, Default, PartialEq)]
pub struct WindSurface {
    /// Corners of each triangle; the normal follows the right-hand rule.
    pub triangles: Vec<[Entity; 3]>,
}

/// Inter-particle contacts: every pair of PMats with a radius interacts through a spring-damper
/// of rest length `r_i + r_j` while `d < r_i + r_j` (the course notes' fully connected conditional
/// links), found in `O(n)` with a spatial hash.
#[derive(Resource, Reflect, Clone, Copy, Debug, PartialEq)]
#[reflect(Resource, Debug)]
pub struct Contacts {
    /// `k`, N/m.
    pub stiffness: f32,
    /// `z`, N·s/m (more damping, less bounce).
    pub damping: f32,
    /// Pairs joined by a chain of at most this many links do not touch (0: every pair may;
    /// 1: not the ends of a link; 2 or 3 for a cloth whose contact radius is its spacing, so that
    /// it folds onto itself without its neighbours pushing each other apart). Counted on the
    /// links of the last rebuild of the tables.
    pub exclude_within_links: u32,
    /// Groups it acts on.
    pub groups: u32,
}

impl Contacts {
    /// Contacts between every PMat with a radius.
    pub fn new(stiffness: f32, damping: f32) -> Self {
        Contacts {
            stiffness,
            damping,
            exclude_within_links: 0,
            groups: ALL_GROUPS,
        }
    }
}

/// A constant external force (N) on this PMat: the course notes' one-ended "external force" link.
/// Write it from your own system to drive it by a function or a device.
#[derive(Component, Reflect, Clone, Copy, Debug, Default, PartialEq)]
#[reflect(Component, Debug)]
pub struct ExternalForce<V: PhysicsVector>(pub V);

/// An external force given by a function of simulated time (s) and this PMat's state.
#[derive(Component, Clone)]
pub struct ForceFn<V: PhysicsVector>(pub Arc<dyn Fn(f32, State<V>) -> V + Send + Sync>);

impl<V: PhysicsVector> ForceFn<V> {
    /// Wraps a function of time and state.
    pub fn new(f: impl Fn(f32, State<V>) -> V + Send + Sync + 'static) -> Self {
        ForceFn(Arc::new(f))
    }
}

pub(crate) fn apply_wind_system<V: PhysicsVector>(
    wind: Res<Wind<V>>,
    clock: Res<MassSpringClock>,
    mut solver: ResMut<MassSpringSolver<V>>,
) {
    // The wind on masses starts the forces with gravity (`ClearForces`, `crate::fusion`).
    if !wind.surfaces {
        return;
    }
    let solver = &mut *solver;
    solver.forces_ready();
    solver.driven = true;
    let t = clock.simulated_seconds() as f32;
    let w = |x: V::Dense| wind.at(V::from_dense(x), t).to_dense();
    let triangles = &solver.surfaces;
    apply_surface_wind(
        &mut solver.model.masses,
        triangles,
        w,
        wind.coefficient,
        wind.groups,
    );
}

impl Contacts {
    /// The same contacts, except between masses within `hops` links of each other.
    pub fn excluding_within_links(mut self, hops: u32) -> Self {
        self.exclude_within_links = hops;
        self
    }
}

pub(crate) fn apply_contacts_system<V: PhysicsVector>(
    contacts: Res<Contacts>,
    mut solver: ResMut<MassSpringSolver<V>>,
    report: Option<ResMut<crate::report::ModelReport<V>>>,
    mut grid: Local<ContactGrid>,
    // The exclusion table and the (rebuild, hops) it was made for.
    mut exclusion: Local<Option<(Exclusion, u64, u32)>>,
) {
    let law = ContactLaw {
        stiffness: contacts.stiffness,
        damping: contacts.damping,
    };
    let solver = &mut *solver;
    solver.forces_ready();
    let hops = contacts.exclude_within_links;
    let key = (solver.rebuilds, hops);
    if hops > 0 && exclusion.as_ref().is_none_or(|(_, r, k)| (*r, *k) != key) {
        let n = solver.model.masses.len();
        let table = Exclusion::within_links(n, solver.model.links.ends(), hops);
        *exclusion = Some((table, key.0, key.1));
    }
    let exclude = match &*exclusion {
        Some((table, ..)) if hops > 0 => Some(table),
        _ => None,
    };
    grid.apply(
        &mut solver.model.masses,
        law,
        contacts.groups,
        exclude,
        &solver.par,
    );
    // Only a report pays for looking.
    if let Some(mut report) = report {
        if grid.touched() {
            report.contacts_acted();
        } else {
            report.contacts_present();
        }
    }
}

pub(crate) fn apply_external_forces<V: PhysicsVector>(
    clock: Res<MassSpringClock>,
    mut solver: ResMut<MassSpringSolver<V>>,
    constant: Query<(&MassIndex, &ExternalForce<V>)>,
    functions: Query<(&MassIndex, &ForceFn<V>)>,
) {
    if constant.is_empty() && functions.is_empty() {
        return;
    }
    solver.forces_ready();
    solver.driven = true;
    let masses = &mut solver.model.masses;
    for (index, force) in &constant {
        let i = index.0 as usize;
        if i < masses.len() && force.0.is_finite() {
            masses.force[i] += force.0.to_dense();
        }
    }
    let t = clock.simulated_seconds() as f32;
    for (index, f) in &functions {
        let i = index.0 as usize;
        let Some(s) = masses.state.get(i) else {
            continue;
        };
        let state = State {
            position: V::from_dense(s.position),
            velocity: V::from_dense(s.velocity),
        };
        let force = (f.0)(t, state);
        if force.is_finite() {
            masses.force[i] += force.to_dense();
        }
    }
}
