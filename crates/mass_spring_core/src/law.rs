//! Force laws of links, in physical units.
//!
//! A link reads the positions and velocities of its two ends `a` and `b`, computes one force and
//! applies `+F` to `a` and `-F` to `b` (Newton's third law, by construction). With
//! `u = (x_b - x_a) / d` and `d = |x_b - x_a|`, the force on `a` is
//!
//! - Hooke spring: `F = k (d - l0) u` — a stretched spring pulls `a` towards `b`;
//! - kinetic damper: `F = z (v_b - v_a)` — it brakes the relative motion;
//! - spring-damper: both, in parallel.
//!
//! The seed writes the same laws as `F = -k (d - l0) M1M2/d - z (V2 - V1)` applied `+F` to `M1`:
//! that is the force on `M2`. The signs here are the physical ones (a stretched spring is
//! attractive); the tests check them.
//!
//! Adding a law is a variant here and its arm in [`LinkLaw::force`]: the solver loop never changes.

use crate::vector::Vector;

/// A link's force law with its parameters resolved to physical units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LinkLaw {
    /// Hooke spring of stiffness `k` (N/m) and rest length `l0`.
    Spring {
        /// `k`, N/m.
        stiffness: f32,
        /// `l0`, the length at which the spring exerts no force.
        rest_length: f32,
    },
    /// Kinetic damper (dashpot) of viscosity `z` (N·s/m).
    Damper {
        /// `z`, N·s/m.
        damping: f32,
    },
    /// A spring and a damper in parallel.
    SpringDamper {
        /// `k`, N/m.
        stiffness: f32,
        /// `z`, N·s/m.
        damping: f32,
        /// `l0`, the length at which the spring exerts no force.
        rest_length: f32,
    },
}

impl LinkLaw {
    /// Force on end `a`, from `delta = x_b - x_a` and `delta_v = v_b - v_a`; end `b` receives the
    /// opposite. Two coincident ends (`d = 0`) give no spring force rather than NaN: the direction
    /// is undefined there.
    #[inline]
    pub fn force<V: Vector>(&self, delta: V, delta_v: V) -> V {
        match *self {
            LinkLaw::Spring {
                stiffness,
                rest_length,
            } => spring_force(stiffness, rest_length, delta),
            LinkLaw::Damper { damping } => delta_v * damping,
            LinkLaw::SpringDamper {
                stiffness,
                damping,
                rest_length,
            } => spring_force(stiffness, rest_length, delta) + delta_v * damping,
        }
    }

    /// Potential energy stored in the link for ends `delta` apart (`k (d - l0)² / 2`).
    #[inline]
    pub fn potential_energy<V: Vector>(&self, delta: V) -> f32 {
        match *self {
            LinkLaw::Spring {
                stiffness,
                rest_length,
            }
            | LinkLaw::SpringDamper {
                stiffness,
                rest_length,
                ..
            } => {
                let stretch = delta.length() - rest_length;
                0.5 * stiffness * stretch * stretch
            }
            LinkLaw::Damper { .. } => 0.0,
        }
    }

    /// Stiffness `k` of the law (0 for a damper).
    #[inline]
    pub fn stiffness(&self) -> f32 {
        match *self {
            LinkLaw::Spring { stiffness, .. } | LinkLaw::SpringDamper { stiffness, .. } => {
                stiffness
            }
            LinkLaw::Damper { .. } => 0.0,
        }
    }

    /// Damping `z` of the law (0 for a pure spring).
    #[inline]
    pub fn damping(&self) -> f32 {
        match *self {
            LinkLaw::Damper { damping } | LinkLaw::SpringDamper { damping, .. } => damping,
            LinkLaw::Spring { .. } => 0.0,
        }
    }

    /// True when every parameter is finite and non-negative (a rest length too).
    pub fn is_valid(&self) -> bool {
        let ok = |v: f32| v.is_finite() && v >= 0.0;
        match *self {
            LinkLaw::Spring {
                stiffness,
                rest_length,
            } => ok(stiffness) && ok(rest_length),
            LinkLaw::Damper { damping } => ok(damping),
            LinkLaw::SpringDamper {
                stiffness,
                damping,
                rest_length,
            } => ok(stiffness) && ok(damping) && ok(rest_length),
        }
    }
}

#[inline]
fn spring_force<V: Vector>(stiffness: f32, rest_length: f32, delta: V) -> V {
    let d = delta.length();
    if d > 0.0 {
        delta * (stiffness * (d - rest_length) / d)
    } else {
        V::ZERO
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn stretched_spring_pulls_a_towards_b() {
        let law = LinkLaw::Spring {
            stiffness: 10.0,
            rest_length: 1.0,
        };
        let f = law.force(Vec3::new(2.0, 0.0, 0.0), Vec3::ZERO);
        assert_eq!(f, Vec3::new(10.0, 0.0, 0.0));
        let f = law.force(0.5_f32, 0.0);
        assert_eq!(f, -5.0, "a compressed spring pushes a away from b");
    }

    #[test]
    fn damper_brakes_relative_velocity() {
        let law = LinkLaw::Damper { damping: 2.0 };
        // b moves away from a at 3 m/s: a is dragged along, b held back.
        assert_eq!(law.force(1.0_f32, 3.0), 6.0);
    }

    #[test]
    fn coincident_ends_give_no_nan() {
        let law = LinkLaw::SpringDamper {
            stiffness: 1.0,
            damping: 1.0,
            rest_length: 1.0,
        };
        let f = law.force(Vec3::ZERO, Vec3::X);
        assert_eq!(f, Vec3::X);
        assert!(law.potential_energy(Vec3::ZERO).is_finite());
    }
}
