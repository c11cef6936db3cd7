//! The forces a field of macro-links starts eight `Vec3A` masses at — gravity, drag, ground
//! planes with friction, a uniform wind — a coordinate of the eight a register, with the bits of
//! [`MassField::force`] mass by mass.
//!
//! The eight states are loaded and transposed as the link kernel's differences are; each term
//! is computed on every lane, in the scalar code's order (`0 + g m`, `− v c`, each plane's
//! `n N − slip (μ N / max(|slip|, v_stick))`, `+ (u − v) c`), and a blend keeps it where the
//! scalar code's branch would have added it: a mobile mass in the term's groups, a plane the
//! mass's sphere reaches, a slip that is not zero. A plane no lane touches is skipped. The
//! eight forces are transposed back to one vector a mass. The tail takes the scalar code.
//!
//! A cloth on a floor in drag (`benches/step.rs`) spends a fifth of its step here mass by mass:
//! the contact's square root and division, and the branches around them.

use core::arch::x86_64::*;

use glam::Vec3A;

use super::mass_loops::outside_eight;
use super::{WIDTH, transposed, vectors_3d};
use crate::macro_links::{HalfSpace, MassField, MassWind, PlaneContact, STICK_SPEED, WindVelocity};
use crate::model::State;

/// Sets each `force` to what `field` puts on its mass, eight masses at a time (the rest mass by
/// mass): the bits of [`MassField::force`]. The other rows are the same masses'. A wind that is
/// a field of position takes the scalar code for every mass.
///
/// # Safety
/// AVX is available; `state`, `mass`, `inv_mass`, `groups` and `radius` are at least as long
/// as `force`.
#[target_feature(enable = "avx")]
pub(crate) unsafe fn field_3d(
    field: &MassField<'_, Vec3A>,
    state: &[State<Vec3A>],
    force: &mut [Vec3A],
    mass: &[f32],
    inv_mass: &[f32],
    groups: &[u32],
    radius: &[f32],
) {
    let n = force.len();
    let uniform_wind = match field.wind {
        None => None,
        Some(MassWind {
            velocity: WindVelocity::Uniform(u),
            coefficient,
            groups,
        }) => Some((u, coefficient, groups)),
        Some(_) => None,
    };
    let whole = if field.wind.is_some() && uniform_wind.is_none() {
        0
    } else {
        n / WIDTH * WIDTH
    };
    let zero = _mm256_setzero_ps();
    let s = state.as_ptr().cast::<f32>();
    for i in (0..whole).step_by(WIDTH) {
        // SAFETY: masses `i .. i + 8` are in every row (the caller's contract); a state is
        // eight floats.
        let ([x, y, z, vx, vy, vz], w, g) = unsafe {
            let rows = core::array::from_fn(|j| _mm256_loadu_ps(s.add(8 * (i + j))));
            let w = _mm256_loadu_ps(inv_mass.as_ptr().add(i));
            (transposed(rows), w, groups.as_ptr().add(i))
        };
        let mobile = _mm256_cmp_ps::<_CMP_GT_OQ>(w, zero);
        // The lanes whose mass feels a term of these groups (`feels`).
        // SAFETY: eight groups from `g`.
        let feels = |mask: u32| unsafe {
            _mm256_andnot_ps(outside_eight(g, _mm_set1_epi32(mask as i32)), mobile)
        };
        let mut f = [zero; 3];
        if let Some((gravity, mask)) = field.gravity {
            // SAFETY: as above.
            let m = unsafe { _mm256_loadu_ps(mass.as_ptr().add(i)) };
            let on = feels(mask);
            f = lanes_of(gravity)
                .map(|g| _mm256_and_ps(on, _mm256_add_ps(zero, _mm256_mul_ps(g, m))));
        }
        if let Some((c, mask)) = field.drag {
            let (on, c) = (feels(mask), _mm256_set1_ps(c));
            f = add_where(f, [vx, vy, vz].map(|v| _mm256_mul_ps(v, c)), on, true);
        }
        if let Some((planes, law, mask)) = field.planes {
            let on = feels(mask);
            // SAFETY: as above.
            let r = unsafe { _mm256_loadu_ps(radius.as_ptr().add(i)) };
            for plane in planes {
                if let Some((contact, touches)) =
                    contact_lanes(plane, law, r, [x, y, z], [vx, vy, vz], on)
                {
                    f = add_where(f, contact, touches, false);
                }
            }
        }
        if let Some((u, c, mask)) = uniform_wind {
            let (on, c) = (feels(mask), _mm256_set1_ps(c));
            let [ux, uy, uz] = lanes_of(u);
            let pull =
                [(ux, vx), (uy, vy), (uz, vz)].map(|(u, v)| _mm256_mul_ps(_mm256_sub_ps(u, v), c));
            f = add_where(f, pull, on, false);
        }
        let [fx, fy, fz] = f;
        // SAFETY: masses `i .. i + 8` are in `force`.
        unsafe {
            let out = force.as_mut_ptr().add(i);
            for (j, v) in vectors_3d(fx, fy, fz).into_iter().enumerate() {
                *out.add(j) = v;
            }
        }
    }
    for j in whole..n {
        force[j] = field.force(&state[j], mass[j], inv_mass[j], groups[j], radius[j]);
    }
}

/// A vector's three coordinates, each broadcast to a register.
#[inline]
#[target_feature(enable = "avx")]
fn lanes_of(v: Vec3A) -> [__m256; 3] {
    [
        _mm256_set1_ps(v.x),
        _mm256_set1_ps(v.y),
        _mm256_set1_ps(v.z),
    ]
}

/// `f + t` (or `f − t` with `subtract`) where `on`, `f` elsewhere, coordinate by coordinate.
#[inline]
#[target_feature(enable = "avx")]
fn add_where(f: [__m256; 3], t: [__m256; 3], on: __m256, subtract: bool) -> [__m256; 3] {
    core::array::from_fn(|c| {
        let sum = if subtract {
            _mm256_sub_ps(f[c], t[c])
        } else {
            _mm256_add_ps(f[c], t[c])
        };
        _mm256_blendv_ps(f[c], sum, on)
    })
}

/// The contact force of `plane` on eight masses at `x` moving at `v`, of radius `r`, and the
/// lanes it acts on: those of `on` whose sphere reaches below the plane (`depth > 0`). `None`
/// when no lane does. The operations of the planes' scalar `contact_force`, in its order.
#[inline]
#[target_feature(enable = "avx")]
fn contact_lanes(
    plane: &HalfSpace<Vec3A>,
    law: PlaneContact,
    r: __m256,
    [x, y, z]: [__m256; 3],
    [vx, vy, vz]: [__m256; 3],
    on: __m256,
) -> Option<([__m256; 3], __m256)> {
    let zero = _mm256_setzero_ps();
    let [nx, ny, nz] = lanes_of(plane.normal);
    // `n · a` as `Vec3A::dot` sums it: `(n_x a_x + n_y a_y) + n_z a_z`.
    let dot = |[ax, ay, az]: [__m256; 3]| {
        _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(nx, ax), _mm256_mul_ps(ny, ay)),
            _mm256_mul_ps(nz, az),
        )
    };
    let height = _mm256_sub_ps(dot([x, y, z]), _mm256_set1_ps(plane.offset));
    let depth = _mm256_sub_ps(r, height);
    let touches = _mm256_and_ps(on, _mm256_cmp_ps::<_CMP_GT_OQ>(depth, zero));
    if _mm256_movemask_ps(touches) == 0 {
        return None;
    }
    let vn = dot([vx, vy, vz]);
    let push = _mm256_sub_ps(
        _mm256_mul_ps(_mm256_set1_ps(law.stiffness), depth),
        _mm256_mul_ps(_mm256_set1_ps(law.damping), vn),
    );
    // `push` where it pushes, `+0` elsewhere (and for NaN), as the scalar comparison.
    let normal_force = _mm256_and_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(push, zero), push);
    let mut f = [nx, ny, nz].map(|n| _mm256_mul_ps(n, normal_force));
    if law.friction > 0.0 {
        let slip =
            [(vx, nx), (vy, ny), (vz, nz)].map(|(v, n)| _mm256_sub_ps(v, _mm256_mul_ps(n, vn)));
        let [sx, sy, sz] = slip;
        let speed = _mm256_sqrt_ps(_mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(sx, sx), _mm256_mul_ps(sy, sy)),
            _mm256_mul_ps(sz, sz),
        ));
        let slips = _mm256_cmp_ps::<_CMP_GT_OQ>(speed, zero);
        let resisted = _mm256_mul_ps(_mm256_set1_ps(law.friction), normal_force);
        let scale = _mm256_div_ps(resisted, _mm256_max_ps(speed, _mm256_set1_ps(STICK_SPEED)));
        f = add_where(f, slip.map(|s| _mm256_mul_ps(s, scale)), slips, true);
    }
    Some((f, touches))
}

#[cfg(test)]
mod tests {
    use super::super::tests::numbers;
    use super::*;

    /// Every combination of gravity, drag, a floor and a tilted wall (with friction and
    /// without) and a uniform wind, on masses above, at and below the planes, sliding and
    /// barely, fixed ones and ones outside a term's groups (bit 31 among them), 203 of them (a
    /// tail): the eight-lane
    /// field gives [`MassField::force`]'s bits mass by mass.
    #[test]
    fn the_lanes_give_the_bits_of_the_field_mass_by_mass() {
        if !super::super::available() {
            return;
        }
        let n = 203;
        let mut r = numbers(17);
        let mut v3 = |scale: f32| Vec3A::new(r() - 0.5, r() - 0.5, r() - 0.5) * scale;
        // Every seventh mass barely slides: its slip is under the stick speed.
        let state: Vec<State<Vec3A>> = (0..n)
            .map(|i| State {
                position: v3(0.2),
                velocity: v3(if i % 7 == 3 { 1e-3 } else { 2.0 }),
            })
            .collect();
        let mut r = numbers(29);
        let mass: Vec<f32> = (0..n).map(|_| 0.1 + r()).collect();
        let inv_mass: Vec<f32> = (0..n)
            .map(|i| if i % 9 == 4 { 0.0 } else { 1.0 / mass[i] })
            .collect();
        let groups: Vec<u32> = (0..n).map(|i| [1, 2, 1 << 31, 3][i % 4]).collect();
        let radius: Vec<f32> = (0..n).map(|_| 0.05 * r()).collect();
        let planes = [
            HalfSpace {
                normal: Vec3A::Y,
                offset: 0.0,
            },
            // No coordinate of its normal is zero: the order of the dot products shows.
            HalfSpace {
                normal: Vec3A::new(0.48, 0.6, 0.64),
                offset: -0.02,
            },
        ];
        let sticky = PlaneContact {
            stiffness: 800.0,
            damping: 0.7,
            friction: 0.4,
        };
        let smooth = PlaneContact {
            friction: 0.0,
            ..sticky
        };
        let mut touched = 0;
        for case in 0..32 {
            let on = |bit: u32| case & (1 << bit) != 0;
            let law = if on(4) { sticky } else { smooth };
            let field = MassField {
                gravity: on(0).then_some((Vec3A::new(0.1, -9.81, 0.2), 1 | (1 << 31))),
                drag: on(1).then_some((0.03, 2 | 1)),
                planes: on(2).then_some((&planes[..], law, u32::MAX)),
                wind: on(3).then_some(MassWind {
                    velocity: WindVelocity::Uniform(Vec3A::new(1.0, 0.2, -0.5)),
                    coefficient: 0.02,
                    groups: 1 << 31,
                }),
            };
            if field.drag.is_none() && field.planes.is_none() && field.wind.is_none() {
                continue;
            }
            let mut force = vec![Vec3A::splat(7.0); n];
            // SAFETY: AVX runs (checked); every row has `n` masses.
            unsafe {
                field_3d(
                    &field, &state, &mut force, &mass, &inv_mass, &groups, &radius,
                );
            }
            for i in 0..n {
                let want = field.force(&state[i], mass[i], inv_mass[i], groups[i], radius[i]);
                assert_eq!(
                    force[i].to_array().map(f32::to_bits),
                    want.to_array().map(f32::to_bits),
                    "case {case}, mass {i}"
                );
            }
            if on(2) {
                touched += (0..n)
                    .filter(|&i| {
                        planes
                            .iter()
                            .any(|p| radius[i] > p.normal.dot(state[i].position) - p.offset)
                    })
                    .count();
            }
        }
        // The planes acted on a good share of the masses.
        assert!(touched > 8 * n, "{touched} contacts");
    }
}
