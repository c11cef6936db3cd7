//! The eight-lane kernel for 1D models (`f32` states: a string, a chain of masses along one
//! axis, the models of sound synthesis).
//!
//! A `State<f32>` is 8 bytes — `x` and `v` side by side — so eight consecutive states are two
//! registers, which two cross-half permutes and two shuffles split into the eight positions and
//! the eight velocities: a chain's or a run's links need no gather and no transpose. The length
//! is `|Δ|` (no square root); the rest is the 3D kernel's — `k (d − l0) / d`, `Δ s + Δv z`, the
//! viscous force alone for coincident ends — in the same order, so the forces are the bits of
//! [`crate::kernel::plain_group`] and of each link's law (tested in `kernel.rs`). The forces go
//! back eight at a time too: a run's with one load, add and store an end, a chain's shifted one
//! lane so that each mass receives `−F_{j−1}` then `+F_j`, in link order.

use core::arch::x86_64::*;
use core::ops::Range;

use super::{OctetTables, WIDTH, scatter};
use crate::model::State;

const _: () = assert!(core::mem::size_of::<State<f32>>() == 8);

/// Adds the forces of the plain links `links` (a multiple of eight long) of an `f32` model to
/// their ends, link by link in order (`+F` at end `a`, `−F` at end `b`), or, with `owned`, to
/// the ends in that range of masses only (one thread's share).
///
/// # Safety
/// As [`super::scatter_octets_3d`]: AVX is available; `links.end <= ends.len()`, `k.len()`,
/// `l0.len()`, `z.len()`; the heads are these tables'; every end of these links is below `state.len()` and the length of
/// the table behind `force`; with `owned`, no other thread writes those masses' forces, and
/// without it, none writes any.
#[target_feature(enable = "avx")]
pub(crate) unsafe fn scatter_octets_1d(
    state: &[State<f32>],
    force: *mut f32,
    t: OctetTables<'_>,
    links: Range<usize>,
    owned: Option<Range<usize>>,
) {
    // Masses `from .. from + len` are all this member's (all are, on one thread).
    let mine = |from: usize, len: usize| {
        owned
            .as_ref()
            .is_none_or(|mine| mine.start <= from && from + len <= mine.end)
    };
    // Macros, not closures: a closure would not inherit the target feature. `[Δx, Δv]` of the
    // eight links from `$l`: a chain's from the states from `a` and from `a + 1`, a run's from
    // those from `a` and from `b`, any other octet's from its sixteen states one by one.
    macro_rules! lanes {
        ($l:expr) => {
            // SAFETY: the caller's contract, for the eight links from `$l`; a chain's nine
            // masses are its links' ends, a run's sixteen too.
            unsafe {
                let head = t.head($l);
                let [a, b] = head.ends.map(|e| e as usize);
                if head.is_chain() {
                    difference(eight_states(state, a), eight_states(state, a + 1))
                } else if head.is_run() {
                    difference(eight_states(state, a), eight_states(state, b))
                } else {
                    octet_lanes(state, t.ends, $l)
                }
            }
        };
    }
    macro_rules! tension {
        ($lanes:expr, $l:expr) => {
            // SAFETY: the caller's contract, for the eight links from `$l`.
            tension($lanes[0], unsafe { t.parameters($l) })
        };
    }
    // The forces added to the ends, link by link in order; a macro, not a function, so that it
    // is inlined (`perf` found the function called once an octet).
    macro_rules! put {
        ($lanes:expr, $tension:expr, $l:expr) => {
            // SAFETY: the caller's contract, for the eight links from `$l`.
            unsafe {
                let (l, f) = ($l, forces($lanes, $tension));
                let head = t.head(l);
                let [a, b] = head.ends.map(|e| e as usize);
                if head.is_chain() && mine(a, WIDTH + 1) {
                    add_chain(force.add(a), f);
                } else if head.is_run()
                    && a.abs_diff(b) >= WIDTH
                    && mine(a, WIDTH)
                    && mine(b, WIDTH)
                {
                    // Each mass receives one force of the eight.
                    let (pa, pb) = (force.add(a), force.add(b));
                    _mm256_storeu_ps(pa, _mm256_add_ps(_mm256_loadu_ps(pa), f));
                    _mm256_storeu_ps(pb, _mm256_sub_ps(_mm256_loadu_ps(pb), f));
                } else {
                    let mut each = [0.0_f32; WIDTH];
                    _mm256_storeu_ps(each.as_mut_ptr(), f);
                    scatter(force, t.ends, l, each, &owned);
                }
            }
        };
    }
    in_pairs!(links, lanes, tension, put);
}

/// `[x, v]` of the eight masses from `a`, a register each.
///
/// # Safety
/// AVX is available; `a + 8 <= state.len()`.
#[inline]
#[target_feature(enable = "avx")]
pub(super) unsafe fn eight_states(state: &[State<f32>], a: usize) -> [__m256; 2] {
    // SAFETY: the 64 bytes of the eight states from `a` (the caller's contract).
    let (s0, s1) = unsafe {
        let p = state.as_ptr().add(a).cast::<f32>();
        (_mm256_loadu_ps(p), _mm256_loadu_ps(p.add(8)))
    };
    // [x0 v0 x1 v1 | x4 v4 x5 v5] and [x2 v2 x3 v3 | x6 v6 x7 v7].
    let lo = _mm256_permute2f128_ps::<0x20>(s0, s1);
    let hi = _mm256_permute2f128_ps::<0x31>(s0, s1);
    [
        _mm256_shuffle_ps::<0b10_00_10_00>(lo, hi),
        _mm256_shuffle_ps::<0b11_01_11_01>(lo, hi),
    ]
}

/// `[xb − xa, vb − va]`.
#[inline]
#[target_feature(enable = "avx")]
fn difference([xa, va]: [__m256; 2], [xb, vb]: [__m256; 2]) -> [__m256; 2] {
    [_mm256_sub_ps(xb, xa), _mm256_sub_ps(vb, va)]
}

/// `[Δx, Δv]` of the links `l .. l + 8` from their sixteen states, one by one (the same
/// subtractions).
///
/// # Safety
/// AVX is available; `l + 8 <= ends.len()`; every end of the eight links is below
/// `state.len()`.
#[inline]
#[target_feature(enable = "avx")]
unsafe fn octet_lanes(state: &[State<f32>], ends: &[[u32; 2]], l: usize) -> [__m256; 2] {
    let (mut dx, mut dv) = ([0.0_f32; WIDTH], [0.0_f32; WIDTH]);
    for j in 0..WIDTH {
        // SAFETY: `l + j < ends.len()`, and both ends index `state` (the caller's contract).
        unsafe {
            let [a, b] = *ends.get_unchecked(l + j);
            let (sa, sb) = (
                *state.get_unchecked(a as usize),
                *state.get_unchecked(b as usize),
            );
            dx[j] = sb.position - sa.position;
            dv[j] = sb.velocity - sa.velocity;
        }
    }
    // SAFETY: eight floats each.
    unsafe { [_mm256_loadu_ps(dx.as_ptr()), _mm256_loadu_ps(dv.as_ptr())] }
}

/// `s = k (d − l0) / d` with `d = |Δx|`, the lanes whose ends are apart (`d > 0`; coincident
/// ends have no direction: their lanes compute on 1 and keep the viscous force alone) and `z`.
#[inline]
#[target_feature(enable = "avx")]
fn tension(dx: __m256, [k, l0, z]: [__m256; 3]) -> [__m256; 3] {
    let d = _mm256_andnot_ps(_mm256_set1_ps(-0.0), dx);
    let apart = _mm256_cmp_ps::<_CMP_GT_OQ>(d, _mm256_setzero_ps());
    let d = _mm256_blendv_ps(_mm256_set1_ps(1.0), d, apart);
    let t = _mm256_div_ps(_mm256_mul_ps(k, _mm256_sub_ps(d, l0)), d);
    [t, apart, z]
}

/// The forces on end `a` of the eight links: `Δ s + Δv z`, the viscous force alone where the
/// ends coincide.
#[inline]
#[target_feature(enable = "avx")]
fn forces([dx, dv]: [__m256; 2], [t, apart, z]: [__m256; 3]) -> __m256 {
    let viscous = _mm256_mul_ps(dv, z);
    let total = _mm256_add_ps(_mm256_mul_ps(dx, t), viscous);
    _mm256_blendv_ps(viscous, total, apart)
}

/// `[0, f0, …, f6]`: the forces one lane up, a zero first.
#[inline]
#[target_feature(enable = "avx")]
fn shifted_up(f: __m256) -> __m256 {
    // [f3 f0 f1 f2 | f7 f4 f5 f6], and [0 0 0 0 | f3 f0 f1 f2].
    let rotated = _mm256_permute_ps::<0b10_01_00_11>(f);
    let carried = _mm256_permute2f128_ps::<0x08>(rotated, rotated);
    _mm256_blend_ps::<0b0001_0001>(rotated, carried)
}

/// Adds the forces `f` of a stretch of chain — link `j` from mass `a + j` to `a + j + 1`, `p`
/// pointing at mass `a`'s force — with the bits of the link-by-link scatter: mass `a + j`
/// receives `−F_{j−1}` then `+F_j` (`F_{−1}` is this octet's zero: `x − 0` is `x`, to the
/// bit), mass `a + 8` receives `−F_7`.
///
/// # Safety
/// AVX is available; `p .. p + 9` are forces no other thread writes.
#[inline]
#[target_feature(enable = "avx")]
unsafe fn add_chain(p: *mut f32, f: __m256) {
    // SAFETY: the caller's contract.
    unsafe {
        let sum = _mm256_add_ps(_mm256_sub_ps(_mm256_loadu_ps(p), shifted_up(f)), f);
        _mm256_storeu_ps(p, sum);
        let last = _mm_cvtss_f32(_mm_permute_ps::<0b11>(_mm256_extractf128_ps::<1>(f)));
        *p.add(WIDTH) -= last;
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::numbers;
    use crate::law::LinkLaw;
    use crate::model::Model;
    use crate::parallel::Parallelism;

    /// A string whose links come in runs — each mass to its neighbour (a chain), to the one
    /// three on (runs whose ends overlap) and to the one ten on (runs apart) — with random
    /// links among them and two coincident masses: the eight-lane kernel adds the forces of
    /// each link's own law, in link order, to the bit, on one thread and on two.
    #[test]
    fn a_1d_string_in_runs_gives_the_laws_bits() {
        if !super::super::available() {
            return;
        }
        let mut r = numbers(11);
        let mut m = Model::<f32>::new();
        let n = 24_000_u32;
        for i in 0..n {
            let x = i as f32 * 0.1 + 0.03 * r();
            if i % 500 == 0 {
                m.add_fixed(x).unwrap();
            } else {
                m.add_particle(0.5 + r(), x, r() - 0.5).unwrap();
            }
        }
        m.masses.state[41].position = m.masses.state[40].position;
        let law = |r: &mut dyn FnMut() -> f32| {
            LinkLaw::spring_damper(10.0 + 100.0 * r(), if r() < 0.2 { 0.0 } else { r() }, r())
        };
        // Blocks of 64 masses, each family of links in turn: runs of 64 links, broken now and
        // then by a link between random masses.
        for block in (0..n - 10).step_by(64) {
            for d in [1, 3, 10] {
                for i in block..(block + 64).min(n - 10) {
                    m.add_link(i, i + d, law(&mut r)).unwrap();
                    if i % 97 == 0 {
                        let b = (i * 7 + 13) % n;
                        m.add_link(i, if b == i { b + 1 } else { b }, law(&mut r))
                            .unwrap();
                    }
                }
            }
        }
        let start: Vec<f32> = (0..n).map(|i| 0.37 * (i % 17) as f32 - 2.0).collect();
        let mut expected = start.clone();
        for l in 0..m.links.len() {
            let f = m.link_force(l);
            let [a, b] = m.links.ends[l];
            expected[a as usize] += f;
            expected[b as usize] -= f;
        }
        let bits = |f: &[f32]| f.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
        for par in [
            Parallelism::Sequential,
            Parallelism::with_threads(2).unwrap(),
        ] {
            m.masses.force.copy_from_slice(&start);
            m.distribute_link_forces(&par);
            assert!(m.links.plan.octets, "the eight-lane kernel runs");
            let runs = m.links.plan.heads.iter().filter(|h| h.is_run()).count();
            let chains = m.links.plan.heads.iter().filter(|h| h.is_chain()).count();
            assert!(
                runs > 1_000 && chains > 1_000,
                "{runs} runs, {chains} chains"
            );
            assert_eq!(bits(&m.masses.force), bits(&expected), "{par:?}");
        }
    }
}
