//! The configurations `tune` tries: rungs of the model's step `h`, each half the one below, from
//! 64 times the scene's own step down to 1/64 of it. Below the scene's rate the clock is slowed
//! (fewer, longer clock steps); above it a rung is reached both by substeps (the clock unchanged)
//! and by a faster clock, and the cheaper one shows in the table. Every clock rate is the
//! scene's times a power of two, so each run's clock steps fall on the scene's own: that is
//! where runs are compared.

/// Rungs either side of the scene's own step.
pub const RUNGS: i32 = 6;

/// Fewest clock steps a run must have to be measured at all.
pub const MIN_STEPS: u64 = 8;

/// One configuration of the clock: `sample_rate = scene's × 2^clock_shift`, `substeps`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rung {
    /// The model's step is the scene's `/ 2^level`.
    pub level: i32,
    /// The clock runs at the scene's rate `× 2^clock_shift`.
    pub clock_shift: i32,
    /// Steps of the model per clock step.
    pub substeps: u32,
}

impl Rung {
    /// The clock rate, for a scene clocked at `scene_rate`.
    pub fn sample_rate(self, scene_rate: f32) -> f32 {
        // Scaling by a power of two is exact in f32.
        scene_rate * 2f32.powi(self.clock_shift)
    }

    /// Clock steps of a run of `grid_steps` of the scene's clock.
    pub fn clock_steps(self, grid_steps: u64) -> u64 {
        if self.clock_shift >= 0 {
            grid_steps << self.clock_shift
        } else {
            grid_steps >> -self.clock_shift
        }
    }

    /// The scene's clock step at this run's clock step `k`, if they fall together.
    pub fn grid_step(self, k: u64) -> Option<u64> {
        if self.clock_shift >= 0 {
            let every = 1u64 << self.clock_shift;
            k.is_multiple_of(every).then(|| k / every)
        } else {
            Some(k << -self.clock_shift)
        }
    }

    /// This run's clock steps from one scene clock step to the next it shares.
    pub fn steps_per_record(self) -> u64 {
        1u64 << self.clock_shift.max(0)
    }
}

/// The configurations of rung `level` for a scene with `substeps`: a slower clock below the
/// scene's step; at or above it, more substeps or (above it) a faster clock.
pub fn rungs_at(level: i32, substeps: u32) -> Vec<Rung> {
    if level <= 0 {
        return vec![Rung {
            level,
            clock_shift: level,
            substeps,
        }];
    }
    vec![
        Rung {
            level,
            clock_shift: 0,
            substeps: substeps << level,
        },
        Rung {
            level,
            clock_shift: level,
            substeps,
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_rung_halves_the_step_and_meets_the_scenes_clock() {
        // 1024 grid steps: every rung's clock divides the run evenly.
        let (fe, substeps, grid) = (1024.0f32, 3, 1024u64);
        let h0 = 1.0 / (f64::from(fe) * f64::from(substeps));
        for level in -RUNGS..=RUNGS {
            for r in rungs_at(level, substeps) {
                let rate = f64::from(r.sample_rate(fe)) * f64::from(r.substeps);
                let h = 1.0 / rate;
                assert!((h * 2f64.powi(level) / h0 - 1.0).abs() < 1e-12, "{r:?}");
                // The run's last clock step is the scene's last.
                let n = r.clock_steps(grid);
                let last = r.grid_step(n).expect("the last step is shared");
                assert_eq!(last, grid, "{r:?}");
                let t = n as f64 / f64::from(r.sample_rate(fe));
                assert!((t - 1.0).abs() < 1e-12, "{r:?}: {t}");
                let next = r.grid_step(r.steps_per_record()).unwrap();
                assert_eq!(next, 1u64 << (-r.clock_shift).max(0), "{r:?}");
            }
        }
        assert_eq!(rungs_at(2, 1)[0].substeps, 4);
        assert_eq!(rungs_at(2, 1)[1].sample_rate(fe), 4096.0);
        assert_eq!(rungs_at(-3, 1)[0].sample_rate(fe), 128.0);
    }
}
