//! What "accurate enough" means (`--metric`): how far a run is from the reference, at the scene's
//! clock steps both share.

use glam::Vec3;

use super::trajectory::Trajectory;

/// The error `tune` holds runs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Metric {
    /// The largest distance of any mass from its reference position at any shared step, in
    /// scene units (m).
    Position,
    /// The largest difference of the total energy (kinetic, links, gravity's potential) from
    /// the reference's at any shared step, J.
    Energy,
    /// The relative error of the motion's frequency: the upward crossings of its mean by the
    /// coordinate that moves most in the reference (one mass, one axis), counted over the run.
    Frequency,
}

impl Metric {
    /// As the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            Metric::Position => "position",
            Metric::Energy => "energy",
            Metric::Frequency => "frequency",
        }
    }

    /// What the error is and its unit, for the table's heading.
    pub fn meaning(self) -> &'static str {
        match self {
            Metric::Position => "largest distance of any mass from its reference position (m)",
            Metric::Energy => "largest difference of the total energy from the reference's (J)",
            Metric::Frequency => {
                "relative error of the frequency of the coordinate that moves most"
            }
        }
    }
}

/// The coordinate the frequency metric follows: one mass, one axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Probe {
    /// The mass, in file order.
    pub mass: usize,
    /// 0, 1 or 2: x, y or z.
    pub axis: usize,
}

impl Probe {
    /// The coordinate with the largest variance over `reference`, if anything moves.
    pub fn of(reference: &Trajectory) -> Option<Probe> {
        let n = reference.len() as f64;
        let mut best = (0.0, None);
        for mass in 0..reference.masses {
            for axis in 0..3 {
                let values = (0..reference.len()).map(|r| f64::from(reference.at(r)[mass][axis]));
                let (sum, sq) = values.fold((0.0, 0.0), |(s, q), v| (s + v, q + v * v));
                let variance = sq / n - (sum / n).powi(2);
                if variance > best.0 {
                    best = (variance, Some(Probe { mass, axis }));
                }
            }
        }
        best.1
    }
}

/// Frequency (Hz) of `y` sampled at `times` (s): the number of upward crossings of its mean,
/// less one, over the time between the first and the last (each crossing placed by linear
/// interpolation; crossings of one direction only, so that a mean a little off the signal's
/// centre shifts them all alike). `None` with fewer than two (not one whole period).
pub fn crossing_frequency(times: &[f64], y: &[f64]) -> Option<f64> {
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let mut first_last = None;
    let mut crossings = 0usize;
    for k in 1..y.len() {
        let (a, b) = (y[k - 1] - mean, y[k] - mean);
        if a < 0.0 && b >= 0.0 {
            let t = times[k - 1] + (times[k] - times[k - 1]) * a / (a - b);
            first_last = Some((first_last.map_or(t, |(f, _)| f), t));
            crossings += 1;
        }
    }
    let (first, last) = first_last?;
    (crossings >= 2 && last > first).then(|| (crossings - 1) as f64 / (last - first))
}

/// The frequency of `probe` over trajectory `t`, its records at `grid / scene_rate` seconds.
pub fn frequency_of(t: &Trajectory, probe: Probe, scene_rate: f64) -> Option<f64> {
    let times: Vec<f64> = t.grid.iter().map(|&g| g as f64 / scene_rate).collect();
    let y: Vec<f64> = (0..t.len())
        .map(|r| f64::from(t.at(r)[probe.mass][probe.axis]))
        .collect();
    crossing_frequency(&times, &y)
}

/// How far `run` is from `reference` under `metric` (`reference` has every scene clock step);
/// infinite if the metric cannot be measured on `run`.
pub fn error(
    metric: Metric,
    reference: &Trajectory,
    run: &Trajectory,
    probe: Option<Probe>,
    scene_rate: f64,
) -> f64 {
    match metric {
        Metric::Position => (0..run.len())
            .map(|r| {
                let at = reference.at(run.grid[r] as usize);
                let distance = |(a, b): (&Vec3, &Vec3)| f64::from(a.distance(*b));
                run.at(r).iter().zip(at).map(distance).fold(0.0, f64::max)
            })
            .fold(0.0, f64::max),
        Metric::Energy => (0..run.len())
            .map(|r| (run.energy[r] - reference.energy[run.grid[r] as usize]).abs())
            .fold(0.0, f64::max),
        Metric::Frequency => {
            let measured = probe.and_then(|p| {
                let f = frequency_of(run, p, scene_rate)?;
                let f_ref = frequency_of(reference, p, scene_rate)?;
                Some((f - f_ref).abs() / f_ref)
            });
            measured.unwrap_or(f64::INFINITY)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossings_give_a_sampled_cosines_frequency() {
        // 3.3 Hz, sampled at 200 Hz for 2 s from an arbitrary phase: within 1e-4 relative.
        let f = 3.3;
        let times: Vec<f64> = (0..=400).map(|k| k as f64 / 200.0).collect();
        let y: Vec<f64> = times
            .iter()
            .map(|t| 0.2 + (2.0 * std::f64::consts::PI * f * t + 0.4).cos())
            .collect();
        let measured = crossing_frequency(&times, &y).unwrap();
        assert!((measured / f - 1.0).abs() < 1e-4, "{measured}");
        // Less than a period: no frequency.
        assert_eq!(crossing_frequency(&times[..60], &y[..60]), None);
    }
}
