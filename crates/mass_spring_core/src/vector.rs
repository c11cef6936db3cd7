//! The vector type a model lives in: `f32` (1D), `Vec2` (2D), `Vec3` / `Vec3A` (3D).
//!
//! One code base serves every dimension: tables, force laws and integrators are generic over
//! [`Vector`], so a 2D model stores two coordinates per mass, not three.

use core::fmt::Debug;
use core::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};
use glam::{Vec2, Vec3, Vec3A};

/// A position, velocity or force in 1, 2 or 3 dimensions.
pub trait Vector:
    Copy
    + Debug
    + Default
    + PartialEq
    + Send
    + Sync
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Neg<Output = Self>
    + Mul<f32, Output = Self>
    + AddAssign
    + SubAssign
{
    /// Number of coordinates stored per vector.
    const DIM: usize;
    /// The null vector.
    const ZERO: Self;

    /// Scalar product.
    fn dot(self, other: Self) -> f32;

    /// Euclidean norm (in 1D, the absolute value).
    #[inline]
    fn length(self) -> f32 {
        self.dot(self).sqrt()
    }

    /// Squared Euclidean norm.
    #[inline]
    fn length_squared(self) -> f32 {
        self.dot(self)
    }

    /// True when every coordinate is finite (neither NaN nor infinite).
    fn is_finite(self) -> bool;

    /// Coordinate `i` (`i < DIM`).
    fn coord(self, i: usize) -> f32;

    /// The vector padded with zeros to three coordinates (for CSV, hashes, rendering).
    fn to_vec3(self) -> Vec3;

    /// Builds the vector from the first `DIM` coordinates of `v`.
    fn from_vec3(v: Vec3) -> Self;

    /// Writes the model's coordinates into `out`, leaving the ones this dimension lacks
    /// untouched (a 2D model keeps a `Transform`'s `z`).
    fn write_into(self, out: &mut Vec3);
}

impl Vector for f32 {
    const DIM: usize = 1;
    const ZERO: Self = 0.0;
    #[inline]
    fn dot(self, other: Self) -> f32 {
        self * other
    }
    #[inline]
    fn length(self) -> f32 {
        self.abs()
    }
    #[inline]
    fn is_finite(self) -> bool {
        f32::is_finite(self)
    }
    #[inline]
    fn coord(self, _i: usize) -> f32 {
        self
    }
    #[inline]
    fn to_vec3(self) -> Vec3 {
        Vec3::new(self, 0.0, 0.0)
    }
    #[inline]
    fn from_vec3(v: Vec3) -> Self {
        v.x
    }
    #[inline]
    fn write_into(self, out: &mut Vec3) {
        out.x = self;
    }
}

impl Vector for Vec2 {
    const DIM: usize = 2;
    const ZERO: Self = Vec2::ZERO;
    #[inline]
    fn dot(self, other: Self) -> f32 {
        Vec2::dot(self, other)
    }
    #[inline]
    fn is_finite(self) -> bool {
        Vec2::is_finite(self)
    }
    #[inline]
    fn coord(self, i: usize) -> f32 {
        self[i]
    }
    #[inline]
    fn to_vec3(self) -> Vec3 {
        self.extend(0.0)
    }
    #[inline]
    fn from_vec3(v: Vec3) -> Self {
        v.truncate()
    }
    #[inline]
    fn write_into(self, out: &mut Vec3) {
        out.x = self.x;
        out.y = self.y;
    }
}

impl Vector for Vec3 {
    const DIM: usize = 3;
    const ZERO: Self = Vec3::ZERO;
    #[inline]
    fn dot(self, other: Self) -> f32 {
        Vec3::dot(self, other)
    }
    #[inline]
    fn is_finite(self) -> bool {
        Vec3::is_finite(self)
    }
    #[inline]
    fn coord(self, i: usize) -> f32 {
        self[i]
    }
    #[inline]
    fn to_vec3(self) -> Vec3 {
        self
    }
    #[inline]
    fn from_vec3(v: Vec3) -> Self {
        v
    }
    #[inline]
    fn write_into(self, out: &mut Vec3) {
        *out = self;
    }
}

impl Vector for Vec3A {
    const DIM: usize = 3;
    const ZERO: Self = Vec3A::ZERO;
    #[inline]
    fn dot(self, other: Self) -> f32 {
        Vec3A::dot(self, other)
    }
    #[inline]
    fn is_finite(self) -> bool {
        Vec3A::is_finite(self)
    }
    #[inline]
    fn coord(self, i: usize) -> f32 {
        self[i]
    }
    #[inline]
    fn to_vec3(self) -> Vec3 {
        self.into()
    }
    #[inline]
    fn from_vec3(v: Vec3) -> Self {
        v.into()
    }
    #[inline]
    fn write_into(self, out: &mut Vec3) {
        *out = self.into();
    }
}
