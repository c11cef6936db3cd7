//! Obstacles: solid shapes of the game (planes, spheres, boxes, capsules, triangle meshes) that
//! masses with a radius touch through the same one-sided spring-damper with Coulomb friction as
//! the ground planes, measured against the obstacle's own velocity at the contact (a moving
//! paddle throws masses), with the reaction on each obstacle summed for whoever moves it.
//!
//! A uniform grid over the obstacles' bounding boxes (`grid.rs`), rebuilt at every call, gives
//! each mass the few obstacles near it: the cost per mass does not grow with the number of
//! obstacles, nor with the number of masses. Forces are summed per mass in obstacle order, so the
//! result does not depend on the thread count.

mod grid;
mod shape;
mod trimesh;

use glam::{Mat3, Quat, Vec3, Vec3A};

use crate::macro_links::plane::{PlaneContact, contact_force};
use crate::model::MassTable;
use crate::parallel::Parallelism;
use crate::vector::Vector;

pub use grid::ObstacleGrid;
pub use shape::{Shape, Surface};
pub use trimesh::{MeshError, TriMesh};

/// The contact law of one obstacle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObstacleLaw {
    /// `k`, N/m — or, with `per_kg`, `k / m` in N/(m·kg) (`Ka / h²`: every mass then has the
    /// same contact `Ka`, whatever its mass).
    pub stiffness: f32,
    /// `z`, N·s/m — or, with `per_kg`, `z / m` (`Za / h`).
    pub damping: f32,
    /// Coulomb friction coefficient `μ` (tangential force up to `μ` times the normal force).
    pub friction: f32,
    /// Stiffness and damping are per kilogram of the touching mass (algorithmic units).
    pub per_kg: bool,
}

impl ObstacleLaw {
    /// The law for a mass of inverse mass `inv_mass`, in newtons.
    #[inline]
    fn for_mass(self, inv_mass: f32) -> PlaneContact {
        let scale = if self.per_kg { 1.0 / inv_mass } else { 1.0 };
        PlaneContact {
            stiffness: self.stiffness * scale,
            damping: self.damping * scale,
            friction: self.friction,
        }
    }

    /// The stiffest contact this law makes against a mass of `mass` kg: `(k, z)` in N/m, N·s/m.
    pub fn physical(self, mass: f32) -> (f32, f32) {
        let law = self.for_mass(1.0 / mass);
        (law.stiffness, law.damping)
    }
}

/// One obstacle where it is during this force pass, and how it moves.
#[derive(Clone, Debug, PartialEq)]
pub struct Obstacle {
    /// Its shape, in its own frame.
    pub shape: Shape,
    /// Where its frame's origin is.
    pub position: Vec3,
    /// How its frame is turned.
    pub rotation: Quat,
    /// Velocity of its origin, m/s.
    pub velocity: Vec3,
    /// Angular velocity about its origin, rad/s.
    pub angular_velocity: Vec3,
    /// The contact law.
    pub law: ObstacleLaw,
    /// The mass groups it touches.
    pub groups: u32,
}

impl Obstacle {
    /// An obstacle at rest at `position`, unturned.
    pub fn at_rest(shape: Shape, position: Vec3, law: ObstacleLaw) -> Obstacle {
        Obstacle {
            shape,
            position,
            rotation: Quat::IDENTITY,
            velocity: Vec3::ZERO,
            angular_velocity: Vec3::ZERO,
            law,
            groups: u32::MAX,
        }
    }

    /// Velocity of the obstacle's material at the world point `p`.
    #[inline]
    pub fn velocity_at(&self, p: Vec3) -> Vec3 {
        self.velocity + self.angular_velocity.cross(p - self.position)
    }
}

/// The force and torque (about the obstacle's origin) that the masses' contacts put on one
/// obstacle: the opposite of what it put on them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reaction {
    /// Force on the obstacle, N.
    pub force: Vec3,
    /// Torque on the obstacle about its origin, N·m.
    pub torque: Vec3,
    /// Masses in contact with it.
    pub contacts: u32,
}

/// An obstacle made ready for queries: its rotation as a matrix and the inverse.
#[derive(Clone, Debug)]
pub(crate) struct Placed {
    pub(crate) shape: Shape,
    pub(crate) position: Vec3,
    pub(crate) rotation: Mat3,
    pub(crate) inverse: Mat3,
    pub(crate) velocity: Vec3,
    pub(crate) angular_velocity: Vec3,
    pub(crate) law: ObstacleLaw,
    pub(crate) groups: u32,
    /// World bounding box, grown by the largest mass radius (`None`: unbounded).
    pub(crate) bounds: Option<(Vec3, Vec3)>,
}

impl Placed {
    /// Velocity of the obstacle's material at the world point `p`.
    #[inline]
    pub(crate) fn velocity_at(&self, p: Vec3) -> Vec3 {
        self.velocity + self.angular_velocity.cross(p - self.position)
    }

    /// The contact of a mass at `p` of radius `r`: the outward normal, the penetration and the
    /// nearest surface point, if it touches.
    #[inline]
    pub(crate) fn contact(&self, p: Vec3, r: f32) -> Option<(Vec3, f32, Vec3)> {
        // The six comparisons at once, one branch (which way it goes is the mass's position:
        // unpredictable where masses are scattered among obstacles).
        if let Some((lo, hi)) = self.bounds {
            let p = Vec3A::from(p);
            if (p.cmplt(lo.into()) | p.cmpgt(hi.into())).any() {
                return None;
            }
        }
        let q = self.inverse * (p - self.position);
        let s = self.shape.surface(q, r)?;
        let depth = r - s.distance;
        if depth <= 0.0 {
            return None;
        }
        let normal = self.rotation * s.normal;
        Some((normal, depth, p - normal * s.distance))
    }
}

/// Adds the contact force of every obstacle to every mobile mass with a radius in the
/// obstacles' groups, through `grid` (whose tables are reused from call to call). With
/// `reactions` (one per obstacle), also sums what each obstacle receives; the masses are then
/// visited on one thread.
pub fn apply_obstacles<V: Vector>(
    grid: &mut ObstacleGrid,
    masses: &mut MassTable<V>,
    obstacles: &[Obstacle],
    reactions: Option<&mut [Reaction]>,
    par: &Parallelism,
) {
    if obstacles.is_empty() {
        return;
    }
    let r_max = masses
        .radius
        .iter()
        .copied()
        .filter(|r| r.is_finite())
        .fold(0.0_f32, f32::max);
    if r_max <= 0.0 {
        return;
    }
    grid.build(obstacles, r_max, V::DIM);
    let grid = &*grid;
    let (state, inv_mass, groups, radius) = (
        &masses.state,
        &masses.inv_mass,
        &masses.groups,
        &masses.radius,
    );
    // The contacts of mass `i`, each with its obstacle's index, force and surface point.
    let visit = |i: usize, on: &mut dyn FnMut(usize, Vec3, Vec3)| {
        let (w, r) = (inv_mass[i], radius[i]);
        if w <= 0.0 || !(r > 0.0 && r.is_finite()) {
            return;
        }
        let s = state[i];
        let p = s.position.to_vec3();
        let v = s.velocity.to_vec3();
        for o in grid.near(p) {
            let placed = &grid.placed[o as usize];
            if groups[i] & placed.groups == 0 {
                continue;
            }
            if let Some((normal, depth, point)) = placed.contact(p, r) {
                let v_rel = v - placed.velocity_at(point);
                let f = contact_force(normal, depth, v_rel, placed.law.for_mass(w));
                on(o as usize, f, point);
            }
        }
    };
    match reactions {
        None => par.for_each(&mut masses.force, |i, f| {
            let mut sum = Vec3::ZERO;
            visit(i, &mut |_, force, _| sum += force);
            if sum != Vec3::ZERO {
                *f += V::from_vec3(sum);
            }
        }),
        Some(reactions) => {
            reactions.iter_mut().for_each(|r| *r = Reaction::default());
            for i in 0..masses.force.len() {
                let mut sum = Vec3::ZERO;
                visit(i, &mut |o, force, point| {
                    sum += force;
                    if let Some(r) = reactions.get_mut(o) {
                        r.force -= force;
                        r.torque -= (point - grid.placed[o].position).cross(force);
                        r.contacts += 1;
                    }
                });
                if sum != Vec3::ZERO {
                    masses.force[i] += V::from_vec3(sum);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests;
