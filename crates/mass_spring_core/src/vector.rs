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

    /// The product coordinate by coordinate.
    fn mul_each(self, other: Self) -> Self;

    /// The sum of the coordinates, `(x + y) + z`.
    #[inline]
    fn sum_coords(self) -> f32 {
        (1..Self::DIM).fold(self.coord(0), |s, i| s + self.coord(i))
    }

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

    /// The vector with every coordinate of magnitude below [`TINY`] set to zero.
    fn flush_tiny(self) -> Self;
}

/// Magnitude below which the integrators set a velocity coordinate to zero: 30 orders of
/// magnitude below anything a model observes, and well above the subnormal numbers
/// (`< 1.2e-38`), which cost the processor up to a hundred times more per operation. A damped
/// model at rest decays towards them; without the flush, a settled cloth steps ≈ 1.4× slower
/// (`docs/perf/`).
pub const TINY: f32 = 1e-30;

impl Vector for f32 {
    #[inline]
    fn mul_each(self, other: Self) -> Self {
        self * other
    }

    #[inline]
    fn flush_tiny(self) -> Self {
        if self.abs() < TINY { 0.0 } else { self }
    }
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
    #[inline]
    fn mul_each(self, other: Self) -> Self {
        self * other
    }

    #[inline]
    fn flush_tiny(self) -> Self {
        Vec2::select(self.abs().cmplt(Vec2::splat(TINY)), Vec2::ZERO, self)
    }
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
    #[inline]
    fn mul_each(self, other: Self) -> Self {
        self * other
    }

    #[inline]
    fn flush_tiny(self) -> Self {
        Vec3::select(self.abs().cmplt(Vec3::splat(TINY)), Vec3::ZERO, self)
    }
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
    #[inline]
    fn mul_each(self, other: Self) -> Self {
        self * other
    }

    #[inline]
    fn flush_tiny(self) -> Self {
        Vec3A::select(self.abs().cmplt(Vec3A::splat(TINY)), Vec3A::ZERO, self)
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Integrator, LinkLaw, Model, Parallelism};

    #[test]
    fn flush_zeroes_exactly_the_tiny_coordinates() {
        let v = Vec3A::new(1e-31, -2e-30, 5e-38).flush_tiny();
        assert_eq!(v, Vec3A::new(0.0, -2e-30, 0.0));
        assert_eq!((-9e-31_f32).flush_tiny(), 0.0);
        assert_eq!(Vec2::new(1.0, -1e-40).flush_tiny(), Vec2::new(1.0, 0.0));
        assert_eq!(
            Vec3::new(f32::MIN_POSITIVE, 3.0, 0.0).flush_tiny(),
            Vec3::Y * 3.0
        );
    }

    /// A mass braked by a damper to a fixed point loses the fraction `Za = h z / m` of its
    /// velocity each step, down through the subnormal range; with the flush its velocity lands
    /// on exactly zero once below `TINY`, at step `ln(1 / TINY) / -ln(1 - Za)`, and no
    /// coordinate is ever subnormal (the cost of settled scenes, `docs/perf/`).
    #[test]
    fn a_settling_model_never_holds_a_subnormal_velocity() {
        let mut m = Model::<Vec3A>::new();
        let anchor = m.add_fixed(Vec3A::ZERO).unwrap();
        let bob = m
            .add_particle(1.0, Vec3A::new(1.0, 0.0, 0.0), Vec3A::new(0.0, 1.0, -1.0))
            .unwrap();
        let (h, z) = (1e-3_f32, 4.0_f32);
        m.add_link(anchor, bob, LinkLaw::damper(z)).unwrap();
        let par = Parallelism::Sequential;
        let mut stopped_at = None;
        for step in 0..30_000 {
            m.step(h, Integrator::LeapFrog, &par, None);
            let v = m.masses.state[bob as usize].velocity;
            assert!(
                v.to_array().iter().all(|c| !c.is_subnormal()),
                "step {step}: {v}"
            );
            if v == Vec3A::ZERO && stopped_at.is_none() {
                stopped_at = Some(step);
            }
        }
        let za = f64::from(h * z);
        let predicted = (1.0 / f64::from(TINY)).ln() / -(1.0 - za).ln();
        let at = stopped_at.expect("the velocity reaches exactly zero") as f64;
        assert!(
            (at - predicted).abs() < 0.01 * predicted,
            "stopped at {at}, predicted {predicted}"
        );
    }
}
