//! How the link stage splits over several threads, and how the split follows the members'
//! speeds.
//!
//! Member `t` owns the masses `bounds[t] .. bounds[t + 1]` and walks, in link order, every link
//! that touches one of them, keeping the forces on its own masses only. A mass sums its links'
//! forces in link order whoever owns it, so the bits do not depend on where the bounds fall
//! (tested with uneven splits): the split may move between steps.
//!
//! It does, because the cores of a shared host do not run at one speed: on these machines the
//! second core ran 30–50 % slower than the first on equal shares in some runs, and a region with
//! equal shares waits at its barriers for the slowest member. The one-region step times each
//! member's work (its phases, not its waits), and every [`BALANCE_STEPS`] steps moves the bounds
//! halfway towards shares in proportion to the speeds it measured — which member computes a
//! mass depends on timing; what it computes does not.

use core::ops::Range;
use core::sync::atomic::{AtomicU64, Ordering};

use crate::kernel::LinkPlan;
use crate::lanes::LANES;
use crate::model::Incidence;

/// Steps between two moves of the bounds: the work measured over them is summed, so that one
/// step where the host took a core away moves the split less.
pub const BALANCE_STEPS: u32 = 16;

/// Bounds fall on multiples of this many masses (an octet of a run spans eight), but for the
/// table's end.
const ALIGN: usize = 8;

/// Masses a block of [`Shares::blocks`] sums up: a move of the bounds reads a few hundred rows
/// of the incidence instead of every mass's.
const SUMMARY: usize = 256;

/// The smallest share a member keeps, as a fraction of an equal one: a member whose core was
/// away for a whole measure still takes part, and its speed is measured again.
const FLOOR: f64 = 0.125;

/// The split of the masses and links over `threads` members (see the module's documentation).
#[derive(Debug)]
pub(crate) struct Shares {
    /// `threads + 1` mass indices: member `t` owns `bounds[t] .. bounds[t + 1]`.
    bounds: Vec<usize>,
    /// Per member, the first and one past the last link touching its masses.
    pub(crate) links: Vec<Range<usize>>,
    /// True when the members walk few links twice: together at most 1.25× the table. A table
    /// in no particular order (every member's masses touched from end to end) takes the
    /// per-mass gather instead.
    pub(crate) worth: bool,
    /// Per block of [`SUMMARY`] masses, the first and one past the last link touching one of
    /// them (`0..0` for none): each move of the bounds (every [`BALANCE_STEPS`] steps while
    /// the speeds differ) finds the members' links from these, not from every mass's row —
    /// which took 30–50 µs at 16,384 masses, the step's length on two threads.
    blocks: Vec<Range<usize>>,
    /// Per member, the masses of its share that no other member's walk reads (whole blocks
    /// of [`SUMMARY`], or the parts of them the share holds, between those others read): a
    /// member that sweeps may integrate them before the barrier (`crate::fused`).
    pub(crate) early: Vec<Range<usize>>,
    /// Nanoseconds of work per member since the bounds last moved.
    busy: Vec<AtomicU64>,
    /// Steps measured since the bounds last moved.
    steps: u32,
    /// False: the bounds stay where they are (equal shares, or a test's).
    follow: bool,
}

impl Clone for Shares {
    fn clone(&self) -> Shares {
        Shares {
            bounds: self.bounds.clone(),
            links: self.links.clone(),
            worth: self.worth,
            blocks: self.blocks.clone(),
            early: self.early.clone(),
            busy: (0..self.threads()).map(|_| AtomicU64::new(0)).collect(),
            steps: 0,
            follow: self.follow,
        }
    }
}

impl Shares {
    /// The split with the given bounds (`threads + 1` of them, from 0 to `masses`).
    fn with_bounds(bounds: Vec<usize>, links: usize, incidence: &Incidence) -> Shares {
        let threads = bounds.len() - 1;
        let masses = bounds.last().copied().unwrap_or(0);
        let blocks = (0..masses.div_ceil(SUMMARY))
            .map(|b| touching(incidence, b * SUMMARY..((b + 1) * SUMMARY).min(masses)))
            .collect();
        let mut shares = Shares {
            bounds: Vec::new(),
            links: Vec::new(),
            worth: false,
            blocks,
            early: Vec::new(),
            busy: (0..threads).map(|_| AtomicU64::new(0)).collect(),
            steps: 0,
            follow: true,
        };
        shares.place(bounds, links, incidence);
        shares
    }

    /// Equal shares of `masses` masses over `threads` members (those of [`crate::team::share`]).
    fn equal(threads: usize, masses: usize, links: usize, incidence: &Incidence) -> Shares {
        let bounds = (0..=threads).map(|t| masses * t / threads).collect();
        Shares::with_bounds(bounds, links, incidence)
    }

    /// Moves the bounds and finds each member's links again.
    fn place(&mut self, bounds: Vec<usize>, links: usize, incidence: &Incidence) {
        self.links = bounds
            .windows(2)
            .map(|w| {
                // The rows before the first whole block and after the last, the blocks' sums
                // between.
                let (lo, hi) = (w[0], w[1]);
                let (whole_lo, whole_hi) = (lo.div_ceil(SUMMARY), hi / SUMMARY);
                if whole_lo >= whole_hi {
                    return touching(incidence, lo..hi);
                }
                let (head, tail) = (lo..whole_lo * SUMMARY, whole_hi * SUMMARY..hi);
                let parts = self.blocks[whole_lo..whole_hi].iter().cloned();
                [touching(incidence, head), touching(incidence, tail)]
                    .into_iter()
                    .chain(parts)
                    .fold(0..0, union)
            })
            .collect();
        let walked: usize = self.links.iter().map(|r| r.len()).sum();
        self.worth = walked * 4 <= links * 5;
        let masses = bounds.last().copied().unwrap_or(0);
        self.early = (0..bounds.len() - 1)
            .map(|t| self.read_by_none_but(t, bounds[t]..bounds[t + 1], masses, incidence))
            .collect();
        self.bounds = bounds;
    }

    /// The longest stretch of masses of `share` (member `t`'s) that no other member's walk
    /// reads, in whole blocks of [`SUMMARY`] (or the parts of them the share holds) whose links
    /// no other walk reaches. A walk reads whole groups of links, from the group of its first
    /// link to the group of its last.
    fn read_by_none_but(
        &self,
        t: usize,
        share: Range<usize>,
        masses: usize,
        incidence: &Incidence,
    ) -> Range<usize> {
        let walks: Vec<Range<usize>> = (0..self.links.len())
            .filter(|&u| u != t && !self.links[u].is_empty())
            .map(|u| {
                let w = &self.links[u];
                w.start / LANES * LANES..w.end.div_ceil(LANES) * LANES
            })
            .collect();
        // The longest stretch of parts no other walk reads (the others' are integrated after
        // the barrier with those read).
        let (mut best, mut run) = (share.start..share.start, share.start..share.start);
        let mut start = share.start;
        while start < share.end {
            let block = start / SUMMARY;
            let whole = block * SUMMARY..((block + 1) * SUMMARY).min(masses);
            let end = whole.end.min(share.end);
            let links = if start == whole.start && end == whole.end {
                self.blocks[block].clone()
            } else {
                touching(incidence, start..end)
            };
            let read = !links.is_empty()
                && walks
                    .iter()
                    .any(|w| w.start < links.end && links.start < w.end);
            if read {
                run = end..end;
            } else {
                run.end = end;
                if run.len() > best.len() {
                    best = run.clone();
                }
            }
            start = end;
        }
        best
    }

    /// Number of members.
    fn threads(&self) -> usize {
        self.busy.len()
    }

    /// Number of masses split.
    fn mass_count(&self) -> usize {
        self.bounds.last().copied().unwrap_or(0)
    }

    /// The masses member `t` owns.
    #[inline]
    pub(crate) fn masses(&self, t: usize) -> Range<usize> {
        self.bounds[t]..self.bounds[t + 1]
    }

    /// Adds `nanos` of work to member `t`'s measure.
    #[inline]
    pub(crate) fn record(&self, t: usize, nanos: u64) {
        self.busy[t].fetch_add(nanos, Ordering::Relaxed);
    }

    /// Counts a step measured; every [`BALANCE_STEPS`], moves the bounds halfway towards
    /// shares in proportion to the members' measured speeds (masses per nanosecond), when
    /// that moves a bound by more than `1/512` of the masses and keeps the walk worth it.
    pub(crate) fn balance(&mut self, links: usize, incidence: &Incidence) {
        self.steps += 1;
        if !self.follow || self.steps < BALANCE_STEPS {
            return;
        }
        self.steps = 0;
        let busy: Vec<u64> = self
            .busy
            .iter()
            .map(|b| b.swap(0, Ordering::Relaxed))
            .collect();
        if let Some(bounds) = balanced(&self.bounds, &busy) {
            let moved = bounds
                .iter()
                .zip(&self.bounds)
                .map(|(a, b)| a.abs_diff(*b))
                .max()
                .unwrap_or(0);
            if moved > (self.mass_count() / 512).max(ALIGN - 1) {
                let before = self.bounds.clone();
                self.place(bounds, links, incidence);
                if !self.worth {
                    self.place(before, links, incidence);
                }
            }
        }
    }
}

/// The first and one past the last link touching one of the masses `range` (`0..0` for none).
fn touching(incidence: &Incidence, range: Range<usize>) -> Range<usize> {
    range
        .map(|i| {
            // Rows are in link order: the first and last entries bound the row.
            let row = incidence.of(i);
            match (row.first(), row.last()) {
                (Some(&lo), Some(&hi)) => (lo >> 1) as usize..(hi >> 1) as usize + 1,
                _ => 0..0,
            }
        })
        .fold(0..0, union)
}

/// The smallest range holding both `a` and `b`, an empty one holding nothing.
fn union(a: Range<usize>, b: Range<usize>) -> Range<usize> {
    match (a.is_empty(), b.is_empty()) {
        (true, _) => b,
        (_, true) => a,
        _ => a.start.min(b.start)..a.end.max(b.end),
    }
}

/// The bounds halfway from `bounds` to shares in proportion to each member's speed (its masses
/// over its `busy` nanoseconds), each share at least [`FLOOR`] of an equal one, on multiples of
/// [`ALIGN`]; `None` when a member measured nothing (its share empty, or no time).
fn balanced(bounds: &[usize], busy: &[u64]) -> Option<Vec<usize>> {
    let threads = busy.len();
    let masses = bounds[threads];
    let speeds: Vec<f64> = (0..threads)
        .map(|t| (bounds[t + 1] - bounds[t]) as f64 / busy[t] as f64)
        .collect();
    if speeds.iter().any(|s| !s.is_finite() || *s <= 0.0) {
        return None;
    }
    let total: f64 = speeds.iter().sum();
    let equal = masses as f64 / threads as f64;
    let mut wanted: Vec<f64> = (0..threads)
        .map(|t| {
            let now = (bounds[t + 1] - bounds[t]) as f64;
            let target = (masses as f64 * speeds[t] / total).max(FLOOR * equal);
            now + 0.5 * (target - now)
        })
        .collect();
    // The floor may have added masses: scale back to the table.
    let sum: f64 = wanted.iter().sum();
    wanted.iter_mut().for_each(|w| *w *= masses as f64 / sum);
    let mut next = Vec::with_capacity(threads + 1);
    let mut at = 0.0;
    next.push(0);
    for w in &wanted[..threads - 1] {
        at += w;
        let bound = ((at / ALIGN as f64).round() as usize * ALIGN).min(masses);
        next.push(bound.max(*next.last().expect("pushed")));
    }
    next.push(masses);
    Some(next)
}

impl LinkPlan {
    /// The split for `threads` threads over `masses` masses (kept until the table changes;
    /// a plan rebuilt for a table of as many masses starts from the last one's bounds).
    pub(crate) fn shares(
        &mut self,
        threads: usize,
        masses: usize,
        links: usize,
        incidence: &Incidence,
    ) -> &Shares {
        let fresh = self
            .shares
            .as_ref()
            .is_some_and(|s| s.threads() == threads && s.mass_count() == masses);
        if !fresh {
            let kept = self
                .kept_bounds
                .take()
                .filter(|b| b.len() == threads + 1 && b[threads] == masses);
            // A kept split the new table's links make unworthy starts equal again.
            let mut shares = kept
                .map(|bounds| Shares::with_bounds(bounds, links, incidence))
                .filter(|s| s.worth)
                .unwrap_or_else(|| Shares::equal(threads, masses, links, incidence));
            shares.follow = !self.equal_shares;
            self.shares = Some(shares);
        }
        self.shares.as_ref().expect("just built")
    }

    /// The bounds to start the next plan's split from (see [`LinkPlan::shares`]).
    pub(crate) fn bounds_to_keep(&self) -> Option<Vec<usize>> {
        self.shares.as_ref().map(|s| s.bounds.clone())
    }

    /// Sets the split of the next steps to `bounds` and keeps it there (tests: the bits of any
    /// split). The plan's shares must have been built for `bounds.len() - 1` threads.
    #[cfg(test)]
    pub(crate) fn fix_shares_at(
        &mut self,
        bounds: Vec<usize>,
        links: usize,
        incidence: &Incidence,
    ) {
        let shares = self.shares.as_mut().expect("shares built by a step");
        assert_eq!(bounds.len(), shares.threads() + 1);
        shares.place(bounds, links, incidence);
        shares.follow = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rope's incidence: `masses` masses, link `i` joining `i` and `i + 1`.
    fn rope(masses: usize) -> (usize, Incidence) {
        let ends: Vec<[u32; 2]> = (0..masses as u32 - 1).map(|i| [i, i + 1]).collect();
        (ends.len(), Incidence::new(masses, &ends))
    }

    /// A member whose masses take it 1.5× as long ends, measure after measure, with 1/1.5 of
    /// the other's share: 40 % of the masses. The halfway moves stop once a move would be less
    /// than 1/512 of the masses (195), so within 390 of 60,000; the links each walks follow
    /// its masses.
    #[test]
    fn the_split_follows_the_members_speeds() {
        let (links, incidence) = rope(100_000);
        let mut s = Shares::equal(2, 100_000, links, &incidence);
        assert_eq!(s.masses(0), 0..50_000);
        for _ in 0..20 {
            for _ in 0..BALANCE_STEPS {
                let (m0, m1) = (s.masses(0).len() as u64, s.masses(1).len() as u64);
                s.record(0, 10 * m0);
                s.record(1, 15 * m1);
                s.balance(links, &incidence);
            }
        }
        let split = s.masses(0).end;
        assert_eq!(split % ALIGN, 0);
        assert!(
            (59_610..=60_000).contains(&split),
            "member 0 owns {split} masses"
        );
        assert_eq!(s.links[0], 0..split);
        assert_eq!(s.links[1], split - 1..links);
        assert!(s.worth);
    }

    /// The links each member walks, found from the blocks' sums and the rows at either end,
    /// are those of every one of its masses' rows: for bounds inside a block, on a block's
    /// bound, within one block, and masses that no link touches.
    #[test]
    fn the_blocks_give_the_links_of_every_row() {
        let masses = 3_000;
        let mut seed = 7_u32;
        let mut next = |n: u32| {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) % n
        };
        // Links near each other in mass, a few far apart; masses 1,000 to 1,300 untouched.
        let ends: Vec<[u32; 2]> = (0..6_000)
            .map(|l| {
                let a = (l / 2) as u32 % masses as u32;
                let b = if next(50) == 0 {
                    next(masses as u32)
                } else {
                    (a + 1 + next(40)) % masses as u32
                };
                [a, b]
            })
            .filter(|&[a, b]| !(1_000..1_300).contains(&a) && !(1_000..1_300).contains(&b))
            .collect();
        let incidence = Incidence::new(masses, &ends);
        let cases = [
            vec![0, 1_500, 3_000],
            vec![0, 256, 3_000],
            vec![0, 100, 200, 3_000],
            vec![0, 1_024, 1_280, 2_999, 3_000],
            vec![0, 0, 3_000],
        ];
        for bounds in cases {
            let shares = Shares::with_bounds(bounds.clone(), ends.len(), &incidence);
            for (t, w) in bounds.windows(2).enumerate() {
                assert_eq!(
                    shares.links[t],
                    touching(&incidence, w[0]..w[1]),
                    "{bounds:?}"
                );
            }
        }
        assert_eq!(touching(&incidence, 1_000..1_300), 0..0);
    }

    /// A plan rebuilt (a link added, a rupture link broken) starts its split from the last
    /// plan's bounds, not from equal shares: what the members' speeds taught is kept.
    #[test]
    fn a_rebuilt_plan_keeps_the_split() {
        use crate::{Integrator, LinkLaw, Model, Parallelism};
        use glam::Vec3A;
        let mut m = Model::<Vec3A>::new();
        for i in 0..50_000 {
            m.add_particle(1.0, Vec3A::X * i as f32, Vec3A::ZERO)
                .unwrap();
        }
        for i in 0..49_999 {
            m.add_link(i, i + 1, LinkLaw::spring_damper(10.0, 0.0, 1.0))
                .unwrap();
        }
        let par = Parallelism::with_threads(2).unwrap();
        assert!(m.step(1e-3, Integrator::LeapFrog, &par, None));
        let bounds = vec![0, 20_000, 50_000];
        let (_, links, incidence) = m.parts_mut();
        let n = links.len();
        links.plan.fix_shares_at(bounds, n, incidence);
        // Appended, between two of the second member's masses: the walk stays worth it.
        m.add_link(49_998, 49_999, LinkLaw::spring(1.0, 1.0))
            .unwrap();
        assert!(m.step(1e-3, Integrator::LeapFrog, &par, None));
        let shares = m.links.plan.shares.as_ref().expect("the region ran");
        assert_eq!(shares.masses(0), 0..20_000);
        assert_eq!(shares.masses(1), 20_000..50_000);
    }

    /// A member that measured nothing moves no bound; a member whose core was away keeps an
    /// eighth of an equal share; three members keep their bounds in order.
    #[test]
    fn the_split_keeps_every_member_in() {
        assert_eq!(balanced(&[0, 0, 100], &[0, 10]), None);
        let b = balanced(&[0, 5_000, 10_000], &[1, 1_000_000_000]).unwrap();
        // Targets 10,000 and the floor, 625: halfway 7,500 and 2,812.5, scaled back to the
        // 10,000 masses 7,272.7 and 2,727.3; on a multiple of eight, 7,272.
        assert_eq!(b, vec![0, 7_272, 10_000]);
        let b = balanced(&[0, 3_000, 6_000, 9_000], &[1_000, 2_000, 1_000]).unwrap();
        assert!(b.windows(2).all(|w| w[0] <= w[1]), "{b:?}");
        // Speeds 3, 1.5, 3 masses/ns: targets 3,600, 1,800, 3,600; halfway 3,300, 2,400, 3,300.
        assert_eq!(b, vec![0, 3_304, 5_704, 9_000]);
    }
}
