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
//! Nonlinear laws from the mass-interaction tradition sit beside them:
//!
//! - power-law spring: `F = k |d - l0|^p sign(d - l0) u` (`p > 1` hardens, `p < 1` softens);
//! - piecewise-linear spring: stiffness `k` up to a stretch (or compression) of `knee`, then
//!   `k_beyond` (a hardening or a saturating spring);
//! - attractor / repulsor: `F = a u / d²` while `d > limit_distance`, nothing closer (`a > 0`
//!   attracts, `a < 0` repels; the limit keeps the force bounded).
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
    /// Power-law spring `F = k |d - l0|^p sign(d - l0) u`.
    PowerSpring {
        /// `k`, in N/m^p.
        stiffness: f32,
        /// `p > 0`.
        exponent: f32,
        /// `l0`.
        rest_length: f32,
    },
    /// Piecewise-linear spring: stiffness `k` while `|d - l0| <= knee`, `k_beyond` past it.
    PiecewiseSpring {
        /// `k` near the rest length, N/m.
        stiffness: f32,
        /// Stiffness past the knee, N/m.
        stiffness_beyond: f32,
        /// Stretch or compression at which the stiffness changes.
        knee: f32,
        /// `l0`.
        rest_length: f32,
    },
    /// Attractor (`strength > 0`) or repulsor (`strength < 0`): `F = a u / d²` beyond
    /// `limit_distance`, nothing within it.
    Attractor {
        /// `a`, in N·m².
        strength: f32,
        /// Distance within which the law does nothing.
        limit_distance: f32,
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
            LinkLaw::PowerSpring {
                stiffness,
                exponent,
                rest_length,
            } => radial_force(delta, |d| {
                let s = d - rest_length;
                stiffness * s.abs().powf(exponent) * s.signum()
            }),
            LinkLaw::PiecewiseSpring {
                stiffness,
                stiffness_beyond,
                knee,
                rest_length,
            } => radial_force(delta, |d| {
                piecewise_tension(stiffness, stiffness_beyond, knee, d - rest_length)
            }),
            LinkLaw::Attractor {
                strength,
                limit_distance,
            } => radial_force(delta, |d| {
                if d > limit_distance {
                    strength / (d * d)
                } else {
                    0.0
                }
            }),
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
            LinkLaw::PowerSpring {
                stiffness,
                exponent,
                rest_length,
            } => {
                let s = (delta.length() - rest_length).abs();
                stiffness * s.powf(exponent + 1.0) / (exponent + 1.0)
            }
            LinkLaw::PiecewiseSpring {
                stiffness,
                stiffness_beyond,
                knee,
                rest_length,
            } => {
                let s = (delta.length() - rest_length).abs();
                if s <= knee {
                    0.5 * stiffness * s * s
                } else {
                    0.5 * stiffness * knee * knee
                        + stiffness * knee * (s - knee)
                        + 0.5 * stiffness_beyond * (s - knee) * (s - knee)
                }
            }
            LinkLaw::Attractor {
                strength,
                limit_distance,
            } => {
                // Zero at the limit distance, -a/d + a/limit beyond it.
                let d = delta.length();
                if d > limit_distance && limit_distance > 0.0 {
                    strength * (1.0 / limit_distance - 1.0 / d)
                } else {
                    0.0
                }
            }
        }
    }

    /// Stiffness `k` of the law (0 for a damper).
    #[inline]
    pub fn stiffness(&self) -> f32 {
        match *self {
            LinkLaw::Spring { stiffness, .. }
            | LinkLaw::SpringDamper { stiffness, .. }
            | LinkLaw::PiecewiseSpring { stiffness, .. } => stiffness,
            LinkLaw::PowerSpring { stiffness, .. } => stiffness,
            LinkLaw::Damper { .. } | LinkLaw::Attractor { .. } => 0.0,
        }
    }

    /// Rest length `l0`, for the laws that have one.
    #[inline]
    pub fn rest_length(&self) -> Option<f32> {
        match *self {
            LinkLaw::Spring { rest_length, .. }
            | LinkLaw::SpringDamper { rest_length, .. }
            | LinkLaw::PowerSpring { rest_length, .. }
            | LinkLaw::PiecewiseSpring { rest_length, .. } => Some(rest_length),
            LinkLaw::Damper { .. } | LinkLaw::Attractor { .. } => None,
        }
    }

    /// Damping `z` of the law (0 for a pure spring).
    #[inline]
    pub fn damping(&self) -> f32 {
        match *self {
            LinkLaw::Damper { damping } | LinkLaw::SpringDamper { damping, .. } => damping,
            _ => 0.0,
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
            LinkLaw::PowerSpring {
                stiffness,
                exponent,
                rest_length,
            } => ok(stiffness) && ok(exponent) && exponent > 0.0 && ok(rest_length),
            LinkLaw::PiecewiseSpring {
                stiffness,
                stiffness_beyond,
                knee,
                rest_length,
            } => ok(stiffness) && ok(stiffness_beyond) && ok(knee) && ok(rest_length),
            LinkLaw::Attractor {
                strength,
                limit_distance,
            } => strength.is_finite() && ok(limit_distance),
        }
    }
}

/// Tension `T` (positive when stretched) of a piecewise-linear spring at stretch `s`.
#[inline]
fn piecewise_tension(stiffness: f32, stiffness_beyond: f32, knee: f32, s: f32) -> f32 {
    let a = s.abs();
    let t = if a <= knee {
        stiffness * a
    } else {
        stiffness * knee + stiffness_beyond * (a - knee)
    };
    t * s.signum()
}

/// A force along `u = delta / d` of magnitude `tension(d)` (positive pulls `a` towards `b`);
/// none when the ends coincide.
#[inline]
fn radial_force<V: Vector>(delta: V, tension: impl FnOnce(f32) -> f32) -> V {
    let d = delta.length();
    if d > 0.0 {
        delta * (tension(d) / d)
    } else {
        V::ZERO
    }
}

#[inline]
fn spring_force<V: Vector>(stiffness: f32, rest_length: f32, delta: V) -> V {
    radial_force(delta, |d| stiffness * (d - rest_length))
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
        for law in [
            LinkLaw::PowerSpring { stiffness: 1.0, exponent: 3.0, rest_length: 1.0 },
            LinkLaw::Attractor { strength: 1.0, limit_distance: 0.0 },
        ] {
            assert_eq!(law.force(Vec3::ZERO, Vec3::ZERO), Vec3::ZERO);
        }
    }

    /// Each nonlinear law's force is minus the derivative of its potential (central difference).
    #[test]
    fn nonlinear_forces_derive_from_their_potentials() {
        let laws = [
            LinkLaw::PowerSpring { stiffness: 30.0, exponent: 3.0, rest_length: 1.0 },
            LinkLaw::PowerSpring { stiffness: 30.0, exponent: 0.5, rest_length: 1.0 },
            LinkLaw::PiecewiseSpring {
                stiffness: 10.0,
                stiffness_beyond: 200.0,
                knee: 0.1,
                rest_length: 1.0,
            },
            LinkLaw::Attractor { strength: 2.0, limit_distance: 0.5 },
            LinkLaw::Attractor { strength: -2.0, limit_distance: 0.5 },
        ];
        for law in laws {
            for d in [0.7_f64, 0.95, 1.05, 1.3, 2.0] {
                let e = 1e-3_f64;
                let u = |x: f64| f64::from(law.potential_energy((x as f32, 0.0, 0.0).into_vec()));
                // The force on b is -F(a) along +x; it equals -dU/dd.
                let f_b = -f64::from(law.force::<f32>(d as f32, 0.0));
                let numeric = -(u(d + e) - u(d - e)) / (2.0 * e);
                assert!(
                    (f_b - numeric).abs() < 2e-3 * (1.0 + numeric.abs()),
                    "{law:?} at d = {d}: force {f_b}, -dU/dd {numeric}"
                );
            }
        }
    }

    #[test]
    fn piecewise_spring_changes_stiffness_at_the_knee() {
        let law = LinkLaw::PiecewiseSpring {
            stiffness: 10.0,
            stiffness_beyond: 100.0,
            knee: 0.1,
            rest_length: 1.0,
        };
        assert!((law.force(1.05_f32, 0.0) - 0.5).abs() < 1e-5);
        // 10 * 0.1 + 100 * 0.1 = 11 at a stretch of 0.2
        assert!((law.force(1.2_f32, 0.0) - 11.0).abs() < 1e-4);
        assert!((law.force(0.8_f32, 0.0) + 11.0).abs() < 1e-4);
    }

    #[test]
    fn attractor_pulls_beyond_its_limit_only() {
        let law = LinkLaw::Attractor { strength: 4.0, limit_distance: 1.0 };
        assert_eq!(law.force(2.0_f32, 0.0), 1.0, "a / d² towards b");
        assert_eq!(law.force(0.5_f32, 0.0), 0.0);
        let repulsor = LinkLaw::Attractor { strength: -4.0, limit_distance: 1.0 };
        assert_eq!(repulsor.force(-2.0_f32, 0.0), 1.0, "pushes a away from b");
    }

    trait IntoVec {
        fn into_vec(self) -> f32;
    }
    impl IntoVec for (f32, f32, f32) {
        fn into_vec(self) -> f32 {
            self.0
        }
    }
}
