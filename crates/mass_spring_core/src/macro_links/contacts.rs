//! Inter-particle contacts: the course notes' fully connected conditional link — every pair of masses
//! with a radius interacts through a spring-damper of rest length `r_i + r_j` while
//! `d < r_i + r_j` — made `O(n)` by a uniform grid.
//!
//! The grid's cells are `2 r_max` wide, so a pair in contact always lies in neighbouring cells.
//! Masses are counting-sorted by cell. Every mass then sums the forces of the masses in its own
//! and neighbouring cells **in increasing sorted order**; that fixed order makes the result
//! independent of the thread count, and equal to the brute-force `O(n²)` sum up to float
//! reassociation.
//!
//! In the usual (dense) case each pair is computed once and applied to both masses (`+F`, `−F`:
//! the two forces of a pair are exact opposites in floating point, so this gives the bits of the
//! per-mass gather at half the cost). Threads own contiguous ranges of the sorted masses; a mass
//! whose neighbours reach into the range below computes those pairs itself first, so no mass
//! is written by two threads and the order of every sum stays the same — whatever the ranges,
//! so on several threads the pass is cut in more pieces than threads, taken as each finishes.
//!
//! A pile at rest keeps its cells from step to step: when every participant is where the last
//! sort put it, that order is kept and only the states are copied again. Candidates are tested
//! four at a time (their coordinates side by side in per-coordinate tables), and touching
//! pairs' forces computed four at a time; every operation is the one-pair code's, so neither
//! changes a bit.

use core::ops::Range;
use core::sync::atomic::{AtomicU64, Ordering};

use crate::lanes::{LANES, cells_of_four, tension_over_length, touching_lanes};
use crate::macro_links::exclusion::Exclusion;
use crate::model::MassTable;
use crate::parallel::{Parallelism, Shared};
use crate::team::share;
use crate::vector::Vector;

/// The contact law: a spring-damper of rest length `r_i + r_j`, acting while `d < r_i + r_j`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactLaw {
    /// `k`, N/m.
    pub stiffness: f32,
    /// `z`, N·s/m, on the full relative velocity (as the course notes' spring-damper).
    pub damping: f32,
}

impl ContactLaw {
    /// Force on `i` from `j`, if they touch. Swapping `i` and `j` gives the exact opposite
    /// (every operation is sign-symmetric), which lets a pair be computed once.
    #[inline(always)]
    fn force<V: Vector>(&self, xi: V, vi: V, ri: f32, xj: V, vj: V, rj: f32) -> Option<V> {
        let delta = xj - xi;
        let reach = ri + rj;
        let d2 = delta.length_squared();
        if d2 >= reach * reach {
            return None;
        }
        let d = d2.sqrt();
        let spring = if d > 0.0 {
            delta * (self.stiffness * (d - reach) / d)
        } else {
            V::ZERO
        };
        Some(spring + (vj - vi) * self.damping)
    }
}

/// True when `i` takes part in contacts: it has a radius and is in the groups.
#[inline]
fn takes_part<V: Vector>(masses: &MassTable<V>, i: usize, mask: u32) -> bool {
    masses.radius[i] > 0.0 && masses.groups[i] & mask != 0
}

/// The contact grid, kept between steps so that its tables are reused.
///
/// Participants (masses with a radius, in the groups) are counting-sorted by cell and copied in
/// that order, so that neighbours are close in memory. Cells are keyed densely (row-major over
/// the bounding box, one empty cell of padding around it) when the box has at most 32 cells per
/// participant, plus a few thousand (a cloth, a sheet across a 3D box, stays dense: twice as fast
/// as the hash for the `drape` scene); a scattered set falls back to a spatial hash. In the dense
/// case the three cells of a row are one contiguous range of the sorted arrays.
#[derive(Clone, Debug, Default)]
pub struct ContactGrid {
    /// Participants in mass order, and their cells, keys and slots in cell order (same order).
    members: Vec<u32>,
    member_cell: Vec<[i32; 3]>,
    member_key: Vec<u32>,
    member_slot: Vec<u32>,
    /// The last sort's participants, keys and key map: when this sort finds them all again, it
    /// keeps its order and only refreshes the states (a settled pile, most steps).
    last_members: Vec<u32>,
    last_key: Vec<u32>,
    last_keys: Option<Keys>,
    /// Mass index of each participant, in cell order.
    sorted: Vec<u32>,
    /// Per participant in cell order: its cell's key, velocity (`DIM` floats each), radius,
    /// whether it moves, and its cell (hashed keys only).
    key: Vec<u32>,
    vel: Vec<f32>,
    rad: Vec<f32>,
    mobile: Vec<bool>,
    cell: Vec<[i32; 3]>,
    /// The positions, as `DIM` tables of one coordinate, [`ContactGrid::stride`] floats
    /// apart, for [`touching_lanes`]; these, `rad` and `mobile` have [`LANES`] entries of
    /// padding after the last participant, so that four candidates can always be loaded.
    columns: Vec<f32>,
    /// Cell (or bucket) `c` holds sorted participants `start[c]..start[c + 1]`.
    start: Vec<u32>,
    /// On several threads: each thread's count of its participants in each bucket, then its
    /// fill pointer there (`threads × buckets`).
    thread_start: Vec<u32>,
    /// Force summed on each participant, in cell order (`DIM` floats each).
    acc: Vec<f32>,
    /// Pairs tested at the last call (candidates in neighbouring cells: each pair once in the
    /// dense case, plus the pairs across two threads' ranges again; from both sides in the
    /// hashed case), for benchmarks.
    pub candidates: u64,
    /// Whether the last call found every participant in the cell of the call before, and so
    /// kept that call's order instead of sorting again.
    pub kept_order: bool,
    /// The last call's inverse cell size.
    inv_cell: f32,
    /// True: a settled pile's order is kept through the passes of a sort (cells, then keys,
    /// then states), not in one pass: the baseline of `benches/contacts.rs`.
    keep_in_passes: bool,
}

/// Where the counting sort writes each participant (the grid's sorted tables, sized for every
/// participant), so that threads can write disjoint slots at once.
struct SortedTables {
    sorted: Shared<u32>,
    key: Shared<u32>,
    vel: Shared<f32>,
    rad: Shared<f32>,
    mobile: Shared<bool>,
    /// With hashed keys only.
    cell: Option<Shared<[i32; 3]>>,
    /// The coordinate tables, `stride` floats apart.
    columns: Shared<f32>,
    stride: usize,
    /// Each participant's slot, in mass order.
    slot: Shared<u32>,
}

impl SortedTables {
    /// Writes participant `q` (in mass order) at slot `p`.
    ///
    /// # Safety
    /// `q` and `p` are below the number of participants the tables were sized for, and no
    /// other thread writes slot `p` meanwhile.
    #[inline(always)]
    unsafe fn place<V: Vector>(
        &self,
        masses: &MassTable<V>,
        members: &[u32],
        member_key: &[u32],
        member_cell: &[[i32; 3]],
        q: usize,
        p: usize,
    ) {
        let i = members[q];
        // SAFETY: the caller's contract.
        unsafe {
            *self.slot.at(q) = p as u32;
            *self.sorted.at(p) = i;
            *self.key.at(p) = member_key[q];
            self.refresh(masses, i as usize, p);
            if let Some(cell) = &self.cell {
                *cell.at(p) = member_cell[q];
            }
        }
    }

    /// Writes the state, radius and mobility of mass `i` at slot `p` (what changes from step
    /// to step).
    ///
    /// # Safety
    /// As [`SortedTables::place`]; `i` is a mass.
    #[inline(always)]
    unsafe fn refresh<V: Vector>(&self, masses: &MassTable<V>, i: usize, p: usize) {
        let d = V::DIM;
        // SAFETY: `i` is a mass (the caller's contract).
        let (s, radius, inv_mass) = unsafe {
            (
                *masses.state.get_unchecked(i),
                *masses.radius.get_unchecked(i),
                *masses.inv_mass.get_unchecked(i),
            )
        };
        // SAFETY: the caller's contract.
        unsafe {
            for c in 0..d {
                *self.vel.at(p * d + c) = s.velocity.coord(c);
                *self.columns.at(c * self.stride + p) = s.position.coord(c);
            }
            *self.rad.at(p) = radius;
            *self.mobile.at(p) = inv_mass > 0.0;
        }
    }
}

/// The cells of the participants `q .. q + 4` below `end`, a coordinate a row, computed four
/// at a time ([`cells_of_four`]); the lanes past `end` take `q`'s position, their cells to be
/// discarded.
#[inline(always)]
fn cells_of_members<V: Vector>(
    state: &[crate::model::State<V>],
    members: &[u32],
    q: usize,
    end: usize,
    inv_cell: f32,
) -> [[i32; LANES]; 3] {
    let mut x = [[0.0_f32; LANES]; 3];
    for j in 0..LANES {
        let p = state[members[if q + j < end { q + j } else { q }] as usize];
        for (d, x) in x.iter_mut().enumerate().take(V::DIM) {
            x[j] = p.position.coord(d);
        }
    }
    let mut c = [[0_i32; LANES]; 3];
    for (c, x) in c.iter_mut().zip(&x).take(V::DIM) {
        *c = cells_of_four(*x, inv_cell);
    }
    c
}

/// Runs `run(t, threads)` for every member `t` of `par`'s team when `threads > 1` (the team's
/// size), or `run(0, 1)` on this thread.
fn on_threads(threads: usize, par: &Parallelism, run: impl Fn(usize, usize) + Send + Sync) {
    if threads > 1 {
        par.members(|t, n| {
            assert!(n == threads && t < threads, "a team of {threads}");
            run(t, n);
        });
    } else {
        run(0, 1);
    }
}

/// The box of no cell: `(lo, hi)` at the far ends of `i32` in each of `DIM` coordinates.
fn empty_box<V: Vector>() -> ([i32; 3], [i32; 3]) {
    let (mut lo, mut hi) = ([0i32; 3], [0i32; 3]);
    lo[..V::DIM].fill(i32::MAX);
    hi[..V::DIM].fill(i32::MIN);
    (lo, hi)
}

/// The box `(lo, hi)` of cells widened to hold cell `c` (its `DIM` coordinates).
#[inline(always)]
fn widen<V: Vector>((mut lo, mut hi): ([i32; 3], [i32; 3]), c: [i32; 3]) -> ([i32; 3], [i32; 3]) {
    for d in 0..V::DIM {
        lo[d] = lo[d].min(c[d]);
        hi[d] = hi[d].max(c[d]);
    }
    (lo, hi)
}

/// A touching pair `k, m` found by [`ContactGrid::pairs_once`], waiting for its force: `k` in
/// the low half, `m` in the high one (one store).
type Touching = u64;

/// The pair `k, m`.
#[inline(always)]
fn touching(k: usize, m: usize) -> Touching {
    k as u64 | (m as u64) << 32
}

/// Participants below which the contact pass runs on one thread. Measured with a team of two
/// in `benches/contacts.rs` (the grid on one and two threads in one run, medians of five): at
/// 2,000 participants two threads took 0.85× one's time, at 3,000 0.95×, at 5,000 and 7,000
/// 0.69×, at 10,000 0.65× (the mass stages' 16,384 kept them on one thread before).
pub const MIN_PARALLEL_CONTACTS: usize = 4_096;

/// Touching pairs computed together.
const BATCH: usize = 64;

/// The pieces of the pair pass for each thread ([`Parallelism::claimed`]).
const PIECES: usize = 4;

/// The mask of the first `n` of four lanes.
#[inline(always)]
fn first_lanes(n: usize) -> u32 {
    (1u32 << n.min(LANES)) - 1
}

/// How cells map to keys.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Keys {
    /// Row-major over the padded bounding box `lo - 1 ..= hi + 1`.
    Dense { lo: [i32; 3], stride: [i64; 3] },
    /// A hash into `mask + 1` buckets.
    Hashed { mask: usize },
}

impl Keys {
    /// The keys for cells `lo ..= hi` of `count` participants: dense over the padded box when
    /// it has at most 32 cells a participant (plus a few thousand), hashed otherwise.
    fn for_box(lo: [i32; 3], hi: [i32; 3], count: usize) -> Keys {
        let ext: [i64; 3] = core::array::from_fn(|d| i64::from(hi[d]) - i64::from(lo[d]) + 3);
        let cells = ext[0].saturating_mul(ext[1]).saturating_mul(ext[2]);
        if cells <= 32 * count as i64 + 4096 {
            Keys::Dense {
                lo,
                stride: [1, ext[0], ext[0] * ext[1]],
            }
        } else {
            Keys::Hashed {
                mask: (count * 2).next_power_of_two() - 1,
            }
        }
    }

    #[inline]
    fn of(self, c: [i32; 3]) -> usize {
        match self {
            Keys::Dense { lo, stride } => {
                let k: i64 = (0..3)
                    .map(|d| i64::from(c[d] - lo[d] + 1) * stride[d])
                    .sum();
                k as usize
            }
            Keys::Hashed { mask } => {
                let h = (c[0] as u32).wrapping_mul(73_856_093)
                    ^ (c[1] as u32).wrapping_mul(19_349_663)
                    ^ (c[2] as u32).wrapping_mul(83_492_791);
                h as usize & mask
            }
        }
    }
}

/// The rows of neighbouring cells, as `(dz, dy)` offsets in increasing key order, that come
/// before a cell's own row (`BELOW`) and after it (`ABOVE`), in 2D and 3D.
type Rows = &'static [(i32, i32)];
const BELOW_2D: Rows = &[(0, -1)];
const ABOVE_2D: Rows = &[(0, 1)];
const BELOW_3D: Rows = &[(-1, -1), (-1, 0), (-1, 1), (0, -1)];
const ABOVE_3D: Rows = &[(0, 1), (1, -1), (1, 0), (1, 1)];

/// Vector `k` of a table of `V::DIM` floats per vector.
///
/// # Safety
/// `p` points to a table of at least `(k + 1) V::DIM` floats that no one writes now.
#[inline(always)]
unsafe fn load<V: Vector>(p: *const f32, k: usize) -> V {
    let at = |i: usize| {
        if i < V::DIM {
            // SAFETY: within vector `k` (the caller's contract).
            unsafe { *p.add(k * V::DIM + i) }
        } else {
            0.0
        }
    };
    V::from_vec3(glam::Vec3::new(at(0), at(1), at(2)))
}

/// Stores `v` as vector `k` of a table of `V::DIM` floats per vector.
///
/// # Safety
/// `p` points to a table of at least `(k + 1) V::DIM` floats that no one else writes now.
#[inline(always)]
unsafe fn store<V: Vector>(p: *mut f32, k: usize, v: V) {
    for i in 0..V::DIM {
        // SAFETY: within vector `k` (the caller's contract).
        unsafe { *p.add(k * V::DIM + i) = v.coord(i) };
    }
}

impl ContactGrid {
    /// An empty grid.
    pub fn new() -> Self {
        Self::default()
    }

    /// Keeps a settled pile's order through the passes of a sort (each participant's cell,
    /// then its key, then its state) instead of in one pass: the baseline of
    /// `benches/contacts.rs` (the same bits either way).
    pub fn keep_order_in_passes(&mut self) {
        self.keep_in_passes = true;
    }

    /// True when the last [`ContactGrid::apply`] found a pair touching (a contact force that is
    /// not zero).
    pub fn touched(&self) -> bool {
        self.acc.iter().any(|&f| f != 0.0)
    }

    /// Adds the contact forces to every mobile mass with a radius in `mask`. With `exclude`,
    /// the pairs it lists do not touch (masses joined by a link, or by a chain of `k` links:
    /// [`Exclusion::within_links`]).
    pub fn apply<V: Vector>(
        &mut self,
        masses: &mut MassTable<V>,
        law: ContactLaw,
        mask: u32,
        exclude: Option<&Exclusion>,
        par: &Parallelism,
    ) {
        self.candidates = 0;
        let Some(keys) = self.sort(masses, mask, par) else {
            return;
        };
        let count = self.sorted.len();
        // Not cleared here: each member clears its own share (cleared by this thread, the
        // other member's share would come from this core's cache).
        self.acc.resize(count * V::DIM, 0.0);
        let tested = AtomicU64::new(0);
        let acc = Shared(self.acc.as_mut_ptr());
        let this = &*self;
        match keys {
            Keys::Dense { stride, .. } => {
                let run = |mine: Range<usize>| {
                    // SAFETY: `pairs_once` writes only the entries of its own range `mine`,
                    // and the pieces are disjoint.
                    let n = unsafe { this.pairs_once::<V>(stride, law, exclude, mine, &acc) };
                    tested.fetch_add(n, Ordering::Relaxed);
                };
                if par.splits_from(count, MIN_PARALLEL_CONTACTS) {
                    // Any split gives the same bits: pieces taken as the members finish, so
                    // that a slower core takes fewer (a piece's first row of pairs, with the
                    // range below it, is computed again: a few % more work).
                    par.claimed(count, PIECES * par.threads(), run);
                } else {
                    run(0..count);
                }
            }
            Keys::Hashed { .. } => {
                let run = |t: usize, threads: usize| {
                    let mut n = 0;
                    for k in share(count, threads, t, 1) {
                        let (f, tested) = this.gather::<V>(keys, law, exclude, k);
                        // SAFETY: each member writes its own share of the table.
                        unsafe { store(acc.at(0), k, f) };
                        n += u64::from(tested);
                    }
                    tested.fetch_add(n, Ordering::Relaxed);
                };
                if par.splits_from(count, MIN_PARALLEL_CONTACTS) {
                    par.members(run);
                } else {
                    run(0, 1);
                }
            }
        }
        self.candidates = tested.into_inner();
        // Each participant is one mass: its force is added by whichever thread owns its slot.
        let force = Shared(masses.force.as_mut_ptr());
        let (sorted, mobile, acc) = (&self.sorted, &self.mobile, &self.acc);
        let add = |range: Range<usize>| {
            for k in range {
                if mobile[k] {
                    // SAFETY: `acc` holds `count` vectors; `sorted` names each mass once, below
                    // the table's length, so no two slots write the same force.
                    unsafe { *force.at(sorted[k] as usize) += load::<V>(acc.as_ptr(), k) };
                }
            }
        };
        if par.splits_from(count, MIN_PARALLEL_CONTACTS) {
            par.members(|t, n| add(share(count, n, t, 1)));
        } else {
            add(0..count);
        }
    }

    /// Counting-sorts the participants by cell into the grid's tables; `None` when fewer than
    /// two take part (or a radius is not finite). On several threads each phase is split by
    /// ranges of participants, and a participant lands where the one-thread sort puts it.
    fn sort<V: Vector>(
        &mut self,
        masses: &MassTable<V>,
        mask: u32,
        par: &Parallelism,
    ) -> Option<Keys> {
        let n = masses.len();
        let mut r_max = 0.0_f32;
        core::mem::swap(&mut self.members, &mut self.last_members);
        // Every mass written, those that take part kept: no branch, no push.
        self.members.resize(n, 0);
        let mut count = 0;
        for i in 0..n {
            let r = masses.radius[i];
            let part = takes_part(masses, i, mask);
            // A radius that takes part is > 0, never NaN.
            r_max = if part && r > r_max { r } else { r_max };
            self.members[count] = i as u32;
            count += usize::from(part);
        }
        self.members.truncate(count);
        let kept_before = core::mem::replace(&mut self.kept_order, false);
        if count < 2 || !r_max.is_finite() {
            self.last_keys = None;
            return None;
        }
        let threads = if par.splits_from(count, MIN_PARALLEL_CONTACTS) {
            par.threads()
        } else {
            1
        };
        // Any pair in contact is closer than 2 r_max: it lies in neighbouring cells.
        let inv_cell = 1.0 / (2.0 * r_max);
        let last_inv_cell = core::mem::replace(&mut self.inv_cell, inv_cell);
        // A settled pile (the last call kept its order): its cells, keys and states in one
        // pass, where the passes below would write each participant's cell and read it again.
        if let Some(keys @ Keys::Dense { .. }) = self.last_keys
            && kept_before
            && !self.keep_in_passes
            && inv_cell == last_inv_cell
            && self.members == self.last_members
            && self.keep_in_one_pass(masses, keys, threads, par)
        {
            self.kept_order = true;
            return Some(keys);
        }
        let (lo, hi) = self.cells(masses, inv_cell, threads, par);
        let keys = Keys::for_box(lo, hi, count);
        let cells = (0..3).fold(1_i64, |c, d| {
            c.saturating_mul(i64::from(hi[d]) - i64::from(lo[d]) + 3)
        });
        let (buckets, hashed) = match keys {
            Keys::Dense { .. } => (cells as usize, false),
            Keys::Hashed { mask } => (mask + 1, true),
        };
        let same_keys = self.keys_of(keys, threads, par);
        // The same participants with the same keys: the counting sort would give the last
        // order again, slot for slot, and the same buckets.
        let keep = same_keys && self.last_keys == Some(keys) && self.members == self.last_members;
        self.last_keys = Some(keys);
        let d = V::DIM;
        self.sorted.resize(count, 0);
        self.vel.resize(count * d, 0.0);
        self.rad.resize(count + LANES, 0.0);
        self.mobile.resize(count + LANES, false);
        self.columns.resize((count + LANES) * d, 0.0);
        self.key.resize(count, 0);
        self.member_slot.resize(count, 0);
        if keep {
            self.kept_order = true;
            self.place_again(masses, threads, par);
            return Some(keys);
        }
        self.cell.clear();
        if hashed {
            self.cell.resize(count, [0; 3]);
        }
        self.start.clear();
        self.start.resize(buckets + 1, 0);
        if threads > 1 {
            self.place_parallel(masses, buckets, threads, par);
            return Some(keys);
        }

        // Counting sort by key (stable: mass order within a cell).
        for &k in &self.member_key {
            self.start[k as usize + 1] += 1;
        }
        // The running sum in a register: through memory, each bucket would wait for the
        // store of the one before (15 % of a pass, measured).
        let mut total = 0;
        for s in &mut self.start {
            total += *s;
            *s = total;
        }
        // `start` itself is the fill pointer, then shifted back by one bucket.
        let out = self.sorted_tables();
        for q in 0..count {
            let k = self.member_key[q] as usize;
            let p = self.start[k] as usize;
            self.start[k] += 1;
            // SAFETY: `p < count`, and every table was sized for `count` participants above.
            unsafe {
                out.place(
                    masses,
                    &self.members,
                    &self.member_key,
                    &self.member_cell,
                    q,
                    p,
                )
            };
        }
        self.start.copy_within(0..buckets, 1);
        self.start[0] = 0;
        Some(keys)
    }

    /// Each participant's key into `member_key`; true when they are the last sort's keys.
    fn keys_of(&mut self, keys: Keys, threads: usize, par: &Parallelism) -> bool {
        core::mem::swap(&mut self.member_key, &mut self.last_key);
        let count = self.member_cell.len();
        // Every key is written below, each by the member that computes it.
        self.member_key.resize(count, 0);
        let comparable = self.last_key.len() == count;
        let differ = core::sync::atomic::AtomicBool::new(!comparable);
        let (key, cell, last) = (
            Shared(self.member_key.as_mut_ptr()),
            &self.member_cell,
            &self.last_key,
        );
        let run = |t: usize, n: usize| {
            let mut same = true;
            for q in share(count, n, t, 1) {
                let k = keys.of(cell[q]) as u32;
                // SAFETY: `q < count`; each member writes its own range.
                unsafe { *key.at(q) = k };
                same &= !comparable || last[q] == k;
            }
            if !same {
                differ.store(true, Ordering::Relaxed);
            }
        };
        on_threads(threads, par, run);
        !differ.into_inner()
    }

    /// The last sort's order kept: each participant's state copied again to its slot.
    fn place_again<V: Vector>(&mut self, masses: &MassTable<V>, threads: usize, par: &Parallelism) {
        let count = self.members.len();
        let out = self.sorted_tables();
        let (members, member_cell, slot) = (&self.members, &self.member_cell, &self.member_slot);
        let run = |t: usize, n: usize| {
            for q in share(count, n, t, 1) {
                let p = slot[q] as usize;
                // SAFETY: the slots are a permutation of `0..count` (the last sort's, of the
                // same participants): each member writes the slots of its own participants;
                // the participants are masses. The slot, mass and key of `p` are unchanged.
                unsafe {
                    out.refresh(masses, members[q] as usize, p);
                    if let Some(cell) = &out.cell {
                        *cell.at(p) = member_cell[q];
                    }
                }
            }
        };
        on_threads(threads, par, run);
    }

    /// The last sort's order kept in one pass over the participants (the same participants
    /// and cell size as the last call, which kept its order too), on `threads` threads, each
    /// taking a range of them: each participant's cell and key, compared with the last
    /// call's, and its state copied to its slot. True when every key is the last one and the
    /// cells' box gives the same `keys`; otherwise the caller sorts (the slots written here
    /// are all written again).
    fn keep_in_one_pass<V: Vector>(
        &mut self,
        masses: &MassTable<V>,
        keys: Keys,
        threads: usize,
        par: &Parallelism,
    ) -> bool {
        let count = self.members.len();
        if self.member_key.len() != count || self.member_slot.len() != count {
            return false;
        }
        let out = self.sorted_tables();
        let (members, slot, last) = (&self.members, &self.member_slot, &self.member_key);
        let (state, inv_cell) = (&masses.state, self.inv_cell);
        let (lo, hi) = empty_box::<V>();
        let empty = (lo, hi, true);
        // Per member: the box of its participants' cells, and whether their keys are the last.
        let mut found = vec![empty; threads];
        let found_at = Shared(found.as_mut_ptr());
        let run = |t: usize, n: usize| {
            let (mut lo, mut hi, _) = empty;
            let mine = share(count, n, t, 1);
            let mut same = true;
            for q in mine.clone().step_by(LANES) {
                let c = cells_of_members(state, members, q, mine.end, inv_cell);
                for j in 0..LANES.min(mine.end - q) {
                    let cell = [c[0][j], c[1][j], c[2][j]];
                    (lo, hi) = widen::<V>((lo, hi), cell);
                    same &= keys.of(cell) as u32 == last[q + j];
                    // SAFETY: the slots are a permutation of `0..count` (the last sort's, of
                    // the same participants), and the tables were sized for them: each member
                    // writes the slots of its own participants.
                    unsafe { out.refresh(masses, members[q + j] as usize, slot[q + j] as usize) };
                }
                if !same {
                    break;
                }
            }
            // SAFETY: `t < threads`, each member its own entry.
            unsafe { *found_at.at(t) = (lo, hi, same) };
        };
        on_threads(threads, par, run);
        let (mut lo, mut hi, mut same) = empty;
        for (l, h, s) in found {
            (lo, hi) = widen::<V>(widen::<V>((lo, hi), l), h);
            same &= s;
        }
        same && Keys::for_box(lo, hi, count) == keys
    }

    /// Each participant's cell into `member_cell`, and the lowest and highest cell coordinates.
    fn cells<V: Vector>(
        &mut self,
        masses: &MassTable<V>,
        inv_cell: f32,
        threads: usize,
        par: &Parallelism,
    ) -> ([i32; 3], [i32; 3]) {
        let count = self.members.len();
        // Every cell is written below, each by the member that computes it.
        self.member_cell.resize(count, [0; 3]);
        let state = &masses.state;
        let empty = empty_box::<V>();
        let mut bounds = vec![empty; threads];
        let out = Shared(bounds.as_mut_ptr());
        let cell = Shared(self.member_cell.as_mut_ptr());
        let members = &self.members;
        let run = |t: usize, n: usize| {
            let mut b = empty;
            let mine = share(count, n, t, 1);
            for q in mine.clone().step_by(LANES) {
                let c = cells_of_members(state, members, q, mine.end, inv_cell);
                for j in 0..LANES.min(mine.end - q) {
                    let c = [c[0][j], c[1][j], c[2][j]];
                    b = widen::<V>(b, c);
                    // SAFETY: `q + j < count`; each member writes its own range.
                    unsafe { *cell.at(q + j) = c };
                }
            }
            // SAFETY: `t < threads`, each member its own entry.
            unsafe { *out.at(t) = b };
        };
        on_threads(threads, par, run);
        bounds
            .into_iter()
            .fold(empty, |a, (lo, hi)| widen::<V>(widen::<V>(a, lo), hi))
    }

    /// The counting sort on `threads` threads: each counts its range of participants into its
    /// own buckets; one running sum gives, bucket by bucket, each thread's first slot after
    /// the threads before it (so that a cell keeps mass order); each then places its own.
    fn place_parallel<V: Vector>(
        &mut self,
        masses: &MassTable<V>,
        buckets: usize,
        threads: usize,
        par: &Parallelism,
    ) {
        let count = self.members.len();
        self.thread_start.clear();
        self.thread_start.resize(threads * buckets, 0);
        {
            let counts = Shared(self.thread_start.as_mut_ptr());
            let member_key = &self.member_key;
            par.members(|t, n| {
                assert!(n == threads && t < threads, "a team of {threads}");
                for q in share(count, n, t, 1) {
                    let k = member_key[q] as usize;
                    // SAFETY: `k < buckets`; each member its own row of counts.
                    unsafe { *counts.at(t * buckets + k) += 1 };
                }
            });
        }
        // The running sum over (bucket, thread), split by ranges of buckets: each member sums
        // its range, one pass adds the ranges' totals in order, then each member writes its
        // range's first slots (integers: the one-thread sums exactly). A dense grid has many
        // more buckets than participants: on one thread this pass was the sort's longest.
        let mut totals = vec![0u32; threads];
        {
            let counts = &self.thread_start;
            let out = Shared(totals.as_mut_ptr());
            par.members(|m, n| {
                assert!(n == threads && m < threads, "a team of {threads}");
                let sum = (0..threads)
                    .map(|t| {
                        let row = &counts[t * buckets..(t + 1) * buckets];
                        row[share(buckets, n, m, 1)].iter().sum::<u32>()
                    })
                    .sum();
                // SAFETY: each member its own entry.
                unsafe { *out.at(m) = sum };
            });
        }
        let mut total = 0u32;
        for sum in &mut totals {
            (*sum, total) = (total, total + *sum);
        }
        {
            let (counts, start) = (
                Shared(self.thread_start.as_mut_ptr()),
                Shared(self.start.as_mut_ptr()),
            );
            let totals = &totals;
            par.members(|m, n| {
                let mut running = totals[m];
                for k in share(buckets, n, m, 1) {
                    // SAFETY: bucket `k` is this member's alone: its start and its slot in
                    // every thread's row; `k < buckets`, `t < threads`.
                    unsafe {
                        *start.at(k) = running;
                        for t in 0..threads {
                            let slot = counts.at(t * buckets + k);
                            let c = *slot;
                            *slot = running;
                            running += c;
                        }
                    }
                }
            });
        }
        self.start[buckets] = total;
        let fill = Shared(self.thread_start.as_mut_ptr());
        let out = self.sorted_tables();
        let (members, member_key, member_cell) =
            (&self.members, &self.member_key, &self.member_cell);
        par.members(|t, n| {
            assert!(n == threads && t < threads, "a team of {threads}");
            for q in share(count, n, t, 1) {
                let k = member_key[q] as usize;
                // SAFETY: each member writes only its own fill pointers, and the slots they
                // hand out, which no other member is handed; `p < count`.
                unsafe {
                    let slot = fill.at(t * buckets + k);
                    let p = *slot as usize;
                    *slot += 1;
                    out.place(masses, members, member_key, member_cell, q, p);
                }
            }
        });
    }

    /// Pointers to the sorted tables, for [`SortedTables::place`].
    fn sorted_tables(&mut self) -> SortedTables {
        SortedTables {
            sorted: Shared(self.sorted.as_mut_ptr()),
            key: Shared(self.key.as_mut_ptr()),
            vel: Shared(self.vel.as_mut_ptr()),
            rad: Shared(self.rad.as_mut_ptr()),
            mobile: Shared(self.mobile.as_mut_ptr()),
            cell: (!self.cell.is_empty()).then_some(Shared(self.cell.as_mut_ptr())),
            columns: Shared(self.columns.as_mut_ptr()),
            stride: self.stride(),
            slot: Shared(self.member_slot.as_mut_ptr()),
        }
    }

    /// The distance between two coordinate tables in `columns`: the participants and
    /// [`LANES`] of padding.
    fn stride(&self) -> usize {
        self.sorted.len() + LANES
    }

    /// The position of sorted participant `k`, from the coordinate tables.
    ///
    /// # Safety
    /// `k` is below the number of participants.
    #[inline(always)]
    unsafe fn position<V: Vector>(&self, k: usize) -> V {
        let (columns, stride) = (self.columns.as_ptr(), self.stride());
        // SAFETY: coordinate `c < DIM` of participant `k` (the caller's contract).
        let at = |c: usize| unsafe { *columns.add(c * stride + k) };
        V::from_vec3(glam::Vec3::new(
            at(0),
            if V::DIM > 1 { at(1) } else { 0.0 },
            if V::DIM > 2 { at(2) } else { 0.0 },
        ))
    }

    /// The mobility of the four participants from `m`, as lane bits.
    #[inline(always)]
    fn mobile_lanes(&self, m: usize) -> u32 {
        // SAFETY: `mobile` has `LANES` entries of padding after the last participant.
        let four = unsafe { self.mobile.as_ptr().add(m).cast::<[u8; LANES]>().read() };
        // Byte j's low bit to bit 24 + j (the products do not overlap: no carry).
        ((u32::from_le_bytes(four) & 0x0101_0101).wrapping_mul(0x0102_0408) >> 24) & 0xF
    }

    /// The force on sorted participant `k` from `m`, if they touch and are not excluded.
    ///
    /// # Safety
    /// `k` and `m` are below the number of participants.
    #[inline(always)]
    unsafe fn pair<V: Vector>(
        &self,
        law: ContactLaw,
        exclude: Option<&Exclusion>,
        k: usize,
        m: usize,
    ) -> Option<V> {
        // SAFETY: `k` and `m` index the sorted tables (the caller's contract).
        let f = unsafe {
            law.force(
                self.position::<V>(k),
                load::<V>(self.vel.as_ptr(), k),
                *self.rad.get_unchecked(k),
                self.position::<V>(m),
                load::<V>(self.vel.as_ptr(), m),
                *self.rad.get_unchecked(m),
            )
        }?;
        match exclude {
            Some(x) if x.excludes(self.sorted[k] as usize, self.sorted[m]) => None,
            _ => Some(f),
        }
    }

    /// Dense keys: the contact forces on the sorted participants `mine`, each pair computed
    /// once. Pairs within `mine` add `+F` to the lower and `−F` to the upper participant; pairs
    /// with a participant below `mine` are computed first, by the upper one, and pairs with one
    /// above it add to the lower one only. Every participant thus sums its neighbours in
    /// increasing sorted order, as [`ContactGrid::gather`] would. Clears the entries `mine`
    /// first. Returns the pairs tested.
    ///
    /// # Safety
    /// `acc` points to `self.acc`, `V::DIM` floats for each participant; no other thread
    /// writes the entries `mine`.
    unsafe fn pairs_once<V: Vector>(
        &self,
        stride: [i64; 3],
        law: ContactLaw,
        exclude: Option<&Exclusion>,
        mine: Range<usize>,
        acc: &Shared<f32>,
    ) -> u64 {
        let (below, above): (Rows, Rows) = match V::DIM {
            1 => (&[], &[]),
            2 => (BELOW_2D, ABOVE_2D),
            _ => (BELOW_3D, ABOVE_3D),
        };
        // A row's key offset from its cell's.
        let offset = |(dz, dy): (i32, i32)| i64::from(dy) * stride[1] + i64::from(dz) * stride[2];
        let start = &self.start;
        // The three cells `x - 1 ..= x + 1` of the row at `offset` from key `key`: one range.
        let row = |key: u32, offset: i64| {
            let k = (i64::from(key) + offset) as usize;
            debug_assert!(
                k >= 1 && k + 2 < start.len(),
                "a neighbouring row in the padding"
            );
            // SAFETY: a participant's cell lies inside the bounding box, which has a cell of
            // padding on every side: the neighbouring cells `k - 1 ..= k + 1` are buckets, and
            // `start` has one entry more than the buckets.
            unsafe { *start.get_unchecked(k - 1) as usize..*start.get_unchecked(k + 2) as usize }
        };
        // At most four rows each side (3D).
        let (mut lower, mut upper) = ([0i64; 4], [0i64; 4]);
        for (o, &r) in lower.iter_mut().zip(below) {
            *o = offset(r);
        }
        for (o, &r) in upper.iter_mut().zip(above) {
            *o = offset(r);
        }
        let (lower, upper) = (&lower[..below.len()], &upper[..above.len()]);
        // SAFETY: the table's first float.
        let acc = unsafe { acc.at(0) };
        // SAFETY: `mine` is this member's (the caller's contract), within the table.
        unsafe {
            acc.add(mine.start * V::DIM)
                .write_bytes(0, mine.len() * V::DIM)
        };
        let (columns, stride, radius) = (self.columns.as_ptr(), self.stride(), self.rad.as_ptr());
        let mut tested = 0u64;
        // Room for a batch and one more group of lanes: four are written at once.
        let mut touching: [Touching; BATCH + LANES] = [0; BATCH + LANES];
        let mut found = 0;
        // Participants whose neighbours reach below `mine`: those pairs first, in order.
        if mine.start > 0 {
            for k in mine.clone() {
                let key = self.key[k];
                if row(key, lower.first().copied().unwrap_or(0)).start >= mine.start {
                    // Keys grow with `k`, and with them the lowest neighbour.
                    break;
                }
                if !self.mobile[k] {
                    continue;
                }
                let mut sum = V::ZERO;
                for &o in lower.iter().chain([&0]) {
                    let range = row(key, o);
                    for m in range.start..range.end.min(mine.start) {
                        tested += 1;
                        // SAFETY: both are participants.
                        if let Some(f) = unsafe { self.pair::<V>(law, exclude, k, m) } {
                            sum += f;
                        }
                    }
                }
                // SAFETY: `k` is in `mine`.
                unsafe { store(acc, k, sum) };
            }
        }
        for k in mine.clone() {
            // SAFETY: `k` is a participant.
            let (key, k_moves, xk, rk) = unsafe {
                let at = |c: usize| {
                    if c < V::DIM {
                        *columns.add(c * stride + k)
                    } else {
                        0.0
                    }
                };
                (
                    *self.key.get_unchecked(k),
                    *self.mobile.get_unchecked(k),
                    [at(0), at(1), at(2)],
                    *radius.add(k),
                )
            };
            let own = row(key, 0);
            // The rest of its own row, then the rows above (not a chained iterator: its state
            // machine cost a tenth of the pass).
            for r in 0..=upper.len() {
                let range = if r == 0 {
                    k + 1..own.end
                } else {
                    row(key, upper[r - 1])
                };
                if k_moves {
                    tested += range.len() as u64;
                }
                // Four candidates at a time: the neighbouring cells of a row are side by side.
                // Once at least, even on an empty range (its lanes masked off): a loop that may
                // not run costs a mispredicted branch on every other particle.
                let mut m = range.start;
                loop {
                    let mut partners = first_lanes(range.end.saturating_sub(m));
                    if !k_moves {
                        partners &= first_lanes(mine.end.saturating_sub(m)) & self.mobile_lanes(m);
                        tested += u64::from(partners.count_ones());
                    }
                    // SAFETY: `m ≤ count`, and every table has `LANES` entries of padding.
                    let touch = partners
                        & unsafe {
                            match V::DIM {
                                1 => touching_lanes::<1>(columns, stride, radius, m, xk, rk),
                                2 => touching_lanes::<2>(columns, stride, radius, m, xk, rk),
                                _ => touching_lanes::<3>(columns, stride, radius, m, xk, rk),
                            }
                        };
                    if let Some(x) = exclude {
                        for j in 0..LANES {
                            let mj = m + j;
                            if touch >> j & 1 != 0
                                && !x.excludes(self.sorted[k] as usize, self.sorted[mj])
                            {
                                touching[found] = self::touching(k, mj);
                                found += 1;
                            }
                        }
                    } else {
                        // Written whether they touch or not, kept if they do: no branch.
                        let pair = self::touching(k, m);
                        for j in 0..LANES {
                            // SAFETY: `found < BATCH` before the four (the batch is applied
                            // below once it holds `BATCH`), and the list has `LANES` more.
                            unsafe {
                                *touching.get_unchecked_mut(found) = pair + ((j as u64) << 32)
                            };
                            found += (touch >> j & 1) as usize;
                        }
                    }
                    if found >= BATCH {
                        // SAFETY: the pairs' participants are in the tables; `acc` as above.
                        unsafe { self.apply_touching::<V>(law, &touching[..found], mine.end, acc) };
                        found = 0;
                    }
                    m += LANES;
                    if m >= range.end {
                        break;
                    }
                }
            }
        }
        // SAFETY: as above.
        unsafe { self.apply_touching::<V>(law, &touching[..found], mine.end, acc) };
        tested
    }

    /// Applies the touching pairs found, in the order found (`+F` on `k`, and `−F` on `m` when
    /// it is below `end`, in this thread's range). Their square roots and divisions go four at
    /// a time ([`tension_over_length`], the same bits as one at a time): found one by one, each
    /// would wait for the last.
    ///
    /// # Safety
    /// Every `k` and `m` is a participant; `acc` as in [`ContactGrid::pairs_once`], and every
    /// `k`, and every `m` below `end`, is this thread's.
    #[inline(always)]
    unsafe fn apply_touching<V: Vector>(
        &self,
        law: ContactLaw,
        touching: &[Touching],
        end: usize,
        acc: *mut f32,
    ) {
        let (columns, stride) = (self.columns.as_ptr(), self.stride());
        let (vel, rad) = (self.vel.as_ptr(), self.rad.as_ptr());
        let d = V::DIM;
        // Coordinate by coordinate, four pairs a row (the operations of a pair's vectors, in
        // the same order: the same bits as one pair at a time).
        for four in touching.chunks(LANES) {
            // A short group repeats its first pair; those lanes are not applied.
            let pair = |j: usize| {
                let t = four[if j < four.len() { j } else { 0 }];
                (t as u32 as usize, (t >> 32) as usize)
            };
            let (k, m): ([usize; LANES], [usize; LANES]) = (
                core::array::from_fn(|j| pair(j).0),
                core::array::from_fn(|j| pair(j).1),
            );
            let mut delta = [[0.0_f32; LANES]; 3];
            let mut dv = [[0.0_f32; LANES]; 3];
            let mut reach = [0.0_f32; LANES];
            for j in 0..LANES {
                // SAFETY: participants (the caller's contract).
                unsafe {
                    for c in 0..d {
                        delta[c][j] =
                            *columns.add(c * stride + m[j]) - *columns.add(c * stride + k[j]);
                        dv[c][j] = *vel.add(m[j] * d + c) - *vel.add(k[j] * d + c);
                    }
                    reach[j] = *rad.add(k[j]) + *rad.add(m[j]);
                }
            }
            let mut d2 = [0.0_f32; LANES];
            for j in 0..LANES {
                d2[j] = (1..d).fold(delta[0][j] * delta[0][j], |s, c| {
                    s + delta[c][j] * delta[c][j]
                });
            }
            // Coincident masses have no direction: computed on 1, the spring discarded below.
            let apart = d2.map(|d2| d2 > 0.0);
            let x: [f32; LANES] = core::array::from_fn(|j| if apart[j] { d2[j] } else { 1.0 });
            let s = tension_over_length::<true>(x, &[law.stiffness; LANES], &reach);
            let mut f = [[0.0_f32; LANES]; 3];
            for c in 0..d {
                for j in 0..LANES {
                    let spring = if apart[j] { delta[c][j] * s[j] } else { 0.0 };
                    f[c][j] = spring + dv[c][j] * law.damping;
                }
            }
            for j in 0..four.len() {
                // SAFETY: this thread's entries (the caller's contract).
                unsafe {
                    for (c, f) in f.iter().enumerate().take(d) {
                        *acc.add(k[j] * d + c) += f[j];
                    }
                    if m[j] < end {
                        for (c, f) in f.iter().enumerate().take(d) {
                            *acc.add(m[j] * d + c) -= f[j];
                        }
                    }
                }
            }
        }
    }

    /// The contact force on sorted participant `k` from every neighbour, in the order of the
    /// neighbouring cells (the hashed keys, whose buckets are in no spatial order), and the
    /// pairs tested.
    fn gather<V: Vector>(
        &self,
        keys: Keys,
        law: ContactLaw,
        exclude: Option<&Exclusion>,
        k: usize,
    ) -> (V, u32) {
        if !self.mobile[k] {
            return (V::ZERO, 0);
        }
        let ci = self.cell[k];
        let span = |d: usize| if d < V::DIM { -1..=1 } else { 0..=0 };
        let (mut acc, mut tested) = (V::ZERO, 0u32);
        for oz in span(2) {
            for oy in span(1) {
                for ox in span(0) {
                    let c = [ci[0] + ox, ci[1] + oy, ci[2] + oz];
                    let b = keys.of(c);
                    // Another cell may share the bucket: check it.
                    for m in self.start[b] as usize..self.start[b + 1] as usize {
                        if m == k || self.cell[m] != c {
                            continue;
                        }
                        tested += 1;
                        // SAFETY: both are participants.
                        if let Some(f) = unsafe { self.pair::<V>(law, exclude, k, m) } {
                            acc += f;
                        }
                    }
                }
            }
        }
        (acc, tested)
    }
}

/// The same forces by testing every pair (`O(n²)`): the reference the grid is checked against.
pub fn brute_force_contacts<V: Vector>(
    masses: &mut MassTable<V>,
    law: ContactLaw,
    mask: u32,
    exclude: Option<&Exclusion>,
    par: &Parallelism,
) {
    let n = masses.len();
    let parts: Vec<u32> = (0..n as u32)
        .filter(|&i| takes_part(masses, i as usize, mask))
        .collect();
    let (state, radius, inv_mass) = (&masses.state, &masses.radius, &masses.inv_mass);
    par.for_each(&mut masses.force, |i, f| {
        if inv_mass[i] <= 0.0 || parts.binary_search(&(i as u32)).is_err() {
            return;
        }
        let si = state[i];
        let mut acc = V::ZERO;
        for &j in &parts {
            let ju = j as usize;
            if ju == i {
                continue;
            }
            let sj = state[ju];
            if let Some(fij) = law.force(
                si.position,
                si.velocity,
                radius[i],
                sj.position,
                sj.velocity,
                radius[ju],
            ) && !exclude.is_some_and(|x| x.excludes(i, j))
            {
                acc += fij;
            }
        }
        *f += acc;
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lanes::cell_coordinate;
    use crate::model::Model;
    use glam::{Vec2, Vec3};

    /// A deterministic pseudo-random sequence in [0, 1).
    fn lcg(seed: &mut u64) -> f32 {
        *seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((*seed >> 40) as f32) / (1u64 << 24) as f32
    }

    fn random_model<V: Vector>(n: usize, side: f32, seed: u64) -> Model<V> {
        let mut s = seed;
        let mut m = Model::new();
        for _ in 0..n {
            let p = V::from_vec3(Vec3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * side);
            let v = V::from_vec3(Vec3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s)) - 0.5);
            let i = m.add_particle(1.0, p, v).unwrap() as usize;
            m.masses.radius[i] = 0.02 + 0.03 * lcg(&mut s);
        }
        m
    }

    /// Adds a far-away mass: the bounding box becomes too sparse for dense keys (the hash
    /// path).
    fn add_outlier<V: Vector>(m: &mut Model<V>) {
        let far = V::from_vec3(Vec3::splat(1e5));
        let i = m.add_particle(1.0, far, V::ZERO).unwrap() as usize;
        m.masses.radius[i] = 0.01;
    }

    fn compare<V: Vector>(n: usize, side: f32, outlier: bool) -> (f32, u64) {
        let law = ContactLaw {
            stiffness: 1000.0,
            damping: 0.5,
        };
        let mut grid_model = random_model::<V>(n, side, 7);
        if outlier {
            add_outlier(&mut grid_model);
        }
        let mut brute_model = grid_model.clone();
        let mut grid = ContactGrid::new();
        let par = Parallelism::Sequential;
        grid.apply(&mut grid_model.masses, law, u32::MAX, None, &par);
        brute_force_contacts(&mut brute_model.masses, law, u32::MAX, None, &par);
        let mut worst = 0.0_f32;
        let mut touching = 0;
        for (g, b) in grid_model
            .masses
            .force
            .iter()
            .zip(&brute_model.masses.force)
        {
            worst = worst.max((*g - *b).length() / (1.0 + b.length()));
            if b.length() > 0.0 {
                touching += 1;
            }
        }
        assert!(touching > n / 10, "the test has contacts ({touching})");
        (worst, grid.candidates)
    }

    #[test]
    fn grid_equals_brute_force_on_1k_random_particles_2d() {
        for outlier in [false, true] {
            let (worst, candidates) = compare::<Vec2>(1000, 1.0, outlier);
            assert!(worst < 1e-5, "relative difference {worst}");
            assert!(
                candidates < 1000 * 999 / 10,
                "the grid prunes ({candidates} pairs tested)"
            );
        }
    }

    #[test]
    fn grid_equals_brute_force_on_1k_random_particles_3d() {
        for outlier in [false, true] {
            let (worst, _) = compare::<Vec3>(1000, 0.4, outlier);
            assert!(worst < 1e-5, "relative difference {worst}");
        }
    }

    /// Each pair computed once, over any split of the sorted masses into ranges, gives the
    /// per-mass gather's bits: the same sums in the same order (the two forces of a pair being
    /// exact opposites). Fixed masses and excluded pairs among them.
    fn pairs_once_is_the_gather<V: Vector>(n: usize, side: f32) {
        let law = ContactLaw {
            stiffness: 1000.0,
            damping: 0.5,
        };
        let mut m = random_model::<V>(n, side, 11);
        for i in (0..n).step_by(7) {
            m.masses.inv_mass[i] = 0.0;
        }
        let ends: Vec<[u32; 2]> = (0..n as u32 - 1).step_by(3).map(|i| [i, i + 1]).collect();
        let exclusion = Exclusion::within_links(n, &ends, 1);
        let mut grid = ContactGrid::new();
        let keys = grid
            .sort(&m.masses, u32::MAX, &Parallelism::Sequential)
            .expect("participants");
        // The gather on the same sort, with hashed keys' cells (the dense keys need none).
        grid.cell = (0..n)
            .map(|k| {
                let x = unsafe { grid.position::<V>(k) };
                let inv_cell = 1.0 / (2.0 * grid.rad.iter().copied().fold(0.0, f32::max));
                core::array::from_fn(|d| {
                    if d < V::DIM {
                        cell_coordinate(x.coord(d), inv_cell)
                    } else {
                        0
                    }
                })
            })
            .collect();
        assert!(matches!(keys, Keys::Dense { .. }), "dense keys");
        let gathered: Vec<[u32; 3]> = (0..n)
            .map(|k| {
                let (f, _) = grid.gather::<V>(keys, law, Some(&exclusion), k);
                f.to_vec3().to_array().map(f32::to_bits)
            })
            .collect();
        let touching = gathered.iter().filter(|f| **f != [0; 3]).count();
        assert!(touching > n / 5, "the test has contacts ({touching})");
        let Keys::Dense { stride, .. } = keys else {
            unreachable!()
        };
        for parts in [1, 2, 3, 7] {
            grid.acc = vec![0.0; n * V::DIM];
            let acc = Shared(grid.acc.as_mut_ptr());
            for t in 0..parts {
                let mine = share(n, parts, t, 1);
                // SAFETY: one range at a time, within the table.
                unsafe { grid.pairs_once::<V>(stride, law, Some(&exclusion), mine, &acc) };
            }
            for (k, expected) in gathered.iter().enumerate() {
                if grid.mobile[k] {
                    // SAFETY: `n` vectors.
                    let f = unsafe { load::<V>(grid.acc.as_ptr(), k) };
                    let bits = f.to_vec3().to_array().map(f32::to_bits);
                    assert_eq!(bits, *expected, "{parts} parts, {k}");
                }
            }
        }
    }

    #[test]
    fn each_pair_once_gives_the_gathers_bits() {
        pairs_once_is_the_gather::<f32>(300, 3.0);
        pairs_once_is_the_gather::<Vec2>(2000, 1.5);
        pairs_once_is_the_gather::<Vec3>(2000, 0.5);
    }

    /// The counting sort on 2 or 3 threads places every participant where the one-thread sort
    /// does, with dense keys and with hashed ones (a far-away mass), in 2D and 3D.
    fn sorts_alike<V: Vector>(n: usize, side: f32, outlier: bool) {
        let mut m = random_model::<V>(n, side, 11);
        if outlier {
            add_outlier(&mut m);
        }
        // A few fixed and a few left out (no radius): the sort keeps them apart.
        for i in (0..n).step_by(97) {
            m.masses.inv_mass[i] = 0.0;
            m.masses.mass[i] = f32::INFINITY;
        }
        for i in (5..n).step_by(89) {
            m.masses.radius[i] = 0.0;
        }
        let tables = |par: &Parallelism| {
            let mut grid = ContactGrid::new();
            let keys = grid.sort(&m.masses, u32::MAX, par).expect("participants");
            let hashed = matches!(keys, Keys::Hashed { .. });
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            (
                hashed,
                grid.sorted.clone(),
                grid.key.clone(),
                bits(&grid.columns),
                bits(&grid.vel),
                bits(&grid.rad),
                grid.mobile.clone(),
                grid.cell.clone(),
                grid.start.clone(),
            )
        };
        let one = tables(&Parallelism::Sequential);
        assert_eq!(one.0, outlier, "the keys the test means");
        for threads in [2, 3] {
            let par = Parallelism::with_threads(threads).unwrap();
            assert!(
                par.splits_from(n, MIN_PARALLEL_CONTACTS),
                "large enough to split"
            );
            assert!(tables(&par) == one, "{threads} threads, {n} participants");
        }
    }

    #[test]
    fn the_parallel_sort_places_every_participant_where_one_thread_does() {
        sorts_alike::<Vec2>(30_000, 4.0, false);
        sorts_alike::<Vec2>(30_000, 4.0, true);
        sorts_alike::<Vec3>(20_000, 1.5, false);
        sorts_alike::<Vec3>(20_000, 1.5, true);
        // Just past the cut-off: a few hundred participants a member.
        sorts_alike::<Vec2>(MIN_PARALLEL_CONTACTS + 7, 4.0, false);
    }

    /// A grid that keeps the last step's order gives a fresh grid's bits: after the velocities
    /// change (every participant in its cell: the order is kept) and after one particle crosses
    /// into another cell (sorted again), on one and two threads, with dense and hashed keys.
    fn kept_order_is_a_fresh_sort<V: Vector>(n: usize, side: f32, outlier: bool) {
        let law = ContactLaw {
            stiffness: 1000.0,
            damping: 0.5,
        };
        let mut m = random_model::<V>(n, side, 5);
        if outlier {
            add_outlier(&mut m);
        }
        let bits = |f: &[V]| -> Vec<[u32; 3]> {
            f.iter()
                .map(|v| v.to_vec3().to_array().map(f32::to_bits))
                .collect()
        };
        for par in [
            Parallelism::Sequential,
            Parallelism::with_threads(2).unwrap(),
        ] {
            let mut kept = ContactGrid::new();
            let pass = |grid: &mut ContactGrid, m: &mut Model<V>| {
                m.masses.force.fill(V::ZERO);
                grid.apply(&mut m.masses, law, u32::MAX, None, &par);
                bits(&m.masses.force)
            };
            pass(&mut kept, &mut m);
            assert!(!kept.kept_order, "the first call sorts");
            for s in &mut m.masses.state {
                s.velocity = s.velocity * -0.5 + V::from_vec3(Vec3::splat(0.25));
            }
            let again = pass(&mut kept, &mut m);
            assert!(kept.kept_order, "nothing changed cell: the order is kept");
            assert_eq!(again, pass(&mut ContactGrid::new(), &mut m));
            // Kept once more, now in one pass (the last call kept too): the bits of the sort's
            // passes and of a fresh sort, the new velocities read.
            for s in &mut m.masses.state {
                s.velocity = s.velocity * 0.75 - V::from_vec3(Vec3::splat(0.5));
            }
            let once = pass(&mut kept, &mut m);
            assert!(kept.kept_order, "nothing changed cell: the order is kept");
            let mut in_passes = ContactGrid::new();
            in_passes.keep_order_in_passes();
            for _ in 0..2 {
                pass(&mut in_passes, &mut m);
            }
            assert_eq!(once, pass(&mut in_passes, &mut m));
            assert!(in_passes.kept_order);
            assert_eq!(once, pass(&mut ContactGrid::new(), &mut m));
            assert_ne!(once, again, "the velocities changed the forces");
            // Two particles of the first quarter swap places: the cells' box is the same, two
            // keys are not (on two threads, both in the first member's range).
            let (i, j) = (n / 8, n / 4);
            let (xi, xj) = (m.masses.state[i].position, m.masses.state[j].position);
            (m.masses.state[i].position, m.masses.state[j].position) = (xj, xi);
            let swapped = pass(&mut kept, &mut m);
            assert!(!kept.kept_order, "two particles changed cell: sorted again");
            assert_eq!(swapped, pass(&mut ContactGrid::new(), &mut m));
            // Kept twice again, to reach the one pass before the move below.
            pass(&mut kept, &mut m);
            pass(&mut kept, &mut m);
            assert!(kept.kept_order);
            // A touching particle moved three cells away along x.
            let i = (0..n)
                .find(|&i| m.masses.force[i] != V::ZERO)
                .expect("a touching particle");
            let r = m.masses.radius.iter().copied().fold(0.0, f32::max);
            m.masses.state[i].position += V::from_vec3(Vec3::X * 6.0 * r);
            let moved = pass(&mut kept, &mut m);
            assert!(!kept.kept_order, "a particle changed cell: sorted again");
            assert_eq!(moved, pass(&mut ContactGrid::new(), &mut m));
            assert_ne!(moved, again, "the move changed the forces");
        }
    }

    #[test]
    fn a_kept_order_gives_a_fresh_sorts_bits() {
        kept_order_is_a_fresh_sort::<Vec2>(30_000, 4.0, false);
        kept_order_is_a_fresh_sort::<Vec2>(30_000, 4.0, true);
        kept_order_is_a_fresh_sort::<Vec3>(20_000, 1.5, false);
        kept_order_is_a_fresh_sort::<f32>(3_000, 30.0, false);
    }

    #[test]
    fn thread_count_does_not_change_the_bits() {
        let law = ContactLaw {
            stiffness: 1000.0,
            damping: 0.5,
        };
        let run = |par: Parallelism| {
            let mut m = random_model::<Vec2>(40_000, 6.0, 3);
            ContactGrid::new().apply(&mut m.masses, law, u32::MAX, None, &par);
            m.masses.force
        };
        let one = run(Parallelism::Sequential);
        let two = run(Parallelism::with_threads(2).unwrap());
        assert!(
            one.iter()
                .zip(&two)
                .all(|(a, b)| a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits))
        );
    }

    #[test]
    fn linked_masses_can_be_excluded() {
        let law = ContactLaw {
            stiffness: 1000.0,
            damping: 0.0,
        };
        let mut m = Model::<Vec2>::new();
        let a = m.add_particle(1.0, Vec2::ZERO, Vec2::ZERO).unwrap();
        let b = m
            .add_particle(1.0, Vec2::new(0.05, 0.0), Vec2::ZERO)
            .unwrap();
        m.masses.radius = vec![0.04, 0.04];
        m.add_link(a, b, crate::LinkLaw::damper(0.0)).unwrap();
        let exclusion = Exclusion::within_links(2, m.links.ends(), 1);
        let mut grid = ContactGrid::new();
        grid.apply(
            &mut m.masses,
            law,
            u32::MAX,
            Some(&exclusion),
            &Parallelism::Sequential,
        );
        assert_eq!(m.masses.force, vec![Vec2::ZERO; 2]);
        grid.apply(&mut m.masses, law, u32::MAX, None, &Parallelism::Sequential);
        // Overlap 0.03: 30 N apart.
        assert!((m.masses.force[0] - Vec2::new(-30.0, 0.0)).length() < 1e-3);
        assert_eq!(m.masses.force[0], -m.masses.force[1]);
    }
}
