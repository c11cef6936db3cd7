//! A static triangle mesh with a bounding-volume hierarchy (binary, median split on the longest
//! axis, built once), queried for the nearest triangle to a point within a reach.

use core::fmt;

use glam::Vec3;

/// Triangles per leaf of the hierarchy.
const LEAF: usize = 4;

/// A triangle mesh obstacle's geometry, in its own frame.
#[derive(Clone, Debug, PartialEq)]
pub struct TriMesh {
    vertices: Vec<Vec3>,
    /// Corners of each triangle, in hierarchy order (degenerate triangles dropped).
    triangles: Vec<[u32; 3]>,
    nodes: Vec<Node>,
}

/// A node of the hierarchy: a leaf holds triangles `first..first + count`; an inner node
/// (`count == 0`) has its children at `first` and `first + 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Node {
    lo: Vec3,
    hi: Vec3,
    first: u32,
    count: u32,
}

/// Why a mesh cannot be built.
#[derive(Clone, Debug, PartialEq)]
pub enum MeshError {
    /// A triangle names a vertex that does not exist.
    VertexOutOfRange {
        /// The triangle.
        triangle: usize,
        /// The vertex index it names.
        vertex: u32,
    },
    /// A vertex has a NaN or infinite coordinate.
    NonFiniteVertex(usize),
    /// No triangle has a non-zero area.
    Empty,
}

impl fmt::Display for MeshError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MeshError::VertexOutOfRange { triangle, vertex } => write!(
                f,
                "triangle #{triangle} names vertex {vertex}, which does not exist"
            ),
            MeshError::NonFiniteVertex(v) => write!(f, "vertex #{v} is not finite"),
            MeshError::Empty => write!(f, "the mesh has no triangle of non-zero area"),
        }
    }
}

impl std::error::Error for MeshError {}

impl TriMesh {
    /// The mesh of `triangles` (indices into `vertices`); triangles of zero area are dropped.
    pub fn new(vertices: Vec<Vec3>, triangles: &[[u32; 3]]) -> Result<TriMesh, MeshError> {
        if let Some(v) = vertices.iter().position(|v| !v.is_finite()) {
            return Err(MeshError::NonFiniteVertex(v));
        }
        let mut kept = Vec::with_capacity(triangles.len());
        for (t, tri) in triangles.iter().enumerate() {
            if let Some(&vertex) = tri.iter().find(|&&v| v as usize >= vertices.len()) {
                return Err(MeshError::VertexOutOfRange {
                    triangle: t,
                    vertex,
                });
            }
            let [a, b, c] = tri.map(|v| vertices[v as usize]);
            if (b - a).cross(c - a).length_squared() > 0.0 {
                kept.push(*tri);
            }
        }
        if kept.is_empty() {
            return Err(MeshError::Empty);
        }
        let mut mesh = TriMesh {
            vertices,
            triangles: kept,
            nodes: Vec::new(),
        };
        mesh.build();
        Ok(mesh)
    }

    /// Number of triangles kept.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// The corners of every triangle kept (in the hierarchy's order).
    pub fn triangles(&self) -> impl Iterator<Item = [Vec3; 3]> + '_ {
        self.triangles
            .iter()
            .map(|t| t.map(|v| self.vertices[v as usize]))
    }

    /// The mesh's bounding box in its own frame.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        (self.nodes[0].lo, self.nodes[0].hi)
    }

    fn build(&mut self) {
        let centroid = |t: &[u32; 3], v: &[Vec3]| t.iter().map(|&i| v[i as usize]).sum::<Vec3>();
        self.nodes.push(Node {
            lo: Vec3::ZERO,
            hi: Vec3::ZERO,
            first: 0,
            count: self.triangles.len() as u32,
        });
        let mut stack = vec![0usize];
        while let Some(n) = stack.pop() {
            let Node { first, count, .. } = self.nodes[n];
            let range = first as usize..(first + count) as usize;
            let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
            for t in &self.triangles[range.clone()] {
                for &v in t {
                    lo = lo.min(self.vertices[v as usize]);
                    hi = hi.max(self.vertices[v as usize]);
                }
            }
            self.nodes[n].lo = lo;
            self.nodes[n].hi = hi;
            if range.len() <= LEAF {
                continue;
            }
            let axis = (hi - lo).max_position();
            let vertices = &self.vertices;
            let mid = range.len() / 2;
            self.triangles[range.clone()].select_nth_unstable_by(mid, |a, b| {
                centroid(a, vertices)[axis].total_cmp(&centroid(b, vertices)[axis])
            });
            let left = self.nodes.len();
            self.nodes[n].first = left as u32;
            self.nodes[n].count = 0;
            self.nodes.push(Node {
                lo,
                hi,
                first,
                count: mid as u32,
            });
            self.nodes.push(Node {
                lo,
                hi,
                first: first + mid as u32,
                count: count - mid as u32,
            });
            stack.extend([left, left + 1]);
        }
    }

    /// The nearest triangle to `q` if closer than `reach`: distance (not negative: the mesh is
    /// a shell) and the normal from the triangle towards `q`.
    pub fn surface(&self, q: Vec3, reach: f32) -> Option<super::Surface> {
        let mut best = reach * reach;
        let mut found: Option<(Vec3, usize)> = None;
        let mut stack = [0u32; 64];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let node = self.nodes[stack[top] as usize];
            let gap = (node.lo - q).max(q - node.hi).max(Vec3::ZERO);
            if gap.length_squared() >= best {
                continue;
            }
            if node.count == 0 {
                // A median split is balanced: its depth stays far below the stack's size.
                debug_assert!(top + 2 <= stack.len());
                stack[top] = node.first;
                stack[top + 1] = node.first + 1;
                top += 2;
                continue;
            }
            for t in node.first..node.first + node.count {
                let [a, b, c] = self.triangles[t as usize].map(|v| self.vertices[v as usize]);
                let p = closest_on_triangle(q, a, b, c);
                let d2 = (q - p).length_squared();
                if d2 < best {
                    best = d2;
                    found = Some((p, t as usize));
                }
            }
        }
        let (p, t) = found?;
        let d = best.sqrt();
        let normal = if d > 0.0 {
            (q - p) / d
        } else {
            let [a, b, c] = self.triangles[t].map(|v| self.vertices[v as usize]);
            (b - a).cross(c - a).normalize()
        };
        Some(super::Surface {
            distance: d,
            normal,
        })
    }
}

/// The point of triangle `abc` nearest to `p` (Ericson, *Real-Time Collision Detection* §5.1.5).
fn closest_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> Vec3 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bumpy height field of `n × n` quads over [0, 1]², two triangles each.
    fn terrain(n: u32) -> TriMesh {
        let mut vertices = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                let (x, z) = (i as f32 / n as f32, j as f32 / n as f32);
                vertices.push(Vec3::new(x, 0.1 * (7.0 * x).sin() * (5.0 * z).cos(), z));
            }
        }
        let at = |i: u32, j: u32| j * (n + 1) + i;
        let mut triangles = Vec::new();
        for j in 0..n {
            for i in 0..n {
                triangles.push([at(i, j), at(i, j + 1), at(i + 1, j)]);
                triangles.push([at(i + 1, j), at(i, j + 1), at(i + 1, j + 1)]);
            }
        }
        TriMesh::new(vertices, &triangles).unwrap()
    }

    #[test]
    fn hierarchy_finds_the_nearest_triangle_as_brute_force_does() {
        let mesh = terrain(24);
        let mut seed = 11u64;
        let mut rand = || {
            seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
            (seed >> 40) as f32 / (1u64 << 24) as f32
        };
        let mut hits = 0;
        for _ in 0..2000 {
            let q = Vec3::new(rand() * 1.2 - 0.1, rand() * 0.6 - 0.3, rand() * 1.2 - 0.1);
            let brute = mesh
                .triangles()
                .map(|[a, b, c]| (q - closest_on_triangle(q, a, b, c)).length())
                .fold(f32::MAX, f32::min);
            match mesh.surface(q, 0.15) {
                Some(s) => {
                    hits += 1;
                    assert!(
                        (s.distance - brute).abs() < 1e-6,
                        "{} vs {brute}",
                        s.distance
                    );
                    assert!((s.normal.length() - 1.0).abs() < 1e-5);
                }
                None => assert!(brute >= 0.15 - 1e-6, "missed a triangle at {brute}"),
            }
        }
        assert!(hits > 500, "the test reaches the mesh ({hits})");
    }

    #[test]
    fn closest_point_regions() {
        let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Y);
        assert_eq!(closest_on_triangle(Vec3::new(-1.0, -1.0, 0.0), a, b, c), a);
        assert_eq!(
            closest_on_triangle(Vec3::new(0.25, 0.25, 2.0), a, b, c),
            Vec3::new(0.25, 0.25, 0.0)
        );
        assert_eq!(
            closest_on_triangle(Vec3::new(0.5, -3.0, 0.0), a, b, c),
            Vec3::new(0.5, 0.0, 0.0)
        );
        let hyp = closest_on_triangle(Vec3::new(1.0, 1.0, 0.0), a, b, c);
        assert!((hyp - Vec3::new(0.5, 0.5, 0.0)).length() < 1e-6);
    }

    #[test]
    fn bad_meshes_are_refused_by_name() {
        let v = vec![Vec3::ZERO, Vec3::X, Vec3::Y];
        assert_eq!(
            TriMesh::new(v.clone(), &[[0, 1, 3]]),
            Err(MeshError::VertexOutOfRange {
                triangle: 0,
                vertex: 3
            })
        );
        assert_eq!(TriMesh::new(v.clone(), &[[0, 1, 1]]), Err(MeshError::Empty));
        let mut nan = v;
        nan[2].x = f32::NAN;
        assert_eq!(
            TriMesh::new(nan, &[[0, 1, 2]]),
            Err(MeshError::NonFiniteVertex(2))
        );
    }
}
