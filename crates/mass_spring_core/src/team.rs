//! A team of threads that run each stage together, kept awake between stages.
//!
//! A step is a handful of short stages (clear, macro-links, links, gather, integrate), each a
//! fraction of a millisecond. Handing each to a thread pool as a job costs two cross-thread
//! wake-ups per stage (the pool's worker, then the waiting caller): measured on the 128×128
//! cloth of `benches/step.rs`, a stage that takes 6 µs on one thread took 70 µs on two. Here
//! the caller works as member 0 and the helpers spin on a shared counter between stages: a new
//! stage reaches a spinning helper in well under a microsecond. A helper that sees no stage
//! for [`SPIN`] parks, so a paused game burns no core; the next stage unparks it.
//!
//! A stage is split by its caller: most statically (member `t` of `T` takes the `t`-th of `T`
//! equal ranges); the one-region step's shares follow the members' measured speeds
//! ([`crate::shares`]), and the contacts' pair pass hands out pieces as members finish
//! ([`crate::parallel::Parallelism::claimed`]). Which thread computes an element may then
//! depend on timing; what it computes never does.

use std::cell::UnsafeCell;
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::thread::{self, JoinHandle, Thread};
use std::time::{Duration, Instant};

/// How long a helper spins for the next stage before it parks, by default
/// ([`Team::with_spin`] sets it).
pub const SPIN: Duration = Duration::from_micros(50);

/// How long a helper woken by [`Team::wake`] spins for the stage announced: long enough to
/// cover what a game does before its first step (the plugin's sync-in), short enough that a
/// stage that never comes costs the core little.
pub const WAKE_SPIN: Duration = Duration::from_micros(300);

/// The stage being run: a closure called with the member's index, its lifetime erased (the
/// caller of [`Team::run`] waits for every member before the closure goes out of scope).
type Job = *const (dyn Fn(usize) + Sync);

struct Shared {
    /// Bumped once per stage; helpers wait for it to change.
    epoch: AtomicU64,
    /// The current stage's closure, written before `epoch` is bumped.
    job: UnsafeCell<Option<Job>>,
    /// Helpers done with the current stage.
    done: AtomicUsize,
    /// A helper's closure panicked during the current stage.
    panicked: AtomicBool,
    /// Helpers that may be parked (they set it before parking, and re-check `epoch`).
    sleepers: AtomicUsize,
    /// Bumped by [`Team::wake`]: parked helpers get up and spin for [`WAKE_SPIN`].
    nudges: AtomicUsize,
    /// Times a helper got up from parking (the tests' witness of a wake).
    risen: AtomicUsize,
    /// Set when the team is dropped.
    stop: AtomicBool,
    /// How long a helper spins for the next stage before it parks.
    spin: Duration,
}

// SAFETY: `job` is written only by the thread in `Team::run` while no helper reads it (all are
// done with the previous stage and wait for the epoch bump, which is a release/acquire pair),
// and read by helpers only between that bump and their `done` increment.
unsafe impl Sync for Shared {}
unsafe impl Send for Shared {}

/// A team of `threads` members: the calling thread and `threads - 1` helpers.
pub struct Team {
    /// Set while a stage runs: a stage started meanwhile (from another thread sharing the
    /// team, or from inside a stage) runs every share itself instead.
    busy: AtomicBool,
    shared: Arc<Shared>,
    helpers: Vec<(Thread, JoinHandle<()>)>,
    /// Members, the caller included (more than the helpers + 1 only for a team that runs
    /// every share on the caller, [`Team::serial_reversed`]).
    members: usize,
    /// Shares run on the caller go from the last member to the first.
    reversed: bool,
}

impl core::fmt::Debug for Team {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "Team({} threads)", self.threads())
    }
}

impl Team {
    /// A team of `threads` members (at least 1); `threads - 1` helper threads are spawned.
    /// They spin [`SPIN`] for the next stage before they park.
    pub fn new(threads: usize) -> std::io::Result<Team> {
        Team::with_spin(threads, SPIN)
    }

    /// A team whose helpers spin `spin` for the next stage before they park. A spin longer
    /// than the gaps between a program's runs of steps (a game's frames, a benchmark's
    /// batches) keeps them awake — a core kept busy — where a parked thread comes back slowly:
    /// on the virtual machines `docs/perf` was measured on, a helper woken after a pause ran
    /// its steps ≈ 1.4× slower than the caller for milliseconds, and the two-thread step of a
    /// 128² cloth took 1.5× less time than one thread's in 16-step batches with the default
    /// spin, 1.8× less with the helper kept awake.
    pub fn with_spin(threads: usize, spin: Duration) -> std::io::Result<Team> {
        let shared = Arc::new(Shared {
            epoch: AtomicU64::new(0),
            job: UnsafeCell::new(None),
            done: AtomicUsize::new(0),
            panicked: AtomicBool::new(false),
            sleepers: AtomicUsize::new(0),
            nudges: AtomicUsize::new(0),
            risen: AtomicUsize::new(0),
            stop: AtomicBool::new(false),
            spin,
        });
        // The team exists before its helpers: if a spawn fails, dropping it stops those
        // already started.
        let mut team = Team {
            busy: AtomicBool::new(false),
            shared,
            helpers: Vec::new(),
            members: threads.max(1),
            reversed: false,
        };
        for member in 1..threads.max(1) {
            let shared = Arc::clone(&team.shared);
            let handle = thread::Builder::new()
                .name(format!("mass-spring-{member}"))
                .spawn(move || helper(&shared, member))?;
            team.helpers.push((handle.thread().clone(), handle));
        }
        Ok(team)
    }

    /// A team of `threads` members and no helper: every stage runs its members' shares one
    /// after another on the caller, from the last to the first. A member that writes what is
    /// another's is then caught whatever the timing (run together, the other's later writes
    /// could hide it): the tests' check of the owned ranges.
    #[cfg(test)]
    pub(crate) fn serial_reversed(threads: usize) -> Team {
        let mut team = Team::serial_in_order(threads);
        team.reversed = true;
        team
    }

    /// A team of `threads` members and no helper whose stages run their members' shares one
    /// after another on the caller, from the first to the last: with
    /// [`Team::serial_reversed`], a member that reads what another writes in the same stage
    /// is caught whichever of the two writes first.
    #[cfg(test)]
    pub(crate) fn serial_in_order(threads: usize) -> Team {
        let mut team = Team::new(1).expect("no helper to spawn");
        team.members = threads.max(1);
        team
    }

    /// How long a helper spins for the next stage before it parks.
    pub fn spin(&self) -> Duration {
        self.shared.spin
    }

    /// Number of members, the caller included.
    pub fn threads(&self) -> usize {
        self.members
    }

    /// The members in the order the caller runs their shares when it runs them all.
    fn in_turn(&self) -> impl Iterator<Item = usize> {
        let (n, reversed) = (self.members, self.reversed);
        (0..n).map(move |i| if reversed { n - 1 - i } else { i })
    }

    /// Gets parked helpers up ahead of a stage soon to come (a game's first step of a frame,
    /// while its components reach the solver): they spin for [`WAKE_SPIN`], so the stage
    /// does not wait for them to wake — tens of microseconds on these machines (measured in
    /// `benches/step.rs`, the `frames apart` rows). Helpers already spinning spin on.
    pub fn wake(&self) {
        let shared = &*self.shared;
        shared.nudges.fetch_add(1, Ordering::SeqCst);
        if shared.sleepers.load(Ordering::SeqCst) > 0 {
            for (thread, _) in &self.helpers {
                thread.unpark();
            }
        }
    }

    /// Runs `f(t)` for every member `t` at once (`t = 0` on the calling thread) and returns
    /// when all have finished. A panic in any member is resumed here after all have finished.
    pub fn run(&self, f: &(dyn Fn(usize) + Sync)) {
        if self.helpers.is_empty() || self.busy.swap(true, Ordering::Acquire) {
            // Every share in turn on this thread: the same elements, the same results.
            for t in self.in_turn() {
                f(t);
            }
            return;
        }
        self.run_together(f);
        self.busy.store(false, Ordering::Release);
    }

    /// Runs the phases in order, as one stage: every member runs its share of a phase, waits
    /// at a barrier for the others, then goes on to the next phase — one wake-up of the
    /// helpers for the whole sequence, instead of one per phase. Where [`Team::run`] would run
    /// every share on the calling thread, this runs every share of each phase in turn, the
    /// phases in order: the same elements, the same results. A panic in any member is resumed
    /// here after every member has passed every barrier.
    pub fn run_phases(&self, phases: &[&(dyn Fn(usize) + Sync)]) {
        let threads = self.threads();
        if self.helpers.is_empty() || self.busy.swap(true, Ordering::Acquire) {
            for phase in phases {
                for t in self.in_turn() {
                    phase(t);
                }
            }
            return;
        }
        let barrier = Barrier::new(threads);
        // Each member keeps passing the barriers after a panic of its own, so that none waits
        // for it forever; the first payload is resumed once all are done.
        let failed = std::sync::Mutex::new(None);
        self.run_together(&|t| {
            let mut ok = true;
            for (i, phase) in phases.iter().enumerate() {
                if i > 0 {
                    barrier.wait();
                }
                if ok && let Err(payload) = catch_unwind(AssertUnwindSafe(|| phase(t))) {
                    ok = false;
                    failed
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .get_or_insert(payload);
                }
            }
        });
        self.busy.store(false, Ordering::Release);
        if let Some(payload) = failed.into_inner().unwrap_or_else(|e| e.into_inner()) {
            resume_unwind(payload);
        }
    }

    fn run_together(&self, f: &(dyn Fn(usize) + Sync)) {
        let shared = &*self.shared;
        // SAFETY: every helper finished the previous stage (we waited for `done` below), so
        // none reads `job` now; the erased lifetime ends after we wait for this stage.
        unsafe {
            let job: Job = core::mem::transmute::<&(dyn Fn(usize) + Sync), Job>(f);
            *shared.job.get() = Some(job);
        }
        shared.done.store(0, Ordering::Relaxed);
        shared.epoch.fetch_add(1, Ordering::SeqCst);
        if shared.sleepers.load(Ordering::SeqCst) > 0 {
            for (thread, _) in &self.helpers {
                thread.unpark();
            }
        }
        let mine = catch_unwind(AssertUnwindSafe(|| f(0)));
        while shared.done.load(Ordering::Acquire) < self.helpers.len() {
            core::hint::spin_loop();
        }
        let helper_panicked = shared.panicked.swap(false, Ordering::Relaxed);
        if mine.is_err() || helper_panicked {
            self.busy.store(false, Ordering::Release);
        }
        if let Err(payload) = mine {
            resume_unwind(payload);
        }
        if helper_panicked {
            panic!("a mass-spring worker thread panicked");
        }
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        self.shared.epoch.fetch_add(1, Ordering::SeqCst);
        for (thread, _) in &self.helpers {
            thread.unpark();
        }
        for (_, handle) in self.helpers.drain(..) {
            let _ = handle.join();
        }
    }
}

/// A barrier the members of a stage spin at (they are all awake: the stage woke them).
struct Barrier {
    threads: usize,
    /// Members arrived at the current barrier.
    arrived: AtomicUsize,
    /// Bumped by the last member to arrive: the others wait for it to change.
    generation: AtomicUsize,
}

impl Barrier {
    fn new(threads: usize) -> Barrier {
        Barrier {
            threads,
            arrived: AtomicUsize::new(0),
            generation: AtomicUsize::new(0),
        }
    }

    /// Returns once every member has called it (as many times as this one).
    fn wait(&self) {
        let generation = self.generation.load(Ordering::Acquire);
        if self.arrived.fetch_add(1, Ordering::AcqRel) + 1 == self.threads {
            self.arrived.store(0, Ordering::Relaxed);
            self.generation.fetch_add(1, Ordering::Release);
        } else {
            while self.generation.load(Ordering::Acquire) == generation {
                core::hint::spin_loop();
            }
        }
    }
}

/// A helper's life: wait for a stage (spinning, then parked), run its share, report done.
fn helper(shared: &Shared, member: usize) {
    // The epoch the team was created with: a stage posted before this thread got going is
    // still seen as new.
    let mut seen = 0;
    loop {
        let (mut start, mut window) = (Instant::now(), shared.spin);
        let mut nudged = shared.nudges.load(Ordering::SeqCst);
        let mut spins = 0_u32;
        while shared.epoch.load(Ordering::Acquire) == seen {
            core::hint::spin_loop();
            spins = spins.wrapping_add(1);
            // The clock is read now and then: it costs more than a spin.
            if !spins.is_multiple_of(1024) {
                continue;
            }
            let nudges = shared.nudges.load(Ordering::SeqCst);
            if nudges != nudged {
                // Woken ahead of a stage while spinning: spin for it.
                nudged = nudges;
                (start, window) = (Instant::now(), WAKE_SPIN.max(shared.spin));
            } else if start.elapsed() > window {
                shared.sleepers.fetch_add(1, Ordering::SeqCst);
                // A wake from here on changes `nudges` (seen below) or finds a sleeper to
                // unpark: none is lost.
                while shared.epoch.load(Ordering::SeqCst) == seen
                    && shared.nudges.load(Ordering::SeqCst) == nudged
                {
                    thread::park();
                }
                shared.sleepers.fetch_sub(1, Ordering::SeqCst);
                shared.risen.fetch_add(1, Ordering::Relaxed);
                // Up for a stage, or woken ahead of one: spin for it.
                nudged = shared.nudges.load(Ordering::SeqCst);
                (start, window) = (Instant::now(), WAKE_SPIN.max(shared.spin));
            }
        }
        seen = shared.epoch.load(Ordering::Acquire);
        if shared.stop.load(Ordering::SeqCst) {
            return;
        }
        // SAFETY: the epoch changed after `run` wrote the job (release/acquire), and `run`
        // keeps the closure alive until this helper's `done` increment below.
        let job = unsafe { (*shared.job.get()).expect("a stage was posted") };
        let f = unsafe { &*job };
        if catch_unwind(AssertUnwindSafe(|| f(member))).is_err() {
            shared.panicked.store(true, Ordering::Relaxed);
        }
        shared.done.fetch_add(1, Ordering::Release);
    }
}

/// The `t`-th of `threads` near-equal ranges of `0..len`, rounded to multiples of `align`.
pub fn share(len: usize, threads: usize, t: usize, align: usize) -> core::ops::Range<usize> {
    let units = len.div_ceil(align);
    let bound = |t: usize| (units * t / threads * align).min(len);
    bound(t)..bound(t + 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicU32;

    #[test]
    fn every_member_runs_every_stage_once() {
        let team = Team::new(3).unwrap();
        let hits: Vec<AtomicU32> = (0..3).map(|_| AtomicU32::new(0)).collect();
        for _ in 0..1000 {
            team.run(&|t| {
                hits[t].fetch_add(1, Ordering::Relaxed);
            });
        }
        // A parked helper is woken by the next stage.
        thread::sleep(SPIN * 4);
        team.run(&|t| {
            hits[t].fetch_add(1, Ordering::Relaxed);
        });
        assert!(hits.iter().all(|h| h.load(Ordering::Relaxed) == 1001));
    }

    /// A parked helper gets up at [`Team::wake`] and spins (no longer counted asleep), parks
    /// again when no stage comes within [`WAKE_SPIN`], and is woken by the next stage.
    #[test]
    fn a_wake_gets_parked_helpers_up_ahead_of_a_stage() {
        let team = Team::new(2).unwrap();
        let hits = AtomicU32::new(0);
        team.run(&|_| {
            hits.fetch_add(1, Ordering::Relaxed);
        });
        let asleep = || team.shared.sleepers.load(Ordering::SeqCst);
        let risen = || team.shared.risen.load(Ordering::Relaxed);
        // Polled, with a generous bound: a shared host may be slow to schedule the helper.
        let within = |what: &str, cond: &dyn Fn() -> bool| {
            let start = Instant::now();
            while !cond() {
                assert!(start.elapsed() < Duration::from_secs(5), "{what}");
                thread::sleep(Duration::from_micros(50));
            }
        };
        within("parked after the stage", &|| asleep() == 1);
        let before = risen();
        team.wake();
        within("up at the wake", &|| risen() > before);
        within("parked again, no stage coming", &|| asleep() == 1);
        assert_eq!(risen(), before + 1, "up once, no stage having come");
        team.run(&|_| {
            hits.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(
            hits.load(Ordering::Relaxed),
            4,
            "both members ran both stages"
        );
    }

    /// A team's helpers spin the team's spin for the next stage before they park: one that
    /// spins a minute is still up long after the default's [`SPIN`] (and a wake's
    /// [`WAKE_SPIN`]), and the default's is parked by then.
    #[test]
    fn helpers_spin_the_teams_spin_before_they_park() {
        let awake = Team::with_spin(2, Duration::from_secs(60)).unwrap();
        let default = Team::new(2).unwrap();
        for team in [&awake, &default] {
            team.run(&|_| {});
        }
        let asleep = |team: &Team| team.shared.sleepers.load(Ordering::SeqCst);
        let start = Instant::now();
        while asleep(&default) == 0 {
            assert!(
                start.elapsed() < Duration::from_secs(5),
                "the default parks"
            );
            thread::sleep(Duration::from_micros(50));
        }
        // Well past both spins of the default (a slow host's scheduling delays included).
        thread::sleep((SPIN + WAKE_SPIN) * 20);
        assert_eq!(asleep(&awake), 0, "the long spin's helper is still up");
        assert_eq!(awake.shared.risen.load(Ordering::Relaxed), 0);
        let hits = AtomicU32::new(0);
        awake.run(&|_| {
            hits.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(
            hits.load(Ordering::Relaxed),
            2,
            "its next stage ran on both"
        );
    }

    /// Every member finishes a phase before any starts the next; run nested, the phases still
    /// run in order, every share of each.
    #[test]
    fn phases_run_in_order_with_a_barrier_between() {
        let team = Team::new(3).unwrap();
        let first = AtomicU32::new(0);
        let seen_by_second = AtomicU32::new(0);
        for round in 1..=200 {
            team.run_phases(&[
                &|_| {
                    first.fetch_add(1, Ordering::Relaxed);
                },
                &|_| {
                    // Every member sees all three of this round's first-phase increments.
                    if first.load(Ordering::Relaxed) == 3 * round {
                        seen_by_second.fetch_add(1, Ordering::Relaxed);
                    }
                },
            ]);
        }
        assert_eq!(seen_by_second.load(Ordering::Relaxed), 3 * 200);
        let order = std::sync::Mutex::new(Vec::new());
        team.run(&|t| {
            if t == 0 {
                team.run_phases(&[&|t| order.lock().unwrap().push((0, t)), &|t| {
                    order.lock().unwrap().push((1, t))
                }]);
            }
        });
        let order = order.into_inner().unwrap();
        assert_eq!(order, [(0, 0), (0, 1), (0, 2), (1, 0), (1, 1), (1, 2)]);
    }

    #[test]
    fn a_panicking_phase_is_reported_after_every_barrier() {
        let team = Team::new(2).unwrap();
        let second = AtomicU32::new(0);
        let result = catch_unwind(AssertUnwindSafe(|| {
            team.run_phases(&[&|t| assert!(t != 1, "member 1 fails"), &|_| {
                second.fetch_add(1, Ordering::Relaxed);
            }]);
        }));
        assert!(result.is_err());
        // Member 0 ran the second phase; member 1 skipped it but passed the barrier.
        assert_eq!(second.load(Ordering::Relaxed), 1);
        let ran = AtomicU32::new(0);
        team.run(&|_| {
            ran.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(ran.load(Ordering::Relaxed), 2);
    }

    #[test]
    fn shares_cover_the_range_once_on_aligned_bounds() {
        for len in [0, 1, 5, 1000, 1003] {
            for threads in 1..5 {
                let ranges: Vec<_> = (0..threads).map(|t| share(len, threads, t, 4)).collect();
                assert_eq!(ranges[0].start, 0);
                assert_eq!(ranges[threads - 1].end, len);
                for w in ranges.windows(2) {
                    assert_eq!(w[0].end, w[1].start);
                    assert!(w[0].end % 4 == 0 || w[0].end == len);
                }
            }
        }
    }

    /// A stage started from inside a stage, or from a second thread while one runs, runs every
    /// share on its own thread.
    #[test]
    fn nested_and_concurrent_stages_run_every_share() {
        let team = Team::new(2).unwrap();
        let inner = AtomicU32::new(0);
        team.run(&|_| {
            team.run(&|_| {
                inner.fetch_add(1, Ordering::Relaxed);
            })
        });
        assert_eq!(
            inner.load(Ordering::Relaxed),
            4,
            "two members, two shares each"
        );
        let total = AtomicU32::new(0);
        thread::scope(|s| {
            for _ in 0..2 {
                s.spawn(|| {
                    for _ in 0..200 {
                        team.run(&|_| {
                            total.fetch_add(1, Ordering::Relaxed);
                        });
                    }
                });
            }
        });
        assert_eq!(total.load(Ordering::Relaxed), 2 * 200 * 2);
    }

    #[test]
    fn a_panicking_member_is_reported_to_the_caller() {
        let team = Team::new(2).unwrap();
        let result = catch_unwind(AssertUnwindSafe(|| {
            team.run(&|t| assert!(t != 1, "member 1 fails"));
        }));
        assert!(result.is_err());
        // The team still works afterwards.
        let ran = AtomicU32::new(0);
        team.run(&|_| {
            ran.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(ran.load(Ordering::Relaxed), 2);
    }
}
