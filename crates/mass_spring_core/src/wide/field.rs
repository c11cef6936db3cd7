//! The forces a field of macro-links starts eight masses at — gravity, drag, ground planes with
//! friction, a uniform wind — a coordinate of the eight a register, with the bits of
//! [`MassField::force`] mass by mass: `Vec3A` models and `Vec2` ones.
//!
//! The eight states are loaded and transposed as the link kernels' differences are; each term
//! is computed on every lane, in the scalar code's order (`0 + g m`, `− v c`, each plane's
//! `n N − slip (μ N / max(|slip|, v_stick))`, `+ (u − v) c`), and a blend keeps it where the
//! scalar code's branch would have added it: a mobile mass in the term's groups, a plane the
//! mass's sphere reaches, a slip that is not zero. A plane no lane touches is skipped. The
//! eight forces are transposed back to one vector a mass. The tail takes the scalar code.
//!
//! Mass by mass, a cloth on a floor in drag (`benches/step.rs`) spent a quarter to a third of
//! its step here: the contact's square root and division, and the branches around them.

use core::arch::x86_64::*;

use glam::{Vec2, Vec3A};

use super::mass_loops::outside_eight;
use super::{WIDTH, transposed, transposed_2d, vectors_2d, vectors_3d};
use crate::macro_links::{MassField, MassWind, PlaneContact, STICK_SPEED, WindVelocity};
use crate::model::State;
use crate::vector::Vector;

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
    rows: Rows<'_>,
) {
    // SAFETY: the caller's contract; a state is eight floats, a force four.
    unsafe {
        field_octets(
            field,
            state,
            force,
            rows,
            |v| v.to_array(),
            |s| {
                let [x, y, z, vx, vy, vz] =
                    transposed(core::array::from_fn(|j| _mm256_loadu_ps(s.add(8 * j))));
                ([x, y, z], [vx, vy, vz])
            },
            |out, [fx, fy, fz]| {
                out.cast::<[Vec3A; WIDTH]>()
                    .write_unaligned(vectors_3d(fx, fy, fz))
            },
        )
    }
}

/// [`field_3d`] for a `Vec2` model.
///
/// # Safety
/// As [`field_3d`].
#[target_feature(enable = "avx")]
pub(crate) unsafe fn field_2d(
    field: &MassField<'_, Vec2>,
    state: &[State<Vec2>],
    force: &mut [Vec2],
    rows: Rows<'_>,
) {
    // SAFETY: the caller's contract; a state is four floats, a force two. Row `j`: mass `j` |
    // mass `j + 4`.
    unsafe {
        field_octets(
            field,
            state,
            force,
            rows,
            |v| v.to_array(),
            |s| {
                let [x, y, vx, vy] = transposed_2d(core::array::from_fn(|j| {
                    _mm256_insertf128_ps::<1>(
                        _mm256_castps128_ps256(_mm_loadu_ps(s.add(4 * j))),
                        _mm_loadu_ps(s.add(4 * (j + 4))),
                    )
                }));
                ([x, y], [vx, vy])
            },
            |out, [fx, fy]| {
                out.cast::<[Vec2; WIDTH]>()
                    .write_unaligned(vectors_2d(fx, fy))
            },
        )
    }
}

/// The loop of [`field_3d`] and [`field_2d`]: `eight(s)` the positions and velocities of the
/// eight states from `s`, a coordinate a register; `put(out, f)` the eight forces from `out`.
///
/// # Safety
/// As [`field_3d`]; `eight` reads eight states from its pointer, `put` writes eight forces.
#[inline]
#[target_feature(enable = "avx")]
unsafe fn field_octets<V: Vector, const D: usize>(
    field: &MassField<'_, V>,
    state: &[State<V>],
    force: &mut [V],
    rows: Rows<'_>,
    coords: impl Fn(V) -> [f32; D],
    eight: impl Fn(*const f32) -> ([__m256; D], [__m256; D]),
    put: impl Fn(*mut V, [__m256; D]),
) {
    let whole = whole_octets(field, force.len());
    for i in (0..whole).step_by(WIDTH) {
        // SAFETY: masses `i .. i + 8` are in every row and in `force` (the caller's contract).
        unsafe {
            let (x, v) = eight(state.as_ptr().add(i).cast::<f32>());
            put(
                force.as_mut_ptr().add(i),
                eight_forces(field, &coords, x, v, &rows, i),
            );
        }
    }
    let Rows {
        mass,
        inv_mass,
        groups,
        radius,
    } = rows;
    for j in whole..force.len() {
        force[j] = field.force(&state[j], mass[j], inv_mass[j], groups[j], radius[j]);
    }
}

/// The masses' rows the field reads besides their states.
#[derive(Clone, Copy)]
pub(crate) struct Rows<'a> {
    pub(crate) mass: &'a [f32],
    pub(crate) inv_mass: &'a [f32],
    pub(crate) groups: &'a [u32],
    pub(crate) radius: &'a [f32],
}

/// The masses, of `n`, that go eight at a time: none when the wind is a field of position
/// (called at every mass), the whole octets otherwise.
fn whole_octets<V>(field: &MassField<'_, V>, n: usize) -> usize {
    match field.wind {
        Some(MassWind {
            velocity: WindVelocity::Field(_),
            ..
        }) => 0,
        _ => n / WIDTH * WIDTH,
    }
}

/// The forces `field` starts the masses `i .. i + 8` at, a coordinate a register, from their
/// positions `x` and velocities `v` (`coords` gives a vector's coordinates): the terms of
/// [`MassField::force`] in its order, each kept where its branch would have added it.
///
/// # Safety
/// AVX is available; masses `i .. i + 8` are in every row; the wind, if any, is uniform.
#[inline]
#[target_feature(enable = "avx")]
unsafe fn eight_forces<V: Copy, const D: usize>(
    field: &MassField<'_, V>,
    coords: &impl Fn(V) -> [f32; D],
    x: [__m256; D],
    v: [__m256; D],
    rows: &Rows<'_>,
    i: usize,
) -> [__m256; D] {
    let zero = _mm256_setzero_ps();
    let lanes_of = |c: V| coords(c).map(|c| _mm256_set1_ps(c));
    // SAFETY: masses `i .. i + 8` are in every row (the caller's contract).
    let (w, g) = unsafe {
        (
            _mm256_loadu_ps(rows.inv_mass.as_ptr().add(i)),
            rows.groups.as_ptr().add(i),
        )
    };
    let mobile = _mm256_cmp_ps::<_CMP_GT_OQ>(w, zero);
    // The lanes whose mass feels a term of these groups (`feels`).
    // SAFETY: eight groups from `g`.
    let feels = |mask: u32| unsafe {
        _mm256_andnot_ps(outside_eight(g, _mm_set1_epi32(mask as i32)), mobile)
    };
    let mut f = [zero; D];
    if let Some((gravity, mask)) = field.gravity {
        // SAFETY: as above.
        let m = unsafe { _mm256_loadu_ps(rows.mass.as_ptr().add(i)) };
        let on = feels(mask);
        f = lanes_of(gravity).map(|g| _mm256_and_ps(on, _mm256_add_ps(zero, _mm256_mul_ps(g, m))));
    }
    if let Some((c, mask)) = field.drag {
        let (on, c) = (feels(mask), _mm256_set1_ps(c));
        f = add_where(f, v.map(|v| _mm256_mul_ps(v, c)), on, true);
    }
    if let Some((planes, law, mask)) = field.planes {
        let on = feels(mask);
        // SAFETY: as above.
        let r = unsafe { _mm256_loadu_ps(rows.radius.as_ptr().add(i)) };
        for plane in planes {
            let normal = lanes_of(plane.normal);
            if let Some((contact, touches)) = contact_lanes(normal, plane.offset, law, r, x, v, on)
            {
                f = add_where(f, contact, touches, false);
            }
        }
    }
    if let Some(MassWind {
        velocity: WindVelocity::Uniform(u),
        coefficient,
        groups,
    }) = field.wind
    {
        let (on, c) = (feels(groups), _mm256_set1_ps(coefficient));
        let u = lanes_of(u);
        let pull = core::array::from_fn(|d| _mm256_mul_ps(_mm256_sub_ps(u[d], v[d]), c));
        f = add_where(f, pull, on, false);
    }
    f
}

/// `f + t` (or `f − t` with `subtract`) where `on`, `f` elsewhere, coordinate by coordinate.
#[inline]
#[target_feature(enable = "avx")]
fn add_where<const D: usize>(
    f: [__m256; D],
    t: [__m256; D],
    on: __m256,
    subtract: bool,
) -> [__m256; D] {
    core::array::from_fn(|c| {
        let sum = if subtract {
            _mm256_sub_ps(f[c], t[c])
        } else {
            _mm256_add_ps(f[c], t[c])
        };
        _mm256_blendv_ps(f[c], sum, on)
    })
}

/// `a · b` as `glam` sums it: `(a_x b_x + a_y b_y) + a_z b_z`, coordinates in order.
#[inline]
#[target_feature(enable = "avx")]
fn dot<const D: usize>(a: [__m256; D], b: [__m256; D]) -> __m256 {
    (1..D).fold(_mm256_mul_ps(a[0], b[0]), |sum, c| {
        _mm256_add_ps(sum, _mm256_mul_ps(a[c], b[c]))
    })
}

/// The contact force of the plane `normal · x = offset` on eight masses at `x` moving at `v`,
/// of radius `r`, and the lanes it acts on: those of `on` whose sphere reaches below the plane
/// (`depth > 0`). `None` when no lane does. The operations of the planes' scalar
/// `contact_force`, in its order.
#[inline]
#[target_feature(enable = "avx")]
fn contact_lanes<const D: usize>(
    normal: [__m256; D],
    offset: f32,
    law: PlaneContact,
    r: __m256,
    x: [__m256; D],
    v: [__m256; D],
    on: __m256,
) -> Option<([__m256; D], __m256)> {
    let zero = _mm256_setzero_ps();
    let depth = _mm256_sub_ps(r, _mm256_sub_ps(dot(normal, x), _mm256_set1_ps(offset)));
    let touches = _mm256_and_ps(on, _mm256_cmp_ps::<_CMP_GT_OQ>(depth, zero));
    if _mm256_movemask_ps(touches) == 0 {
        return None;
    }
    let vn = dot(normal, v);
    let push = _mm256_sub_ps(
        _mm256_mul_ps(_mm256_set1_ps(law.stiffness), depth),
        _mm256_mul_ps(_mm256_set1_ps(law.damping), vn),
    );
    // `push` where it pushes, `+0` elsewhere (and for NaN), as the scalar comparison.
    let normal_force = _mm256_and_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(push, zero), push);
    let mut f = normal.map(|n| _mm256_mul_ps(n, normal_force));
    if law.friction > 0.0 {
        let slip: [__m256; D] =
            core::array::from_fn(|c| _mm256_sub_ps(v[c], _mm256_mul_ps(normal[c], vn)));
        let speed = _mm256_sqrt_ps(dot(slip, slip));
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
    use crate::macro_links::HalfSpace;

    /// Every combination of gravity, drag, a floor and a tilted wall (with friction and
    /// without) and a uniform wind, on masses above, at and below the planes, sliding and
    /// barely, fixed ones and ones outside a term's groups (bit 31 among them), 203 of them (a
    /// tail): the eight-lane field gives [`MassField::force`]'s bits mass by mass, in 3D and
    /// 2D.
    #[test]
    fn the_lanes_give_the_bits_of_the_field_mass_by_mass() {
        if !super::super::available() {
            return;
        }
        // SAFETY: AVX runs (checked); every row has as many masses as the forces.
        the_bits_of_the_field(|field, s, f, rows| unsafe { field_3d(field, s, f, rows) });
        the_bits_of_the_field(|field, s, f, rows| unsafe { field_2d(field, s, f, rows) });
    }

    type Lanes<V> = fn(&MassField<'_, V>, &[State<V>], &mut [V], Rows<'_>);

    fn the_bits_of_the_field<V: Vector>(lanes: Lanes<V>) {
        let n = 203;
        let vector = |c: [f32; 3]| V::from_vec3(c.into());
        let mut r = numbers(17);
        let mut random = |scale: f32| vector([r() - 0.5, r() - 0.5, r() - 0.5].map(|c| c * scale));
        // Every seventh mass barely slides: its slip is under the stick speed.
        let state: Vec<State<V>> = (0..n)
            .map(|i| State {
                position: random(0.2),
                velocity: random(if i % 7 == 3 { 1e-3 } else { 2.0 }),
            })
            .collect();
        let mut r = numbers(29);
        let mass: Vec<f32> = (0..n).map(|_| 0.1 + r()).collect();
        let inv_mass: Vec<f32> = (0..n)
            .map(|i| if i % 9 == 4 { 0.0 } else { 1.0 / mass[i] })
            .collect();
        let groups: Vec<u32> = (0..n).map(|i| [1, 2, 1 << 31, 3][i % 4]).collect();
        let radius: Vec<f32> = (0..n).map(|_| 0.05 * r()).collect();
        // No coordinate of the wall's normal is zero: the order of the dot products shows.
        let wall = if V::DIM == 3 {
            [0.48, 0.6, 0.64]
        } else {
            [0.6, 0.8, 0.0]
        };
        let planes = [
            HalfSpace {
                normal: vector([0.0, 1.0, 0.0]),
                offset: 0.0,
            },
            HalfSpace {
                normal: vector(wall),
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
                gravity: on(0).then_some((vector([0.1, -9.81, 0.2]), 1 | (1 << 31))),
                drag: on(1).then_some((0.03, 2 | 1)),
                planes: on(2).then_some((&planes[..], law, u32::MAX)),
                wind: on(3).then_some(MassWind {
                    velocity: WindVelocity::Uniform(vector([1.0, 0.2, -0.5])),
                    coefficient: 0.02,
                    groups: 1 << 31,
                }),
            };
            let mut force = vec![vector([7.0; 3]); n];
            let rows = Rows {
                mass: &mass,
                inv_mass: &inv_mass,
                groups: &groups,
                radius: &radius,
            };
            lanes(&field, &state, &mut force, rows);
            for i in 0..n {
                let want = field.force(&state[i], mass[i], inv_mass[i], groups[i], radius[i]);
                let bits = |v: V| v.to_vec3().to_array().map(f32::to_bits);
                assert_eq!(
                    bits(force[i]),
                    bits(want),
                    "{}D, case {case}, mass {i}",
                    V::DIM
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
