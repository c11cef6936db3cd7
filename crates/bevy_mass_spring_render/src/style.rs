//! How the model is drawn: colours by mass kind or speed, links by strain or activity, sizes,
//! what is shown, interpolation. One resource shared by every renderer (meshes and gizmos).

use bevy::prelude::*;

/// What a mass's colour says.
#[derive(Clone, Copy, Debug, PartialEq, Reflect)]
pub enum MassColoring {
    /// Mobile particles in `particle_color`, fixed points in `fixed_color`.
    Kind,
    /// From `particle_color` at rest to `fast_color` at `max_speed` (m/s) and above.
    Speed {
        /// Speed drawn with the full `fast_color`.
        max_speed: f32,
    },
}

/// What a link's colour says.
#[derive(Clone, Copy, Debug, PartialEq, Reflect)]
pub enum LinkColoring {
    /// Relative strain `(d − l0)/l0`: `compressed_color` ← `rest_color` → `stretched_color`,
    /// saturating at `strain_scale`. Links without a rest length use `rest_color`.
    Strain,
    /// `rest_color` while the link acts, `inactive_color` while its condition keeps it off,
    /// `broken_color` once broken (inactive and broken links show with `show_inactive_links`).
    Activity,
}

/// What a link is doing now, for its colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LinkState {
    /// It acts.
    Active,
    /// Its condition keeps it off for now (conditional links).
    Off,
    /// Broken for good (rupture links).
    Broken,
}

/// Colours, sizes and switches of the renderers (a resource).
#[derive(Resource, Clone, Debug, Reflect)]
#[reflect(Resource)]
pub struct MassSpringStyle {
    /// Radius a mass is drawn with when its `PMat::radius` is 0, in world units.
    pub mass_radius: f32,
    /// Multiplies every drawn radius (a `PMat` radius included).
    pub radius_scale: f32,
    /// What a mass's colour says.
    pub mass_coloring: MassColoring,
    /// Colour of mobile masses (at rest, with [`MassColoring::Speed`]).
    pub particle_color: Color,
    /// Colour of fast masses with [`MassColoring::Speed`].
    pub fast_color: Color,
    /// Colour of fixed points.
    pub fixed_color: Color,
    /// Colour of the masses of sleeping parts (`SleepSettings`): what costs nothing now.
    pub sleeping_color: Color,
    /// Colour of the obstacles the renderer draws (those without a mesh of their own).
    pub obstacle_color: Color,
    /// What a link's colour says.
    pub link_coloring: LinkColoring,
    /// Link colour at its rest length.
    pub rest_color: Color,
    /// Link colour when stretched by `strain_scale` or more.
    pub stretched_color: Color,
    /// Link colour when compressed by `strain_scale` or more.
    pub compressed_color: Color,
    /// Colour of links switched off by their condition (drawn with `show_inactive_links`).
    pub inactive_color: Color,
    /// Colour of broken links (drawn with `show_inactive_links`).
    pub broken_color: Color,
    /// Relative strain drawn with the full stretched/compressed colour.
    pub strain_scale: f32,
    /// Draw the masses.
    pub show_masses: bool,
    /// Draw the links.
    pub show_links: bool,
    /// Also draw links that do not act now (conditional links switched off, broken links).
    pub show_inactive_links: bool,
    /// Draw positions interpolated between the last two physics runs of the fixed timestep
    /// (smooth motion when `Fe` steps arrive in `FixedUpdate` chunks), one fixed step behind.
    pub interpolate: bool,
}

impl Default for MassSpringStyle {
    fn default() -> Self {
        MassSpringStyle {
            mass_radius: 0.03,
            radius_scale: 1.0,
            mass_coloring: MassColoring::Kind,
            particle_color: Color::srgb(0.95, 0.8, 0.3),
            fast_color: Color::srgb(0.95, 0.3, 0.2),
            fixed_color: Color::srgb(0.55, 0.55, 0.6),
            sleeping_color: Color::srgb(0.35, 0.5, 0.75),
            obstacle_color: Color::srgb(0.42, 0.46, 0.52),
            link_coloring: LinkColoring::Strain,
            rest_color: Color::srgb(0.85, 0.85, 0.85),
            stretched_color: Color::srgb(0.95, 0.3, 0.25),
            compressed_color: Color::srgb(0.3, 0.55, 0.95),
            inactive_color: Color::srgba(0.5, 0.5, 0.5, 0.5),
            broken_color: Color::srgba(0.6, 0.2, 0.2, 0.6),
            strain_scale: 0.05,
            show_masses: true,
            show_links: true,
            show_inactive_links: false,
            interpolate: true,
        }
    }
}

impl MassSpringStyle {
    /// The colours in linear RGBA, ready for a frame's vertex buffers.
    pub fn palette(&self) -> Palette {
        let (max_speed, by_speed) = match self.mass_coloring {
            MassColoring::Kind => (0.0, false),
            MassColoring::Speed { max_speed } => (max_speed, true),
        };
        Palette {
            particle: self.particle_color.to_linear(),
            fast: self.fast_color.to_linear(),
            fixed: self.fixed_color.to_linear(),
            sleeping: self.sleeping_color.to_linear(),
            rest: self.rest_color.to_linear(),
            stretched: self.stretched_color.to_linear(),
            compressed: self.compressed_color.to_linear(),
            inactive: self.inactive_color.to_linear(),
            broken: self.broken_color.to_linear(),
            strain_scale: self.strain_scale,
            by_strain: self.link_coloring == LinkColoring::Strain,
            by_speed,
            max_speed,
        }
    }

    /// The radius a mass of physical radius `radius` is drawn with.
    pub fn drawn_radius(&self, radius: f32) -> f32 {
        let r = if radius > 0.0 {
            radius
        } else {
            self.mass_radius
        };
        r * self.radius_scale
    }
}

/// The style's colours in linear RGBA (mixed there), with the colour rules.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Palette {
    particle: LinearRgba,
    fast: LinearRgba,
    fixed: LinearRgba,
    sleeping: LinearRgba,
    rest: LinearRgba,
    stretched: LinearRgba,
    compressed: LinearRgba,
    inactive: LinearRgba,
    broken: LinearRgba,
    strain_scale: f32,
    by_strain: bool,
    by_speed: bool,
    max_speed: f32,
}

fn mix(a: LinearRgba, b: LinearRgba, t: f32) -> LinearRgba {
    LinearRgba::from_vec4(a.to_vec4().lerp(b.to_vec4(), t))
}

impl Palette {
    /// The colour of a link of length `d` and rest length `l0`: relative strain `(d − l0)/l0`,
    /// saturating at the style's `strain_scale`.
    pub fn strain_color(&self, d: f32, rest_length: f32) -> LinearRgba {
        if rest_length <= 0.0 || !d.is_finite() || self.strain_scale <= 0.0 {
            return self.rest;
        }
        let strain = ((d - rest_length) / rest_length / self.strain_scale).clamp(-1.0, 1.0);
        let target = if strain > 0.0 {
            self.stretched
        } else {
            self.compressed
        };
        mix(self.rest, target, strain.abs())
    }

    /// The colour of a link in `state`, of length `d` and elastic rest length `rest_length`
    /// (if it has one).
    pub fn link_color(&self, state: LinkState, d: f32, rest_length: Option<f32>) -> LinearRgba {
        match (state, rest_length) {
            (LinkState::Broken, _) => self.broken,
            (LinkState::Off, _) => self.inactive,
            (LinkState::Active, Some(l0)) if self.by_strain => self.strain_color(d, l0),
            (LinkState::Active, _) => self.rest,
        }
    }

    /// The colour of a mass: fixed or mobile, moving at `speed`.
    pub fn mass_color(&self, fixed: bool, speed: f32) -> LinearRgba {
        if fixed {
            self.fixed
        } else if self.by_speed && self.max_speed > 0.0 && speed.is_finite() {
            mix(
                self.particle,
                self.fast,
                (speed / self.max_speed).clamp(0.0, 1.0),
            )
        } else {
            self.particle
        }
    }

    /// The colour of a mass of a sleeping part.
    pub fn sleeping_color(&self) -> LinearRgba {
        self.sleeping
    }

    /// True when a mass's colour depends on its speed (so it changes every frame).
    pub fn by_speed(&self) -> bool {
        self.by_speed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: LinearRgba, b: LinearRgba) -> bool {
        a.to_vec4().distance(b.to_vec4()) < 1e-5
    }

    #[test]
    fn strain_saturates_at_the_scale() {
        let style = MassSpringStyle::default();
        let palette = style.palette();
        let (rest, stretched) = (
            style.rest_color.to_linear(),
            style.stretched_color.to_linear(),
        );
        let l0 = 2.0;
        // 5 % stretched is the full colour, and so is 10 %; at rest, the rest colour.
        assert!(close(palette.strain_color(2.1, l0), stretched));
        assert_eq!(palette.strain_color(2.2, l0), stretched);
        assert_eq!(
            palette.strain_color(1.8, l0),
            style.compressed_color.to_linear()
        );
        assert_eq!(palette.strain_color(2.0, l0), rest);
        // Half the scale: halfway, in linear RGB.
        let half = palette.strain_color(2.05, l0);
        assert!((half.red - (rest.red + stretched.red) / 2.0).abs() < 1e-5);
        assert_eq!(
            palette.link_color(LinkState::Off, 2.2, Some(l0)),
            style.inactive_color.to_linear()
        );
        assert_eq!(palette.link_color(LinkState::Active, 2.2, None), rest);
        assert_eq!(
            palette.link_color(LinkState::Broken, 2.0, Some(l0)),
            style.broken_color.to_linear()
        );
        let activity = MassSpringStyle {
            link_coloring: LinkColoring::Activity,
            ..default()
        };
        assert_eq!(
            activity
                .palette()
                .link_color(LinkState::Active, 2.2, Some(l0)),
            rest
        );
    }

    #[test]
    fn speed_colour_and_radius() {
        let style = MassSpringStyle {
            mass_coloring: MassColoring::Speed { max_speed: 4.0 },
            ..default()
        };
        let palette = style.palette();
        let (slow, fast) = (
            style.particle_color.to_linear(),
            style.fast_color.to_linear(),
        );
        assert_eq!(palette.mass_color(false, 0.0), slow);
        assert_eq!(palette.mass_color(false, 9.0), fast);
        assert!(
            (palette.mass_color(false, 1.0).green - (0.75 * slow.green + 0.25 * fast.green)).abs()
                < 1e-6
        );
        assert_eq!(palette.mass_color(false, f32::NAN), slow);
        assert_eq!(palette.mass_color(true, 9.0), style.fixed_color.to_linear());
        assert_eq!(style.drawn_radius(0.0), style.mass_radius);
        assert_eq!(style.drawn_radius(0.2), 0.2);
    }
}
