//! Ropes tied to rigid bodies: a fixed PMat with [`AttachedToBody`] rides on a point of an avian
//! body — at every force pass it is where the body's point is (the body moving on at its
//! velocity across the run), as fast as that point goes — and the force its links put on it is
//! summed over the run and applied to the body at that point as a force over avian's next step
//! (the run's impulse spread over the step).

use avian3d::prelude::*;
use bevy::prelude::*;
use bevy_mass_spring_physics::{MassSpringClock, MassSpringSolver};

/// Ties this PMat (a fixed point: `PMat::fixed`) to the point `anchor` of rigid body `body`
/// (in the body's frame): a rope tied to a crate.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct AttachedToBody {
    /// The avian rigid body.
    pub body: Entity,
    /// The point, in the body's frame.
    pub anchor: Vec3,
    /// Impulse of the links on the body gathered in the current run, N·s, and the simulated
    /// seconds it covers.
    gathering: (Vec3, f32),
    /// Impulse of the last run applied to the body, N·s, and the seconds it covered.
    last: (Vec3, f32),
}

impl AttachedToBody {
    /// Ties the PMat to `anchor` on `body`.
    pub fn new(body: Entity, anchor: Vec3) -> Self {
        AttachedToBody {
            body,
            anchor,
            gathering: (Vec3::ZERO, 0.0),
            last: (Vec3::ZERO, 0.0),
        }
    }

    /// The mean force the PMat's links put on the body over the last run applied, N: the rope's
    /// tension at the body.
    pub fn force(&self) -> Vec3 {
        if self.last.1 > 0.0 {
            self.last.0 / self.last.1
        } else {
            Vec3::ZERO
        }
    }
}

/// A body's motion as avian left it: where its anchor is and how fast it goes `t` seconds on.
fn anchor_at(
    (transform, v, w, com): (
        &Transform,
        &LinearVelocity,
        &AngularVelocity,
        Option<&ComputedCenterOfMass>,
    ),
    anchor: Vec3,
    t: f32,
) -> (Vec3, Vec3) {
    let com_local = com.map_or(Vec3::ZERO, |c| c.0);
    let centre = transform.translation + transform.rotation * com_local + v.0 * t;
    let turn = Quat::from_scaled_axis(w.0 * t);
    let arm = turn * (transform.rotation * (anchor - com_local));
    (centre + arm, v.0 + w.0.cross(arm))
}

/// The body query: pose, velocities, centre of mass.
type Body<'a> = (
    &'a Transform,
    &'a LinearVelocity,
    &'a AngularVelocity,
    Option<&'a ComputedCenterOfMass>,
);

/// Seconds from the start of the run to the start of this pass's substep.
fn pass_time(clock: &MassSpringClock, solver: &MassSpringSolver<Vec3>) -> f32 {
    let (k, _) = clock.step_in_run();
    let per_substep = solver.integrator().passes().max(1);
    let substeps = solver.substeps().max(1);
    let substep = (clock.pass() / per_substep).min(substeps - 1);
    clock.h() * (k as f32 + substep as f32 / substeps as f32)
}

/// Before `Links`: each attached PMat is moved to its body's point.
pub(crate) fn drive_attachments(
    clock: Res<MassSpringClock>,
    mut solver: ResMut<MassSpringSolver<Vec3>>,
    attached: Query<(Entity, &AttachedToBody)>,
    bodies: Query<Body>,
) {
    let t = pass_time(&clock, &solver);
    for (entity, a) in &attached {
        if let Ok(body) = bodies.get(a.body) {
            let (p, v) = anchor_at(body, a.anchor, t);
            solver.drive(entity, p, v);
        }
    }
}

/// After `Links`: the force of each attached PMat's links, times this pass's share of the step,
/// joins the body's impulse.
pub(crate) fn gather_attachment_forces(
    solver: Res<MassSpringSolver<Vec3>>,
    mut attached: Query<(Entity, &mut AttachedToBody)>,
) {
    let dt = solver.h() / solver.integrator().passes().max(1) as f32;
    for (entity, mut a) in &mut attached {
        if let Some(f) = solver.force(entity)
            && f.is_finite()
        {
            a.gathering.0 += f * dt;
            a.gathering.1 += dt;
        }
    }
}

/// Before avian's step: each attachment's impulse goes to its body, at the anchor.
pub(crate) fn apply_attachment_impulses(
    time: Res<Time>,
    mut attached: Query<&mut AttachedToBody>,
    bodies: Query<&Transform, With<RigidBody>>,
    mut forces: Query<Forces>,
) {
    for mut a in &mut attached {
        let (impulse, seconds) = core::mem::take(&mut a.gathering);
        a.last = (impulse, seconds);
        let Ok(at) = bodies.get(a.body) else {
            continue;
        };
        let dt = time.delta_secs();
        if let Ok(mut f) = forces.get_mut(a.body)
            && impulse != Vec3::ZERO
            && dt > 0.0
        {
            f.apply_force_at_point(impulse / dt, at.transform_point(a.anchor));
        }
    }
}
