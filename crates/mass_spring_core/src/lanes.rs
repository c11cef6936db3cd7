//! Four lanes of `f32` at once: the one operation of the link kernel worth a SIMD register,
//! `s = k (d − l0) / d` with `d = √(d²)`, for four links.
//!
//! A link's vector arithmetic is a few adds and multiplies on two or three coordinates; its
//! square root and division go to the one divider unit and bound the naive loop (one link per
//! `sqrtss` + `divss`). Four links share one `sqrtps` + `divps` here. Every operation is an IEEE
//! one, rounded exactly, with no fused multiply-add, so the SSE path and the scalar fallback give
//! the same bits on every machine (tested below): a model's result never depends on which path
//! ran.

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

#[cfg(target_arch = "x86_64")]
mod sse {
    use super::LANES;
    use core::arch::x86_64::*;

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
