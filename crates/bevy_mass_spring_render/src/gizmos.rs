//! Debug drawing with gizmos: masses as circles (1D, 2D) or spheres (3D), links as lines
//! coloured like the mesh renderer's. Immediate mode, one call per element: for small models
//! and debugging; [`MassSpringRenderPlugin`](crate::MassSpringRenderPlugin) draws large ones.
//! Reads `PMat` and `Link` components only, in `PostUpdate`, outside the physics.

use core::marker::PhantomData;

use bevy::prelude::*;
use bevy_mass_spring_physics::{Link, MassSpringSolver, PMat, PhysicsVector, Sleeping};

use crate::style::{LinkState, MassSpringStyle};

/// Draws every `PMat<V>` and `Link` of a world of dimension `V` with gizmos.
pub struct MassSpringGizmosPlugin<V: PhysicsVector>(PhantomData<fn() -> V>);

impl<V: PhysicsVector> Default for MassSpringGizmosPlugin<V> {
    fn default() -> Self {
        MassSpringGizmosPlugin(PhantomData)
    }
}

impl<V: PhysicsVector> Plugin for MassSpringGizmosPlugin<V> {
    fn build(&self, app: &mut App) {
        app.init_resource::<MassSpringStyle>()
            .add_systems(PostUpdate, draw::<V>);
    }
}

fn draw<V: PhysicsVector>(
    mut gizmos: Gizmos,
    style: Res<MassSpringStyle>,
    solver: Option<Res<MassSpringSolver<V>>>,
    pmats: Query<(&PMat<V>, Has<Sleeping>)>,
    links: Query<(&Link, &bevy_mass_spring_physics::LinkIndex)>,
) {
    let palette = style.palette();
    if style.show_links {
        for (link, &index) in &links {
            let (Ok((a, _)), Ok((b, _))) = (pmats.get(link.a), pmats.get(link.b)) else {
                continue;
            };
            let (pa, pb) = (a.position.to_vec3(), b.position.to_vec3());
            if !(pa.is_finite() && pb.is_finite()) {
                continue;
            }
            let active = !link.broken
                && solver
                    .as_ref()
                    .and_then(|s| s.link_active(index))
                    .unwrap_or(true);
            if !active && !style.show_inactive_links {
                continue;
            }
            let rest = link.rest_length.filter(|_| link.stiffness.is_some());
            let state = match (link.broken, active) {
                (true, _) => LinkState::Broken,
                (false, true) => LinkState::Active,
                (false, false) => LinkState::Off,
            };
            let color = palette.link_color(state, pa.distance(pb), rest);
            if V::DIM == 3 {
                gizmos.line(pa, pb, color);
            } else {
                gizmos.line_2d(pa.truncate(), pb.truncate(), color);
            }
        }
    }
    if style.show_masses {
        for (pmat, sleeping) in &pmats {
            let p = pmat.position.to_vec3();
            if !p.is_finite() {
                continue;
            }
            let color = if sleeping {
                palette.sleeping_color()
            } else {
                palette.mass_color(pmat.is_fixed(), pmat.velocity.length())
            };
            let radius = style.drawn_radius(pmat.radius);
            if V::DIM == 3 {
                gizmos.sphere(Isometry3d::from_translation(p), radius, color);
            } else {
                gizmos.circle_2d(Isometry2d::from_translation(p.truncate()), radius, color);
            }
        }
    }
}
