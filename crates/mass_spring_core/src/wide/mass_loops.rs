//! The sweep's and the region's mass loops eight lanes wide: 1D (`f32`, eight masses a
//! register), 2D (`Vec2`, four masses of two coordinates: `glam`'s `Vec2` has no SIMD of its
//! own) and, for the kick and drift, 3D (`Vec3A`, two masses of four lanes, without the
//! branches of a mass at a time; its weights gained nothing so, `docs/perf`).
//!
//! Each lane is one coordinate of one mass, and gets exactly the scalar loop's operations —
//! the LeapFrog kick `v + f (h w)` flushed of magnitudes below [`TINY`], the drift `x + v h`,
//! gravity's weight `0 + g m` — so the bits are those of
//! [`kick_drift`](crate::integrator::kick_drift) and [`weight`] mass by mass. Where the scalar
//! loop branches (a fixed point, a mass outside gravity's groups), the lanes compute and a
//! blend keeps what the branch would have; masses restarting LeapFrog with a half kick
//! (`fresh`) and the tail take the scalar loop.

use core::arch::x86_64::*;

use glam::{Vec2, Vec3A};

use super::WIDTH;
use super::one_d::eight_states;
use crate::integrator::kick_drift;
use crate::macro_links::weight;
use crate::model::State;
use crate::vector::TINY;

const _: () = assert!(core::mem::size_of::<State<Vec2>>() == 16);

/// The kick and drift of eight lanes (`x`, `v`, `f`, `w` a coordinate each): the new `x` and
/// `v` (unchanged where `w ≤ 0`) and the lanes left finite.
#[inline]
#[target_feature(enable = "avx")]
fn kick_drift_lanes(x: __m256, v: __m256, f: __m256, w: __m256, h: f32) -> [__m256; 3] {
    let (step, sign) = (_mm256_set1_ps(h), _mm256_set1_ps(-0.0));
    let magnitude = |c: __m256| _mm256_andnot_ps(sign, c);
    let mobile = _mm256_cmp_ps::<_CMP_GT_OQ>(w, _mm256_setzero_ps());
    let kicked = _mm256_add_ps(v, _mm256_mul_ps(f, _mm256_mul_ps(step, w)));
    let tiny = _mm256_cmp_ps::<_CMP_LT_OQ>(magnitude(kicked), _mm256_set1_ps(TINY));
    let kicked = _mm256_andnot_ps(tiny, kicked);
    let drifted = _mm256_add_ps(x, _mm256_mul_ps(kicked, step));
    let x = _mm256_blendv_ps(x, drifted, mobile);
    let v = _mm256_blendv_ps(v, kicked, mobile);
    let infinity = _mm256_set1_ps(f32::INFINITY);
    let bounded = |c: __m256| _mm256_cmp_ps::<_CMP_LT_OQ>(magnitude(c), infinity);
    [x, v, _mm256_and_ps(bounded(x), bounded(v))]
}

/// `0 + g m` where the lane's mass feels gravity, `+0` elsewhere (`outside`: its groups miss
/// gravity's; `w ≤ 0`: a fixed point).
#[inline]
#[target_feature(enable = "avx")]
fn weight_lanes(g: __m256, m: __m256, w: __m256, outside: __m256) -> __m256 {
    let zero = _mm256_setzero_ps();
    let feels = _mm256_andnot_ps(outside, _mm256_cmp_ps::<_CMP_GT_OQ>(w, zero));
    _mm256_and_ps(feels, _mm256_add_ps(zero, _mm256_mul_ps(g, m)))
}

/// Whether each of the four masses' `groups` miss `mask`, a lane each (AVX has no 256-bit
/// integer operations).
///
/// # Safety
/// `groups` points at four groups.
#[inline]
#[target_feature(enable = "avx")]
unsafe fn outside(groups: *const u32, mask: __m128i) -> __m128 {
    // SAFETY: the caller's contract.
    let k = unsafe { _mm_loadu_si128(groups.cast()) };
    _mm_castsi128_ps(_mm_cmpeq_epi32(_mm_and_si128(k, mask), _mm_setzero_si128()))
}

/// `[a0 a0 a1 a1 | a2 a2 a3 a3]`: four masses' values, one a coordinate of a 2D mass.
#[inline]
#[target_feature(enable = "avx")]
fn doubled(a: __m128) -> __m256 {
    _mm256_set_m128(_mm_unpackhi_ps(a, a), _mm_unpacklo_ps(a, a))
}

/// Whether any of the `count` masses from `i` restarts LeapFrog with a half kick.
///
/// # Safety
/// `i + count <= fresh.len()`, `count` 2, 4 or 8.
#[inline(always)]
unsafe fn restarts(fresh: &[bool], i: usize, count: usize) -> bool {
    // SAFETY: the caller's contract.
    unsafe {
        let p = fresh.as_ptr().add(i);
        match count {
            8 => u64::from_ne_bytes(*p.cast::<[u8; 8]>()) != 0,
            4 => u32::from_ne_bytes(*p.cast::<[u8; 4]>()) != 0,
            _ => u16::from_ne_bytes(*p.cast::<[u8; 2]>()) != 0,
        }
    }
}

/// The kick and drift of `$masses` masses a register, shared by the three dimensions: `$lanes`
/// gives the eight lanes' `[x, v, f, w]` of the masses from `$i`, `$store` writes back `$x`
/// and `$v`; the lanes of `$padding` (a blend mask) are not coordinates and stay out of the
/// finite check. Masses restarting LeapFrog with a half kick, and the tail, take the scalar
/// update. The value: whether every state is finite.
macro_rules! kick_drift_loop {
    (
        ($state:ident, $force:ident, $inv_mass:ident, $fresh:ident, $h:ident, $half_start:ident),
        $masses:expr, $padding:expr,
        |$i:ident| $lanes:block,
        |$x:ident, $v:ident| $store:block
    ) => {{
        let n = $state.len();
        let whole = n / $masses * $masses;
        let mut finite = _mm256_castsi256_ps(_mm256_set1_epi32(-1));
        let mut ok = true;
        let mut $i = 0;
        while $i < whole {
            // SAFETY: masses `i .. i + $masses` are in every table (the caller's contract).
            unsafe {
                if $half_start && restarts($fresh, $i, $masses) {
                    for j in $i..$i + $masses {
                        let s = $state.get_unchecked_mut(j);
                        ok &= kick_drift(s, $force[j], $inv_mass[j], $fresh[j], $h, $half_start);
                    }
                } else {
                    let [x, v, f, w] = $lanes;
                    let [$x, $v, bounded] = kick_drift_lanes(x, v, f, w, $h);
                    let bounded = _mm256_blend_ps::<$padding>(bounded, finite);
                    finite = _mm256_and_ps(finite, bounded);
                    $store
                }
            }
            $i += $masses;
        }
        for j in whole..n {
            let s = &mut $state[j];
            ok &= kick_drift(s, $force[j], $inv_mass[j], $fresh[j], $h, $half_start);
        }
        ok & (_mm256_movemask_ps(finite) == 0xFF)
    }};
}

/// [`crate::integrator::kick_drift_all`] for an `f32` model, eight masses at a time. Returns
/// whether every state is finite.
///
/// # Safety
/// AVX is available; `force`, `inv_mass` and `fresh` are at least as long as `state`.
#[target_feature(enable = "avx")]
pub(crate) unsafe fn kick_drift_1d(
    state: &mut [State<f32>],
    force: &[f32],
    inv_mass: &[f32],
    fresh: &[bool],
    h: f32,
    half_start: bool,
) -> bool {
    kick_drift_loop!(
        (state, force, inv_mass, fresh, h, half_start),
        WIDTH,
        0,
        |i| {
            let [x, v] = eight_states(state, i);
            let f = _mm256_loadu_ps(force.as_ptr().add(i));
            [x, v, f, _mm256_loadu_ps(inv_mass.as_ptr().add(i))]
        },
        |x, v| {
            // Back to [x0 v0 x1 v1 | x2 v2 x3 v3] and [x4 v4 x5 v5 | x6 v6 x7 v7].
            let (lo, hi) = (_mm256_unpacklo_ps(x, v), _mm256_unpackhi_ps(x, v));
            let p = state.as_mut_ptr().add(i).cast::<f32>();
            _mm256_storeu_ps(p, _mm256_permute2f128_ps::<0x20>(lo, hi));
            _mm256_storeu_ps(p.add(8), _mm256_permute2f128_ps::<0x31>(lo, hi));
        }
    )
}

/// [`crate::integrator::kick_drift_all`] for a `Vec2` model, four masses (eight coordinates)
/// at a time. Returns whether every state is finite.
///
/// # Safety
/// AVX is available; `force`, `inv_mass` and `fresh` are at least as long as `state`.
#[target_feature(enable = "avx")]
pub(crate) unsafe fn kick_drift_2d(
    state: &mut [State<Vec2>],
    force: &[Vec2],
    inv_mass: &[f32],
    fresh: &[bool],
    h: f32,
    half_start: bool,
) -> bool {
    kick_drift_loop!(
        (state, force, inv_mass, fresh, h, half_start),
        WIDTH / 2,
        0,
        |i| {
            let p = state.as_ptr().add(i).cast::<f32>();
            // [x0 y0 vx0 vy0 | x1 y1 vx1 vy1] and the same of masses 2 and 3, then
            // [x0 y0 vx0 vy0 | x2 y2 vx2 vy2] and [x1 y1 vx1 vy1 | x3 y3 vx3 vy3].
            let (s0, s1) = (_mm256_loadu_ps(p), _mm256_loadu_ps(p.add(8)));
            let lo = _mm256_permute2f128_ps::<0x20>(s0, s1);
            let hi = _mm256_permute2f128_ps::<0x31>(s0, s1);
            // [x0 y0 x1 y1 | x2 y2 x3 y3], and the velocities alike.
            let x = _mm256_shuffle_ps::<0b01_00_01_00>(lo, hi);
            let v = _mm256_shuffle_ps::<0b11_10_11_10>(lo, hi);
            let f = _mm256_loadu_ps(force.as_ptr().add(i).cast::<f32>());
            [x, v, f, doubled(_mm_loadu_ps(inv_mass.as_ptr().add(i)))]
        },
        |x, v| {
            let lo = _mm256_shuffle_ps::<0b01_00_01_00>(x, v);
            let hi = _mm256_shuffle_ps::<0b11_10_11_10>(x, v);
            let p = state.as_mut_ptr().add(i).cast::<f32>();
            _mm256_storeu_ps(p, _mm256_permute2f128_ps::<0x20>(lo, hi));
            _mm256_storeu_ps(p.add(8), _mm256_permute2f128_ps::<0x31>(lo, hi));
        }
    )
}

/// [`crate::integrator::kick_drift_all`] for a `Vec3A` model, two masses (their four lanes
/// each, the padding lane computed as `glam` computes it) at a time. Returns whether every
/// state is finite (its three coordinates, as [`Vec3A::is_finite`]).
///
/// # Safety
/// AVX is available; `force`, `inv_mass` and `fresh` are at least as long as `state`.
#[target_feature(enable = "avx")]
pub(crate) unsafe fn kick_drift_3d(
    state: &mut [State<Vec3A>],
    force: &[Vec3A],
    inv_mass: &[f32],
    fresh: &[bool],
    h: f32,
    half_start: bool,
) -> bool {
    // The padding lanes (3 and 7) are not coordinates: `is_finite` leaves them out.
    kick_drift_loop!(
        (state, force, inv_mass, fresh, h, half_start),
        2,
        0b1000_1000,
        |i| {
            let [x, v] = pair_states(state, i);
            let f = _mm256_loadu_ps(force.as_ptr().add(i).cast::<f32>());
            let (w0, w1) = (*inv_mass.get_unchecked(i), *inv_mass.get_unchecked(i + 1));
            [x, v, f, _mm256_set_m128(_mm_set1_ps(w1), _mm_set1_ps(w0))]
        },
        |x, v| {
            let p = state.as_mut_ptr().add(i).cast::<f32>();
            _mm256_storeu_ps(p, _mm256_permute2f128_ps::<0x20>(x, v));
            _mm256_storeu_ps(p.add(8), _mm256_permute2f128_ps::<0x31>(x, v));
        }
    )
}

/// The forces gravity alone starts an `f32` model's masses at, eight at a time: the bits of
/// [`weight`] mass by mass.
///
/// # Safety
/// AVX is available; `mass`, `inv_mass` and `groups` are at least as long as `force`.
#[target_feature(enable = "avx")]
pub(crate) unsafe fn weigh_1d(
    force: &mut [f32],
    mass: &[f32],
    inv_mass: &[f32],
    groups: &[u32],
    g: f32,
    mask: u32,
) {
    let n = force.len();
    let whole = n / WIDTH * WIDTH;
    let (gravity, groups_mask) = (_mm256_set1_ps(g), _mm_set1_epi32(mask as i32));
    for i in (0..whole).step_by(WIDTH) {
        // SAFETY: masses `i .. i + 8` are in every table (the caller's contract).
        unsafe {
            let m = _mm256_loadu_ps(mass.as_ptr().add(i));
            let w = _mm256_loadu_ps(inv_mass.as_ptr().add(i));
            let g = groups.as_ptr().add(i);
            let out = _mm256_set_m128(outside(g.add(4), groups_mask), outside(g, groups_mask));
            _mm256_storeu_ps(force.as_mut_ptr().add(i), weight_lanes(gravity, m, w, out));
        }
    }
    for j in whole..n {
        force[j] = weight(g, mass[j], inv_mass[j], groups[j], mask);
    }
}

/// The forces gravity alone starts a `Vec2` model's masses at, four at a time: the bits of
/// [`weight`] mass by mass.
///
/// # Safety
/// AVX is available; `mass`, `inv_mass` and `groups` are at least as long as `force`.
#[target_feature(enable = "avx")]
pub(crate) unsafe fn weigh_2d(
    force: &mut [Vec2],
    mass: &[f32],
    inv_mass: &[f32],
    groups: &[u32],
    g: Vec2,
    mask: u32,
) {
    const MASSES: usize = WIDTH / 2;
    let n = force.len();
    let whole = n / MASSES * MASSES;
    let gravity = _mm256_setr_ps(g.x, g.y, g.x, g.y, g.x, g.y, g.x, g.y);
    let groups_mask = _mm_set1_epi32(mask as i32);
    for i in (0..whole).step_by(MASSES) {
        // SAFETY: masses `i .. i + 4` are in every table (the caller's contract).
        unsafe {
            let m = doubled(_mm_loadu_ps(mass.as_ptr().add(i)));
            let w = doubled(_mm_loadu_ps(inv_mass.as_ptr().add(i)));
            let out = doubled(outside(groups.as_ptr().add(i), groups_mask));
            let f = weight_lanes(gravity, m, w, out);
            _mm256_storeu_ps(force.as_mut_ptr().add(i).cast::<f32>(), f);
        }
    }
    for j in whole..n {
        force[j] = weight(g, mass[j], inv_mass[j], groups[j], mask);
    }
}

/// The energy pass's factors of eight masses' lanes (`m`, `w` and `outside` a lane each):
/// `m / 2` where the mass is mobile and `+0` elsewhere, for `v_c²`; `m` where gravity acts on
/// it too and `+0` elsewhere, for `g_c x_c` (as [`crate::energy`]'s sums mass by mass).
#[inline]
#[target_feature(enable = "avx")]
fn energy_factors(m: __m256, w: __m256, outside: __m256) -> [__m256; 2] {
    let mobile = _mm256_cmp_ps::<_CMP_GT_OQ>(w, _mm256_setzero_ps());
    let feels = _mm256_andnot_ps(outside, mobile);
    let half = _mm256_mul_ps(_mm256_set1_ps(0.5), m);
    [_mm256_and_ps(mobile, half), _mm256_and_ps(feels, m)]
}

/// The energy pass's sums, a lane each: `t + v_c² k` and `u − g_c x_c p` (`k`, `p`: the
/// lane's [`energy_factors`]).
#[inline]
#[target_feature(enable = "avx")]
fn energy_lanes(lanes: [__m256; 4], g: __m256, [t, u]: [__m256; 2]) -> [__m256; 2] {
    let [x, v, kinetic, potential] = lanes;
    [
        _mm256_add_ps(t, _mm256_mul_ps(_mm256_mul_ps(v, v), kinetic)),
        _mm256_sub_ps(u, _mm256_mul_ps(_mm256_mul_ps(g, x), potential)),
    ]
}

/// Two registers of sums into their lanes.
#[inline]
#[target_feature(enable = "avx")]
fn stored([t, u]: [__m256; 2]) -> [[f32; WIDTH]; 2] {
    let mut lanes = [[0.0_f32; WIDTH]; 2];
    // SAFETY: two registers into two arrays of eight lanes.
    unsafe {
        _mm256_storeu_ps(lanes[0].as_mut_ptr(), t);
        _mm256_storeu_ps(lanes[1].as_mut_ptr(), u);
    }
    lanes
}

/// Whether each of eight masses' `groups` miss `mask`, a lane each.
///
/// # Safety
/// `groups` points at eight groups.
#[inline]
#[target_feature(enable = "avx")]
pub(super) unsafe fn outside_eight(groups: *const u32, mask: __m128i) -> __m256 {
    // SAFETY: the caller's contract.
    unsafe { _mm256_set_m128(outside(groups.add(4), mask), outside(groups, mask)) }
}

/// The energy pass's sums of a block of an `f32` model, eight masses a register (a mass a
/// lane): the lanes, and the masses summed (the tail is the caller's).
///
/// # Safety
/// AVX is available; `mass`, `inv_mass` and `groups` are at least as long as `state`.
#[target_feature(enable = "avx")]
pub(crate) unsafe fn energy_1d(
    state: &[State<f32>],
    mass: &[f32],
    inv_mass: &[f32],
    groups: &[u32],
    g: f32,
    mask: u32,
) -> ([[f32; WIDTH]; 2], usize) {
    let whole = state.len() / WIDTH * WIDTH;
    let (g, groups_mask) = (_mm256_set1_ps(g), _mm_set1_epi32(mask as i32));
    let mut sums = [_mm256_setzero_ps(); 2];
    for i in (0..whole).step_by(WIDTH) {
        // SAFETY: masses `i .. i + 8` are in every table (the caller's contract).
        unsafe {
            let [x, v] = eight_states(state, i);
            let m = _mm256_loadu_ps(mass.as_ptr().add(i));
            let w = _mm256_loadu_ps(inv_mass.as_ptr().add(i));
            let [k, p] = energy_factors(m, w, outside_eight(groups.as_ptr().add(i), groups_mask));
            sums = energy_lanes([x, v, k, p], g, sums);
        }
    }
    (stored(sums), whole)
}

/// The energy pass's sums of a block of a `Vec2` model, four masses a register (a coordinate
/// a lane): the lanes, and the masses summed (the tail is the caller's).
///
/// # Safety
/// AVX is available; `mass`, `inv_mass` and `groups` are at least as long as `state`.
#[target_feature(enable = "avx")]
pub(crate) unsafe fn energy_2d(
    state: &[State<Vec2>],
    mass: &[f32],
    inv_mass: &[f32],
    groups: &[u32],
    g: Vec2,
    mask: u32,
) -> ([[f32; WIDTH]; 2], usize) {
    const MASSES: usize = WIDTH / 2;
    let whole = state.len() / MASSES * MASSES;
    let g = _mm256_setr_ps(g.x, g.y, g.x, g.y, g.x, g.y, g.x, g.y);
    let groups_mask = _mm_set1_epi32(mask as i32);
    let mut sums = [_mm256_setzero_ps(); 2];
    for i in (0..whole).step_by(MASSES) {
        // SAFETY: masses `i .. i + 4` are in every table (the caller's contract).
        unsafe {
            let p = state.as_ptr().add(i).cast::<f32>();
            // As the kick and drift load them: [x0 y0 x1 y1 | x2 y2 x3 y3] and the velocities.
            let (s0, s1) = (_mm256_loadu_ps(p), _mm256_loadu_ps(p.add(8)));
            let lo = _mm256_permute2f128_ps::<0x20>(s0, s1);
            let hi = _mm256_permute2f128_ps::<0x31>(s0, s1);
            let x = _mm256_shuffle_ps::<0b01_00_01_00>(lo, hi);
            let v = _mm256_shuffle_ps::<0b11_10_11_10>(lo, hi);
            let m = doubled(_mm_loadu_ps(mass.as_ptr().add(i)));
            let w = doubled(_mm_loadu_ps(inv_mass.as_ptr().add(i)));
            let out = doubled(outside(groups.as_ptr().add(i), groups_mask));
            let [k, p] = energy_factors(m, w, out);
            sums = energy_lanes([x, v, k, p], g, sums);
        }
    }
    (stored(sums), whole)
}

/// Eight masses' values (a lane each) as four registers of two masses, each value over its
/// mass's four lanes: register `q` holds masses `2q` and `2q + 1`.
#[inline]
#[target_feature(enable = "avx")]
fn pairs(a: __m256) -> [__m256; 4] {
    let (low, high) = (
        _mm256_permute2f128_ps::<0x00>(a, a),
        _mm256_permute2f128_ps::<0x11>(a, a),
    );
    let first = _mm256_setr_epi32(0, 0, 0, 0, 1, 1, 1, 1);
    let second = _mm256_setr_epi32(2, 2, 2, 2, 3, 3, 3, 3);
    [
        _mm256_permutevar_ps(low, first),
        _mm256_permutevar_ps(low, second),
        _mm256_permutevar_ps(high, first),
        _mm256_permutevar_ps(high, second),
    ]
}

/// The positions and the velocities of the two `Vec3A` masses from `j`: `[x_j | x_j+1]` and
/// `[v_j | v_j+1]`.
///
/// # Safety
/// `j + 2 <= state.len()`.
#[inline]
#[target_feature(enable = "avx")]
unsafe fn pair_states(state: &[State<Vec3A>], j: usize) -> [__m256; 2] {
    // SAFETY: the caller's contract.
    unsafe {
        let s = state.as_ptr().add(j).cast::<f32>();
        let (s0, s1) = (_mm256_loadu_ps(s), _mm256_loadu_ps(s.add(8)));
        [
            _mm256_permute2f128_ps::<0x20>(s0, s1),
            _mm256_permute2f128_ps::<0x31>(s0, s1),
        ]
    }
}

/// A `Vec3A` in both halves of a register, its padding lane 0 (summed as glam sums it, and
/// left out with it).
#[inline]
#[target_feature(enable = "avx")]
fn doubled_3d(v: Vec3A) -> __m256 {
    let v = _mm_setr_ps(v.x, v.y, v.z, 0.0);
    _mm256_set_m128(v, v)
}

/// The energy pass's sums of a block of a `Vec3A` model, two masses a register (their four
/// lanes each): the lanes, and the masses summed (the tail is the caller's). The factors are
/// found eight masses at a time, then spread over each pair's lanes.
///
/// # Safety
/// AVX is available; `mass`, `inv_mass` and `groups` are at least as long as `state`.
#[target_feature(enable = "avx")]
pub(crate) unsafe fn energy_3d(
    state: &[State<Vec3A>],
    mass: &[f32],
    inv_mass: &[f32],
    groups: &[u32],
    g: Vec3A,
    mask: u32,
) -> ([[f32; WIDTH]; 2], usize) {
    let whole = state.len() / WIDTH * WIDTH;
    let (g, groups_mask) = (doubled_3d(g), _mm_set1_epi32(mask as i32));
    let mut sums = [_mm256_setzero_ps(); 2];
    for i in (0..whole).step_by(WIDTH) {
        // SAFETY: masses `i .. i + 8` are in every table (the caller's contract).
        unsafe {
            let m = _mm256_loadu_ps(mass.as_ptr().add(i));
            let w = _mm256_loadu_ps(inv_mass.as_ptr().add(i));
            let out = outside_eight(groups.as_ptr().add(i), groups_mask);
            let [k, p] = energy_factors(m, w, out);
            let (k, p) = (pairs(k), pairs(p));
            for q in 0..4 {
                let [x, v] = pair_states(state, i + 2 * q);
                sums = energy_lanes([x, v, k[q], p[q]], g, sums);
            }
        }
    }
    (stored(sums), whole)
}

/// The work terms of eight lanes ([`crate::energy::work_of`], a coordinate's product each):
/// `F' (v + F' (h / 2) w)` with `F' = F − g m` where gravity acts on the mass (not
/// `outside`), `+0` where the mass is fixed.
#[inline]
#[target_feature(enable = "avx")]
fn work_lanes([v, f, m, w, outside]: [__m256; 5], g: __m256, half_h: __m256) -> __m256 {
    let mobile = _mm256_cmp_ps::<_CMP_GT_OQ>(w, _mm256_setzero_ps());
    let f = _mm256_blendv_ps(_mm256_sub_ps(f, _mm256_mul_ps(g, m)), f, outside);
    let v = _mm256_add_ps(v, _mm256_mul_ps(f, _mm256_mul_ps(half_h, w)));
    _mm256_and_ps(mobile, _mm256_mul_ps(f, v))
}

/// [`crate::energy::find_works`] for an `f32` model, eight masses at a time: the masses done
/// (the tail is the caller's).
///
/// # Safety
/// AVX is available; `state`, `force`, `mass`, `inv_mass` and `groups` are at least as long as
/// `out`.
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx")]
pub(crate) unsafe fn works_1d(
    out: &mut [f32],
    state: &[State<f32>],
    force: &[f32],
    mass: &[f32],
    inv_mass: &[f32],
    groups: &[u32],
    (g, mask): (f32, u32),
    h: f32,
) -> usize {
    let whole = out.len() / WIDTH * WIDTH;
    let (g, half_h) = (_mm256_set1_ps(g), _mm256_set1_ps(0.5 * h));
    let groups_mask = _mm_set1_epi32(mask as i32);
    for i in (0..whole).step_by(WIDTH) {
        // SAFETY: masses `i .. i + 8` are in every table (the caller's contract).
        unsafe {
            let [_, v] = eight_states(state, i);
            let f = _mm256_loadu_ps(force.as_ptr().add(i));
            let m = _mm256_loadu_ps(mass.as_ptr().add(i));
            let w = _mm256_loadu_ps(inv_mass.as_ptr().add(i));
            let outside = outside_eight(groups.as_ptr().add(i), groups_mask);
            let work = work_lanes([v, f, m, w, outside], g, half_h);
            _mm256_storeu_ps(out.as_mut_ptr().add(i), work);
        }
    }
    whole
}

/// [`crate::energy::find_works`] for a `Vec2` model, four masses at a time (`x + y`, as
/// `Vec2::dot`): the masses done (the tail is the caller's).
///
/// # Safety
/// AVX is available; `state`, `force`, `mass`, `inv_mass` and `groups` are at least as long as
/// `out`.
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx")]
pub(crate) unsafe fn works_2d(
    out: &mut [f32],
    state: &[State<Vec2>],
    force: &[Vec2],
    mass: &[f32],
    inv_mass: &[f32],
    groups: &[u32],
    (g, mask): (Vec2, u32),
    h: f32,
) -> usize {
    const MASSES: usize = WIDTH / 2;
    let whole = out.len() / MASSES * MASSES;
    let g = _mm256_setr_ps(g.x, g.y, g.x, g.y, g.x, g.y, g.x, g.y);
    let (half_h, groups_mask) = (_mm256_set1_ps(0.5 * h), _mm_set1_epi32(mask as i32));
    for i in (0..whole).step_by(MASSES) {
        // SAFETY: masses `i .. i + 4` are in every table (the caller's contract).
        unsafe {
            let p = state.as_ptr().add(i).cast::<f32>();
            // [v0 v1 | v2 v3], as the kick and drift load them.
            let (s0, s1) = (_mm256_loadu_ps(p), _mm256_loadu_ps(p.add(8)));
            let lo = _mm256_permute2f128_ps::<0x20>(s0, s1);
            let hi = _mm256_permute2f128_ps::<0x31>(s0, s1);
            let v = _mm256_shuffle_ps::<0b11_10_11_10>(lo, hi);
            let f = _mm256_loadu_ps(force.as_ptr().add(i).cast::<f32>());
            let m = doubled(_mm_loadu_ps(mass.as_ptr().add(i)));
            let w = doubled(_mm_loadu_ps(inv_mass.as_ptr().add(i)));
            let outside = doubled(outside(groups.as_ptr().add(i), groups_mask));
            let products = work_lanes([v, f, m, w, outside], g, half_h);
            // [x0+y0 x1+y1 . . | x2+y2 x3+y3 . .], then the four in order.
            let sums = _mm256_hadd_ps(products, products);
            let four = _mm_unpacklo_pd(
                _mm_castps_pd(_mm256_castps256_ps128(sums)),
                _mm_castps_pd(_mm256_extractf128_ps::<1>(sums)),
            );
            _mm_storeu_ps(out.as_mut_ptr().add(i), _mm_castpd_ps(four));
        }
    }
    whole
}

/// [`crate::energy::find_works`] for a `Vec3A` model, two masses a register (`(x + y) + z`, as
/// `Vec3A::dot`), their factors found eight masses at a time: the masses done (the tail is
/// the caller's).
///
/// # Safety
/// AVX is available; `state`, `force`, `mass`, `inv_mass` and `groups` are at least as long as
/// `out`.
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx")]
pub(crate) unsafe fn works_3d(
    out: &mut [f32],
    state: &[State<Vec3A>],
    force: &[Vec3A],
    mass: &[f32],
    inv_mass: &[f32],
    groups: &[u32],
    (g, mask): (Vec3A, u32),
    h: f32,
) -> usize {
    let whole = out.len() / WIDTH * WIDTH;
    let (g, half_h) = (doubled_3d(g), _mm256_set1_ps(0.5 * h));
    let groups_mask = _mm_set1_epi32(mask as i32);
    for i in (0..whole).step_by(WIDTH) {
        // SAFETY: masses `i .. i + 8` are in every table (the caller's contract).
        unsafe {
            let m = pairs(_mm256_loadu_ps(mass.as_ptr().add(i)));
            let w = pairs(_mm256_loadu_ps(inv_mass.as_ptr().add(i)));
            let outside = pairs(outside_eight(groups.as_ptr().add(i), groups_mask));
            for q in 0..4 {
                let j = i + 2 * q;
                let [_, v] = pair_states(state, j);
                let f = _mm256_loadu_ps(force.as_ptr().add(j).cast::<f32>());
                let p = work_lanes([v, f, m[q], w[q], outside[q]], g, half_h);
                // (x + y) + z in each mass's first lane.
                let xy = _mm256_add_ps(p, _mm256_permute_ps::<0b01_01_01_01>(p));
                let xyz = _mm256_add_ps(xy, _mm256_permute_ps::<0b10_10_10_10>(p));
                *out.get_unchecked_mut(j) = _mm256_cvtss_f32(xyz);
                *out.get_unchecked_mut(j + 1) = _mm_cvtss_f32(_mm256_extractf128_ps::<1>(xyz));
            }
        }
    }
    whole
}

#[cfg(test)]
mod tests {
    use super::super::tests::numbers;
    use glam::{Vec2, Vec3A};

    use crate::integrator::kick_drift;
    use crate::macro_links::weight;
    use crate::model::State;
    use crate::vector::Vector;

    /// An eight-lane update: `(state, force, inv_mass, fresh, h, half_start)`.
    type Update<V> = unsafe fn(&mut [State<V>], &[V], &[f32], &[bool], f32, bool) -> bool;
    /// An eight-lane weighing: `(force, mass, inv_mass, groups, g, mask)`.
    type Weigh<V> = unsafe fn(&mut [V], &[f32], &[f32], &[u32], V, u32);

    /// The bits of every coordinate of `v`.
    fn bits<V: Vector>(v: &[V]) -> Vec<u32> {
        v.iter()
            .flat_map(|v| (0..V::DIM).map(move |c| v.coord(c).to_bits()))
            .collect()
    }

    /// The eight-lane update, `wide`, gives the mass-by-mass update's bits: mobile masses and
    /// fixed points, velocities kicked to below the flush, masses that restart LeapFrog with a
    /// half kick, a tail; and it reports a non-finite state wherever it is.
    fn the_update_gives_the_mass_by_mass_bits<V: Vector>(
        wide: Update<V>,
        pick: impl Fn(&mut dyn FnMut() -> f32) -> V,
    ) {
        let mut r = numbers(5);
        let n = 1_005;
        let h = 1e-3;
        let start: Vec<State<V>> = (0..n)
            .map(|i| State {
                position: pick(&mut r) * 10.0,
                // Every 13th velocity is left by its kick below `TINY`, and flushed.
                velocity: if i % 13 == 0 {
                    V::from_vec3(glam::Vec3::splat(1e-31))
                } else {
                    pick(&mut r)
                },
            })
            .collect();
        let force: Vec<V> = (0..n)
            .map(|i| {
                if i % 13 == 0 {
                    V::ZERO
                } else {
                    pick(&mut r) * 100.0
                }
            })
            .collect();
        let inv_mass: Vec<f32> = (0..n)
            .map(|i| if i % 7 == 0 { 0.0 } else { 0.5 + r() })
            .collect();
        let states = |s: &[State<V>]| -> Vec<u32> {
            let (x, v): (Vec<V>, Vec<V>) = s.iter().map(|s| (s.position, s.velocity)).unzip();
            [bits(&x), bits(&v)].concat()
        };
        for (half_start, fresh_every) in [(true, 50), (false, 50), (true, usize::MAX)] {
            let fresh: Vec<bool> = (0..n).map(|i| i % fresh_every == 3).collect();
            for broken in [None, Some(998), Some(300)] {
                let mut force = force.clone();
                if let Some(i) = broken {
                    force[i] = V::from_vec3(glam::Vec3::splat(f32::NAN));
                }
                let mut one_by_one = start.clone();
                let expected = one_by_one.iter_mut().enumerate().fold(true, |ok, (i, s)| {
                    kick_drift(s, force[i], inv_mass[i], fresh[i], h, half_start) & ok
                });
                let mut lanes = start.clone();
                // SAFETY: AVX checked by the caller; the rows have one length.
                let finite = unsafe { wide(&mut lanes, &force, &inv_mass, &fresh, h, half_start) };
                assert_eq!(
                    states(&lanes),
                    states(&one_by_one),
                    "{half_start} {broken:?}"
                );
                assert_eq!(finite, expected);
                assert_eq!(finite, broken.is_none_or(|i| inv_mass[i] == 0.0));
                if broken.is_none() {
                    let flushed = start.iter().zip(&one_by_one);
                    let flushed =
                        flushed.filter(|(s, e)| s.velocity != V::ZERO && e.velocity == V::ZERO);
                    assert!(flushed.count() > 50, "velocities flushed to zero");
                }
            }
        }
    }

    #[test]
    fn the_1d_update_gives_the_mass_by_mass_bits() {
        if super::super::available() {
            the_update_gives_the_mass_by_mass_bits::<f32>(super::kick_drift_1d, |r| r() - 0.5);
        }
    }

    #[test]
    fn the_2d_update_gives_the_mass_by_mass_bits() {
        if super::super::available() {
            the_update_gives_the_mass_by_mass_bits::<Vec2>(super::kick_drift_2d, |r| {
                Vec2::new(r() - 0.5, r() - 0.5)
            });
        }
    }

    /// Gravity's starting forces eight lanes at a time, `wide`, are the mass-by-mass weights:
    /// mobile masses in and out of gravity's groups (group 31 among them, whose bit is a
    /// float's sign), fixed points, a `−0` weight (`0 + (−0)` is `+0`), a tail.
    fn the_weights_are_those_mass_by_mass<V: Vector>(wide: Weigh<V>, down: V) {
        let mut r = numbers(3);
        let n = 803;
        let mass: Vec<f32> = (0..n)
            .map(|i| if i == 9 { 0.0 } else { 0.1 + r() })
            .collect();
        let inv_mass: Vec<f32> = (0..n).map(|i| if i % 6 == 0 { 0.0 } else { 1.0 }).collect();
        let groups: Vec<u32> = (0..n).map(|i| [1, 2, 1 << 31, 5, 1, 3, 2][i % 7]).collect();
        let cases = [
            (down * 9.81, 1),
            (down * 9.81, 1 << 31),
            (down * 0.0, u32::MAX),
            (down * -3.5, 0),
        ];
        for (g, mask) in cases {
            let expected: Vec<V> = (0..n)
                .map(|i| weight(g, mass[i], inv_mass[i], groups[i], mask))
                .collect();
            let mut force = vec![down * 7.0; n];
            // SAFETY: AVX checked by the caller; the rows have one length.
            unsafe { wide(&mut force, &mass, &inv_mass, &groups, g, mask) };
            assert_eq!(bits(&force), bits(&expected), "g {g:?}, groups {mask:#x}");
            let felt = force.iter().filter(|&&f| f != V::ZERO).count();
            assert_eq!(felt > 0, g != V::ZERO && mask != 0, "{felt} masses weighed");
        }
    }

    #[test]
    fn the_3d_update_gives_the_mass_by_mass_bits() {
        if super::super::available() {
            the_update_gives_the_mass_by_mass_bits::<Vec3A>(super::kick_drift_3d, |r| {
                Vec3A::new(r() - 0.5, r() - 0.5, r() - 0.5)
            });
        }
    }

    /// A `Vec3A`'s padding lane is not a coordinate: a state finite in its three is finite,
    /// whatever its padding holds (`Vec3A::is_finite`).
    #[test]
    fn the_3d_update_ignores_the_padding_lane() {
        use core::arch::x86_64::_mm_set_ps;
        if !super::super::available() {
            return;
        }
        let n = 10;
        // SAFETY: SSE is part of x86_64.
        let padded = |x: f32| Vec3A::from(unsafe { _mm_set_ps(f32::NAN, x, -x, 0.5 * x) });
        let mut state: Vec<State<Vec3A>> = (0..n)
            .map(|i| State {
                position: padded(i as f32),
                velocity: padded(0.1),
            })
            .collect();
        let force = vec![padded(1.0); n];
        let (inv_mass, fresh) = (vec![1.0; n], vec![false; n]);
        let mut one_by_one = state.clone();
        let expected = one_by_one.iter_mut().enumerate().fold(true, |ok, (i, s)| {
            kick_drift(s, force[i], inv_mass[i], fresh[i], 1e-3, true) & ok
        });
        // SAFETY: AVX checked above; the rows have one length.
        let finite =
            unsafe { super::kick_drift_3d(&mut state, &force, &inv_mass, &fresh, 1e-3, true) };
        assert!(expected && finite, "finite in x, y and z");
        let (x, v): (Vec<Vec3A>, Vec<Vec3A>) =
            state.iter().map(|s| (s.position, s.velocity)).unzip();
        let (ex, ev): (Vec<Vec3A>, Vec<Vec3A>) =
            one_by_one.iter().map(|s| (s.position, s.velocity)).unzip();
        assert_eq!([bits(&x), bits(&v)], [bits(&ex), bits(&ev)]);
    }

    #[test]
    fn the_1d_weights_are_those_mass_by_mass() {
        if super::super::available() {
            the_weights_are_those_mass_by_mass::<f32>(super::weigh_1d, -1.0);
        }
    }

    #[test]
    fn the_2d_weights_are_those_mass_by_mass() {
        if super::super::available() {
            the_weights_are_those_mass_by_mass::<Vec2>(super::weigh_2d, Vec2::new(0.6, -0.8));
        }
    }
}
