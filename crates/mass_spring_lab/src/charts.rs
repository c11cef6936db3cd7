//! Chart drawing (plotters, bitmap backend) and the CSV behind each chart.

use std::fmt::Write as _;
use std::path::Path;

use plotters::prelude::*;

/// One curve: a label and its points.
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Points `(x, y)`; non-finite or non-positive ones are left out of log charts.
    pub points: Vec<(f64, f64)>,
}

/// Colour of the `i`-th series.
pub fn color(i: usize) -> RGBColor {
    const PALETTE: [RGBColor; 12] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
        RGBColor(0, 0, 0),
        RGBColor(174, 199, 232),
    ];
    PALETTE[i % PALETTE.len()]
}

type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

/// Writes `series` as CSV: `series,x,y`.
pub fn write_csv(path: &Path, x: &str, y: &str, series: &[Series]) -> Result<()> {
    let mut out = format!("series,{x},{y}\n");
    for s in series {
        for (a, b) in &s.points {
            writeln!(out, "{},{a:e},{b:e}", s.label)?;
        }
    }
    std::fs::write(path, out)?;
    Ok(())
}

/// Where a chart's legend goes.
#[derive(Clone, Copy, PartialEq)]
pub enum Legend {
    /// Inside the plot, lower right (a few series).
    Inside,
    /// In a column of its own right of the plot (many series).
    Beside,
}

/// A chart's title and, under it, its note, in the strip `top`.
fn header(
    top: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    title: &str,
    note: &str,
) -> Result<()> {
    top.draw(&Text::new(
        title.to_string(),
        (20, 8),
        ("sans-serif", 22).into_font(),
    ))?;
    top.draw(&Text::new(
        note.to_string(),
        (20, 32),
        ("sans-serif", 13).into_font().color(&RGBColor(90, 90, 90)),
    ))?;
    Ok(())
}

/// A log-log chart of `series`, with a note under the title.
pub fn loglog(
    path: &Path,
    title: &str,
    note: &str,
    x: &str,
    y: &str,
    series: &[Series],
) -> Result<()> {
    loglog_with(path, title, note, x, y, series, Legend::Inside)
}

/// [`loglog`] with the legend placed as asked.
pub fn loglog_with(
    path: &Path,
    title: &str,
    note: &str,
    x: &str,
    y: &str,
    series: &[Series],
    legend: Legend,
) -> Result<()> {
    let usable = |p: &&(f64, f64)| p.0.is_finite() && p.1.is_finite() && p.0 > 0.0 && p.1 > 0.0;
    let all: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter().filter(usable).copied())
        .collect();
    let (x0, x1) = bounds(all.iter().map(|p| p.0));
    let (y0, y1) = bounds(all.iter().map(|p| p.1));
    let side = if legend == Legend::Beside { 330 } else { 0 };
    let root = BitMapBackend::new(path, (900 + side, 620)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, body) = root.split_vertically(50);
    let (body, column) = body.split_horizontally(900);
    header(&top, title, note)?;
    let mut chart = ChartBuilder::on(&body)
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(75)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?;
    chart
        .configure_mesh()
        .x_desc(x)
        .y_desc(y)
        .x_label_formatter(&|v| format!("{v:.0e}"))
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 15))
        .draw()?;
    for (i, s) in series.iter().enumerate() {
        let pts: Vec<(f64, f64)> = s.points.iter().filter(usable).copied().collect();
        let c = color(i);
        chart
            .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))?
            .label(s.label.clone())
            .legend(move |(px, py)| {
                PathElement::new(vec![(px, py), (px + 20, py)], c.stroke_width(2))
            });
        chart.draw_series(pts.into_iter().map(|p| Circle::new(p, 3, c.filled())))?;
    }
    if legend == Legend::Inside {
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::LowerRight)
            .draw()?;
    } else {
        for (i, s) in series.iter().enumerate() {
            let y = 30 + 22 * i as i32;
            let c = color(i);
            column.draw(&PathElement::new(vec![(5, y), (30, y)], c.stroke_width(3)))?;
            column.draw(&Text::new(
                s.label.clone(),
                (38, y - 8),
                ("sans-serif", 13).into_font(),
            ))?;
        }
    }
    root.present()?;
    Ok(())
}

fn bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)));
    if lo > hi {
        (1e-3, 1.0)
    } else {
        (lo / 1.5, hi * 1.5)
    }
}

/// One panel of the stability map: measured unstable cells, and the theoretical boundary.
pub struct StabilityPanel {
    /// Integrator name.
    pub title: String,
    /// `(ka, za, diverged)` per cell.
    pub cells: Vec<(f32, f32, bool)>,
    /// The theoretical boundary `(ka_limit, za)`.
    pub boundary: Vec<(f64, f64)>,
}

/// The stability maps, two rows of three panels, in the (Ka, Za) plane.
pub fn stability_map(
    path: &Path,
    panels: &[StabilityPanel],
    ka_max: f64,
    za_max: f64,
    cell: (f64, f64),
) -> Result<()> {
    let root = BitMapBackend::new(path, (1350, 860)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, body) = root.split_vertically(50);
    header(
        &top,
        "Stability maps: one mass on a spring-damper to a fixed point",
        "red: measured divergence within 2000 steps; black: theoretical boundary from each scheme's amplification matrix (LeapFrog Ka + 2Za < 4, Za < 2; RK4 Ka ≤ 8 undamped; explicit Euler Ka < Za)",
    )?;
    for (panel, area) in panels.iter().zip(body.split_evenly((2, 3))) {
        let mut chart = ChartBuilder::on(&area)
            .caption(&panel.title, ("sans-serif", 17))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(40)
            .build_cartesian_2d(0.0..ka_max, 0.0..za_max)?;
        chart
            .configure_mesh()
            .x_desc("Ka")
            .y_desc("Za")
            .label_style(("sans-serif", 12))
            .draw()?;
        chart.draw_series(panel.cells.iter().filter(|c| c.2).map(|&(ka, za, _)| {
            let (ka, za) = (f64::from(ka), f64::from(za));
            Rectangle::new(
                [
                    (ka - cell.0 / 2.0, za - cell.1 / 2.0),
                    (ka + cell.0 / 2.0, za + cell.1 / 2.0),
                ],
                RGBColor(230, 90, 80).filled(),
            )
        }))?;
        // Dots, not a line: the boundary has several branches (explicit Euler, RK4).
        let (dx, dy) = (ka_max / 500.0, za_max / 250.0);
        let inside = |p: &&(f64, f64)| p.0.is_finite() && p.0 <= ka_max;
        chart.draw_series(
            panel.boundary.iter().filter(inside).map(|&(x, y)| {
                Rectangle::new([(x - dx, y - dy), (x + dx, y + dy)], BLACK.filled())
            }),
        )?;
    }
    root.present()?;
    Ok(())
}

/// One mode of a string: its number, the continuous-time formula's frequency, the one the
/// scheme predicts, and the one measured on the rendered sound (Hz).
pub struct ModeRow {
    /// `j`, from 1.
    pub mode: usize,
    /// `2 sqrt(k/m) sin(jπ/(2(n+1))) / 2π`.
    pub continuous: f64,
    /// The scheme's dispersion relation.
    pub predicted: f64,
    /// The peak of the rendered spectrum.
    pub measured: f64,
}

/// A string's modes: frequencies against mode number (continuous formula, predicted, measured)
/// above, `|measured / predicted − 1|` and `|continuous / predicted − 1|` below (log scale).
pub fn modes_chart(path: &Path, title: &str, note: &str, rows: &[ModeRow]) -> Result<()> {
    let root = BitMapBackend::new(path, (900, 760)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, body) = root.split_vertically(50);
    header(&top, title, note)?;
    let (upper, lower) = body.split_vertically(420);
    let n = rows.len() as f64;
    let f_max = rows
        .iter()
        .map(|r| r.predicted.max(r.measured).max(r.continuous))
        .fold(0.0, f64::max)
        * 1.05;
    let mut chart = ChartBuilder::on(&upper)
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(75)
        .build_cartesian_2d(0.5..n + 0.5, 0.0..f_max)?;
    chart
        .configure_mesh()
        .x_desc("mode j")
        .y_desc("frequency (Hz)")
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 15))
        .draw()?;
    let line = |pick: fn(&ModeRow) -> f64| -> Vec<(f64, f64)> {
        rows.iter().map(|r| (r.mode as f64, pick(r))).collect()
    };
    let (c0, c1, c2) = (color(7), color(0), color(3));
    chart
        .draw_series(LineSeries::new(line(|r| r.continuous), c0.stroke_width(2)))?
        .label("continuous time: 2 sqrt(k/m) sin(jπ/2(n+1))")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c0.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(line(|r| r.predicted), c1.stroke_width(2)))?
        .label("LeapFrog: cos(ωh) = 1 − 2 Ka sin²(jπ/2(n+1))")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c1.stroke_width(2)));
    chart
        .draw_series(
            line(|r| r.measured)
                .into_iter()
                .map(|p| Circle::new(p, 5, c2.stroke_width(2))),
        )?
        .label("measured: the rendered sound's spectral peaks")
        .legend(move |(x, y)| Circle::new((x + 10, y), 5, c2.stroke_width(2)));
    chart
        .configure_series_labels()
        .label_font(("sans-serif", 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()?;

    let relative = |a: f64, b: f64| ((a / b) - 1.0).abs().max(1e-9);
    let measured: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| (r.mode as f64, relative(r.measured, r.predicted)))
        .collect();
    let continuous: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| (r.mode as f64, relative(r.continuous, r.predicted)))
        .collect();
    let mut chart = ChartBuilder::on(&lower)
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(75)
        .build_cartesian_2d(0.5..n + 0.5, (1e-9..1.0).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("mode j")
        .y_desc("relative difference from LeapFrog's")
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 15))
        .draw()?;
    chart
        .draw_series(LineSeries::new(continuous, c0.stroke_width(2)))?
        .label("continuous formula (what LeapFrog's dispersion adds)")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c0.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(measured.clone(), c2.stroke_width(2)))?
        .label("measured peak (the test's bound: 5e-4)")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c2.stroke_width(2)));
    chart.draw_series(measured.into_iter().map(|p| Circle::new(p, 4, c2.filled())))?;
    chart.draw_series(LineSeries::new(
        [(0.5, 5e-4), (n + 0.5, 5e-4)],
        RGBColor(200, 200, 200).stroke_width(1),
    ))?;
    chart
        .configure_series_labels()
        .label_font(("sans-serif", 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::LowerRight)
        .draw()?;
    root.present()?;
    Ok(())
}
