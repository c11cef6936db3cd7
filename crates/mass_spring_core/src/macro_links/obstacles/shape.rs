//! The shapes of obstacles, in their own frame: for a point, the nearest point of the surface,
//! the signed distance to it and the outward normal there — closed forms for the plane, sphere,
//! box and capsule, a bounding-volume hierarchy for triangle meshes (`trimesh.rs`).

use std::sync::Arc;

use glam::{Mat3, Vec3};

use super::trimesh::TriMesh;

/// An obstacle's shape, centred on its position, in its own frame (its rotation turns it).
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// The half-space below the plane through the position with this normal (normalised when
    /// used); free space on the side the normal points to.
    Plane {
        /// Outward normal.
        normal: Vec3,
    },
    /// A ball (a disc in 2D, a segment in 1D).
    Sphere {
        /// Radius.
        radius: f32,
    },
    /// A box (a rectangle in 2D).
    Box {
        /// Half the box's size along each axis of its frame (2D: `z` is not used).
        half_extents: Vec3,
    },
    /// The points within `radius` of the segment from `-half_height` to `+half_height` along
    /// the frame's `y` axis.
    Capsule {
        /// Radius.
        radius: f32,
        /// Half the length of the axis segment.
        half_height: f32,
    },
    /// A static triangle mesh, a two-sided shell (a mass is pushed away from the nearest
    /// triangle, on whichever side it is).
    Mesh(Arc<TriMesh>),
}

/// The surface of a shape near a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surface {
    /// Signed distance of the point from the surface (negative inside a solid).
    pub distance: f32,
    /// Unit outward normal at the nearest surface point.
    pub normal: Vec3,
}

/// A half-extent that no point of a plane-bound model reaches: a 2D box's `z`.
pub(crate) const UNBOUNDED: f32 = 1e30;

impl Shape {
    /// The surface near `q` (in the shape's frame) when `q` is closer to it than `reach`, or
    /// inside the solid; `None` when farther (no contact possible).
    pub fn surface(&self, q: Vec3, reach: f32) -> Option<Surface> {
        let s = match self {
            Shape::Plane { normal } => {
                let n = normal.normalize_or_zero();
                Surface {
                    distance: n.dot(q),
                    normal: n,
                }
            }
            Shape::Sphere { radius } => {
                let d = q.length();
                let normal = if d > 0.0 { q / d } else { Vec3::Y };
                Surface {
                    distance: d - radius,
                    normal,
                }
            }
            Shape::Box { half_extents } => box_surface(q, *half_extents),
            Shape::Capsule {
                radius,
                half_height,
            } => {
                let axis = Vec3::new(0.0, q.y.clamp(-half_height, *half_height), 0.0);
                let v = q - axis;
                let d = v.length();
                let normal = if d > 0.0 { v / d } else { Vec3::X };
                Surface {
                    distance: d - radius,
                    normal,
                }
            }
            Shape::Mesh(mesh) => return mesh.surface(q, reach),
        };
        (s.distance < reach).then_some(s)
    }

    /// Half-size of the shape's bounding box in the world, turned by `rotation`; `None` for a
    /// plane (unbounded).
    pub fn half_size(&self, rotation: Mat3) -> Option<Vec3> {
        let abs = Mat3::from_cols(
            rotation.x_axis.abs(),
            rotation.y_axis.abs(),
            rotation.z_axis.abs(),
        );
        match self {
            Shape::Plane { .. } => None,
            Shape::Sphere { radius } => Some(Vec3::splat(*radius)),
            Shape::Box { half_extents } => Some(abs * *half_extents),
            Shape::Capsule {
                radius,
                half_height,
            } => Some(abs * Vec3::new(0.0, *half_height, 0.0) + Vec3::splat(*radius)),
            Shape::Mesh(mesh) => {
                let (lo, hi) = mesh.bounds();
                // The local box's centre may be off the origin: bound it about the origin.
                Some(abs * lo.abs().max(hi.abs()))
            }
        }
    }

    /// The shape for a model of `dim` coordinates: a 2D box has no `z` faces.
    pub(crate) fn for_dimension(&self, dim: usize) -> Shape {
        match self {
            Shape::Box { half_extents } if dim < 3 => Shape::Box {
                half_extents: Vec3::new(half_extents.x, half_extents.y, UNBOUNDED),
            },
            other => other.clone(),
        }
    }

    /// True when every size is finite and not negative (and a plane's normal not zero).
    pub fn is_valid(&self) -> bool {
        let size = |v: f32| v.is_finite() && v >= 0.0;
        match self {
            Shape::Plane { normal } => normal.is_finite() && normal.length_squared() > 0.0,
            Shape::Sphere { radius } => size(*radius),
            Shape::Box { half_extents } => half_extents.to_array().into_iter().all(size),
            Shape::Capsule {
                radius,
                half_height,
            } => size(*radius) && size(*half_height),
            Shape::Mesh(_) => true,
        }
    }
}

/// Signed distance and normal of a box of half-extents `e` centred on the origin.
fn box_surface(q: Vec3, e: Vec3) -> Surface {
    let clamped = q.clamp(-e, e);
    let outside = q - clamped;
    let d = outside.length();
    if d > 0.0 {
        return Surface {
            distance: d,
            normal: outside / d,
        };
    }
    // Inside: out through the nearest face.
    let gap = e - q.abs();
    let axis = if gap.x <= gap.y && gap.x <= gap.z {
        0
    } else if gap.y <= gap.z {
        1
    } else {
        2
    };
    let mut normal = Vec3::ZERO;
    normal[axis] = if q[axis] < 0.0 { -1.0 } else { 1.0 };
    Surface {
        distance: -gap[axis],
        normal,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn near(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-6
    }

    #[test]
    fn sphere_distance_and_normal() {
        let s = Shape::Sphere { radius: 0.5 };
        let at = s.surface(Vec3::new(0.0, 0.6, 0.0), 1.0).unwrap();
        assert!(near(at.distance, 0.1) && at.normal == Vec3::Y);
        assert!(s.surface(Vec3::new(0.0, 0.6, 0.0), 0.05).is_none());
        let inside = s.surface(Vec3::new(-0.2, 0.0, 0.0), 0.0).unwrap();
        assert!(near(inside.distance, -0.3) && inside.normal == Vec3::NEG_X);
    }

    #[test]
    fn box_faces_edges_and_inside() {
        let b = Shape::Box {
            half_extents: Vec3::new(1.0, 0.5, 0.25),
        };
        // Off a face.
        let face = b.surface(Vec3::new(0.3, 0.7, 0.0), 1.0).unwrap();
        assert!(near(face.distance, 0.2) && face.normal == Vec3::Y);
        // Off an edge: the normal points from the edge to the point.
        let edge = b.surface(Vec3::new(1.3, 0.9, 0.0), 1.0).unwrap();
        assert!(near(edge.distance, 0.5));
        assert!((edge.normal - Vec3::new(0.6, 0.8, 0.0)).length() < 1e-6);
        // Inside, nearest the z faces.
        let inside = b.surface(Vec3::new(0.0, 0.0, -0.2), 0.0).unwrap();
        assert!(near(inside.distance, -0.05) && inside.normal == Vec3::NEG_Z);
        // A 2D box has no z faces: the same point is nearest the y faces.
        let flat = b.for_dimension(2).surface(Vec3::new(0.0, 0.3, 0.0), 0.0);
        assert!(near(flat.unwrap().distance, -0.2));
    }

    #[test]
    fn capsule_side_and_cap() {
        let c = Shape::Capsule {
            radius: 0.2,
            half_height: 0.5,
        };
        let side = c.surface(Vec3::new(0.3, 0.4, 0.0), 1.0).unwrap();
        assert!(near(side.distance, 0.1) && side.normal == Vec3::X);
        let cap = c.surface(Vec3::new(0.0, 1.0, 0.0), 1.0).unwrap();
        assert!(near(cap.distance, 0.3) && cap.normal == Vec3::Y);
    }

    #[test]
    fn plane_through_origin() {
        let p = Shape::Plane {
            normal: Vec3::new(0.0, 2.0, 0.0),
        };
        let s = p.surface(Vec3::new(5.0, -0.1, 3.0), 0.0).unwrap();
        assert!(near(s.distance, -0.1) && s.normal == Vec3::Y);
    }

    #[test]
    fn bounding_boxes_turn_with_the_shape() {
        let b = Shape::Box {
            half_extents: Vec3::new(1.0, 0.0, 0.0),
        };
        let quarter = Mat3::from_rotation_z(core::f32::consts::FRAC_PI_2);
        let h = b.half_size(quarter).unwrap();
        assert!(h.x < 1e-6 && near(h.y, 1.0));
        assert!(
            Shape::Plane { normal: Vec3::Y }
                .half_size(quarter)
                .is_none()
        );
    }
}
