//! The vector types a world may use, with what Bevy's reflection needs of them, and the type its
//! dense tables store.

use bevy::math::{Vec2, Vec3, Vec3A};
use bevy::reflect::{FromReflect, GetTypeRegistration, Reflect, TypePath, Typed};
use mass_spring_core::Vector;

/// A [`Vector`] usable in components and resources: `f32` (1D), `Vec2` (2D), `Vec3` (3D).
pub trait PhysicsVector:
    Vector + Reflect + FromReflect + TypePath + Typed + GetTypeRegistration
{
    /// What the solver's tables store: the same type, except `Vec3A` for `Vec3` (16-byte
    /// aligned, so glam's SIMD applies; `benches/step.rs` measures the difference).
    type Dense: Vector;
    /// To the tables' type.
    fn to_dense(self) -> Self::Dense;
    /// From the tables' type.
    fn from_dense(dense: Self::Dense) -> Self;
}

impl PhysicsVector for f32 {
    type Dense = f32;
    #[inline]
    fn to_dense(self) -> f32 {
        self
    }
    #[inline]
    fn from_dense(dense: f32) -> Self {
        dense
    }
}

impl PhysicsVector for Vec2 {
    type Dense = Vec2;
    #[inline]
    fn to_dense(self) -> Vec2 {
        self
    }
    #[inline]
    fn from_dense(dense: Vec2) -> Self {
        dense
    }
}

impl PhysicsVector for Vec3 {
    type Dense = Vec3A;
    #[inline]
    fn to_dense(self) -> Vec3A {
        self.into()
    }
    #[inline]
    fn from_dense(dense: Vec3A) -> Self {
        dense.into()
    }
}
