//! `tune --chart`: the scene's own work-precision diagram, in the look of `docs/lab/` — error
//! against cost, a curve per integrator, the tolerance as a line and the choice circled — with
//! the CSV behind it beside the PNG.

use std::path::Path;

use mass_spring_lab::charts::{Legend, Series, loglog_with, write_csv};

use super::Tuning;

/// Draws `tuning` of the scene `name` to `png` (and `png` with `.csv`).
pub fn draw(png: &Path, tuning: &Tuning, name: &str) -> Result<(), String> {
    let fail = |e: Box<dyn std::error::Error>| format!("{}: {e}", png.display());
    mass_spring_lab::register_font()?;
    let mut series: Vec<Series> = Vec::new();
    for row in &tuning.rows {
        let (Some(e), Some(c)) = (row.error, row.cost) else {
            continue;
        };
        match series.iter_mut().find(|s| s.label == row.integrator) {
            Some(s) => s.points.push((c, e)),
            None => series.push(Series {
                label: row.integrator.into(),
                points: vec![(c, e)],
            }),
        }
    }
    for s in &mut series {
        s.points.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    let costs = series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
    let (lo, hi) = costs.fold((f64::MAX, f64::MIN), |(a, b), c| (a.min(c), b.max(c)));
    if lo <= hi {
        series.push(Series {
            label: format!("tolerance {:e}", tuning.tolerance),
            points: vec![(lo, tuning.tolerance), (hi, tuning.tolerance)],
        });
    }
    if let Some(row) = tuning.chosen() {
        series.push(Series {
            label: format!(
                "choice: {} at {} Hz × {}",
                row.integrator, row.sample_rate, row.rung.substeps
            ),
            points: vec![(row.cost.unwrap(), row.error.unwrap())],
        });
    }
    let note = format!(
        "{}: {} over {} s, against RK4 × {} substeps; cost = wall s per simulated s (median)",
        tuning.metric.name(),
        tuning.metric.meaning(),
        tuning.seconds,
        tuning.reference.rung.substeps
    );
    loglog_with(
        png,
        &format!("mass-spring tune {name}"),
        &note,
        "cost (wall seconds per simulated second)",
        &format!("{} error", tuning.metric.name()),
        &series,
        Legend::Beside,
    )
    .map_err(fail)?;
    write_csv(&png.with_extension("csv"), "cost", "error", &series).map_err(fail)
}
