//! The vector types a world may use, with what Bevy's reflection needs of them.

use bevy::reflect::{FromReflect, GetTypeRegistration, Reflect, TypePath, Typed};
use mass_spring_core::Vector;

/// A [`Vector`] usable in components and resources: `f32` (1D), `Vec2` (2D), `Vec3` (3D).
pub trait PhysicsVector:
    Vector + Reflect + FromReflect + TypePath + Typed + GetTypeRegistration
{
}

impl<V> PhysicsVector for V where
    V: Vector + Reflect + FromReflect + TypePath + Typed + GetTypeRegistration
{
}
