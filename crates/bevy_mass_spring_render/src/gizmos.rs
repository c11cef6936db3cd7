//! Debug drawing with gizmos: masses as circles (1D, 2D) or spheres (3D), links as lines coloured
//! by strain. Reads `PMat` and `Link` components only, in `PostUpdate`, outside the physics.

use core::marker::PhantomData;

use bevy::prelude::*;
use bevy_mass_spring_physics::{Link, PMat, PhysicsVector};

/// Colours and sizes of the gizmo drawing (a resource).
#[derive(Resource, Clone, Debug)]
pub struct MassSpringGizmos {
    /// Radius a mass is drawn with, in world units.
    pub mass_radius: f32,
    /// Colour of mobile masses.
    pub particle_color: Color,
    /// Colour of fixed points.
    pub fixed_color: Color,
    /// Link colour at its rest length.
    pub rest_color: Color,
    /// Link colour when stretched by `strain_scale` or more.
    pub stretched_color: Color,
    /// Link colour when compressed by `strain_scale` or more.
    pub compressed_color: Color,
    /// Relative strain `(d - l0)/l0` drawn with the full stretched/compressed colour.
    pub strain_scale: f32,
}

impl Default for MassSpringGizmos {
    fn default() -> Self {
        MassSpringGizmos {
            mass_radius: 0.03,
            particle_color: Color::srgb(0.95, 0.8, 0.3),
            fixed_color: Color::srgb(0.6, 0.6, 0.65),
            rest_color: Color::srgb(0.85, 0.85, 0.85),
            stretched_color: Color::srgb(0.95, 0.3, 0.25),
            compressed_color: Color::srgb(0.3, 0.55, 0.95),
            strain_scale: 0.05,
        }
    }
}

impl MassSpringGizmos {
    /// The colour of a link of length `d` and rest length `l0`.
    pub fn strain_color(&self, d: f32, rest_length: f32) -> Color {
        if rest_length <= 0.0 || !d.is_finite() {
            return self.rest_color;
        }
        let strain = ((d - rest_length) / rest_length / self.strain_scale).clamp(-1.0, 1.0);
        let target = if strain > 0.0 {
            self.stretched_color
        } else {
            self.compressed_color
        };
        self.rest_color.mix(&target, strain.abs())
    }
}

/// Draws every `PMat<V>` and `Link` of a world of dimension `V` with gizmos.
pub struct MassSpringGizmosPlugin<V: PhysicsVector>(PhantomData<fn() -> V>);

impl<V: PhysicsVector> Default for MassSpringGizmosPlugin<V> {
    fn default() -> Self {
        MassSpringGizmosPlugin(PhantomData)
    }
}

impl<V: PhysicsVector> Plugin for MassSpringGizmosPlugin<V> {
    fn build(&self, app: &mut App) {
        app.init_resource::<MassSpringGizmos>()
            .add_systems(PostUpdate, draw::<V>);
    }
}

fn draw<V: PhysicsVector>(
    mut gizmos: Gizmos,
    style: Res<MassSpringGizmos>,
    pmats: Query<&PMat<V>>,
    links: Query<&Link>,
) {
    for link in &links {
        let (Ok(a), Ok(b)) = (pmats.get(link.a), pmats.get(link.b)) else {
            continue;
        };
        let (pa, pb) = (a.position.to_vec3(), b.position.to_vec3());
        if !(pa.is_finite() && pb.is_finite()) {
            continue;
        }
        let d = pa.distance(pb);
        let color = match link.rest_length {
            Some(l0) if link.stiffness.is_some() => style.strain_color(d, l0),
            _ => style.rest_color,
        };
        if V::DIM == 3 {
            gizmos.line(pa, pb, color);
        } else {
            gizmos.line_2d(pa.truncate(), pb.truncate(), color);
        }
    }
    for pmat in &pmats {
        let p = pmat.position.to_vec3();
        if !p.is_finite() {
            continue;
        }
        let color = if pmat.is_fixed() {
            style.fixed_color
        } else {
            style.particle_color
        };
        if V::DIM == 3 {
            gizmos.sphere(Isometry3d::from_translation(p), style.mass_radius, color);
        } else {
            gizmos.circle_2d(
                Isometry2d::from_translation(p.truncate()),
                style.mass_radius,
                color,
            );
        }
    }
}
