//! The state's columns: positions and velocities coordinate by coordinate (`x`, `y`, `z`,
//! `vx`, `vy`, `vz`, a table each), a copy the one-thread sweep keeps for the link runs.
//!
//! A *run* is eight links from masses `a .. a + 8` to masses `b .. b + 8` (a cloth's rows, a
//! rope). From the columns, its eight differences per coordinate are one subtraction of two
//! contiguous loads, where the state's own rows (`State`: position and velocity side by side)
//! take sixteen loads and a transpose. The sweep copies each mass's state into the columns when
//! it starts its force, just before the links that read it, so the copy is always the state
//! of this step; the values, and so the bits, are the state's.
//!
//! The sweep needs a mass's columns only between its copy and its last link: a cloth built row
//! by row, a few rows of masses at a time. So its columns are a *ring* of `C` masses (a power of
//! two at least that span, `Frontiers::span`): mass `i` at slot `i mod C`, the first eight slots
//! repeated after the last so that eight masses from any slot are contiguous. A ring stays in
//! the cache, where columns of every mass, written once a step, go out to memory and come back
//! (24 bytes a mass each way, and as much again read for ownership before they are written).
//! The two-thread region, whose members read each other's masses after a barrier, keeps
//! columns of every mass.

use core::ops::Range;

use glam::Vec3;

use crate::model::State;
use crate::vector::Vector;

/// Six columns of `f32`, one per coordinate of position and velocity (a 2D model's `z` and
/// `vz` unused).
#[derive(Clone, Debug)]
pub(crate) struct Columns {
    data: [Vec<f32>; 6],
    /// Mass `i` is at slot `i & mask`: `usize::MAX` for columns of every mass, `C − 1` for a
    /// ring of `C`.
    mask: usize,
}

impl Default for Columns {
    fn default() -> Self {
        Columns {
            data: Default::default(),
            mask: usize::MAX,
        }
    }
}

/// The smallest ring: below it, the ring's eight repeated slots would cost more than it saves.
const SMALLEST_RING: usize = 64;

impl Columns {
    /// Room for every one of `n` masses.
    pub(crate) fn resize(&mut self, n: usize) {
        for c in &mut self.data {
            c.resize(n, 0.0);
        }
        self.mask = usize::MAX;
    }

    /// A ring for `span` masses at a time (the smallest power of two at least `span`), or
    /// room for every one of `n` masses where that is no larger.
    pub(crate) fn ring(&mut self, n: usize, span: usize) {
        let capacity = span.max(SMALLEST_RING).next_power_of_two();
        if capacity >= n {
            return self.resize(n);
        }
        for c in &mut self.data {
            c.resize(capacity + RUN, 0.0);
        }
        self.mask = capacity - 1;
    }

    /// The six tables' pointers, for the copy and the kernel: taken once a step, after
    /// [`Columns::resize`] or [`Columns::ring`].
    pub(crate) fn pointers(&mut self) -> ColumnPointers {
        let mut p = [core::ptr::null_mut(); 6];
        for (p, c) in p.iter_mut().zip(&mut self.data) {
            *p = c.as_mut_ptr();
        }
        ColumnPointers { p, mask: self.mask }
    }

    /// Bytes held.
    pub(crate) fn bytes(&self) -> usize {
        self.data.iter().map(|c| 4 * c.capacity()).sum()
    }
}

/// Masses a run reads from one slot on: the slots repeated after a ring's last.
const RUN: usize = 8;

/// The columns' pointers, sent to a step's threads: each writes the columns of its own masses
/// in one phase, and all read them in the next.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ColumnPointers {
    p: [*mut f32; 6],
    mask: usize,
}
// SAFETY: the threads write disjoint elements, and read only after a barrier.
unsafe impl Send for ColumnPointers {}
unsafe impl Sync for ColumnPointers {}

impl ColumnPointers {
    /// The columns for reading.
    pub(crate) fn read(&self) -> ColumnsRead {
        ColumnsRead {
            p: self.p.map(|p| p.cast_const()),
            mask: self.mask,
        }
    }

    /// Whether the columns are a ring, not a slot for every mass.
    fn wraps(&self) -> bool {
        self.mask != usize::MAX
    }
}

/// The columns as the link kernel reads them: coordinate `c` of the eight masses from `i` at
/// `p[c] + (i & mask)` (contiguous, a ring's first slots repeated after its last).
#[derive(Clone, Copy, Debug)]
pub(crate) struct ColumnsRead {
    pub(crate) p: [*const f32; 6],
    pub(crate) mask: usize,
}

/// Copies the states `range` into the columns behind `p`: eight at a time through the link
/// kernel's transpose where it runs (`Vec3A` and `Vec2` with AVX: the two models that read
/// columns).
///
/// # Safety
/// `p` are the pointers of columns with room for `range.end` masses (or a ring), which nothing
/// else reads or writes during the copy.
#[inline]
pub(crate) unsafe fn copy_states<V: Vector>(
    p: &ColumnPointers,
    state: &[State<V>],
    range: Range<usize>,
) {
    #[cfg(target_arch = "x86_64")]
    if core::any::TypeId::of::<V>() == core::any::TypeId::of::<glam::Vec3A>()
        && crate::wide::available()
    {
        // SAFETY: `V` is `Vec3A` (compared above) and AVX runs; the caller's contract.
        unsafe {
            let state = &*(core::ptr::from_ref(state) as *const [State<glam::Vec3A>]);
            crate::wide::copy_states_3d(p, state, range);
        }
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if core::any::TypeId::of::<V>() == core::any::TypeId::of::<glam::Vec2>()
        && crate::wide::available()
    {
        // SAFETY: `V` is `Vec2` (compared above) and AVX runs; the caller's contract.
        unsafe {
            let state = &*(core::ptr::from_ref(state) as *const [State<glam::Vec2>]);
            crate::wide::copy_states_2d(p, state, range);
        }
        return;
    }
    // SAFETY: the caller's contract.
    unsafe { copy_each(p, state, range) }
}

impl ColumnPointers {
    /// The pointers, and the slot of mass `i`, for eight masses from `i` stored contiguously
    /// at once: `None` where a ring's copy must go one by one (a slot repeated at the end, or
    /// eight that would pass it).
    #[inline]
    pub(crate) fn eight_at(&self, i: usize) -> Option<(&[*mut f32; 6], usize)> {
        let q = i & self.mask;
        let whole = !self.wraps() || (q >= RUN && q + RUN <= self.mask + 1);
        whole.then_some((&self.p, q))
    }
}

/// [`copy_states`] one mass at a time.
///
/// # Safety
/// As [`copy_states`].
#[inline]
pub(crate) unsafe fn copy_each<V: Vector>(
    p: &ColumnPointers,
    state: &[State<V>],
    range: Range<usize>,
) {
    // The model's `DIM` coordinates (a 2D model's columns 2 and 5 stay unread).
    let put = |q: usize, x: Vec3, v: Vec3| {
        for c in 0..V::DIM {
            // SAFETY: `q` is a slot of each column (the caller's contract).
            unsafe {
                *p.p[c].add(q) = x[c];
                *p.p[3 + c].add(q) = v[c];
            }
        }
    };
    for (i, s) in state[range.clone()].iter().enumerate() {
        let q = (range.start + i) & p.mask;
        let (x, v) = (s.position.to_vec3(), s.velocity.to_vec3());
        put(q, x, v);
        if p.wraps() && q < RUN {
            // The first slots again after the ring's last, for runs that pass its end.
            put(q + p.mask + 1, x, v);
        }
    }
}
