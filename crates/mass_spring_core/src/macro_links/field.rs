//! The macro-links a mass feels from its own state alone — gravity, drag, ground planes, wind
//! on masses — set in one pass over the forces instead of one pass each.
//!
//! Each starts a force pass: the clear, then the weight `m g`, then the drag `−c v`, then each
//! plane's contact, then the wind's `c (w(x) − v)`, mass by mass, with the bits of
//! [`clear_forces_to_gravity`], [`apply_drag`], [`apply_plane_contacts`] and [`apply_wind`] run
//! one after the other. The fused step
//! ([`Model::step_fused`](crate::Model::step_fused)) sets each mass's force this way just before
//! its links add theirs.
//!
//! [`clear_forces_to_gravity`]: crate::macro_links::clear_forces_to_gravity
//! [`apply_drag`]: crate::macro_links::apply_drag
//! [`apply_plane_contacts`]: crate::macro_links::apply_plane_contacts
//! [`apply_wind`]: crate::macro_links::apply_wind

use crate::macro_links::plane::contact_force;
use crate::macro_links::{HalfSpace, PlaneContact, feels, weight};
use crate::model::{MassTable, State};
use crate::parallel::Parallelism;
use crate::vector::Vector;

/// Gravity, drag, ground planes and wind on masses, each with its group mask, or absent.
#[derive(Clone, Copy, Debug)]
pub struct MassField<'a, V> {
    /// `g` and the groups it acts on.
    pub gravity: Option<(V, u32)>,
    /// The drag coefficient `c` (N·s/m) and its groups.
    pub drag: Option<(f32, u32)>,
    /// The planes (unit normals), their contact law and their groups.
    pub planes: Option<(&'a [HalfSpace<V>], PlaneContact, u32)>,
    /// The wind on masses.
    pub wind: Option<MassWind<'a, V>>,
}

/// Wind on masses, `F = c (w(x) − v)` ([`apply_wind`](crate::macro_links::apply_wind)).
#[derive(Clone, Copy, Debug)]
pub struct MassWind<'a, V> {
    /// The wind velocity at the time of the pass.
    pub velocity: WindVelocity<'a, V>,
    /// `c`, N·s/m.
    pub coefficient: f32,
    /// The groups it acts on.
    pub groups: u32,
}

/// The wind velocity `w(x)` of a pass, m/s.
#[derive(Clone, Copy)]
pub enum WindVelocity<'a, V> {
    /// The same everywhere (a constant or gusting wind): no call a mass.
    Uniform(V),
    /// A field of position, called at every mass.
    Field(&'a (dyn Fn(V) -> V + Sync)),
}

impl<V: Vector> WindVelocity<'_, V> {
    /// `w(x)`.
    #[inline(always)]
    pub fn at(&self, x: V) -> V {
        match self {
            WindVelocity::Uniform(w) => *w,
            WindVelocity::Field(w) => w(x),
        }
    }
}

impl<V: core::fmt::Debug> core::fmt::Debug for WindVelocity<'_, V> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            WindVelocity::Uniform(w) => f.debug_tuple("Uniform").field(w).finish(),
            WindVelocity::Field(_) => f.write_str("Field(..)"),
        }
    }
}

impl<V> Default for MassField<'_, V> {
    fn default() -> Self {
        MassField {
            gravity: None,
            drag: None,
            planes: None,
            wind: None,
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
        self.drag.is_none() && self.planes.is_none() && self.wind.is_none()
    }

    /// `(g, its groups, w, c, the wind's groups)` when the field is gravity and a uniform wind
    /// alone (a flag's): the sweep's loop for it.
    #[inline]
    pub(crate) fn gravity_and_uniform_wind(&self) -> Option<(V, u32, V, f32, u32)> {
        match (self.gravity, self.drag, self.planes, self.wind) {
            (
                Some((g, mask)),
                None,
                None,
                Some(MassWind {
                    velocity: WindVelocity::Uniform(u),
                    coefficient,
                    groups,
                }),
            ) => Some((g, mask, u, coefficient, groups)),
            _ => None,
        }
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
        if let Some(wind) = self.wind
            && feels(w, groups, wind.groups)
        {
            f += (wind.velocity.at(s.position) - s.velocity) * wind.coefficient;
        }
        f
    }
}

impl<V: Vector> MassField<'_, V> {
    /// Sets each `force` to what the field puts on its mass: `state`, `mass`, `inv_mass`,
    /// `groups` and `radius` are the same masses' rows. Gravity alone, and gravity with a
    /// uniform wind (a flag's), run loops of their own; with `lanes`, a 2D or 3D field with
    /// drag or planes sets eight masses at a time where AVX runs; any other field [`MassField::force`]
    /// a mass. The bits are [`MassField::force`]'s either way.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(crate) fn set_forces(
        &self,
        state: &[State<V>],
        force: &mut [V],
        mass: &[f32],
        inv_mass: &[f32],
        groups: &[u32],
        radius: &[f32],
        lanes: bool,
    ) {
        // No macro-link at all (an instrument's string): the forces start at zero.
        if self.gravity.is_none() && self.gravity_alone() {
            force.fill(V::ZERO);
            return;
        }
        // 1D and 2D gravity eight lanes at a time where AVX runs.
        #[cfg(target_arch = "x86_64")]
        if let (Some((g, mask)), true) = (self.gravity, self.gravity_alone()) {
            use core::any::TypeId;
            let v = TypeId::of::<V>();
            if (v == TypeId::of::<f32>() || v == TypeId::of::<glam::Vec2>())
                && crate::wide::available()
            {
                let n = force.len();
                assert!(mass.len() >= n && inv_mass.len() >= n && groups.len() >= n);
                // SAFETY: `V` is the type compared with (reinterpreted as its own type); AVX
                // runs; the rows are as long as the forces (checked).
                unsafe {
                    if v == TypeId::of::<f32>() {
                        let force = &mut *(core::ptr::from_mut(force) as *mut [f32]);
                        let g = *(core::ptr::from_ref(&g) as *const f32);
                        crate::wide::weigh_1d(force, mass, inv_mass, groups, g, mask);
                    } else {
                        let force = &mut *(core::ptr::from_mut(force) as *mut [glam::Vec2]);
                        let g = *(core::ptr::from_ref(&g) as *const glam::Vec2);
                        crate::wide::weigh_2d(force, mass, inv_mass, groups, g, mask);
                    }
                }
                return;
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = lanes;
        // 2D and 3D drag and planes (a cloth or a rope on the ground, in the air) eight lanes at
        // a time where AVX runs: a 3D cloth's step ×0.7–0.8 (`docs/perf`).
        #[cfg(target_arch = "x86_64")]
        if lanes
            && (self.drag.is_some() || self.planes.is_some())
            && (V::DIM == 2 || V::DIM == 3)
            && crate::wide::available()
        {
            use core::any::TypeId;
            use glam::{Vec2, Vec3A};
            let n = force.len();
            assert!(
                state.len() >= n
                    && mass.len() >= n
                    && inv_mass.len() >= n
                    && groups.len() >= n
                    && radius.len() >= n
            );
            let rows = crate::wide::Rows {
                mass,
                inv_mass,
                groups,
                radius,
            };
            let v = TypeId::of::<V>();
            // SAFETY: `V` is the type compared with: each reference is reinterpreted as its own
            // type. AVX runs; the rows are as long as the forces (checked).
            unsafe {
                if v == TypeId::of::<Vec3A>() {
                    let field = &*core::ptr::from_ref(self).cast::<MassField<'_, Vec3A>>();
                    let state = &*(core::ptr::from_ref(state) as *const [State<Vec3A>]);
                    let force = &mut *(core::ptr::from_mut(force) as *mut [Vec3A]);
                    crate::wide::field_3d(field, state, force, rows);
                    return;
                }
                if v == TypeId::of::<Vec2>() {
                    let field = &*core::ptr::from_ref(self).cast::<MassField<'_, Vec2>>();
                    let state = &*(core::ptr::from_ref(state) as *const [State<Vec2>]);
                    let force = &mut *(core::ptr::from_mut(force) as *mut [Vec2]);
                    crate::wide::field_2d(field, state, force, rows);
                    return;
                }
            }
        }
        let rows = force.iter_mut().zip(mass.iter().zip(inv_mass).zip(groups));
        if let (Some((g, mask)), true) = (self.gravity, self.gravity_alone()) {
            for (f, ((&m, &w), &groups)) in rows {
                *f = weight(g, m, w, groups, mask);
            }
        } else if let Some((g, mask, u, c, wind_mask)) = self.gravity_and_uniform_wind() {
            for ((f, ((&m, &w), &groups)), s) in rows.zip(state) {
                let mut weight = weight(g, m, w, groups, mask);
                if feels(w, groups, wind_mask) {
                    weight += (u - s.velocity) * c;
                }
                *f = weight;
            }
        } else {
            for ((f, ((&m, &w), &groups)), (s, &r)) in rows.zip(state.iter().zip(radius)) {
                *f = self.force(s, m, w, groups, r);
            }
        }
    }
}

impl<V: Vector> crate::model::Model<V> {
    /// Sets the forces a field with drag or planes starts a 2D or 3D model's masses at mass by
    /// mass in the fused step, as before they were set eight at a time: the baseline of
    /// `benches/step.rs` (the same bits either way).
    pub fn keep_field_mass_by_mass(&mut self) {
        self.field_mass_by_mass = true;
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
    use super::{MassField, MassWind, WindVelocity, set_forces_to_field};
    use crate::macro_links::{
        HalfSpace, PlaneContact, apply_drag, apply_plane_contacts, apply_wind,
        clear_forces_to_gravity,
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
        // A wind that varies along the chain, so that each mass is read where it is.
        let breeze = |x: Vec3| Vec3::new(0.3, 0.0, 2.0 * x.x.sin());
        let field = MassField {
            gravity: Some((g, u32::MAX)),
            drag: Some((0.002, u32::MAX)),
            planes: Some((&planes, law, u32::MAX)),
            wind: Some(MassWind {
                velocity: WindVelocity::Field(&breeze),
                coefficient: 0.004,
                groups: u32::MAX,
            }),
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
            apply_wind(&mut stages.masses, breeze, 0.004, u32::MAX, &one);
            stages.distribute_link_forces(&one);
            assert!(Integrator::LeapFrog.integrate_pass(&mut stages, 0, h, &one));
        }
        // The floor acted: the lowest masses, 6 mm up, reach it by then; the wind pushed
        // masses along z both ways.
        assert!(stages.masses.state.iter().any(|s| s.position.y < 0.005));
        assert!(stages.masses.state.iter().any(|s| s.position.z > 1e-6));
        assert!(stages.masses.state.iter().any(|s| s.position.z < -1e-6));
        for par in [one.clone(), Parallelism::with_threads(2).unwrap()] {
            let mut fused = m.clone();
            for _ in 0..40 {
                let finite = fused.step_fused(h, Integrator::LeapFrog, &par, &field);
                assert_eq!(finite, Some(true), "the fused step runs");
            }
            assert!(bits(&fused) == bits(&stages), "{} threads", par.threads());
        }
        // Gravity and a uniform wind alone (a flag's field: the sweep has a loop for it).
        let w = Vec3::new(0.3, 0.1, 2.0);
        let mut stages = m.clone();
        for _ in 0..40 {
            clear_forces_to_gravity(&mut stages.masses, g, u32::MAX, &one);
            apply_wind(&mut stages.masses, |_| w, 0.004, 1, &one);
            stages.distribute_link_forces(&one);
            assert!(Integrator::LeapFrog.integrate_pass(&mut stages, 0, h, &one));
        }
        let flag = MassField {
            gravity: Some((g, u32::MAX)),
            wind: Some(MassWind {
                velocity: WindVelocity::Uniform(w),
                coefficient: 0.004,
                groups: 1,
            }),
            ..Default::default()
        };
        assert!(flag.gravity_and_uniform_wind().is_some());
        for par in [one.clone(), Parallelism::with_threads(2).unwrap()] {
            let mut fused = m.clone();
            for _ in 0..40 {
                fused.step_fused(h, Integrator::LeapFrog, &par, &flag);
            }
            assert!(
                bits(&fused) == bits(&stages),
                "a flag, {} threads",
                par.threads()
            );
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
            let gust = |x: Vec3| Vec3::new(4.0 * x.y, 1.0, -2.0);
            let mut passes = m.masses.clone();
            clear_forces_to_gravity(&mut passes, g, 1, &par);
            apply_drag(&mut passes, 0.7, 3, &par);
            apply_plane_contacts(&mut passes, &planes, law, 1, &par);
            apply_wind(&mut passes, gust, 0.3, 2, &par);
            let mut one = m.masses.clone();
            let field = MassField {
                gravity: Some((g, 1)),
                drag: Some((0.7, 3)),
                planes: Some((&planes, law, 1)),
                wind: Some(MassWind {
                    velocity: WindVelocity::Field(&gust),
                    coefficient: 0.3,
                    groups: 2,
                }),
            };
            set_forces_to_field(&mut one, &field, &par);
            let bits = |f: &[Vec3]| {
                f.iter()
                    .map(|f| f.to_array().map(f32::to_bits))
                    .collect::<Vec<_>>()
            };
            assert!(bits(&one.force) == bits(&passes.force));
            // Every term acted somewhere: weights, drags and contacts differ from the weight,
            // and the wind changed the force of every mobile mass of its group, and of no other.
            let pushed = passes.force.iter().filter(|f| f.y > 0.0).count();
            assert!(pushed > 1_000, "{pushed} masses pushed up by the planes");
            let mut calm = m.masses.clone();
            let still = MassField {
                wind: None,
                ..field
            };
            set_forces_to_field(&mut calm, &still, &par);
            let blown: Vec<bool> = (0..m.masses.len())
                .map(|i| calm.force[i] != one.force[i])
                .collect();
            let in_wind: Vec<bool> = (0..m.masses.len())
                .map(|i| m.masses.inv_mass[i] > 0.0 && m.masses.groups[i] & 2 != 0)
                .collect();
            assert!(blown == in_wind);
            // A uniform wind, as a constant closure gives it.
            let w = Vec3::new(0.5, -1.0, 3.0);
            let mut uniform = m.masses.clone();
            let field = MassField {
                wind: Some(MassWind {
                    velocity: WindVelocity::Uniform(w),
                    coefficient: 0.3,
                    groups: 2,
                }),
                ..field
            };
            set_forces_to_field(&mut uniform, &field, &par);
            let mut passes = calm;
            apply_wind(&mut passes, |_| w, 0.3, 2, &par);
            assert!(bits(&uniform.force) == bits(&passes.force));
        }
    }
}
