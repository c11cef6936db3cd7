//! The vertex buffers of the model's meshes, filled from positions alone: one small glyph per
//! mass (an octahedron in 3D, an octagon in 2D), two vertices per link, and a surface's
//! area-weighted vertex normals. Pure functions over slices, so that 100k masses cost one dense
//! loop per frame and the benchmarks and tests need no GPU.

use bevy::math::Vec3;

/// The shape drawn for each mass, scaled by its radius.
#[derive(Clone, Debug, PartialEq)]
pub struct Glyph {
    /// Unit-radius vertices around the origin.
    pub vertices: Vec<Vec3>,
    /// Their normals (for lighting in 3D).
    pub normals: Vec<Vec3>,
    /// Triangles, as indices into `vertices`.
    pub triangles: Vec<[u32; 3]>,
}

impl Glyph {
    /// A regular octahedron: 6 vertices, 8 faces — the fewest that still shade as a ball.
    pub fn octahedron() -> Self {
        let vertices = vec![
            Vec3::X,
            Vec3::NEG_X,
            Vec3::Y,
            Vec3::NEG_Y,
            Vec3::Z,
            Vec3::NEG_Z,
        ];
        let triangles = vec![
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
            [0, 3, 5],
        ];
        Glyph {
            normals: vertices.clone(),
            vertices,
            triangles,
        }
    }

    /// A regular icosahedron: 12 vertices, 20 faces — reads as a sphere at a glance.
    pub fn icosahedron() -> Self {
        let phi = (1.0 + 5f32.sqrt()) / 2.0;
        let vertices: Vec<Vec3> = [
            (-1.0, phi, 0.0),
            (1.0, phi, 0.0),
            (-1.0, -phi, 0.0),
            (1.0, -phi, 0.0),
            (0.0, -1.0, phi),
            (0.0, 1.0, phi),
            (0.0, -1.0, -phi),
            (0.0, 1.0, -phi),
            (phi, 0.0, -1.0),
            (phi, 0.0, 1.0),
            (-phi, 0.0, -1.0),
            (-phi, 0.0, 1.0),
        ]
        .into_iter()
        .map(|(x, y, z)| Vec3::new(x, y, z).normalize())
        .collect();
        let triangles = vec![
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ];
        Glyph {
            normals: vertices.clone(),
            vertices,
            triangles,
        }
    }

    /// The 3D glyph for a model of `masses` masses: an icosahedron, or past 20k masses the
    /// cheaper octahedron (half the vertices to upload each frame).
    pub fn sphere_for(masses: usize) -> Self {
        if masses > 20_000 {
            Glyph::octahedron()
        } else {
            Glyph::icosahedron()
        }
    }

    /// A flat regular polygon of `sides` sides in the `z = 0` plane, facing `+z`.
    pub fn disc(sides: u32) -> Self {
        let sides = sides.max(3);
        let mut vertices = vec![Vec3::ZERO];
        vertices.extend((0..sides).map(|k| {
            let angle = core::f32::consts::TAU * k as f32 / sides as f32;
            Vec3::new(angle.cos(), angle.sin(), 0.0)
        }));
        let triangles = (0..sides)
            .map(|k| [0, 1 + k, 1 + (k + 1) % sides])
            .collect();
        Glyph {
            normals: vec![Vec3::Z; vertices.len()],
            vertices,
            triangles,
        }
    }

    /// Vertices per mass.
    pub fn len(&self) -> usize {
        self.vertices.len()
    }

    /// True for a glyph without vertices.
    pub fn is_empty(&self) -> bool {
        self.vertices.is_empty()
    }

    /// Index buffer for `count` copies of the glyph.
    pub fn indices(&self, count: usize) -> Vec<u32> {
        let n = self.vertices.len() as u32;
        (0..count as u32)
            .flat_map(|copy| {
                self.triangles
                    .iter()
                    .flat_map(move |t| t.map(|i| i + copy * n))
            })
            .collect()
    }

    /// Normal buffer for `count` copies.
    pub fn normals(&self, count: usize) -> Vec<[f32; 3]> {
        (0..count)
            .flat_map(|_| self.normals.iter().map(|n| n.to_array()))
            .collect()
    }

    /// Writes the vertices of one glyph per `(centre, radius)` into `out` (resized to fit). A
    /// non-finite centre or radius gives a glyph of size zero at the origin: invisible, and no
    /// NaN reaches the GPU.
    pub fn fill(
        &self,
        masses: impl ExactSizeIterator<Item = (Vec3, f32)>,
        out: &mut Vec<[f32; 3]>,
    ) {
        let n = self.vertices.len();
        // Sized once, then written through slices: no capacity check per vertex.
        out.resize(masses.len() * n, [0.0; 3]);
        for (copy, (centre, radius)) in out.chunks_exact_mut(n.max(1)).zip(masses) {
            let (centre, radius) = if centre.is_finite() && radius.is_finite() {
                (centre, radius)
            } else {
                (Vec3::ZERO, 0.0)
            };
            for (o, &v) in copy.iter_mut().zip(&self.vertices) {
                *o = (centre + v * radius).to_array();
            }
        }
    }
}

/// Writes the two end positions of each link into `out` (a line list). Hidden links, and links
/// with a non-finite end, collapse onto one point so that the buffer keeps its layout.
pub fn fill_lines(
    ends: impl ExactSizeIterator<Item = (Vec3, Vec3, bool)>,
    out: &mut Vec<[f32; 3]>,
) {
    out.resize(2 * ends.len(), [0.0; 3]);
    fill_lines_into(ends, out);
}

/// [`fill_lines`] into a slice of exactly two vertices per link (a chunk of a larger buffer).
pub fn fill_lines_into(ends: impl Iterator<Item = (Vec3, Vec3, bool)>, out: &mut [[f32; 3]]) {
    for (pair, (a, b, visible)) in out.chunks_exact_mut(2).zip(ends) {
        if visible && a.is_finite() && b.is_finite() {
            pair[0] = a.to_array();
            pair[1] = b.to_array();
        } else {
            let p = if a.is_finite() { a } else { Vec3::ZERO }.to_array();
            pair[0] = p;
            pair[1] = p;
        }
    }
}

/// Area-weighted vertex normals of a triangle mesh: each vertex gets the normalised sum of its
/// triangles' cross products (which are twice their areas), so big faces weigh more. A vertex
/// of degenerate triangles only gets `+z`.
pub fn vertex_normals(positions: &[[f32; 3]], triangles: &[[u32; 3]], out: &mut Vec<[f32; 3]>) {
    out.clear();
    out.resize(positions.len(), [0.0; 3]);
    for t in triangles {
        let [a, b, c] = t.map(|i| Vec3::from_array(positions[i as usize]));
        let n = (b - a).cross(c - a);
        if !n.is_finite() {
            continue;
        }
        for &i in t {
            let acc = &mut out[i as usize];
            *acc = (Vec3::from_array(*acc) + n).to_array();
        }
    }
    for n in out.iter_mut() {
        *n = Vec3::from_array(*n)
            .try_normalize()
            .unwrap_or(Vec3::Z)
            .to_array();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glyphs_are_closed_and_outward() {
        for g in [Glyph::octahedron(), Glyph::icosahedron()] {
            // Each face's winding agrees with the outward normal of its centroid, and each
            // edge is shared by exactly two faces (a closed surface: V − E + F = 2).
            let mut edges = std::collections::HashMap::new();
            for t in &g.triangles {
                let [a, b, c] = t.map(|i| g.vertices[i as usize]);
                let centroid = (a + b + c) / 3.0;
                assert!((b - a).cross(c - a).dot(centroid) > 0.0, "{t:?}");
                for k in 0..3 {
                    let (i, j) = (t[k], t[(k + 1) % 3]);
                    *edges.entry((i.min(j), i.max(j))).or_insert(0) += 1;
                }
            }
            assert!(edges.values().all(|&n| n == 2));
            assert_eq!(g.len() + g.triangles.len(), edges.len() + 2);
        }
        let g = Glyph::octahedron();
        let d = Glyph::disc(8);
        assert_eq!(d.len(), 9);
        for t in &d.triangles {
            let [a, b, c] = t.map(|i| d.vertices[i as usize]);
            assert!((b - a).cross(c - a).z > 0.0);
        }
        assert_eq!(g.indices(3).len(), 3 * 24);
        assert_eq!(*g.indices(2).last().unwrap(), 6 + 5);
    }

    #[test]
    fn glyphs_scale_by_radius_and_hide_non_finite() {
        let g = Glyph::octahedron();
        let mut out = Vec::new();
        let masses = [
            (Vec3::new(1.0, 2.0, 3.0), 0.5),
            (Vec3::new(f32::NAN, 0.0, 0.0), 0.5),
        ];
        g.fill(masses.into_iter(), &mut out);
        assert_eq!(out.len(), 12);
        assert_eq!(out[0], [1.5, 2.0, 3.0]);
        assert_eq!(out[3], [1.0, 1.5, 3.0]);
        assert!(out[6..].iter().all(|p| *p == [0.0; 3]));
    }

    #[test]
    fn hidden_and_broken_lines_collapse() {
        let mut out = Vec::new();
        let ends = [
            (Vec3::ZERO, Vec3::X, true),
            (Vec3::Y, Vec3::X, false),
            (Vec3::Z, Vec3::splat(f32::INFINITY), true),
        ];
        fill_lines(ends.into_iter(), &mut out);
        assert_eq!(
            out,
            vec![
                [0.0; 3],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
                [0.0, 0.0, 1.0]
            ]
        );
    }

    #[test]
    fn normals_of_a_folded_sheet_bisect_the_fold() {
        // Two right triangles sharing the edge 0–1 along x, folded by 90°: one in the z = 0
        // plane (normal +z), one in the y = 0 plane (normal +y by its winding).
        let positions = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ];
        let triangles = [[0, 1, 2], [1, 0, 3]];
        let mut normals = Vec::new();
        vertex_normals(&positions, &triangles, &mut normals);
        let s = core::f32::consts::FRAC_1_SQRT_2;
        let expected_shared = Vec3::new(0.0, s, s);
        for i in [0, 1] {
            assert!(Vec3::from_array(normals[i]).distance(expected_shared) < 1e-6);
        }
        assert_eq!(normals[2], [0.0, 0.0, 1.0]);
        assert_eq!(normals[3], [0.0, 1.0, 0.0]);
        // Area weighting: a triangle twice as large pulls the shared normal towards itself.
        let positions = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 2.0, 0.0],
            [0.0, 0.0, 1.0],
        ];
        vertex_normals(&positions, &triangles, &mut normals);
        let n = Vec3::from_array(normals[0]);
        assert!((n.z / n.y - 2.0).abs() < 1e-5);
    }
}
