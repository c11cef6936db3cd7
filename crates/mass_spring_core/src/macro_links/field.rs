//! The macro-links a mass feels from its own state alone — gravity, drag, ground planes — set
//! in one pass over the forces instead of one pass each.
//!
//! Each starts a force pass: the clear, then the weight `m g`, then the drag `−c v`, then each
//! plane's contact, mass by mass, with the bits of [`clear_forces_to_gravity`],
//! [`apply_drag`] and [`apply_plane_contacts`] run one after the other. The fused step
//! ([`Model::step_fused`](crate::Model::step_fused)) sets each mass's force this way just before
//! its links add theirs.
//!
//! [`clear_forces_to_gravity`]: crate::macro_links::clear_forces_to_gravity
//! [`apply_drag`]: crate::macro_links::apply_drag
//! [`apply_plane_contacts`]: crate::macro_links::apply_plane_contacts

use crate::macro_links::plane::contact_force;
use crate::macro_links::{HalfSpace, PlaneContact, feels, weight};
use crate::model::{MassTable, State};
use crate::parallel::Parallelism;
use crate::vector::Vector;

/// Gravity, drag and ground planes, each with its group mask, or absent.
#[derive(Clone, Copy, Debug)]
pub struct MassField<'a, V> {
    /// `g` and the groups it acts on.
    pub gravity: Option<(V, u32)>,
    /// The drag coefficient `c` (N·s/m) and its groups.
    pub drag: Option<(f32, u32)>,
    /// The planes (unit normals), their contact law and their groups.
    pub planes: Option<(&'a [HalfSpace<V>], PlaneContact, u32)>,
}

impl<V> Default for MassField<'_, V> {
    fn default() -> Self {
        MassField {
            gravity: None,
            drag: None,
            planes: None,
        }
    }
}

impl<'a, V: Vector> MassField<'a, V> {
    /// Gravity `g` on the groups of `mask` alone (none with `None`).
    pub fn gravity(gravity: Option<(V, u32)>) -> Self {
        MassField {
            gravity,
            ..Default::default()
        }
    }

    /// True when gravity is all the field holds.
    #[inline]
    pub(crate) fn gravity_alone(&self) -> bool {
        self.drag.is_none() && self.planes.is_none()
    }

    /// The force the field puts at the start of a pass on a mass at `s` of mass `m`, inverse
    /// mass `w`, `groups` and `radius`.
    #[inline(always)]
    pub(crate) fn force(&self, s: &State<V>, m: f32, w: f32, groups: u32, radius: f32) -> V {
        let mut f = match self.gravity {
            Some((g, mask)) => weight(g, m, w, groups, mask),
            None => V::ZERO,
        };
        if let Some((c, mask)) = self.drag
            && feels(w, groups, mask)
        {
            f -= s.velocity * c;
        }
        if let Some((planes, law, mask)) = self.planes
            && feels(w, groups, mask)
        {
            for plane in planes {
                let depth = radius - (plane.normal.dot(s.position) - plane.offset);
                if depth > 0.0 {
                    f += contact_force(plane.normal, depth, s.velocity, law);
                }
            }
        }
        f
    }
}

/// Sets every force to what `field` puts there: the clear of a force pass and the field's
/// macro-links in one pass over the masses.
pub fn set_forces_to_field<V: Vector>(
    masses: &mut MassTable<V>,
    field: &MassField<'_, V>,
    par: &Parallelism,
) {
    let (state, mass, inv_mass) = (&masses.state, &masses.mass, &masses.inv_mass);
    let (groups, radius) = (&masses.groups, &masses.radius);
    par.for_each(&mut masses.force, |i, f| {
        *f = field.force(&state[i], mass[i], inv_mass[i], groups[i], radius[i]);
    });
}

#[cfg(test)]
mod tests {
    use super::{MassField, set_forces_to_field};
    use crate::macro_links::{
        HalfSpace, PlaneContact, apply_drag, apply_plane_contacts, clear_forces_to_gravity,
    };
    use crate::model::Model;
    use crate::parallel::Parallelism;
    use glam::Vec3;

    /// A chain long enough to split over two threads falls on a floor through a drag: the
    /// fused step (the sweep on one thread, the region on two) gives the bits of the stages
    /// run one by one.
    #[test]
    fn the_fused_step_with_drag_and_a_floor_gives_the_stages_bits() {
        use crate::Integrator;
        use crate::law::LinkLaw;
        let mut m = Model::<Vec3>::new();
        let n = 42_000;
        for i in 0..n {
            let x = Vec3::new(i as f32 * 0.01, 0.006 + 0.01 * (i % 5) as f32, 0.0);
            if i == 0 {
                m.add_fixed(x).unwrap();
            } else {
                m.add_particle(0.01, x, Vec3::ZERO).unwrap();
            }
            m.masses.radius[i] = 0.005;
        }
        for i in 0..n as u32 - 1 {
            m.add_link(i, i + 1, LinkLaw::spring_damper(100.0, 0.01, 0.01))
                .unwrap();
        }
        let planes = [HalfSpace {
            normal: Vec3::Y,
            offset: 0.0,
        }];
        let law = PlaneContact {
            stiffness: 500.0,
            damping: 0.5,
            friction: 0.3,
        };
        let g = Vec3::new(0.0, -9.81, 0.0);
        let field = MassField {
            gravity: Some((g, u32::MAX)),
            drag: Some((0.002, u32::MAX)),
            planes: Some((&planes, law, u32::MAX)),
        };
        let bits = |m: &Model<Vec3>| {
            m.masses
                .state
                .iter()
                .flat_map(|s| [s.position.to_array(), s.velocity.to_array()])
                .flatten()
                .map(f32::to_bits)
                .collect::<Vec<_>>()
        };
        let h = 1e-3;
        let mut stages = m.clone();
        let one = Parallelism::Sequential;
        for _ in 0..40 {
            clear_forces_to_gravity(&mut stages.masses, g, u32::MAX, &one);
            apply_drag(&mut stages.masses, 0.002, u32::MAX, &one);
            apply_plane_contacts(&mut stages.masses, &planes, law, u32::MAX, &one);
            stages.distribute_link_forces(&one);
            assert!(Integrator::LeapFrog.integrate_pass(&mut stages, 0, h, &one));
        }
        // The floor acted: the lowest masses, 6 mm up, reach it by then.
        assert!(stages.masses.state.iter().any(|s| s.position.y < 0.005));
        for par in [one.clone(), Parallelism::with_threads(2).unwrap()] {
            let mut fused = m.clone();
            for _ in 0..40 {
                let finite = fused.step_fused(h, Integrator::LeapFrog, &par, &field);
                assert_eq!(finite, Some(true), "the fused step runs");
            }
            assert!(bits(&fused) == bits(&stages), "{} threads", par.threads());
        }
    }

    /// Masses above, on and in a floor and a wall, moving, in two groups, some fixed: the one
    /// pass gives the three passes' forces to the bit, on one thread and on two.
    #[test]
    fn one_pass_gives_the_passes_bits() {
        let mut m = Model::<Vec3>::new();
        let mut seed = 3_u32;
        let mut r = || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / (1 << 24) as f32 - 0.5
        };
        for i in 0..40_000 {
            let x = Vec3::new(r(), r(), r());
            let v = Vec3::new(r(), r(), r()) * 3.0;
            if i % 11 == 0 {
                m.add_fixed(x).unwrap();
            } else {
                m.add_particle(0.5 + r(), x, v).unwrap();
            }
            m.masses.radius[i] = 0.05;
            m.masses.groups[i] = if i % 3 == 0 { 2 } else { 1 };
        }
        let planes = [
            HalfSpace {
                normal: Vec3::Y,
                offset: -0.2,
            },
            HalfSpace {
                normal: Vec3::new(-0.6, 0.0, 0.8),
                offset: 0.1,
            },
        ];
        let law = PlaneContact {
            stiffness: 1e4,
            damping: 5.0,
            friction: 0.4,
        };
        let g = Vec3::new(0.0, -9.81, 0.0);
        for par in [
            Parallelism::Sequential,
            Parallelism::with_threads(2).unwrap(),
        ] {
            let mut passes = m.masses.clone();
            clear_forces_to_gravity(&mut passes, g, 1, &par);
            apply_drag(&mut passes, 0.7, 3, &par);
            apply_plane_contacts(&mut passes, &planes, law, 1, &par);
            let mut one = m.masses.clone();
            let field = MassField {
                gravity: Some((g, 1)),
                drag: Some((0.7, 3)),
                planes: Some((&planes, law, 1)),
            };
            set_forces_to_field(&mut one, &field, &par);
            let bits = |f: &[Vec3]| {
                f.iter()
                    .map(|f| f.to_array().map(f32::to_bits))
                    .collect::<Vec<_>>()
            };
            assert!(bits(&one.force) == bits(&passes.force));
            // Every term acted somewhere: weights, drags and contacts differ from the weight.
            let pushed = passes.force.iter().filter(|f| f.y > 0.0).count();
            assert!(pushed > 1_000, "{pushed} masses pushed up by the planes");
        }
    }
}
