//! The timing harness the benchmarks share: variants timed in interleaved rounds, so that a
//! shared host's drift over a run hits every variant of a round alike, and each ratio taken
//! within its round against variant 0 (the baseline).

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// One call of a variant: a batch of work (a pass, a frame, a number of steps).
pub type Pass<'a> = Box<dyn FnMut() + 'a>;

/// A benchmark's command line (after cargo's `--bench`): flags with a value, and sizes.
#[allow(dead_code)] // not every benchmark reads one
pub struct Args(Vec<String>);

#[allow(dead_code)]
impl Args {
    /// This process's arguments.
    pub fn from_env() -> Self {
        Self(std::env::args().skip(1).collect())
    }

    /// The value after `name` (`--csv PATH`), if given.
    pub fn flag(&self, name: &str) -> Option<String> {
        let at = self.0.iter().position(|a| a == name)?;
        self.0.get(at + 1).cloned()
    }

    /// `--rounds N`, nine by default (more, for a profile).
    pub fn rounds(&self) -> usize {
        self.flag("--rounds")
            .and_then(|r| r.parse().ok())
            .unwrap_or(9)
    }

    /// The numbers given, but for the value of `--rounds`; `defaults` when there are none.
    pub fn sizes(&self, defaults: Vec<usize>) -> Vec<usize> {
        let sizes: Vec<usize> = (0..self.0.len())
            .filter(|&i| i == 0 || self.0[i - 1] != "--rounds")
            .filter_map(|i| self.0[i].parse().ok())
            .collect();
        if sizes.is_empty() { defaults } else { sizes }
    }
}

/// Whether `--only` (`only`) keeps the variant `name`: no `--only`, or a name that contains one
/// of its texts between `|`, or is one exactly when it ends in `$` (for a profile of one
/// variant). The naive baseline is kept whatever this says.
#[allow(dead_code)] // not every benchmark filters
pub fn kept(only: Option<&str>, name: &str) -> bool {
    only.is_none_or(|o| {
        o.split('|').any(|o| match o.strip_suffix('$') {
            Some(exact) => name == exact,
            None => name.contains(o),
        })
    })
}

/// Nanoseconds a variant spent in [`pause`]: taken out of its time.
static UNTIMED: AtomicU64 = AtomicU64::new(0);

/// Sleeps for `d` inside a variant's call, untimed: what a game does between two frames (the
/// render, the rest of its systems), after which the physics' helper threads are parked.
#[allow(dead_code)] // not every benchmark pauses
pub fn pause(d: Duration) {
    let start = Instant::now();
    std::thread::sleep(d);
    UNTIMED.fetch_add(start.elapsed().as_nanos() as u64, Ordering::Relaxed);
}

/// Times every variant in `rounds` interleaved rounds of `reps` calls each (after one warm-up
/// call); returns, per variant, the median over rounds of its seconds per call and of its ratio
/// to variant 0 within the same round.
pub fn interleaved(passes: &mut [Pass], reps: usize, rounds: usize) -> Vec<(f64, f64)> {
    for pass in passes.iter_mut() {
        pass();
    }
    let mut times = vec![Vec::with_capacity(rounds); passes.len()];
    for _ in 0..rounds {
        for (v, pass) in passes.iter_mut().enumerate() {
            let (t, paused) = (Instant::now(), UNTIMED.load(Ordering::Relaxed));
            for _ in 0..reps {
                pass();
            }
            let paused = (UNTIMED.load(Ordering::Relaxed) - paused) as f64 * 1e-9;
            times[v].push((t.elapsed().as_secs_f64() - paused) / reps as f64);
        }
    }
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    (0..passes.len())
        .map(|v| {
            let ratios = (0..rounds).map(|r| times[v][r] / times[0][r]).collect();
            (median(times[v].clone()), median(ratios))
        })
        .collect()
}

/// A headless App of world `V` at 1 kHz on one thread, `steps_per_frame` steps an update (16 ms
/// of game time), past Bevy's first frame (which runs no fixed step).
#[allow(dead_code)] // not every benchmark steps an App
pub fn headless_app<V: bevy_mass_spring::prelude::PhysicsVector>(
    steps_per_frame: u32,
) -> bevy::prelude::App {
    use bevy::prelude::*;
    use bevy_mass_spring::prelude::*;
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        MassSpringPlugin::<V>::default()
            .sample_rate(1000.0)
            .threads(1)
            .headless(steps_per_frame),
    ))
    .insert_resource(bevy::time::TimeUpdateStrategy::ManualDuration(
        std::time::Duration::from_millis(16),
    ));
    app.update();
    app
}

/// Runs `f` inside a variant's call, untimed: work that sets the scene for what is timed.
#[allow(dead_code)] // not every benchmark needs one
pub fn untimed<R>(f: impl FnOnce() -> R) -> R {
    let start = Instant::now();
    let r = f();
    UNTIMED.fetch_add(start.elapsed().as_nanos() as u64, Ordering::Relaxed);
    r
}

/// How long [`second_core_up`] runs a variant untimed before its timed call: on the virtual
/// machines measured, a core whose helper parked reached its speed again within 5–20 ms of
/// steps (`benches/step.rs`, 128²: 0.31 and 0.27 naive steps against 0.34 without).
#[allow(dead_code)]
pub const WARM_UP: Duration = Duration::from_millis(20);

/// How long [`second_core_up`] leaves the helpers parked after its timed call, the caller busy.
#[allow(dead_code)]
pub const COOL_DOWN: Duration = Duration::from_millis(50);

/// Runs `work` untimed for [`WARM_UP`] (once at least), then once timed, then spins
/// [`COOL_DOWN`] untimed on the caller while the helpers park: a two-thread variant timed with
/// the host's second core up to speed, and the next variant's call starting as it would
/// without this one. A parked helper comes back slowly on a virtual machine; this is what a
/// team whose helpers spin through the gaps (`Team::with_spin`) gives, without its helper
/// spinning through the other variants' calls (it would take the second core from theirs).
#[allow(dead_code)]
pub fn second_core_up(mut work: impl FnMut()) {
    untimed(|| {
        let start = Instant::now();
        work();
        while start.elapsed() < WARM_UP {
            work();
        }
    });
    work();
    untimed(|| {
        let start = Instant::now();
        while start.elapsed() < COOL_DOWN {
            std::hint::spin_loop();
        }
    });
}
