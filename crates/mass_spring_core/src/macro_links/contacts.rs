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
//! is written by two threads and the order of every sum stays the same.

use core::ops::Range;
use core::sync::atomic::{AtomicU64, Ordering};

use crate::lanes::{LANES, tension_over_length};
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

/// `x.floor() as i32` without the library call `floor` is on x86-64 without SSE4.1 (5 % of a
/// cloth's contact pass): truncation, one less for negative non-integers. Saturates as `as`
/// does (NaN gives 0).
#[inline]
fn floor_to_i32(x: f32) -> i32 {
    let t = x as i32;
    t.saturating_sub(i32::from(x < t as f32))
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
    /// Participants in mass order, and their cells and keys (same order).
    members: Vec<u32>,
    member_cell: Vec<[i32; 3]>,
    member_key: Vec<u32>,
    /// Mass index of each participant, in cell order.
    sorted: Vec<u32>,
    /// Per participant in cell order: its cell's key, position and velocity (`DIM` floats
    /// each), radius, whether it moves, and its cell (hashed keys only).
    key: Vec<u32>,
    pos: Vec<f32>,
    vel: Vec<f32>,
    rad: Vec<f32>,
    mobile: Vec<bool>,
    cell: Vec<[i32; 3]>,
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
}

/// Where the counting sort writes each participant (the grid's sorted tables, sized for every
/// participant), so that threads can write disjoint slots at once.
struct SortedTables {
    sorted: Shared<u32>,
    key: Shared<u32>,
    pos: Shared<f32>,
    vel: Shared<f32>,
    rad: Shared<f32>,
    mobile: Shared<bool>,
    /// With hashed keys only.
    cell: Option<Shared<[i32; 3]>>,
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
        let d = V::DIM;
        let i = members[q];
        let s = masses.state[i as usize];
        // SAFETY: the caller's contract.
        unsafe {
            *self.sorted.at(p) = i;
            *self.key.at(p) = member_key[q];
            for c in 0..d {
                *self.pos.at(p * d + c) = s.position.coord(c);
                *self.vel.at(p * d + c) = s.velocity.coord(c);
            }
            *self.rad.at(p) = masses.radius[i as usize];
            *self.mobile.at(p) = masses.inv_mass[i as usize] > 0.0;
            if let Some(cell) = &self.cell {
                *cell.at(p) = member_cell[q];
            }
        }
    }
}

/// A touching pair found by [`ContactGrid::pairs_once`], waiting for its force.
struct Touching {
    k: u32,
    m: u32,
    d2: f32,
    reach: f32,
    /// Whether `m` is in the finding thread's range (it then receives `−F`).
    inside: bool,
}

/// Touching pairs computed together.
const BATCH: usize = 64;

/// How cells map to keys.
#[derive(Clone, Copy)]
enum Keys {
    /// Row-major over the padded bounding box `lo - 1 ..= hi + 1`.
    Dense { lo: [i32; 3], stride: [i64; 3] },
    /// A hash into `mask + 1` buckets.
    Hashed { mask: usize },
}

impl Keys {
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
        self.acc.clear();
        self.acc.resize(count * V::DIM, 0.0);
        let tested = AtomicU64::new(0);
        let acc = Shared(self.acc.as_mut_ptr());
        let this = &*self;
        match keys {
            Keys::Dense { stride, .. } => {
                let run = |t: usize, threads: usize| {
                    let mine = share(count, threads, t, 1);
                    // SAFETY: `pairs_once` writes only the entries of its own range `mine`,
                    // and the ranges of the members are disjoint.
                    let n = unsafe { this.pairs_once::<V>(stride, law, exclude, mine, &acc) };
                    tested.fetch_add(n, Ordering::Relaxed);
                };
                if par.splits(count) {
                    par.members(run);
                } else {
                    run(0, 1);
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
                if par.splits(count) {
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
        if par.splits(count) {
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
        self.members.clear();
        for i in 0..n {
            if takes_part(masses, i, mask) {
                r_max = r_max.max(masses.radius[i]);
                self.members.push(i as u32);
            }
        }
        let count = self.members.len();
        if count < 2 || !r_max.is_finite() {
            return None;
        }
        let threads = if par.splits(count) { par.threads() } else { 1 };
        // Any pair in contact is closer than 2 r_max: it lies in neighbouring cells.
        let inv_cell = 1.0 / (2.0 * r_max);
        let (lo, hi) = self.cells(masses, inv_cell, threads, par);
        let ext: [i64; 3] = core::array::from_fn(|d| i64::from(hi[d]) - i64::from(lo[d]) + 3);
        let cells = ext[0].saturating_mul(ext[1]).saturating_mul(ext[2]);
        let keys = if cells <= 32 * count as i64 + 4096 {
            Keys::Dense {
                lo,
                stride: [1, ext[0], ext[0] * ext[1]],
            }
        } else {
            Keys::Hashed {
                mask: (count * 2).next_power_of_two() - 1,
            }
        };
        let (buckets, hashed) = match keys {
            Keys::Dense { .. } => (cells as usize, false),
            Keys::Hashed { mask } => (mask + 1, true),
        };
        let d = V::DIM;
        self.sorted.resize(count, 0);
        self.pos.resize(count * d, 0.0);
        self.vel.resize(count * d, 0.0);
        self.rad.resize(count, 0.0);
        self.mobile.resize(count, false);
        self.key.resize(count, 0);
        self.cell.clear();
        if hashed {
            self.cell.resize(count, [0; 3]);
        }
        self.start.clear();
        self.start.resize(buckets + 1, 0);
        self.member_key.clear();
        self.member_key.resize(count, 0);
        if threads > 1 {
            self.place_parallel(masses, keys, buckets, threads, par);
            return Some(keys);
        }

        // Counting sort by key (stable: mass order within a cell).
        for (q, &c) in self.member_cell.iter().enumerate() {
            let k = keys.of(c);
            self.member_key[q] = k as u32;
            self.start[k + 1] += 1;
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

    /// Each participant's cell into `member_cell`, and the lowest and highest cell coordinates.
    fn cells<V: Vector>(
        &mut self,
        masses: &MassTable<V>,
        inv_cell: f32,
        threads: usize,
        par: &Parallelism,
    ) -> ([i32; 3], [i32; 3]) {
        let count = self.members.len();
        self.member_cell.clear();
        self.member_cell.resize(count, [0; 3]);
        let cell_of = |i: u32| {
            let x = masses.state[i as usize].position;
            let mut c = [0i32; 3];
            for (d, cd) in c.iter_mut().enumerate().take(V::DIM) {
                // `as` saturates: far-away masses share the extreme cells, still correct.
                *cd = floor_to_i32(x.coord(d) * inv_cell).clamp(-(1 << 28), 1 << 28);
            }
            c
        };
        let mut empty = ([0i32; 3], [0i32; 3]);
        empty.0[..V::DIM].fill(i32::MAX);
        empty.1[..V::DIM].fill(i32::MIN);
        let widen = |(mut lo, mut hi): ([i32; 3], [i32; 3]), c: [i32; 3]| {
            for d in 0..V::DIM {
                lo[d] = lo[d].min(c[d]);
                hi[d] = hi[d].max(c[d]);
            }
            (lo, hi)
        };
        let mut bounds = vec![empty; threads];
        let out = Shared(bounds.as_mut_ptr());
        let cell = Shared(self.member_cell.as_mut_ptr());
        let members = &self.members;
        let run = |t: usize, n: usize| {
            let mut b = empty;
            for q in share(count, n, t, 1) {
                let c = cell_of(members[q]);
                b = widen(b, c);
                // SAFETY: `q < count`; each member writes its own range.
                unsafe { *cell.at(q) = c };
            }
            // SAFETY: `t < threads`, each member its own entry.
            unsafe { *out.at(t) = b };
        };
        if threads > 1 {
            par.members(|t, n| {
                assert!(n == threads && t < threads, "a team of {threads}");
                run(t, n);
            });
        } else {
            run(0, 1);
        }
        bounds
            .into_iter()
            .fold(empty, |a, (lo, hi)| widen(widen(a, lo), hi))
    }

    /// The counting sort on `threads` threads: each counts its range of participants into its
    /// own buckets; one running sum gives, bucket by bucket, each thread's first slot after
    /// the threads before it (so that a cell keeps mass order); each then places its own.
    fn place_parallel<V: Vector>(
        &mut self,
        masses: &MassTable<V>,
        keys: Keys,
        buckets: usize,
        threads: usize,
        par: &Parallelism,
    ) {
        let count = self.members.len();
        self.thread_start.clear();
        self.thread_start.resize(threads * buckets, 0);
        {
            let counts = Shared(self.thread_start.as_mut_ptr());
            let key = Shared(self.member_key.as_mut_ptr());
            let member_cell = &self.member_cell;
            par.members(|t, n| {
                assert!(n == threads && t < threads, "a team of {threads}");
                for q in share(count, n, t, 1) {
                    let k = keys.of(member_cell[q]);
                    // SAFETY: `q < count`, `k < buckets`; each member its own range of
                    // participants and its own row of counts.
                    unsafe {
                        *key.at(q) = k as u32;
                        *counts.at(t * buckets + k) += 1;
                    }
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
            pos: Shared(self.pos.as_mut_ptr()),
            vel: Shared(self.vel.as_mut_ptr()),
            rad: Shared(self.rad.as_mut_ptr()),
            mobile: Shared(self.mobile.as_mut_ptr()),
            cell: (!self.cell.is_empty()).then_some(Shared(self.cell.as_mut_ptr())),
        }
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
                load::<V>(self.pos.as_ptr(), k),
                load::<V>(self.vel.as_ptr(), k),
                *self.rad.get_unchecked(k),
                load::<V>(self.pos.as_ptr(), m),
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
    /// increasing sorted order, as [`ContactGrid::gather`] would. Returns the pairs tested.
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
            start[k - 1] as usize..start[k + 2] as usize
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
        let pos = self.pos.as_ptr();
        let mut tested = 0u64;
        let mut touching = Vec::with_capacity(BATCH);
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
            let key = self.key[k];
            let k_moves = self.mobile[k];
            // SAFETY: `k` is a participant.
            let (xk, rk) = unsafe { (load::<V>(pos, k), *self.rad.get_unchecked(k)) };
            let own = row(key, 0);
            for range in core::iter::once(k + 1..own.end).chain(upper.iter().map(|&o| row(key, o)))
            {
                for m in range {
                    let inside = m < mine.end;
                    if !(k_moves || inside && self.mobile[m]) {
                        continue;
                    }
                    tested += 1;
                    // SAFETY: `m` is a participant.
                    let (xm, rm) = unsafe { (load::<V>(pos, m), *self.rad.get_unchecked(m)) };
                    let reach = rk + rm;
                    let d2 = (xm - xk).length_squared();
                    if d2 >= reach * reach
                        || exclude
                            .is_some_and(|x| x.excludes(self.sorted[k] as usize, self.sorted[m]))
                    {
                        continue;
                    }
                    touching.push(Touching {
                        k: k as u32,
                        m: m as u32,
                        d2,
                        reach,
                        inside,
                    });
                    if touching.len() == BATCH {
                        // SAFETY: the pairs' participants are in the tables; `acc` as above.
                        unsafe { self.apply_touching::<V>(law, &mut touching, acc) };
                    }
                }
            }
        }
        // SAFETY: as above.
        unsafe { self.apply_touching::<V>(law, &mut touching, acc) };
        tested
    }

    /// Applies the touching pairs found, in the order found (`+F` on `k`, and `−F` on `m` when
    /// it is in this thread's range), and empties the list. Their square roots and divisions
    /// go four at a time ([`tension_over_length`], the same bits as one at a time): found one
    /// by one, each would wait for the last.
    ///
    /// # Safety
    /// Every `k` and `m` is a participant; `acc` as in [`ContactGrid::pairs_once`], and every
    /// `k`, and every `m` marked inside, is this thread's.
    #[inline(always)]
    unsafe fn apply_touching<V: Vector>(
        &self,
        law: ContactLaw,
        touching: &mut Vec<Touching>,
        acc: *mut f32,
    ) {
        let (pos, vel) = (self.pos.as_ptr(), self.vel.as_ptr());
        for four in touching.chunks(LANES) {
            let mut x = [1.0_f32; LANES];
            let mut reach = [0.0_f32; LANES];
            for (j, t) in four.iter().enumerate() {
                // Coincident masses have no direction: computed on 1, discarded below.
                x[j] = if t.d2 > 0.0 { t.d2 } else { 1.0 };
                reach[j] = t.reach;
            }
            let s = tension_over_length::<true>(x, &[law.stiffness; LANES], &reach);
            for (t, &s) in four.iter().zip(&s) {
                let (k, m) = (t.k as usize, t.m as usize);
                // SAFETY: participants (the caller's contract).
                let f = unsafe {
                    let delta = load::<V>(pos, m) - load::<V>(pos, k);
                    let spring = if t.d2 > 0.0 { delta * s } else { V::ZERO };
                    spring + (load::<V>(vel, m) - load::<V>(vel, k)) * law.damping
                };
                // SAFETY: this thread's entries (the caller's contract).
                unsafe {
                    store(acc, k, load::<V>(acc, k) + f);
                    if t.inside {
                        store(acc, m, load::<V>(acc, m) - f);
                    }
                }
            }
        }
        touching.clear();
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

    fn compare<V: Vector>(n: usize, side: f32, outlier: bool) -> (f32, u64) {
        let law = ContactLaw {
            stiffness: 1000.0,
            damping: 0.5,
        };
        let mut grid_model = random_model::<V>(n, side, 7);
        if outlier {
            // A far-away mass makes the bounding box too sparse for dense keys: the hash path.
            let far = V::from_vec3(Vec3::splat(1e5));
            let i = grid_model.add_particle(1.0, far, V::ZERO).unwrap() as usize;
            grid_model.masses.radius[i] = 0.01;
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
                let x = unsafe { load::<V>(grid.pos.as_ptr(), k) };
                let inv_cell = 1.0 / (2.0 * grid.rad.iter().copied().fold(0.0, f32::max));
                core::array::from_fn(|d| {
                    if d < V::DIM {
                        floor_to_i32(x.coord(d) * inv_cell)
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

    #[test]
    fn fast_floor_is_floor() {
        for x in [
            -2.5_f32,
            -2.0,
            -1e-7,
            0.0,
            0.3,
            1.0,
            7.9,
            3e9,
            -3e9,
            f32::NAN,
        ] {
            assert_eq!(floor_to_i32(x), x.floor() as i32, "{x}");
        }
    }

    /// The counting sort on 2 or 3 threads places every participant where the one-thread sort
    /// does, with dense keys and with hashed ones (a far-away mass), in 2D and 3D.
    fn sorts_alike<V: Vector>(n: usize, side: f32, outlier: bool) {
        let mut m = random_model::<V>(n, side, 11);
        if outlier {
            let far = V::from_vec3(Vec3::splat(1e5));
            let i = m.add_particle(1.0, far, V::ZERO).unwrap() as usize;
            m.masses.radius[i] = 0.01;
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
                bits(&grid.pos),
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
            assert!(par.splits(n), "large enough to split");
            assert!(tables(&par) == one, "{threads} threads, {n} participants");
        }
    }

    #[test]
    fn the_parallel_sort_places_every_participant_where_one_thread_does() {
        sorts_alike::<Vec2>(30_000, 4.0, false);
        sorts_alike::<Vec2>(30_000, 4.0, true);
        sorts_alike::<Vec3>(20_000, 1.5, false);
        sorts_alike::<Vec3>(20_000, 1.5, true);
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
