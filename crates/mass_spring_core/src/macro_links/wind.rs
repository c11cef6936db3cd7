//! Wind: a velocity field `w(x, t)`; on masses, a drag towards it `F = c (w - v)`; on surfaces
//! (3D triangles), a pressure along the normal `F = c A ((w - v) · n) n`, shared by the three
//! corners.

use crate::macro_links::feels;
use crate::model::MassTable;
use crate::parallel::Parallelism;
use crate::vector::Vector;

/// Adds `c (w(x) - v)` to every mobile mass in `mask`, `w` evaluated at the mass.
pub fn apply_wind<V: Vector>(
    masses: &mut MassTable<V>,
    wind: impl Fn(V) -> V + Sync + Send,
    coefficient: f32,
    mask: u32,
    par: &Parallelism,
) {
    let (state, inv_mass, groups) = (&masses.state, &masses.inv_mass, &masses.groups);
    par.for_each(&mut masses.force, |i, f| {
        if feels(inv_mass[i], groups[i], mask) {
            let s = state[i];
            *f += (wind(s.position) - s.velocity) * coefficient;
        }
    });
}

/// Unit normal and area of a triangle, `None` below 3D or when it is degenerate.
#[inline]
pub fn triangle_normal<V: Vector>(a: V, b: V, c: V) -> Option<(V, f32)> {
    if V::DIM < 3 {
        return None;
    }
    let (u, v) = ((b - a).to_vec3(), (c - a).to_vec3());
    let n = u.cross(v);
    let twice_area = n.length();
    (twice_area > 0.0).then(|| (V::from_vec3(n / twice_area), 0.5 * twice_area))
}

/// Adds the wind pressure on each triangle (mass indices) to its three corners: the component
/// of the relative wind along the normal, times the area, times `coefficient`, a third each.
/// Only the corners that are mobile and in `mask` receive it.
pub fn apply_surface_wind<V: Vector>(
    masses: &mut MassTable<V>,
    triangles: &[[u32; 3]],
    wind: impl Fn(V) -> V,
    coefficient: f32,
    mask: u32,
) {
    for tri in triangles {
        let [a, b, c] = tri.map(|i| masses.state[i as usize]);
        let Some((n, area)) = triangle_normal(a.position, b.position, c.position) else {
            continue;
        };
        let centre = (a.position + b.position + c.position) * (1.0 / 3.0);
        let v = (a.velocity + b.velocity + c.velocity) * (1.0 / 3.0);
        let pressure = coefficient * area * (wind(centre) - v).dot(n);
        let share = n * (pressure / 3.0);
        for &i in tri {
            if masses.feels(i as usize, mask) {
                masses.force[i as usize] += share;
            }
        }
    }
}
