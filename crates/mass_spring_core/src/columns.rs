//! The state's columns: positions and velocities coordinate by coordinate (`x`, `y`, `z`,
//! `vx`, `vy`, `vz`, a table each), a copy the one-thread sweep keeps for the link runs.
//!
//! A *run* is eight links from masses `a .. a + 8` to masses `b .. b + 8` (a cloth's rows, a
//! rope). From the columns, its eight differences per coordinate are one subtraction of two
//! contiguous loads, where the state's own rows (`State`: position and velocity side by side)
//! take sixteen loads and a transpose. The sweep copies each mass's state into the columns when
//! it starts its force, just before the links that read it, so the copy is always the state
//! of this step; the values, and so the bits, are the state's.

use core::ops::Range;

use crate::model::State;
use crate::vector::Vector;

/// Six columns of `f32`, one per coordinate of position and velocity (3D).
#[derive(Clone, Debug, Default)]
pub(crate) struct Columns {
    data: [Vec<f32>; 6],
}

impl Columns {
    /// Room for `n` masses.
    pub(crate) fn resize(&mut self, n: usize) {
        for c in &mut self.data {
            c.resize(n, 0.0);
        }
    }

    /// The six tables' pointers, for the copy and the kernel: taken once a step, after
    /// [`Columns::resize`].
    pub(crate) fn pointers(&mut self) -> ColumnPointers {
        let mut p = [core::ptr::null_mut(); 6];
        for (p, c) in p.iter_mut().zip(&mut self.data) {
            *p = c.as_mut_ptr();
        }
        ColumnPointers(p)
    }

    /// Bytes held.
    pub(crate) fn bytes(&self) -> usize {
        self.data.iter().map(|c| 4 * c.capacity()).sum()
    }
}

/// The columns' pointers, sent to a step's threads: each writes the columns of its own masses
/// in one phase, and all read them in the next.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ColumnPointers(pub(crate) [*mut f32; 6]);
// SAFETY: the threads write disjoint elements, and read only after a barrier.
unsafe impl Send for ColumnPointers {}
unsafe impl Sync for ColumnPointers {}

impl ColumnPointers {
    /// The pointers for writing (a method, so that closures capture the `ColumnPointers`,
    /// not the raw pointers inside).
    pub(crate) fn write(&self) -> &[*mut f32; 6] {
        &self.0
    }

    /// The pointers for reading.
    pub(crate) fn read(&self) -> [*const f32; 6] {
        self.0.map(|p| p.cast_const())
    }
}

/// Copies the states `range` into the columns behind `p`: eight at a time through the link
/// kernel's transpose where it runs (`Vec3A` with AVX: the only model that reads columns).
///
/// # Safety
/// `p` are the pointers of columns with room for `range.end` masses, which nothing else reads
/// or writes during the copy.
#[inline]
pub(crate) unsafe fn copy_states<V: Vector>(
    p: &[*mut f32; 6],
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
    // SAFETY: the caller's contract.
    unsafe { copy_each(p, state, range) }
}

/// [`copy_states`] one mass at a time.
///
/// # Safety
/// As [`copy_states`].
#[inline]
pub(crate) unsafe fn copy_each<V: Vector>(
    p: &[*mut f32; 6],
    state: &[State<V>],
    range: Range<usize>,
) {
    for (i, s) in state[range.clone()].iter().enumerate() {
        let i = range.start + i;
        let (x, v) = (s.position.to_vec3(), s.velocity.to_vec3());
        // SAFETY: `i < range.end`, within each column (the caller's contract).
        unsafe {
            *p[0].add(i) = x.x;
            *p[1].add(i) = x.y;
            *p[2].add(i) = x.z;
            *p[3].add(i) = v.x;
            *p[4].add(i) = v.y;
            *p[5].add(i) = v.z;
        }
    }
}
