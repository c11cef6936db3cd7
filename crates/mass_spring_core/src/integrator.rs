//! Time integration: the one seam through which every scheme updates the mass table.
//!
//! An [`Integrator`] turns the forces accumulated during a step into new positions and
//! velocities. LeapFrog (the seed's scheme) is the default; the other schemes slot in here.

use crate::model::MassTable;
use crate::parallel::Parallelism;
use crate::vector::Vector;

/// A time-integration scheme.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Integrator {
    /// Second-order explicit LeapFrog with staggered velocities (the seed's scheme):
    /// `v(n+½) = v(n−½) + h F(n)/m`, then `x(n+1) = x(n) + h v(n+½)`.
    ///
    /// The stored velocity is the half step behind the position, i.e. the backward difference
    /// `(x(n) − x(n−1))/h` the seed's damper uses. For a mass on a spring-damper to a fixed point
    /// this gives `x(n+1) = (2 − Ka − Za) x(n) − (1 − Za) x(n−1)`: stable iff `Ka > 0`, `Za ≥ 0`,
    /// `Ka + 2 Za < 4`; undamped, `cos(ω_d h) = 1 − Ka/2`. One force evaluation per step; keeps
    /// the seed's execution modularity (links, then masses, each in any order).
    #[default]
    LeapFrog,
}

impl Integrator {
    /// Advances every mobile mass by one step `h` from the forces in `masses.force`.
    /// Fixed points (`1/m = 0`) do not move. Returns false if any state became non-finite.
    pub fn integrate<V: Vector>(
        self,
        masses: &mut MassTable<V>,
        h: f32,
        par: &Parallelism,
    ) -> bool {
        match self {
            Integrator::LeapFrog => {
                let (force, inv_mass) = (&masses.force, &masses.inv_mass);
                par.all(&mut masses.state, |i, s| {
                    let w = inv_mass[i];
                    if w > 0.0 {
                        s.velocity += force[i] * (h * w);
                        s.position += s.velocity * h;
                    }
                    s.position.is_finite() & s.velocity.is_finite()
                })
            }
        }
    }

    /// Name of the scheme, as the scene format and the command line spell it.
    pub fn name(self) -> &'static str {
        match self {
            Integrator::LeapFrog => "leapfrog",
        }
    }
}
