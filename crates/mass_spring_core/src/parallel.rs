//! How a stage spreads over threads.
//!
//! Every stage is a loop over one table whose iterations are independent (one link's force, one
//! mass's gather or update): the result of an element never depends on which thread computes it,
//! so a model gives the same bits on 1 or N threads. Small tables run on the calling thread.
//!
//! Two ways to run a stage on several threads, measured against each other in
//! `benches/step.rs`: a [`Team`] (the default: the caller and spinning helpers, one static share
//! each, no job queue) and a rayon pool (one job per stage, work-stealing), kept as the
//! baseline the team is measured against.

use std::sync::Arc;

use rayon::prelude::*;

use crate::team::{Team, share};

/// Elements below which a stage over the masses is not split: on smaller tables the split
/// costs more than it saves (measured on the cloth of `benches/step.rs`).
pub const MIN_PARALLEL_LEN: usize = 16_384;

/// Links below which a link stage of its own runs on one thread (the stages apart: another
/// scheme than LeapFrog or symplectic Euler, or links in no order), measured with a team of
/// two on the cloths of `benches/step.rs`: at 32,580 links two threads took 1.06–1.17× the
/// one-thread time, at 43,472 they broke even (0.96), at 53,130 they took 0.87×.
pub const MIN_PARALLEL_LINKS: usize = 40_000;

/// The work below which a step in one region ([`Model::step_fused`](crate::Model::step_fused)
/// on a team) stays on one thread: `(links + masses) × dimension`, which costs about a
/// nanosecond a unit on one thread in 1D, 2D and 3D alike. Measured with a team of two on
/// the ropes and cloths of `benches/step.rs` (medians of five runs, one thread's time over
/// two's): two threads broke even near 3,000 on the ropes in 1D, 2D and 3D and near 5,000 on
/// the 2D cloth, and paid 1.07× (2D cloth 28², 7,508) to 1.19× (3D cloth 20², 5,646) and
/// 1.3× (ropes of 6,000 to 12,000) past it.
pub const MIN_REGION_WORK: usize = 8_000;

/// The states and forces (bytes) from which the members of a one-region step sweep their
/// shares of a 3D rope instead of making three passes over them (`crate::fused`): where the
/// tables come from memory, past the 32 MB of these machines' last cache. Measured on ropes
/// of `benches/step.rs`, two threads, the sweep's time over the passes' in the same runs:
/// ×1.00–1.11 at 10⁴ masses, ×0.96–1.10 at 10⁵, ×1.05–1.10 at 3·10⁵ (14 MB), ×1.02–1.09 at
/// 5·10⁵ (23 MB), ×0.91–1.11 at 7.5·10⁵ (34 MB), ×0.90–0.94 in seven runs of eight at 10⁶
/// (46 MB), ×0.85 at 1.5·10⁶, ×0.76–0.85 at 2.5·10⁶.
pub const MIN_SWEPT_REGION_BYTES: usize = 40 << 20;

/// The work of a step over `links` links and `masses` masses of `dim` coordinates, what the
/// cut-offs [`MIN_REGION_WORK`] (and the plugin's) are measured in: `(links + masses) × dim`.
pub fn step_work(links: usize, masses: usize, dim: usize) -> usize {
    (links + masses).saturating_mul(dim)
}

/// The threads a solver may use.
#[derive(Clone, Debug, Default)]
pub enum Parallelism {
    /// Everything on the calling thread.
    #[default]
    Sequential,
    /// A team: the calling thread and spinning helpers, one static share of each stage each.
    Team(Arc<Team>),
    /// A rayon pool of its own, one job per stage (the baseline the team is measured against).
    Rayon(Arc<rayon::ThreadPool>),
}

/// Sends a pointer to another thread; each member derives a disjoint slice from it.
#[derive(Clone, Copy)]
pub(crate) struct Shared<T>(pub(crate) *mut T);
// SAFETY: members only form disjoint slices from it (see `split`), of `T: Send` elements.
unsafe impl<T: Send> Send for Shared<T> {}
unsafe impl<T: Send> Sync for Shared<T> {}

impl<T> Shared<T> {
    /// A pointer to element `i` (a method, so that closures capture the `Shared`, not the
    /// raw pointer inside).
    ///
    /// # Safety
    /// `i` lies within the table.
    #[inline(always)]
    pub(crate) unsafe fn at(&self, i: usize) -> *mut T {
        unsafe { self.0.add(i) }
    }

    /// The pointer (a method, so that closures capture the `Shared`).
    #[inline(always)]
    pub(crate) fn ptr(&self) -> *mut T {
        self.0
    }

    /// The elements `range` of the table behind the pointer.
    ///
    /// # Safety
    /// `range` lies within the table, and no other live slice overlaps it.
    #[allow(clippy::mut_from_ref)]
    pub(crate) unsafe fn slice(&self, range: core::ops::Range<usize>) -> &mut [T] {
        unsafe { core::slice::from_raw_parts_mut(self.0.add(range.start), range.len()) }
    }
}

impl Parallelism {
    /// `threads` workers in a [`Team`]: 1 means sequential, 0 means one per available core.
    pub fn with_threads(threads: usize) -> std::io::Result<Self> {
        Self::with_threads_and_spin(threads, crate::team::SPIN)
    }

    /// `threads` workers in a [`Team`] whose helpers spin `spin` for the next stage before
    /// they park ([`Team::with_spin`]; [`Parallelism::with_threads`] spins
    /// [`SPIN`](crate::team::SPIN)).
    pub fn with_threads_and_spin(
        threads: usize,
        spin: std::time::Duration,
    ) -> std::io::Result<Self> {
        let threads = Self::resolve(threads);
        if threads <= 1 {
            return Ok(Parallelism::Sequential);
        }
        Ok(Parallelism::Team(Arc::new(Team::with_spin(threads, spin)?)))
    }

    /// `threads` workers in a rayon pool, one job per stage (for comparison).
    pub fn rayon(threads: usize) -> Result<Self, rayon::ThreadPoolBuildError> {
        let threads = Self::resolve(threads);
        if threads <= 1 {
            return Ok(Parallelism::Sequential);
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("mass-spring-rayon-{i}"))
            .build()?;
        Ok(Parallelism::Rayon(Arc::new(pool)))
    }

    fn resolve(threads: usize) -> usize {
        if threads == 0 {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        } else {
            threads
        }
    }

    /// Number of worker threads.
    pub fn threads(&self) -> usize {
        match self {
            Parallelism::Sequential => 1,
            Parallelism::Team(team) => team.threads(),
            Parallelism::Rayon(pool) => pool.current_num_threads(),
        }
    }

    /// True when a table of `len` elements is split across threads.
    #[inline]
    pub fn splits(&self, len: usize) -> bool {
        self.splits_from(len, MIN_PARALLEL_LEN)
    }

    /// True when a table of `len` elements is split across threads from `min` elements.
    #[inline]
    pub(crate) fn splits_from(&self, len: usize, min: usize) -> bool {
        !matches!(self, Parallelism::Sequential) && len >= min
    }

    /// True when a link stage over `links` links is split across threads.
    #[inline]
    pub fn splits_links(&self, links: usize) -> bool {
        self.splits_from(links, MIN_PARALLEL_LINKS)
    }

    /// Gets a team's parked helpers up ahead of work soon to come ([`Team::wake`]); nothing
    /// on one thread or a rayon pool.
    pub fn wake(&self) {
        if let Parallelism::Team(team) = self {
            team.wake();
        }
    }

    /// True when a step in one region over `links` links and `masses` masses of `dim`
    /// coordinates is split across threads ([`MIN_REGION_WORK`]).
    #[inline]
    pub fn splits_step(&self, links: usize, masses: usize, dim: usize) -> bool {
        self.splits_from(step_work(links, masses, dim), MIN_REGION_WORK)
    }

    /// Runs `f(t, threads)` once for every worker `t` in `0..threads`, all at once (a stage
    /// that splits its work itself, by `t`).
    pub fn members<F>(&self, f: F)
    where
        F: Fn(usize, usize) + Send + Sync,
    {
        match self {
            Parallelism::Sequential => f(0, 1),
            Parallelism::Team(team) => team.run(&|t| f(t, team.threads())),
            Parallelism::Rayon(pool) => {
                pool.broadcast(|ctx| f(ctx.index(), ctx.num_threads()));
            }
        }
    }

    /// Runs `f` on each of `pieces` near-equal ranges of `0..len`, the members taking the next
    /// piece as they finish one: for a stage whose result does not depend on how its range is
    /// split, on cores that do not run at one speed (a shared host's). Which member runs a
    /// piece depends on timing; what each piece computes does not.
    pub fn claimed<F>(&self, len: usize, pieces: usize, f: F)
    where
        F: Fn(core::ops::Range<usize>) + Send + Sync,
    {
        let next = core::sync::atomic::AtomicUsize::new(0);
        self.members(|_, _| {
            loop {
                let piece = next.fetch_add(1, core::sync::atomic::Ordering::Relaxed);
                if piece >= pieces {
                    break;
                }
                f(share(len, pieces, piece, 1));
            }
        });
    }

    /// Runs the phases in order, each as [`Parallelism::members`] would, every member done
    /// with a phase before any starts the next. On a team the phases are one stage with a
    /// barrier between them (one wake-up of the helpers, [`Team::run_phases`]); on a rayon
    /// pool, one broadcast each.
    pub fn members_in_phases<const N: usize>(&self, phases: [&(dyn Fn(usize, usize) + Sync); N]) {
        match self {
            Parallelism::Sequential => phases.iter().for_each(|phase| phase(0, 1)),
            Parallelism::Team(team) => {
                let threads = team.threads();
                let members = phases.map(|phase| move |t: usize| phase(t, threads));
                team.run_phases(&core::array::from_fn::<_, N, _>(|i| {
                    &members[i] as &(dyn Fn(usize) + Sync)
                }));
            }
            Parallelism::Rayon(pool) => {
                for phase in phases {
                    pool.broadcast(|ctx| phase(ctx.index(), ctx.num_threads()));
                }
            }
        }
    }

    /// Runs `f(i, &mut data[i])` for every element.
    #[inline]
    pub fn for_each<T, F>(&self, data: &mut [T], f: F)
    where
        T: Send,
        F: Fn(usize, &mut T) + Send + Sync,
    {
        let len = data.len();
        match self {
            Parallelism::Team(team) if len >= MIN_PARALLEL_LEN => {
                let data = Shared(data.as_mut_ptr());
                team.run(&|t| {
                    let range = share(len, team.threads(), t, 1);
                    let start = range.start;
                    // SAFETY: the members' shares are disjoint and within `data`.
                    let part = unsafe { data.slice(range) };
                    for (k, x) in part.iter_mut().enumerate() {
                        f(start + k, x);
                    }
                });
            }
            Parallelism::Rayon(pool) if len >= MIN_PARALLEL_LEN => pool.install(|| {
                data.par_iter_mut()
                    .with_min_len(MIN_PARALLEL_LEN / 4)
                    .enumerate()
                    .for_each(|(i, x)| f(i, x))
            }),
            _ => data.iter_mut().enumerate().for_each(|(i, x)| f(i, x)),
        }
    }

    /// Runs `f(i, &mut a[i], &mut b[i])` for every element of two tables of the same length.
    #[inline]
    pub fn for_each_zip<A, B, F>(&self, a: &mut [A], b: &mut [B], f: F)
    where
        A: Send,
        B: Send,
        F: Fn(usize, &mut A, &mut B) + Send + Sync,
    {
        self.for_each_chunk_zip(a, b, 1, |i, x, y| f(i, &mut x[0], &mut y[0]));
    }

    /// Runs `f(c, &mut a[chunk c], &mut b[chunk c])` for every chunk of `chunk` elements of two
    /// tables of the same length (the last chunk may be shorter).
    #[inline]
    pub fn for_each_chunk_zip<A, B, F>(&self, a: &mut [A], b: &mut [B], chunk: usize, f: F)
    where
        A: Send,
        B: Send,
        F: Fn(usize, &mut [A], &mut [B]) + Send + Sync,
    {
        assert_eq!(a.len(), b.len(), "zipped tables of the same length");
        let len = a.len();
        match self {
            Parallelism::Team(team) if len >= MIN_PARALLEL_LEN => {
                let (pa, pb) = (Shared(a.as_mut_ptr()), Shared(b.as_mut_ptr()));
                team.run(&|t| {
                    let range = share(len, team.threads(), t, chunk);
                    let first = range.start / chunk;
                    // SAFETY: the members' shares are disjoint and within both tables.
                    let (x, y) = unsafe { (pa.slice(range.clone()), pb.slice(range)) };
                    for (c, (x, y)) in x.chunks_mut(chunk).zip(y.chunks_mut(chunk)).enumerate() {
                        f(first + c, x, y);
                    }
                });
            }
            Parallelism::Rayon(pool) if len >= MIN_PARALLEL_LEN => pool.install(|| {
                a.par_chunks_mut(chunk)
                    .zip(b.par_chunks_mut(chunk))
                    .with_min_len((MIN_PARALLEL_LEN / 4 / chunk).max(1))
                    .enumerate()
                    .for_each(|(c, (x, y))| f(c, x, y))
            }),
            _ => a
                .chunks_mut(chunk)
                .zip(b.chunks_mut(chunk))
                .enumerate()
                .for_each(|(c, (x, y))| f(c, x, y)),
        }
    }

    /// Runs `f(i, &mut data[i])` for every element and returns whether all calls returned true.
    /// Every element is visited (no short-circuit).
    #[inline]
    pub fn all<T, F>(&self, data: &mut [T], f: F) -> bool
    where
        T: Send,
        F: Fn(usize, &mut T) -> bool + Send + Sync,
    {
        let len = data.len();
        match self {
            Parallelism::Team(team) if len >= MIN_PARALLEL_LEN => {
                let data = Shared(data.as_mut_ptr());
                let ok = std::sync::atomic::AtomicBool::new(true);
                team.run(&|t| {
                    let range = share(len, team.threads(), t, 1);
                    let start = range.start;
                    // SAFETY: the members' shares are disjoint and within `data`.
                    let part = unsafe { data.slice(range) };
                    let mine = part
                        .iter_mut()
                        .enumerate()
                        .fold(true, |ok, (k, x)| f(start + k, x) & ok);
                    if !mine {
                        ok.store(false, std::sync::atomic::Ordering::Relaxed);
                    }
                });
                ok.into_inner()
            }
            Parallelism::Rayon(pool) if len >= MIN_PARALLEL_LEN => pool.install(|| {
                data.par_iter_mut()
                    .with_min_len(MIN_PARALLEL_LEN / 4)
                    .enumerate()
                    .map(|(i, x)| f(i, x))
                    .reduce(|| true, |a, b| a & b)
            }),
            _ => data
                .iter_mut()
                .enumerate()
                .fold(true, |ok, (i, x)| f(i, x) & ok),
        }
    }
}
