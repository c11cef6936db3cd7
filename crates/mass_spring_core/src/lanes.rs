//! Four lanes of `f32` at once: the one operation of the link kernel worth a SIMD register,
//! `s = k (d − l0) / d` with `d = √(d²)`, for four links.
//!
//! A link's vector arithmetic is a few adds and multiplies on two or three coordinates; its
//! square root and division go to the one divider unit and bound the naive loop (one link per
//! `sqrtss` + `divss`). Four links share one `sqrtps` + `divps` here. Every operation is an IEEE
//! one, rounded exactly, with no fused multiply-add, so the SSE path and the scalar fallback give
//! the same bits on every machine (tested below): a model's result never depends on which path
//! ran.
//!
//! The contact grid's test of four candidates against one particle (`|Δ|² < (r + r_m)²`,
//! [`touching_lanes`]) is the other: its neighbours lie side by side in the sorted tables, and
//! four compares and one mask replace four branches the processor cannot predict. So is the
//! cell of four coordinates ([`cells_of_four`]), which baseline x86-64 has no scalar `floor`
//! or integer `min` for.

/// Lanes processed together.
pub const LANES: usize = 4;

/// `s[j] = k[j] (d[j] − l0[j]) / d[j]` for the four links of a group, where `d[j]` is
/// `√x[j]` when `SQRT` (`x` the squared lengths, 2D and 3D) or `x[j]` itself (1D, `x = |Δ|`).
/// `x` must be `> 0` (the caller handles coincident ends).
#[inline(always)]
pub fn tension_over_length<const SQRT: bool>(
    x: [f32; LANES],
    k: &[f32],
    l0: &[f32],
) -> [f32; LANES] {
    #[cfg(target_arch = "x86_64")]
    {
        sse::tension_over_length::<SQRT>(x, k, l0)
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        scalar_tension_over_length::<SQRT>(x, k, l0)
    }
}

/// The scalar definition the SIMD path must match bit for bit.
#[inline(always)]
pub fn scalar_tension_over_length<const SQRT: bool>(
    x: [f32; LANES],
    k: &[f32],
    l0: &[f32],
) -> [f32; LANES] {
    core::array::from_fn(|j| {
        let d = if SQRT { x[j].sqrt() } else { x[j] };
        k[j] * (d - l0[j]) / d
    })
}

/// The lanes `j` of four candidates `m + j` that touch a particle at `x` of radius `r`, as the
/// bits of a mask: `Δ = x_m − x`, `|Δ|² = (Δx² + Δy²) + Δz²` is not `≥ (r + r_m)²` (a NaN
/// distance touches, as in the scalar test it replaces). `columns` holds `DIM` tables of
/// coordinates, `stride` floats apart; `radius` the radii.
///
/// # Safety
/// The four floats from `m` are readable in `radius` and in each of the `DIM` tables.
#[inline(always)]
pub unsafe fn touching_lanes<const DIM: usize>(
    columns: *const f32,
    stride: usize,
    radius: *const f32,
    m: usize,
    x: [f32; 3],
    r: f32,
) -> u32 {
    // SAFETY: the caller's contract.
    unsafe {
        #[cfg(target_arch = "x86_64")]
        {
            sse::touching_lanes::<DIM>(columns, stride, radius, m, x, r)
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            scalar_touching_lanes::<DIM>(columns, stride, radius, m, x, r)
        }
    }
}

/// The scalar definition [`touching_lanes`] must match bit for bit.
///
/// # Safety
/// As [`touching_lanes`].
#[inline(always)]
pub unsafe fn scalar_touching_lanes<const DIM: usize>(
    columns: *const f32,
    stride: usize,
    radius: *const f32,
    m: usize,
    x: [f32; 3],
    r: f32,
) -> u32 {
    let mut bits = 0;
    for j in 0..LANES {
        // SAFETY: the caller's contract.
        let (d2, reach) = unsafe {
            let d2 = (0..DIM)
                .map(|c| {
                    let d = *columns.add(c * stride + m + j) - x[c];
                    d * d
                })
                .reduce(|s, t| s + t)
                .unwrap_or(0.0);
            (d2, r + *radius.add(m + j))
        };
        // `!(≥)` rather than `<`: NaN touches.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        let touches = !(d2 >= reach * reach);
        bits |= u32::from(touches) << j;
    }
    bits
}

/// The largest cell coordinate, either side of zero: far-away masses share the extreme cells
/// (still correct, only slower), and keys computed from cells cannot overflow.
pub const CELL_LIMIT: i32 = 1 << 28;

/// The cell coordinate of `x` for cells `1 / inv_cell` wide: `⌊x · inv_cell⌋`, clamped to
/// `±CELL_LIMIT` (NaN gives 0).
#[inline]
pub fn cell_coordinate(x: f32, inv_cell: f32) -> i32 {
    // `x.floor() as i32` without the library call `floor` is on x86-64 without SSE4.1:
    // truncation (`as` saturates, NaN gives 0), one less for negative non-integers.
    let y = x * inv_cell;
    let t = y as i32;
    t.saturating_sub(i32::from(y < t as f32))
        .clamp(-CELL_LIMIT, CELL_LIMIT)
}

/// [`cell_coordinate`] of four coordinates at once, the same bits.
#[inline(always)]
pub fn cells_of_four(x: [f32; LANES], inv_cell: f32) -> [i32; LANES] {
    #[cfg(target_arch = "x86_64")]
    {
        sse::cells_of_four(x, inv_cell)
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        x.map(|x| cell_coordinate(x, inv_cell))
    }
}

#[cfg(target_arch = "x86_64")]
mod sse {
    use super::{CELL_LIMIT, LANES};
    use core::arch::x86_64::*;

    /// SSE2 [`super::cells_of_four`]: NaN to 0, then clamped in floating point (exact: the
    /// limits are integers, and the floor of a value within them is within them), truncated,
    /// and one less where the truncation rounded up.
    #[inline(always)]
    pub fn cells_of_four(x: [f32; LANES], inv_cell: f32) -> [i32; LANES] {
        let mut out = [0; LANES];
        // SAFETY: SSE2 is always present on x86_64; the load and the store are of the four
        // lanes of `x` and `out`.
        unsafe {
            let y = _mm_mul_ps(_mm_loadu_ps(x.as_ptr()), _mm_set1_ps(inv_cell));
            let y = _mm_and_ps(y, _mm_cmpord_ps(y, y));
            let limit = CELL_LIMIT as f32;
            let y = _mm_min_ps(_mm_max_ps(y, _mm_set1_ps(-limit)), _mm_set1_ps(limit));
            let t = _mm_cvttps_epi32(y);
            // The compare's all-ones lanes are −1.
            let above = _mm_castps_si128(_mm_cmplt_ps(y, _mm_cvtepi32_ps(t)));
            _mm_storeu_si128(out.as_mut_ptr().cast(), _mm_add_epi32(t, above));
        }
        out
    }

    /// SSE2 [`super::touching_lanes`].
    ///
    /// # Safety
    /// As [`super::touching_lanes`].
    #[inline(always)]
    pub unsafe fn touching_lanes<const DIM: usize>(
        columns: *const f32,
        stride: usize,
        radius: *const f32,
        m: usize,
        x: [f32; 3],
        r: f32,
    ) -> u32 {
        // SAFETY: SSE2 is always present on x86_64; the loads read the four floats from `m`
        // of each table (the caller's contract).
        unsafe {
            let delta = |c: usize| {
                let d = _mm_sub_ps(_mm_loadu_ps(columns.add(c * stride + m)), _mm_set1_ps(x[c]));
                _mm_mul_ps(d, d)
            };
            let mut d2 = delta(0);
            for c in 1..DIM {
                d2 = _mm_add_ps(d2, delta(c));
            }
            let reach = _mm_add_ps(_mm_set1_ps(r), _mm_loadu_ps(radius.add(m)));
            _mm_movemask_ps(_mm_cmpnge_ps(d2, _mm_mul_ps(reach, reach))) as u32
        }
    }

    /// SSE2 is part of the x86_64 baseline: no runtime detection needed.
    #[inline(always)]
    pub fn tension_over_length<const SQRT: bool>(
        x: [f32; LANES],
        k: &[f32],
        l0: &[f32],
    ) -> [f32; LANES] {
        assert!(k.len() >= LANES && l0.len() >= LANES);
        let mut out = [0.0; LANES];
        // SAFETY: SSE2 is always present on x86_64; the loads read LANES floats of slices
        // checked above, the store writes the LANES floats of `out`.
        unsafe {
            let x = _mm_loadu_ps(x.as_ptr());
            let d = if SQRT { _mm_sqrt_ps(x) } else { x };
            let stretch = _mm_sub_ps(d, _mm_loadu_ps(l0.as_ptr()));
            let s = _mm_div_ps(_mm_mul_ps(_mm_loadu_ps(k.as_ptr()), stretch), d);
            _mm_storeu_ps(out.as_mut_ptr(), s);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The four-lane cells and the one-coordinate definition agree, over values around cell
    /// boundaries, negative and positive, past the limits, infinite and NaN.
    #[test]
    fn cells_of_four_and_cell_coordinate_agree() {
        let mut seed = 0x1234_5678_u32;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            seed
        };
        let special = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            -1e-7,
            2.5,
            -2.5,
            3e9,
            -3e9,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            (1 << 28) as f32,
            -((1 << 28) as f32),
            1e30,
        ];
        for round in 0..50_000 {
            let mut x = [0.0; 4];
            for v in &mut x {
                let r = next();
                *v = if r % 5 == 0 {
                    special[(r / 5) as usize % special.len()]
                } else {
                    (r as i32 as f32) * 10f32.powi((r % 13) as i32 - 8)
                };
            }
            let inv = [1.0, 0.5, 3.7, 1e-3, 1e6][round % 5];
            let expected = x.map(|x| cell_coordinate(x, inv));
            assert_eq!(cells_of_four(x, inv), expected, "{x:?} {inv}");
        }
        for x in [-2.5_f32, -2.0, -1e-7, 0.0, 0.3, 1.0, 7.9, 1e6] {
            assert_eq!(cell_coordinate(x, 1.0), x.floor() as i32, "{x}");
        }
        assert_eq!(cell_coordinate(f32::NAN, 1.0), 0);
        assert_eq!(cell_coordinate(3e9, 1.0), CELL_LIMIT);
        assert_eq!(cell_coordinate(f32::NEG_INFINITY, 1.0), -CELL_LIMIT);
    }

    /// The SIMD contact test and its scalar definition agree on every lane, in 1D, 2D and 3D,
    /// over distances around the reach, far from it, zero, and NaN.
    #[test]
    fn touching_lanes_and_scalar_agree() {
        let mut seed = 0x2545_f491_u32;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            (seed % 2000) as f32 / 1000.0 - 1.0
        };
        let stride = 8;
        let mut touched = 0;
        for round in 0..20_000 {
            let mut columns = [0.0_f32; 24];
            columns.iter_mut().for_each(|c| *c = next());
            let mut radius = [0.0_f32; 8];
            radius.iter_mut().for_each(|r| *r = next().abs() * 0.5);
            if round % 7 == 0 {
                columns[round % 24] = f32::NAN;
            }
            let x = [next(), next(), next()];
            let r = next().abs() * 0.5;
            for m in 0..4 {
                let (c, rad) = (columns.as_ptr(), radius.as_ptr());
                // SAFETY: `m + 4 ≤ 8` floats in each table.
                let (simd, scalar) = unsafe {
                    (
                        [
                            touching_lanes::<1>(c, stride, rad, m, x, r),
                            touching_lanes::<2>(c, stride, rad, m, x, r),
                            touching_lanes::<3>(c, stride, rad, m, x, r),
                        ],
                        [
                            scalar_touching_lanes::<1>(c, stride, rad, m, x, r),
                            scalar_touching_lanes::<2>(c, stride, rad, m, x, r),
                            scalar_touching_lanes::<3>(c, stride, rad, m, x, r),
                        ],
                    )
                };
                assert_eq!(simd, scalar, "{columns:?} {radius:?} {x:?} {r} {m}");
                touched += simd[2].count_ones();
            }
        }
        assert!(
            touched > 10_000 && touched < 300_000,
            "both outcomes: {touched}"
        );
    }

    /// The SIMD path and the scalar definition agree to the bit, over lengths from 1e-30 to
    /// 1e30 and stiffnesses and rest lengths of every scale.
    #[test]
    fn simd_and_scalar_give_the_same_bits() {
        let mut seed = 0x9e37_79b9_u32;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            seed
        };
        let mut scale = || 10f32.powi((next() % 61) as i32 - 30) * (1.0 + (next() % 1000) as f32);
        for _ in 0..20_000 {
            let len2 = [scale(), scale(), scale(), scale()];
            let k = [scale(), scale(), scale(), scale()];
            let l0 = [scale(), 0.0, scale(), scale()];
            let simd = tension_over_length::<true>(len2, &k, &l0);
            let scalar = scalar_tension_over_length::<true>(len2, &k, &l0);
            assert_eq!(
                simd.map(f32::to_bits),
                scalar.map(f32::to_bits),
                "{len2:?} {k:?} {l0:?}"
            );
            let simd = tension_over_length::<false>(len2, &k, &l0);
            let scalar = scalar_tension_over_length::<false>(len2, &k, &l0);
            assert_eq!(
                simd.map(f32::to_bits),
                scalar.map(f32::to_bits),
                "{len2:?} {k:?} {l0:?}"
            );
        }
    }
}
