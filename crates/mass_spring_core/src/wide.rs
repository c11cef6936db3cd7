//! Eight plain links at once for 3D models stored as `Vec3A`, 2D models (`Vec2`) and 1D
//! models (`f32`, [`one_d`]), on processors with AVX (detected at run time; the four-lane
//! kernel of [`crate::kernel`] runs everywhere else).
//!
//! A `State<Vec3A>` is 32 bytes — position and velocity side by side — which is one AVX
//! register (a `State<Vec2>` is 16 bytes, half of one: two links' states share a register). The kernel loads the two end states of each of eight links and subtracts them
//! whole (one instruction gives a link's `Δ` and `Δv`), transposes the eight differences into
//! coordinates (`Δx` of the eight links in one register, and so on), computes
//! `s = k (d − l0) / d` and the eight forces at once, and transposes the forces back. Subtracting
//! before transposing halves the shuffles of a kernel that transposes positions and velocities
//! separately (tried first: its shuffles cost what the wider divider saved, `docs/perf/`).
//!
//! Every arithmetic operation is the scalar kernel's, in the same order and without fused
//! multiply-add — `(Δx² + Δy²) + Δz²`, `√`, `k (d − l0) / d`, `Δ s + Δv z`, the viscous force
//! alone for coincident ends — so the forces are, to the bit, those of
//! [`crate::kernel::plain_group`] on the same links: which kernel ran never shows in a result,
//! on any machine (tested in `kernel.rs`).

use core::arch::x86_64::*;

use core::ops::{Add, AddAssign, Range, Sub, SubAssign};

use glam::{Vec2, Vec3A};

use crate::columns::{ColumnPointers, ColumnsRead, copy_each};
use crate::kernel::OctetHead;
use crate::model::State;

// The kernel reads a state as eight floats: x y z _ (position), x y z _ (velocity).
const _: () = assert!(core::mem::size_of::<State<Vec3A>>() == 32);
const _: () = assert!(core::mem::offset_of!(State<Vec3A>, velocity) == 16);
const _: () = assert!(core::mem::size_of::<State<Vec2>>() == 16);
const _: () = assert!(core::mem::offset_of!(State<Vec2>, velocity) == 8);

/// Links per call.
pub(crate) const WIDTH: usize = 8;

/// True when this processor runs the eight-lane kernel.
pub(crate) fn available() -> bool {
    std::arch::is_x86_feature_detected!("avx")
}

/// A force the kernels scatter: `Vec3A` or `Vec2`.
trait Force: Copy + AddAssign + SubAssign + Add<Output = Self> + Sub<Output = Self> {}
impl Force for Vec3A {}
impl Force for Vec2 {}

/// Adds the forces `f` of the links `l .. l + 8` to their ends, link by link in order (`+F` at
/// end `a`, `−F` at end `b`), or, with `owned`, to the ends in that range of masses only.
///
/// # Safety
/// The ends index the table behind `force`; with `owned`, no other thread writes those masses,
/// and without it, none writes any.
#[inline(always)]
unsafe fn scatter<T: Copy + AddAssign + SubAssign>(
    force: *mut T,
    ends: &[[u32; 2]],
    l: usize,
    f: [T; WIDTH],
    owned: &Option<Range<usize>>,
) {
    for (j, f) in f.into_iter().enumerate() {
        // SAFETY: the caller's contract.
        unsafe {
            let [a, b] = *ends.get_unchecked(l + j);
            let (a, b) = (a as usize, b as usize);
            match owned {
                None => {
                    *force.add(a) += f;
                    *force.add(b) -= f;
                }
                Some(mine) => {
                    if mine.contains(&a) {
                        *force.add(a) += f;
                    }
                    if mine.contains(&b) {
                        *force.add(b) -= f;
                    }
                }
            }
        }
    }
}

/// Runs the octets of `$links` two at a time, their square roots and divisions side by side
/// (`$lanes!(l)` the differences, `$tension!(lanes, l)` what the square root and division
/// give, `$put!(lanes, tension, l)` the forces added): one octet's `√` then `÷` is a chain of
/// ≈ 30 cycles that the rest of its work cannot hide, while the divider could start the next
/// octet's. The last octet alone.
macro_rules! in_pairs {
    ($links:expr, $lanes:ident, $tension:ident, $put:ident) => {{
        let mut l = $links.start;
        while l + 2 * WIDTH <= $links.end {
            let (first, second) = ($lanes!(l), $lanes!(l + WIDTH));
            let (t_first, t_second) = ($tension!(first, l), $tension!(second, l + WIDTH));
            $put!(first, t_first, l);
            $put!(second, t_second, l + WIDTH);
            l += 2 * WIDTH;
        }
        if l < $links.end {
            let lanes = $lanes!(l);
            let t = $tension!(lanes, l);
            $put!(lanes, t, l);
        }
    }};
}

mod field;
mod mass_loops;
mod one_d;
pub(crate) use field::{Rows, field_2d, field_3d};
pub(crate) use mass_loops::{
    energy_1d, energy_2d, energy_3d, kick_drift_1d, kick_drift_2d, kick_drift_3d, weigh_1d,
    weigh_2d, works_1d, works_2d, works_3d,
};
pub(crate) use one_d::scatter_octets_1d;

/// The link plan's tables that the eight-lane kernel reads ([`crate::kernel::LinkPlan`]).
#[derive(Clone, Copy)]
pub(crate) struct OctetTables<'a> {
    /// Every link's ends.
    pub(crate) ends: &'a [[u32; 2]],
    /// Per group `g`: the head of links `4g .. 4g + 8`.
    pub(crate) heads: &'a [OctetHead],
    /// The `[k, l0, z]` the heads name.
    pub(crate) shared: &'a [[f32; 2]],
    /// Every link's stiffness, rest length and viscosity.
    pub(crate) k: &'a [f32],
    pub(crate) l0: &'a [f32],
    pub(crate) z: &'a [f32],
}

impl OctetTables<'_> {
    /// The head of the eight links from `l` (a multiple of four).
    ///
    /// # Safety
    /// `l / 4 < heads.len()`.
    #[inline(always)]
    unsafe fn head(&self, l: usize) -> OctetHead {
        // SAFETY: the caller's contract.
        unsafe { *self.heads.get_unchecked(l / 4) }
    }

    /// `k`, `l0` and `z` of the eight links from `l`, a register each: broadcast from the
    /// shared parameters their head names, or each link's.
    ///
    /// # Safety
    /// AVX is available; `l / 4 < heads.len()`, the head's index is in `shared`, and
    /// `l + 8 <= k.len()`, `l0.len()`, `z.len()`.
    #[inline]
    #[target_feature(enable = "avx")]
    unsafe fn parameters(&self, l: usize) -> [__m256; 3] {
        // SAFETY: the caller's contract.
        unsafe {
            let i = self.head(l).parameters;
            if i != OctetHead::OWN_PARAMETERS {
                let [k, z] = self.shared.get_unchecked(usize::from(i));
                [
                    _mm256_broadcast_ss(k),
                    _mm256_loadu_ps(self.l0.as_ptr().add(l)),
                    _mm256_broadcast_ss(z),
                ]
            } else {
                [
                    _mm256_loadu_ps(self.k.as_ptr().add(l)),
                    _mm256_loadu_ps(self.l0.as_ptr().add(l)),
                    _mm256_loadu_ps(self.z.as_ptr().add(l)),
                ]
            }
        }
    }
}

/// Adds the forces of the plain links `links` (a multiple of eight long) of a `Vec3A` model to
/// their ends, link by link in order (`+F` at end `a`, `−F` at end `b`), or, with `owned`, to
/// the ends in that range of masses only (one thread's share). One call runs a whole stretch of
/// plain groups, so that the kernel and the scatter stay in one function compiled for AVX.
///
/// # Safety
/// AVX is available ([`available`]); `links.end <= ends.len()`, `k.len()`, `l0.len()`,
/// `z.len()`; the heads are those of these tables (a fresh plan: their ends, shapes and shared
/// parameters tell the truth); every end of these links is below `state.len()` and the length
/// of the table behind `force`; with `owned`, no other thread writes those masses' forces, and
/// without it, none writes any.
#[target_feature(enable = "avx")]
pub(crate) unsafe fn scatter_octets_3d(
    state: &[State<Vec3A>],
    force: *mut Vec3A,
    t: OctetTables<'_>,
    columns: Option<&ColumnsRead>,
    links: Range<usize>,
    owned: Option<Range<usize>>,
) {
    // The state differences of the eight links from `$l`, a coordinate a register
    // (`[Δx Δy Δz Δvx Δvy Δvz]`): a run's read from the state's columns, a chain's from its
    // nine states, any other octet's from its sixteen. Macros, not functions, so that they are
    // inlined: a function returning its registers went through the stack (×1.15).
    macro_rules! lanes {
        ($l:expr) => {
            // SAFETY: the caller's contract, for the eight links from `$l`; a chain's nine
            // masses are its links' ends, a run's sixteen too.
            unsafe {
                let head = t.head($l);
                let [a, b] = head.ends.map(|e| e as usize);
                match columns {
                    Some(columns) if head.is_run() => run_lanes(columns, a, b),
                    _ if head.is_chain() => transposed(chain_rows(state, a)),
                    _ => transposed(octet_rows(state, t.ends, $l)),
                }
            }
        };
    }
    macro_rules! tension {
        ($lanes:expr, $l:expr) => {
            // SAFETY: the caller's contract, for the eight links from `$l`.
            unsafe { tension(&$lanes, t.parameters($l)) }
        };
    }
    macro_rules! put {
        ($lanes:expr, $tension:expr, $l:expr) => {
            // SAFETY: the caller's contract, for the eight links from `$l`.
            unsafe {
                let f = lane_forces(&$lanes, $tension);
                put(force, &t, $l, f, &owned)
            }
        };
    }
    in_pairs!(links, lanes, tension, put);
}

/// Adds the forces `f` of the eight links from `l` to their ends (with `owned`, to those in
/// that range only), link by link in order: a chain's nine forces each read and written once,
/// a run's sixteen at addresses known without its ends.
///
/// # Safety
/// As [`scatter_octets_3d`], for the eight links from `l`.
#[inline(always)]
unsafe fn put<T: Force>(
    force: *mut T,
    t: &OctetTables<'_>,
    l: usize,
    f: [T; WIDTH],
    owned: &Option<Range<usize>>,
) {
    // SAFETY: the caller's contract.
    unsafe {
        let head = t.head(l);
        let [a, b] = head.ends.map(|e| e as usize);
        // Masses `from .. from + len` are all this member's (all are, on one thread).
        let mine = |from: usize, len: usize| {
            owned
                .as_ref()
                .is_none_or(|mine| mine.start <= from && from + len <= mine.end)
        };
        if head.is_chain() && mine(a, 9) {
            scatter_chain(force.add(a), f);
        } else if head.is_run() && a.abs_diff(b) >= WIDTH && mine(a, WIDTH) && mine(b, WIDTH) {
            scatter_run(force.add(a), force.add(b), f);
        } else {
            scatter(force, t.ends, l, f, owned);
        }
    }
}

/// Adds the forces `f` of a stretch of chain — link `j` from mass `a + j` to `a + j + 1`, `p`
/// pointing at mass `a`'s force — with the bits of the link-by-link scatter: mass `a + j`
/// receives `−F_{j−1}` then `+F_j`, in link order, each of the nine forces read and written
/// once (no store waits for the one before).
///
/// # Safety
/// `p .. p + 9` are forces no other thread writes.
#[inline(always)]
unsafe fn scatter_chain<T: Force>(p: *mut T, f: [T; WIDTH]) {
    // SAFETY: the caller's contract.
    unsafe {
        *p += f[0];
        for j in 1..WIDTH {
            *p.add(j) = (*p.add(j) - f[j - 1]) + f[j];
        }
        *p.add(WIDTH) -= f[WIDTH - 1];
    }
}

/// Adds the forces `f` of a run whose ends do not overlap — link `j` from mass `a + j` to
/// `b + j`, `pa` and `pb` pointing at the forces of masses `a` and `b`, `|b − a| ≥ 8` — with
/// the bits of the link-by-link scatter (each mass receives one force of the eight), at
/// addresses known without reading the ends.
///
/// # Safety
/// `pa .. pa + 8` and `pb .. pb + 8` are forces no other thread writes.
#[inline(always)]
unsafe fn scatter_run<T: Force>(pa: *mut T, pb: *mut T, f: [T; WIDTH]) {
    for (j, f) in f.into_iter().enumerate() {
        // SAFETY: the caller's contract.
        unsafe {
            *pa.add(j) += f;
            *pb.add(j) -= f;
        }
    }
}

/// [`scatter_octets_3d`] for a `Vec2` model, two octets at a time as in 3D.
///
/// # Safety
/// As [`scatter_octets_3d`].
#[target_feature(enable = "avx")]
pub(crate) unsafe fn scatter_octets_2d(
    state: &[State<Vec2>],
    force: *mut Vec2,
    t: OctetTables<'_>,
    columns: Option<&ColumnsRead>,
    links: Range<usize>,
    owned: Option<Range<usize>>,
) {
    // Macros, not closures: a closure would not inherit the target feature. A run's
    // differences from the state's columns, any other octet's from its sixteen states.
    macro_rules! lanes {
        ($l:expr) => {
            // SAFETY: the caller's contract, for the eight links from `$l`; a run's sixteen
            // masses are its links' ends.
            unsafe {
                let head = t.head($l);
                match columns {
                    Some(columns) if head.is_run() => {
                        let [a, b] = head.ends.map(|e| e as usize);
                        run_lanes_2d(columns, a, b)
                    }
                    _ => lanes_2d(state, t.ends, $l),
                }
            }
        };
    }
    macro_rules! tension {
        ($lanes:expr, $l:expr) => {{
            let [dx, dy, ..] = $lanes;
            let d2 = _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy));
            // SAFETY: the caller's contract, for the eight links from `$l`.
            tension_of(d2, unsafe { t.parameters($l) })
        }};
    }
    macro_rules! put {
        ($lanes:expr, $tension:expr, $l:expr) => {
            // SAFETY: the caller's contract, for the eight links from `$l`.
            unsafe { put(force, &t, $l, forces_2d(&$lanes, $tension), &owned) }
        };
    }
    in_pairs!(links, lanes, tension, put);
}

/// The state differences of the plain links `l .. l + 8` of a `Vec2` model, a coordinate a
/// register: `[Δx Δy Δvx Δvy]`. Link `j`'s state difference `[Δx Δy Δvx Δvy]` shares a
/// register with link `j + 4`'s, so one in-lane 4 × 4 transpose gives the eight links'
/// coordinates.
///
/// # Safety
/// As [`octet_rows`].
#[inline]
#[target_feature(enable = "avx")]
unsafe fn lanes_2d(state: &[State<Vec2>], ends: &[[u32; 2]], l: usize) -> [__m256; 4] {
    let s = state.as_ptr().cast::<f32>();
    // Row j: [Δx Δy Δvx Δvy] of link l + j | the same of link l + j + 4.
    let mut r = [_mm256_setzero_ps(); 4];
    for (j, r) in r.iter_mut().enumerate() {
        // SAFETY: the eight links are in `ends`, their ends index `state` (the caller's
        // contract): each load reads the 16 bytes of one state.
        unsafe {
            let [a0, b0] = *ends.get_unchecked(l + j);
            let [a1, b1] = *ends.get_unchecked(l + j + 4);
            // A macro, not a closure: a closure would not inherit the target feature.
            macro_rules! pair {
                ($x:expr, $y:expr) => {
                    _mm256_insertf128_ps::<1>(
                        _mm256_castps128_ps256(_mm_loadu_ps(s.add(4 * $x as usize))),
                        _mm_loadu_ps(s.add(4 * $y as usize)),
                    )
                };
            }
            *r = _mm256_sub_ps(pair!(b0, b1), pair!(a0, a1));
        }
    }
    transposed_2d(r)
}

/// The forces on end `a` of eight plain links of a `Vec2` model (end `b` receives the
/// opposite), from their coordinates ([`lanes_2d`]) and their [`tension_of`]: `Δ s + Δv z`,
/// the viscous force alone where the ends coincide.
#[inline]
#[target_feature(enable = "avx")]
fn forces_2d([dx, dy, dvx, dvy]: &[__m256; 4], [t, apart, z]: [__m256; 3]) -> [Vec2; WIDTH] {
    // A macro, not a closure: a closure would not inherit this function's target feature.
    macro_rules! force {
        ($delta:expr, $delta_v:expr) => {{
            let viscous = _mm256_mul_ps($delta_v, z);
            let total = _mm256_add_ps(_mm256_mul_ps($delta, t), viscous);
            _mm256_blendv_ps(viscous, total, apart)
        }};
    }
    vectors_2d(force!(*dx, *dvx), force!(*dy, *dvy))
}

/// Eight 2D vectors from their coordinates, a register each: one vector a lane.
#[inline]
#[target_feature(enable = "avx")]
fn vectors_2d(fx: __m256, fy: __m256) -> [Vec2; WIDTH] {
    // [fx fy] of links 0, 1 | 4, 5, and of links 2, 3 | 6, 7.
    let lo = _mm256_unpacklo_ps(fx, fy);
    let hi = _mm256_unpackhi_ps(fx, fy);
    let mut out = [Vec2::ZERO; WIDTH];
    let p = out.as_mut_ptr().cast::<f32>();
    // SAFETY: four 16-byte stores into the 64 bytes of `out`.
    unsafe {
        _mm_storeu_ps(p, _mm256_castps256_ps128(lo));
        _mm_storeu_ps(p.add(4), _mm256_castps256_ps128(hi));
        _mm_storeu_ps(p.add(8), _mm256_extractf128_ps::<1>(lo));
        _mm_storeu_ps(p.add(12), _mm256_extractf128_ps::<1>(hi));
    }
    out
}

/// The state differences `s_b − s_a` of the links `l .. l + 8`, one row a link:
/// `[Δx Δy Δz _ Δvx Δvy Δvz _]`.
///
/// # Safety
/// AVX is available; `l + 8 <= ends.len()`; every end of the eight links is below
/// `state.len()`.
#[inline]
#[target_feature(enable = "avx")]
unsafe fn octet_rows(state: &[State<Vec3A>], ends: &[[u32; 2]], l: usize) -> [__m256; WIDTH] {
    let s = state.as_ptr().cast::<f32>();
    let mut r = [_mm256_setzero_ps(); WIDTH];
    for (j, r) in r.iter_mut().enumerate() {
        // SAFETY: `l + j < ends.len()`, and both ends index `state` (the caller's contract):
        // each load reads the 32 bytes of one state.
        unsafe {
            let [a, b] = *ends.get_unchecked(l + j);
            let sa = _mm256_loadu_ps(s.add(8 * a as usize));
            let sb = _mm256_loadu_ps(s.add(8 * b as usize));
            *r = _mm256_sub_ps(sb, sa);
        }
    }
    r
}

/// The rows of [`octet_rows`] for a stretch of chain from mass `a` (link `j` from `a + j` to
/// `a + j + 1`): nine states loaded, each row `s_{a+j+1} − s_{a+j}` (the same subtraction).
///
/// # Safety
/// AVX is available; `a + 9 <= state.len()`.
#[inline]
#[target_feature(enable = "avx")]
unsafe fn chain_rows(state: &[State<Vec3A>], a: usize) -> [__m256; WIDTH] {
    // SAFETY: the nine states from `a` (the caller's contract).
    let s = unsafe { state.as_ptr().add(a).cast::<f32>() };
    // A macro, not a closure: a closure would not inherit the target feature.
    macro_rules! load {
        ($j:expr) => {
            // SAFETY: state `a + j`, `j <= 8`.
            unsafe { _mm256_loadu_ps(s.add(8 * $j)) }
        };
    }
    let mut r = [_mm256_setzero_ps(); WIDTH];
    let mut sa = load!(0);
    for (j, r) in r.iter_mut().enumerate() {
        let sb = load!(j + 1);
        *r = _mm256_sub_ps(sb, sa);
        sa = sb;
    }
    r
}

/// The differences of the links `l .. l + 8` of a run — link `j` from mass `a + j` to mass
/// `b + j` — read from the state's columns: `[Δx Δy Δz Δvx Δvy Δvz]`, a coordinate of the eight
/// links a register, with the subtractions of [`octet_rows`] (no transpose).
///
/// # Safety
/// AVX is available; the columns hold masses `a .. a + 8` and `b .. b + 8`.
#[inline]
#[target_feature(enable = "avx")]
unsafe fn run_lanes(columns: &ColumnsRead, a: usize, b: usize) -> [__m256; 6] {
    let (a, b) = (a & columns.mask, b & columns.mask);
    // SAFETY: the caller's contract: eight floats from `a` and from `b` in each column.
    core::array::from_fn(|c| unsafe {
        _mm256_sub_ps(
            _mm256_loadu_ps(columns.p[c].add(b)),
            _mm256_loadu_ps(columns.p[c].add(a)),
        )
    })
}

/// [`run_lanes`] for a `Vec2` model: `[Δx Δy Δvx Δvy]` from columns 0, 1, 3 and 4.
///
/// # Safety
/// As [`run_lanes`].
#[inline]
#[target_feature(enable = "avx")]
unsafe fn run_lanes_2d(columns: &ColumnsRead, a: usize, b: usize) -> [__m256; 4] {
    let (a, b) = (a & columns.mask, b & columns.mask);
    // SAFETY: the caller's contract: eight floats from `a` and from `b` in each column.
    [0, 1, 3, 4].map(|c| unsafe {
        _mm256_sub_ps(
            _mm256_loadu_ps(columns.p[c].add(b)),
            _mm256_loadu_ps(columns.p[c].add(a)),
        )
    })
}

/// Copies the states `range` of a `Vec3A` model into the six columns behind `p`, eight at a
/// time through the kernel's transpose (the rest one by one).
///
/// # Safety
/// AVX is available; `range.end <= state.len()`; the columns have room for `range.end` masses
/// and nothing else reads or writes them during the copy.
#[target_feature(enable = "avx")]
pub(crate) unsafe fn copy_states_3d(
    p: &ColumnPointers,
    state: &[State<Vec3A>],
    range: Range<usize>,
) {
    let s = state.as_ptr().cast::<f32>();
    let mut i = range.start;
    while i + WIDTH <= range.end {
        // SAFETY: the eight states from `i`, and room for them in each column (the caller's
        // contract).
        unsafe {
            match p.eight_at(i) {
                Some((p, q)) => {
                    let r: [__m256; WIDTH] =
                        core::array::from_fn(|j| _mm256_loadu_ps(s.add(8 * (i + j))));
                    for (c, lane) in transposed(r).into_iter().enumerate() {
                        _mm256_storeu_ps(p[c].add(q), lane);
                    }
                }
                None => copy_each(p, state, i..i + WIDTH),
            }
        }
        i += WIDTH;
    }
    // SAFETY: as above.
    unsafe { copy_each(p, state, i..range.end) };
}

/// [`copy_states_3d`] for a `Vec2` model: eight states at a time through the 2D kernel's
/// transpose into columns 0, 1, 3 and 4 (`x`, `y`, `vx`, `vy`).
///
/// # Safety
/// As [`copy_states_3d`].
#[target_feature(enable = "avx")]
pub(crate) unsafe fn copy_states_2d(
    p: &ColumnPointers,
    state: &[State<Vec2>],
    range: Range<usize>,
) {
    let s = state.as_ptr().cast::<f32>();
    let mut i = range.start;
    while i + WIDTH <= range.end {
        // SAFETY: the eight states from `i`, and room for them in each column (the caller's
        // contract).
        unsafe {
            match p.eight_at(i) {
                Some((p, q)) => {
                    // Row j: the state of mass i + j | that of mass i + j + 4.
                    let r: [__m256; 4] = core::array::from_fn(|j| {
                        _mm256_insertf128_ps::<1>(
                            _mm256_castps128_ps256(_mm_loadu_ps(s.add(4 * (i + j)))),
                            _mm_loadu_ps(s.add(4 * (i + j + 4))),
                        )
                    });
                    for (c, lane) in [0, 1, 3, 4].into_iter().zip(transposed_2d(r)) {
                        _mm256_storeu_ps(p[c].add(q), lane);
                    }
                }
                None => copy_each(p, state, i..i + WIDTH),
            }
        }
        i += WIDTH;
    }
    // SAFETY: as above.
    unsafe { copy_each(p, state, i..range.end) };
}

/// Rows `[x y vx vy]` of eight masses or links (row `j`: `j` in the low half, `j + 4` in the
/// high one) to their coordinates, a register each: `[x y vx vy]`, one in-lane 4 × 4
/// transpose.
#[inline]
#[target_feature(enable = "avx")]
fn transposed_2d(r: [__m256; 4]) -> [__m256; 4] {
    let t0 = _mm256_unpacklo_ps(r[0], r[1]);
    let t1 = _mm256_unpackhi_ps(r[0], r[1]);
    let t2 = _mm256_unpacklo_ps(r[2], r[3]);
    let t3 = _mm256_unpackhi_ps(r[2], r[3]);
    [
        _mm256_shuffle_ps::<0x44>(t0, t2),
        _mm256_shuffle_ps::<0xEE>(t0, t2),
        _mm256_shuffle_ps::<0x44>(t1, t3),
        _mm256_shuffle_ps::<0xEE>(t1, t3),
    ]
}

/// Rows `[Δx Δy Δz _ Δvx Δvy Δvz _]` of eight links to their coordinates, a register each:
/// `[Δx Δy Δz Δvx Δvy Δvz]`.
#[inline]
#[target_feature(enable = "avx")]
fn transposed(r: [__m256; WIDTH]) -> [__m256; 6] {
    // Transpose: coordinate c of the eight links in one register.
    let u0 = _mm256_unpacklo_ps(r[0], r[1]);
    let u1 = _mm256_unpackhi_ps(r[0], r[1]);
    let u2 = _mm256_unpacklo_ps(r[2], r[3]);
    let u3 = _mm256_unpackhi_ps(r[2], r[3]);
    let u4 = _mm256_unpacklo_ps(r[4], r[5]);
    let u5 = _mm256_unpackhi_ps(r[4], r[5]);
    let u6 = _mm256_unpacklo_ps(r[6], r[7]);
    let u7 = _mm256_unpackhi_ps(r[6], r[7]);
    // Links 0–3 then 4–7, per 128-bit half: [Δx | Δvx], [Δy | Δvy], [Δz | Δvz].
    let x03 = _mm256_shuffle_ps::<0x44>(u0, u2);
    let y03 = _mm256_shuffle_ps::<0xEE>(u0, u2);
    let z03 = _mm256_shuffle_ps::<0x44>(u1, u3);
    let x47 = _mm256_shuffle_ps::<0x44>(u4, u6);
    let y47 = _mm256_shuffle_ps::<0xEE>(u4, u6);
    let z47 = _mm256_shuffle_ps::<0x44>(u5, u7);
    let dx = _mm256_permute2f128_ps::<0x20>(x03, x47);
    let dvx = _mm256_permute2f128_ps::<0x31>(x03, x47);
    let dy = _mm256_permute2f128_ps::<0x20>(y03, y47);
    let dvy = _mm256_permute2f128_ps::<0x31>(y03, y47);
    let dz = _mm256_permute2f128_ps::<0x20>(z03, z47);
    let dvz = _mm256_permute2f128_ps::<0x31>(z03, z47);
    [dx, dy, dz, dvx, dvy, dvz]
}

/// What the eight links' forces need of their square roots and divisions, from their
/// coordinates `[Δx Δy Δz Δvx Δvy Δvz]` and their `[k, l0, z]`: `s = k (d − l0) / d`, the lanes whose ends are apart
/// (`d² > 0`; coincident ends have no direction: their lanes compute on 1 and keep the viscous
/// force alone) and `z`.
#[inline]
#[target_feature(enable = "avx")]
fn tension(lanes: &[__m256; 6], parameters: [__m256; 3]) -> [__m256; 3] {
    let [dx, dy, dz, ..] = *lanes;
    let d2 = _mm256_add_ps(
        _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
        _mm256_mul_ps(dz, dz),
    );
    tension_of(d2, parameters)
}

/// [`tension`] from the links' squared lengths `d2`, in 2D and 3D.
#[inline]
#[target_feature(enable = "avx")]
fn tension_of(d2: __m256, [k, l0, z]: [__m256; 3]) -> [__m256; 3] {
    let apart = _mm256_cmp_ps::<_CMP_GT_OQ>(d2, _mm256_setzero_ps());
    let d = _mm256_sqrt_ps(_mm256_blendv_ps(_mm256_set1_ps(1.0), d2, apart));
    let t = _mm256_div_ps(_mm256_mul_ps(k, _mm256_sub_ps(d, l0)), d);
    [t, apart, z]
}

/// The forces on end `a` of eight plain links (end `b` receives the opposite), from their
/// coordinates and their [`tension`]: `Δ s + Δv z`, the viscous force alone where the ends
/// coincide.
#[inline]
#[target_feature(enable = "avx")]
fn lane_forces(lanes: &[__m256; 6], [t, apart, z]: [__m256; 3]) -> [Vec3A; WIDTH] {
    let [dx, dy, dz, dvx, dvy, dvz] = *lanes;
    // A macro, not a closure: a closure would not inherit this function's target feature.
    macro_rules! force {
        ($delta:expr, $delta_v:expr) => {{
            let viscous = _mm256_mul_ps($delta_v, z);
            let total = _mm256_add_ps(_mm256_mul_ps($delta, t), viscous);
            _mm256_blendv_ps(viscous, total, apart)
        }};
    }
    vectors_3d(force!(dx, dvx), force!(dy, dvy), force!(dz, dvz))
}

/// Eight 3D vectors from their coordinates, a register each: one vector a lane,
/// `[fx fy fz 0]`.
#[inline]
#[target_feature(enable = "avx")]
fn vectors_3d(fx: __m256, fy: __m256, fz: __m256) -> [Vec3A; WIDTH] {
    let zero = _mm256_setzero_ps();
    let xy_lo = _mm256_unpacklo_ps(fx, fy);
    let xy_hi = _mm256_unpackhi_ps(fx, fy);
    let z0_lo = _mm256_unpacklo_ps(fz, zero);
    let z0_hi = _mm256_unpackhi_ps(fz, zero);
    let f04 = _mm256_shuffle_ps::<0x44>(xy_lo, z0_lo);
    let f15 = _mm256_shuffle_ps::<0xEE>(xy_lo, z0_lo);
    let f26 = _mm256_shuffle_ps::<0x44>(xy_hi, z0_hi);
    let f37 = _mm256_shuffle_ps::<0xEE>(xy_hi, z0_hi);
    macro_rules! low {
        ($v:expr) => {
            Vec3A::from(_mm256_castps256_ps128($v))
        };
    }
    macro_rules! high {
        ($v:expr) => {
            Vec3A::from(_mm256_extractf128_ps::<1>($v))
        };
    }
    [
        low!(f04),
        low!(f15),
        low!(f26),
        low!(f37),
        high!(f04),
        high!(f15),
        high!(f26),
        high!(f37),
    ]
}

#[cfg(test)]
mod tests {
    /// Uniform numbers in `[0, 1)` from a fixed seed, for the kernels' tests.
    pub(super) fn numbers(mut seed: u32) -> impl FnMut() -> f32 {
        move || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / (1 << 24) as f32
        }
    }
}
