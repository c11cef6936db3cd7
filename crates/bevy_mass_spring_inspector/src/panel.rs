//! The egui panel: sliders that write [`InspectorEdit`]s, the predictor's verdict with each
//! slider's stable range, and three plots drawn with egui's painter — energy over the last
//! seconds, the listened mass's spectrum, the links' strains.

use bevy::prelude::*;
use bevy_egui::{EguiContexts, egui};
use bevy_mass_spring_physics::{
    Contacts, Drag, Gravity, Ground, Integrator, MassSpringClock, MassSpringSolver, PhysicsVector,
    Wind,
};

use crate::edit::{Change, InspectorEdit, MacroLinks, MacroParam, macro_value};
use crate::history::{EnergyHistory, ListenedMass};
use crate::ranges::HighestMode;
use crate::strain::StrainHistogram;

/// The panel's own settings (a resource).
#[derive(Resource, Clone, Debug, PartialEq)]
pub struct InspectorPanel {
    /// Shown (`F2` toggles it).
    pub open: bool,
    /// The strain histogram spans `±strain_range`; `None`: the largest strain there is.
    pub strain_range: Option<f32>,
    /// Families shown, the largest first.
    pub max_families: usize,
}

impl Default for InspectorPanel {
    fn default() -> Self {
        InspectorPanel {
            open: true,
            strain_range: None,
            max_families: 4,
        }
    }
}

const PLOT: egui::Vec2 = egui::vec2(330.0, 64.0);
const TOTAL: egui::Color32 = egui::Color32::from_rgb(235, 235, 235);
const KINETIC: egui::Color32 = egui::Color32::from_rgb(255, 160, 60);
const POTENTIAL: egui::Color32 = egui::Color32::from_rgb(90, 160, 255);

pub(crate) fn toggle(input: Res<ButtonInput<KeyCode>>, mut panel: ResMut<InspectorPanel>) {
    if input.just_pressed(KeyCode::F2) {
        panel.open = !panel.open;
    }
}

#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub(crate) fn panel<V: PhysicsVector>(
    mut contexts: EguiContexts,
    settings: Res<InspectorPanel>,
    clock: Res<MassSpringClock>,
    solver: Res<MassSpringSolver<V>>,
    history: Res<EnergyHistory<V>>,
    mode: Res<HighestMode<V>>,
    listened: Res<ListenedMass<V>>,
    macros: (
        Option<Res<Gravity<V>>>,
        Option<Res<Drag>>,
        Option<Res<Ground<V>>>,
        Option<Res<Contacts>>,
        Option<Res<Wind<V>>>,
    ),
    mut edits: MessageWriter<InspectorEdit<V>>,
) -> Result {
    if !settings.open {
        return Ok(());
    }
    let ctx = contexts.ctx_mut()?;
    let mut send = |change| {
        edits.write(InspectorEdit::new(change));
    };
    let shown = &mode.families[..mode.families.len().min(settings.max_families)];
    let ranges = &mode.ranges;
    let report = solver.stability().cloned();
    egui::Window::new(format!("mass-spring inspector ({}D)", V::DIM))
        .default_pos(egui::pos2(10_000.0, 8.0))
        .default_width(PLOT.x)
        .resizable(false)
        .show(ctx, |ui| {
            // The verdict first: what every slider is judged by.
            match &report {
                Some(r) if r.stable => ui.colored_label(
                    egui::Color32::from_rgb(120, 220, 120),
                    format!(
                        "stable: highest mode Ka {:.4} < limit {:.3} (margin {:.0} %)",
                        r.highest_mode_ka,
                        r.limit,
                        100.0 * r.margin
                    ),
                ),
                Some(r) => ui.colored_label(
                    egui::Color32::from_rgb(255, 110, 90),
                    format!("UNSTABLE: {}", r.advice),
                ),
                None => ui.label("predictor: not run yet"),
            };
            ui.separator();

            let mut fe = clock.sample_rate;
            let fe_label = format!("Fe (Hz), stable ≥ {:.0}", ranges.fe_min);
            if ui
                .add(
                    egui::Slider::new(&mut fe, 10.0..=100_000.0)
                        .logarithmic(true)
                        .text(fe_label),
                )
                .changed()
            {
                send(Change::SampleRate(fe));
            }
            let mut substeps = solver.substeps();
            let sub_label = format!("substeps, stable ≥ {}", ranges.substeps_min);
            if ui
                .add(egui::Slider::new(&mut substeps, 1..=32).text(sub_label))
                .changed()
            {
                send(Change::Substeps(substeps));
            }
            let mut integrator = solver.integrator();
            egui::ComboBox::from_label("integrator")
                .selected_text(integrator.name())
                .show_ui(ui, |ui| {
                    for i in Integrator::ALL {
                        ui.selectable_value(&mut integrator, i, i.name());
                    }
                });
            if integrator != solver.integrator() {
                send(Change::Integrator(integrator));
            }

            ui.separator();
            for (k, family) in shown.iter().enumerate() {
                ui.label(format!("links: family {} ({} links)", k + 1, family.links));
                let mut ka = family.ka;
                let label = match ranges.ka_max.get(k) {
                    Some(max) if max.is_finite() => format!("Ka, stable ≤ {max:.4}"),
                    _ => "Ka".into(),
                };
                if family.ka > 0.0
                    && ui
                        .add(
                            egui::Slider::new(&mut ka, 1e-6..=4.0)
                                .logarithmic(true)
                                .text(label),
                        )
                        .changed()
                {
                    send(Change::FamilyKa {
                        family: *family,
                        ka,
                    });
                }
                let mut za = family.za;
                if family.za > 0.0
                    && ui
                        .add(
                            egui::Slider::new(&mut za, 1e-7..=1.0)
                                .logarithmic(true)
                                .text("Za"),
                        )
                        .changed()
                {
                    send(Change::FamilyZa {
                        family: *family,
                        za,
                    });
                }
            }

            let present = MacroLinks {
                gravity: macros.0.as_deref(),
                drag: macros.1.as_deref(),
                ground: macros.2.as_deref(),
                contacts: macros.3.as_deref(),
                wind: macros.4.as_deref(),
            };
            let mut first = true;
            for param in MacroParam::ALL {
                let Some(mut v) = macro_value(&present, param) else {
                    continue;
                };
                if first {
                    ui.separator();
                    ui.label("macro-links");
                    first = false;
                }
                let top = (4.0 * v).max(1.0);
                if ui
                    .add(egui::Slider::new(&mut v, 0.0..=top).text(param.label()))
                    .changed()
                {
                    send(Change::Macro(param, v));
                }
            }

            ui.separator();
            energy_plot(ui, &history);
            if let Some(spectrum) = listened.spectrum() {
                ui.label(format!(
                    "spectrum of the listened mass ({} steps, log frequency up to {:.0} Hz)",
                    listened.samples().len(),
                    clock.sample_rate / 2.0
                ));
                let m = spectrum.magnitudes();
                let floor = m.iter().copied().fold(0.0, f32::max) * 1e-5;
                line_plot(
                    ui,
                    (1..m.len()).map(|k| ((k as f32).ln(), (m[k].max(floor)).ln())),
                    POTENTIAL,
                );
            }
            let range = settings
                .strain_range
                .unwrap_or_else(|| StrainHistogram::largest(solver.model()).max(1e-4));
            let strains = StrainHistogram::of(solver.model(), 40, range);
            ui.label(format!(
                "strain (d − l0)/l0 of {} links, −{r:.3} … +{r:.3}",
                strains.links,
                r = range
            ));
            histogram(ui, &strains.counts);
        });
    Ok(())
}

/// A framed plot area of [`PLOT`]'s size, and its painter.
fn plot_box(ui: &mut egui::Ui) -> (egui::Rect, egui::Painter) {
    let (rect, _) = ui.allocate_exact_size(PLOT, egui::Sense::hover());
    let painter = ui.painter_at(rect);
    painter.rect_stroke(
        rect,
        0.0,
        egui::Stroke::new(1.0, egui::Color32::GRAY),
        egui::StrokeKind::Inside,
    );
    (rect, painter)
}

/// Total, kinetic and potential energy over the history's window.
fn energy_plot<V: PhysicsVector>(ui: &mut egui::Ui, history: &EnergyHistory<V>) {
    let samples: Vec<_> = history.samples().copied().collect();
    let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
        return;
    };
    ui.label(format!(
        "energy: total {:.4} J; its change over {:.1} s:",
        last.energies.total(),
        last.t - first.t
    ));
    ui.horizontal(|ui| {
        ui.colored_label(TOTAL, "total");
        ui.colored_label(KINETIC, "kinetic");
        ui.colored_label(POTENTIAL, "potential (links + gravity)");
    });
    let (rect, painter) = plot_box(ui);
    // Changes from the window's first sample, on one scale: the exchange between kinetic and
    // potential, and what the total loses (damping) or gains (a scheme's error).
    let at = |s: &crate::history::EnergySample| {
        [
            s.energies.total(),
            s.energies.kinetic,
            s.energies.potential(),
        ]
    };
    let origin = at(first);
    let values = |s: &crate::history::EnergySample| {
        let v = at(s);
        [v[0] - origin[0], v[1] - origin[1], v[2] - origin[2]]
    };
    let (lo, hi) = samples
        .iter()
        .flat_map(values)
        .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)));
    let span = (hi - lo).max(1e-12);
    let dt = (last.t - first.t).max(1e-9);
    for (k, color) in [TOTAL, KINETIC, POTENTIAL].into_iter().enumerate() {
        let points: Vec<egui::Pos2> = samples
            .iter()
            .map(|s| {
                let x = ((s.t - first.t) / dt) as f32;
                let y = ((values(s)[k] - lo) / span) as f32;
                egui::pos2(
                    rect.left() + x * rect.width(),
                    rect.bottom() - y * rect.height(),
                )
            })
            .collect();
        painter.add(egui::Shape::line(points, egui::Stroke::new(1.5, color)));
    }
}

/// A curve through `points`, scaled to the plot's box.
fn line_plot(ui: &mut egui::Ui, points: impl Iterator<Item = (f32, f32)>, color: egui::Color32) {
    let points: Vec<(f32, f32)> = points
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    let (rect, painter) = plot_box(ui);
    let bounds = |pick: fn(&(f32, f32)) -> f32| {
        points
            .iter()
            .map(pick)
            .fold((f32::MAX, f32::MIN), |(a, b), v| (a.min(v), b.max(v)))
    };
    let ((x0, x1), (y0, y1)) = (bounds(|p| p.0), bounds(|p| p.1));
    if points.len() < 2 || x1 <= x0 || y1 <= y0 {
        return;
    }
    let line: Vec<egui::Pos2> = points
        .iter()
        .map(|&(x, y)| {
            egui::pos2(
                rect.left() + (x - x0) / (x1 - x0) * rect.width(),
                rect.bottom() - (y - y0) / (y1 - y0) * rect.height(),
            )
        })
        .collect();
    painter.add(egui::Shape::line(line, egui::Stroke::new(1.5, color)));
}

/// Bars of `counts`.
fn histogram(ui: &mut egui::Ui, counts: &[u32]) {
    let (rect, painter) = plot_box(ui);
    let top = counts.iter().copied().max().unwrap_or(0).max(1) as f32;
    let w = rect.width() / counts.len().max(1) as f32;
    let middle = counts.len() / 2;
    for (k, &c) in counts.iter().enumerate() {
        let h = c as f32 / top * rect.height();
        let x = rect.left() + k as f32 * w;
        // Compressed blue, stretched red, as the renderer colours links.
        let color = if k < middle {
            egui::Color32::from_rgb(80, 140, 240)
        } else {
            egui::Color32::from_rgb(240, 80, 70)
        };
        painter.rect_filled(
            egui::Rect::from_min_max(
                egui::pos2(x + 1.0, rect.bottom() - h),
                egui::pos2(x + w - 1.0, rect.bottom()),
            ),
            0.0,
            color,
        );
    }
}
