//! A spectrum drawn with gizmos, for the audio examples and any game that shows what it plays:
//! the magnitude in dB against frequency in a box, and ticks under it at the frequencies a
//! model predicts (its modes) — what you hear against what the physics says.

use bevy::prelude::*;
use mass_spring_core::spectrum::Spectrum;

/// Where and how a spectrum is drawn, in world units of a 2D camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpectrumView {
    /// The box's lower-left corner.
    pub origin: Vec2,
    /// The box's width and height.
    pub size: Vec2,
    /// The frequency at the box's right edge (Hz); 0 Hz is at its left.
    pub max_hz: f32,
    /// The magnitude at the box's floor (dB); 0 dB (magnitude 1) is at its top.
    pub floor_db: f32,
    /// The curve's colour.
    pub color: Color,
    /// The ticks' colour.
    pub mark_color: Color,
}

impl SpectrumView {
    /// A box at `origin`, `size`, from 0 to `max_hz`, 90 dB deep.
    pub fn new(origin: Vec2, size: Vec2, max_hz: f32) -> Self {
        SpectrumView {
            origin,
            size,
            max_hz,
            floor_db: -90.0,
            color: Color::srgb(0.4, 0.8, 1.0),
            mark_color: Color::srgb(0.95, 0.45, 0.3),
        }
    }

    /// Screen x of `hz`.
    pub fn x_of(&self, hz: f32) -> f32 {
        self.origin.x + self.size.x * hz / self.max_hz
    }

    /// Screen y of a magnitude (clamped to the box).
    pub fn y_of(&self, magnitude: f32) -> f32 {
        let db = 20.0 * magnitude.max(1e-12).log10();
        self.origin.y + self.size.y * (1.0 - db / self.floor_db).clamp(0.0, 1.0)
    }

    /// Draws the box, `spectrum` up to `max_hz`, and a tick under the box at each of `marks`
    /// (Hz) that falls inside it.
    pub fn draw(
        &self,
        gizmos: &mut Gizmos,
        spectrum: &Spectrum,
        marks: impl IntoIterator<Item = f32>,
    ) {
        gizmos.rect_2d(
            Isometry2d::from_translation(self.origin + self.size / 2.0),
            self.size,
            Color::srgb(0.4, 0.4, 0.45),
        );
        let bins = spectrum.magnitudes();
        let bin_hz = spectrum.bin_hz();
        if !bins.is_empty() && bin_hz > 0.0 {
            let last = ((self.max_hz / bin_hz) as usize).min(bins.len() - 1);
            gizmos.linestrip_2d(
                (0..=last).map(|k| Vec2::new(self.x_of(k as f32 * bin_hz), self.y_of(bins[k]))),
                self.color,
            );
        }
        for hz in marks {
            if !(0.0..=self.max_hz).contains(&hz) {
                continue;
            }
            let x = self.x_of(hz);
            gizmos.line_2d(
                Vec2::new(x, self.origin.y - 12.0),
                Vec2::new(x, self.origin.y),
                self.mark_color,
            );
        }
    }
}
