//! How a stage spreads over threads.
//!
//! Every stage is a loop over one table whose iterations are independent (one link's force, one
//! mass's gather or update): the result of an element never depends on which thread computes it,
//! so a model gives the same bits on 1 or N threads. Small tables run on the calling thread.

use std::sync::Arc;

use rayon::prelude::*;

/// Elements below which a stage is not split: on smaller tables the split costs more than it
/// saves (measured on the cloth of `benches/step.rs`: at 40k links, 2 threads were slower).
pub const MIN_PARALLEL_LEN: usize = 16_384;

/// The threads a solver may use.
#[derive(Clone, Debug, Default)]
pub enum Parallelism {
    /// Everything on the calling thread.
    #[default]
    Sequential,
    /// A rayon pool of its own (not the global one, so the thread count is the user's choice).
    Pool(Arc<rayon::ThreadPool>),
}

impl Parallelism {
    /// `threads` workers: 1 means sequential, 0 means one per available core.
    pub fn with_threads(threads: usize) -> Result<Self, rayon::ThreadPoolBuildError> {
        let threads = if threads == 0 {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        } else {
            threads
        };
        if threads <= 1 {
            return Ok(Parallelism::Sequential);
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("mass-spring-{i}"))
            .build()?;
        Ok(Parallelism::Pool(Arc::new(pool)))
    }

    /// Number of worker threads.
    pub fn threads(&self) -> usize {
        match self {
            Parallelism::Sequential => 1,
            Parallelism::Pool(pool) => pool.current_num_threads(),
        }
    }

    /// True when a table of `len` elements is split across threads.
    #[inline]
    pub fn splits(&self, len: usize) -> bool {
        matches!(self, Parallelism::Pool(_)) && len >= MIN_PARALLEL_LEN
    }

    /// Runs `f(i, &mut data[i])` for every element.
    #[inline]
    pub fn for_each<T, F>(&self, data: &mut [T], f: F)
    where
        T: Send,
        F: Fn(usize, &mut T) + Send + Sync,
    {
        match self {
            Parallelism::Pool(pool) if data.len() >= MIN_PARALLEL_LEN => pool.install(|| {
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
        debug_assert_eq!(a.len(), b.len());
        match self {
            Parallelism::Pool(pool) if a.len() >= MIN_PARALLEL_LEN => pool.install(|| {
                a.par_iter_mut()
                    .zip(b.par_iter_mut())
                    .with_min_len(MIN_PARALLEL_LEN / 4)
                    .enumerate()
                    .for_each(|(i, (x, y))| f(i, x, y))
            }),
            _ => a
                .iter_mut()
                .zip(b.iter_mut())
                .enumerate()
                .for_each(|(i, (x, y))| f(i, x, y)),
        }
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
        debug_assert_eq!(a.len(), b.len());
        match self {
            Parallelism::Pool(pool) if a.len() >= MIN_PARALLEL_LEN => pool.install(|| {
                a.par_chunks_mut(chunk)
                    .zip(b.par_chunks_mut(chunk))
                    .with_min_len(MIN_PARALLEL_LEN / 4 / chunk)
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
        match self {
            Parallelism::Pool(pool) if data.len() >= MIN_PARALLEL_LEN => pool.install(|| {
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
