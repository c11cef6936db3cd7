//! Force laws of links, in physical units.
//!
//! A link reads the positions and velocities of its two ends `a` and `b`, computes one force and
//! applies `+F` to `a` and `-F` to `b` (Newton's third law, by construction). With
//! `u = (x_b - x_a) / d` and `d = |x_b - x_a|`, the force on `a` is an elastic part along `u`
//! plus a viscous part, `F = T(d) u + z (v_b - v_a)`, where the tension `T` is
//!
//! - Hooke spring: `T = k (d - l0)` — a stretched spring pulls `a` towards `b`;
//! - power-law spring: `T = k |d - l0|^p sign(d - l0)` (`p > 1` hardens, `p < 1` softens);
//! - piecewise-linear spring: stiffness `k` up to a stretch (or compression) of `knee`, then
//!   `k_beyond` (hardening, or saturating with `k_beyond = 0`);
//! - attractor / repulsor: `T = a / d²` while `d > limit_distance`, nothing closer (`a > 0`
//!   attracts, `a < 0` repels; the limit keeps the force bounded);
//!
//! and `z` is the kinetic damper's viscosity. A spring is `z = 0`, a damper has no elastic part,
//! a spring-damper has both in parallel.
//!
//! The course notes write the spring-damper as `F = -k (d - l0) M1M2/d - z (V2 - V1)` applied `+F` to
//! `M1`: that is the force on `M2`. The signs here are the physical ones (a stretched spring is
//! attractive); the tests check them.
//!
//! Adding a law is a variant of [`Elastic`] and its arm in [`Elastic::tension`]: the solver loop
//! never changes.

use crate::vector::Vector;

/// The elastic part of a link's law: a tension `T(d)` along the link.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Elastic {
    /// No elastic part (a pure damper).
    None,
    /// Hooke spring `T = k (d - l0)`.
    Hooke {
        /// `k`, N/m.
        stiffness: f32,
        /// `l0`, the length at which the spring exerts no force.
        rest_length: f32,
    },
    /// Power-law spring `T = k |d - l0|^p sign(d - l0)`.
    Power {
        /// `k`, N/m^p.
        stiffness: f32,
        /// `p > 0`.
        exponent: f32,
        /// `l0`.
        rest_length: f32,
    },
    /// Piecewise-linear spring: stiffness `k` while `|d - l0| <= knee`, `k_beyond` past it.
    Piecewise {
        /// `k` near the rest length, N/m.
        stiffness: f32,
        /// Stiffness past the knee, N/m.
        stiffness_beyond: f32,
        /// Stretch or compression at which the stiffness changes.
        knee: f32,
        /// `l0`.
        rest_length: f32,
    },
    /// Attractor (`strength > 0`) or repulsor (`strength < 0`): `T = a / d²` beyond
    /// `limit_distance`, nothing within it.
    Attractor {
        /// `a`, in N·m².
        strength: f32,
        /// Distance within which the law does nothing.
        limit_distance: f32,
    },
}

impl Elastic {
    /// Tension at length `d` (positive pulls the ends together).
    #[inline]
    pub fn tension(&self, d: f32) -> f32 {
        match *self {
            Elastic::None => 0.0,
            Elastic::Hooke {
                stiffness,
                rest_length,
            } => stiffness * (d - rest_length),
            Elastic::Power {
                stiffness,
                exponent,
                rest_length,
            } => {
                let s = d - rest_length;
                stiffness * s.abs().powf(exponent) * s.signum()
            }
            Elastic::Piecewise {
                stiffness,
                stiffness_beyond,
                knee,
                rest_length,
            } => {
                let s = d - rest_length;
                let a = s.abs();
                let t = if a <= knee {
                    stiffness * a
                } else {
                    stiffness * knee + stiffness_beyond * (a - knee)
                };
                t * s.signum()
            }
            Elastic::Attractor {
                strength,
                limit_distance,
            } => {
                if d > limit_distance {
                    strength / (d * d)
                } else {
                    0.0
                }
            }
        }
    }

    /// Potential energy at length `d` (zero at the rest length, or at the attractor's limit).
    pub fn potential_energy(&self, d: f32) -> f32 {
        match *self {
            Elastic::None => 0.0,
            Elastic::Hooke {
                stiffness,
                rest_length,
            } => 0.5 * stiffness * (d - rest_length) * (d - rest_length),
            Elastic::Power {
                stiffness,
                exponent,
                rest_length,
            } => stiffness * (d - rest_length).abs().powf(exponent + 1.0) / (exponent + 1.0),
            Elastic::Piecewise {
                stiffness,
                stiffness_beyond,
                knee,
                rest_length,
            } => {
                let s = (d - rest_length).abs();
                if s <= knee {
                    0.5 * stiffness * s * s
                } else {
                    0.5 * stiffness * knee * knee
                        + stiffness * knee * (s - knee)
                        + 0.5 * stiffness_beyond * (s - knee) * (s - knee)
                }
            }
            Elastic::Attractor {
                strength,
                limit_distance,
            } => {
                if d > limit_distance && limit_distance > 0.0 {
                    strength * (1.0 / limit_distance - 1.0 / d)
                } else {
                    0.0
                }
            }
        }
    }

    /// The small-displacement stiffness `dT/dd` at the rest length (what sets the link's
    /// frequency, hence its stability): `k` for Hooke and piecewise springs, 0 otherwise.
    pub fn stiffness(&self) -> f32 {
        match *self {
            Elastic::Hooke { stiffness, .. } | Elastic::Piecewise { stiffness, .. } => stiffness,
            // `T ∝ |d − l0|^p`: linear for p = 1; flat at the rest length for p > 1.
            Elastic::Power {
                stiffness,
                exponent,
                ..
            } => {
                if exponent == 1.0 {
                    stiffness
                } else {
                    0.0
                }
            }
            // No elastic part, or a law with no rest length (an attractor's stiffness depends
            // on where the ends are, not on a rest state).
            Elastic::None | Elastic::Attractor { .. } => 0.0,
        }
    }

    /// Rest length `l0`, for the laws that have one.
    pub fn rest_length(&self) -> Option<f32> {
        match *self {
            Elastic::Hooke { rest_length, .. }
            | Elastic::Power { rest_length, .. }
            | Elastic::Piecewise { rest_length, .. } => Some(rest_length),
            Elastic::None | Elastic::Attractor { .. } => None,
        }
    }

    fn is_valid(&self) -> bool {
        let ok = |v: f32| v.is_finite() && v >= 0.0;
        match *self {
            Elastic::None => true,
            Elastic::Hooke {
                stiffness,
                rest_length,
            } => ok(stiffness) && ok(rest_length),
            Elastic::Power {
                stiffness,
                exponent,
                rest_length,
            } => ok(stiffness) && ok(exponent) && exponent > 0.0 && ok(rest_length),
            Elastic::Piecewise {
                stiffness,
                stiffness_beyond,
                knee,
                rest_length,
            } => ok(stiffness) && ok(stiffness_beyond) && ok(knee) && ok(rest_length),
            Elastic::Attractor {
                strength,
                limit_distance,
            } => strength.is_finite() && ok(limit_distance),
        }
    }
}

/// A link's force law with its parameters resolved to physical units: an elastic part along the
/// link and a kinetic damper `z` in parallel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkLaw {
    /// The elastic part.
    pub elastic: Elastic,
    /// `z`, N·s/m (0: no damper).
    pub damping: f32,
}

impl LinkLaw {
    /// Hooke spring of stiffness `k` and rest length `l0`.
    pub fn spring(stiffness: f32, rest_length: f32) -> Self {
        LinkLaw {
            elastic: Elastic::Hooke {
                stiffness,
                rest_length,
            },
            damping: 0.0,
        }
    }

    /// Kinetic damper of viscosity `z`.
    pub fn damper(damping: f32) -> Self {
        LinkLaw {
            elastic: Elastic::None,
            damping,
        }
    }

    /// Spring and damper in parallel.
    pub fn spring_damper(stiffness: f32, damping: f32, rest_length: f32) -> Self {
        LinkLaw {
            damping,
            ..LinkLaw::spring(stiffness, rest_length)
        }
    }

    /// Force on end `a`, from `delta = x_b - x_a` and `delta_v = v_b - v_a`; end `b` receives the
    /// opposite. Two coincident ends (`d = 0`) give no elastic force rather than NaN: the
    /// direction is undefined there.
    #[inline]
    pub fn force<V: Vector>(&self, delta: V, delta_v: V) -> V {
        let viscous = delta_v * self.damping;
        if let Elastic::None = self.elastic {
            return viscous;
        }
        let d = delta.length();
        if d > 0.0 {
            delta * (self.elastic.tension(d) / d) + viscous
        } else {
            viscous
        }
    }

    /// Potential energy stored in the link for ends `delta` apart.
    #[inline]
    pub fn potential_energy<V: Vector>(&self, delta: V) -> f32 {
        self.elastic.potential_energy(delta.length())
    }

    /// Small-displacement stiffness `k` (0 for a damper).
    #[inline]
    pub fn stiffness(&self) -> f32 {
        self.elastic.stiffness()
    }

    /// Damping `z` (0 for a pure spring).
    #[inline]
    pub fn damping(&self) -> f32 {
        self.damping
    }

    /// Rest length, for the laws that have one.
    #[inline]
    pub fn rest_length(&self) -> Option<f32> {
        self.elastic.rest_length()
    }

    /// True when every parameter is finite and non-negative (a rest length too; an attractor's
    /// strength may be negative).
    pub fn is_valid(&self) -> bool {
        self.elastic.is_valid() && self.damping.is_finite() && self.damping >= 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn stretched_spring_pulls_a_towards_b() {
        let law = LinkLaw::spring(10.0, 1.0);
        let f = law.force(Vec3::new(2.0, 0.0, 0.0), Vec3::ZERO);
        assert_eq!(f, Vec3::new(10.0, 0.0, 0.0));
        let f = law.force(0.5_f32, 0.0);
        assert_eq!(f, -5.0, "a compressed spring pushes a away from b");
    }

    #[test]
    fn damper_brakes_relative_velocity() {
        let law = LinkLaw::damper(2.0);
        // b moves away from a at 3 m/s: a is dragged along, b held back.
        assert_eq!(law.force(1.0_f32, 3.0), 6.0);
    }

    #[test]
    fn coincident_ends_give_no_nan() {
        let law = LinkLaw::spring_damper(1.0, 1.0, 1.0);
        let f = law.force(Vec3::ZERO, Vec3::X);
        assert_eq!(f, Vec3::X);
        assert!(law.potential_energy(Vec3::ZERO).is_finite());
        for elastic in [
            Elastic::Power {
                stiffness: 1.0,
                exponent: 3.0,
                rest_length: 1.0,
            },
            Elastic::Attractor {
                strength: 1.0,
                limit_distance: 0.0,
            },
        ] {
            let law = LinkLaw {
                elastic,
                damping: 0.0,
            };
            assert_eq!(law.force(Vec3::ZERO, Vec3::ZERO), Vec3::ZERO);
        }
    }

    /// Each law's tension is the derivative of its potential (central difference).
    #[test]
    fn tensions_derive_from_their_potentials() {
        let laws = [
            Elastic::Hooke {
                stiffness: 30.0,
                rest_length: 1.0,
            },
            Elastic::Power {
                stiffness: 30.0,
                exponent: 3.0,
                rest_length: 1.0,
            },
            Elastic::Power {
                stiffness: 30.0,
                exponent: 0.5,
                rest_length: 1.0,
            },
            Elastic::Piecewise {
                stiffness: 10.0,
                stiffness_beyond: 200.0,
                knee: 0.1,
                rest_length: 1.0,
            },
            Elastic::Attractor {
                strength: 2.0,
                limit_distance: 0.5,
            },
            Elastic::Attractor {
                strength: -2.0,
                limit_distance: 0.5,
            },
        ];
        for law in laws {
            for d in [0.7_f64, 0.95, 1.05, 1.3, 2.0] {
                let e = 1e-3_f64;
                let u = |x: f64| f64::from(law.potential_energy(x as f32));
                let numeric = (u(d + e) - u(d - e)) / (2.0 * e);
                let t = f64::from(law.tension(d as f32));
                assert!(
                    (t - numeric).abs() < 2e-3 * (1.0 + numeric.abs()),
                    "{law:?} at d = {d}: tension {t}, dU/dd {numeric}"
                );
            }
        }
    }

    #[test]
    fn piecewise_spring_changes_stiffness_at_the_knee() {
        let law = LinkLaw {
            elastic: Elastic::Piecewise {
                stiffness: 10.0,
                stiffness_beyond: 100.0,
                knee: 0.1,
                rest_length: 1.0,
            },
            damping: 0.0,
        };
        assert!((law.force(1.05_f32, 0.0) - 0.5).abs() < 1e-5);
        // 10 * 0.1 + 100 * 0.1 = 11 at a stretch of 0.2
        assert!((law.force(1.2_f32, 0.0) - 11.0).abs() < 1e-4);
        assert!((law.force(0.8_f32, 0.0) + 11.0).abs() < 1e-4);
    }

    #[test]
    fn attractor_pulls_beyond_its_limit_only() {
        let attractor = |strength| LinkLaw {
            elastic: Elastic::Attractor {
                strength,
                limit_distance: 1.0,
            },
            damping: 0.0,
        };
        assert_eq!(attractor(4.0).force(2.0_f32, 0.0), 1.0, "a / d² towards b");
        assert_eq!(attractor(4.0).force(0.5_f32, 0.0), 0.0);
        assert_eq!(
            attractor(-4.0).force(-2.0_f32, 0.0),
            1.0,
            "pushes a away from b"
        );
    }
}
