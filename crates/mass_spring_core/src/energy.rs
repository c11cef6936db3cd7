//! Energy bookkeeping for the divergence watch: what the model holds, and what was put in.
//!
//! A model without sources cannot gain energy: its links and passive macro-links (drag, ground,
//! contacts) only store or dissipate it. So the energy it holds stays below what it started with
//! plus the work done on it from outside — by gravity (counted as its potential `−m g·x`), by
//! the active macro-links (wind, obstacles, external forces: their work `h F·v`), and by the
//! game's edits (a moved, driven or thrown mass: the energy change it made). The watch keeps
//! that sum as a budget; a model whose motion holds many times its budget is diverging,
//! however slowly it got there (`theory.md` §8).
//!
//! Sums run in mass order (the per-step pass in f32 along blocks of masses, the blocks added in
//! `f64`), so they have the same bits on any thread count.

use crate::macro_links::feels;
use core::ops::Range;

use crate::model::{Activity, MassTable, Model};
use crate::parallel::{MIN_PARALLEL_LEN, Parallelism, Shared};
use crate::team::share;
use crate::vector::Vector;

/// Interleaved partial sums of the per-step passes.
const SUMS: usize = 4;
/// Masses a block of the energy pass sums in f32 before adding them in f64.
const BLOCK: usize = 256;

/// Uniform gravity as the energy bookkeeping sees it: acceleration and group mask.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GravityField<V> {
    /// `g`.
    pub acceleration: V,
    /// The groups it acts on.
    pub groups: u32,
}

/// The energy of a model's motion, from one pass over its masses.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotionEnergy {
    /// `Σ m v² / 2` over the mobile masses.
    pub kinetic: f64,
    /// `−Σ m g·x` over the masses gravity acts on (its zero is the origin).
    pub gravity_potential: f64,
}

impl<V: Vector> MassTable<V> {
    /// Kinetic energy and gravity's potential, in one pass.
    pub fn motion_energy(&self, gravity: Option<GravityField<V>>) -> MotionEnergy {
        // Each block of masses summed in f32, the blocks added in f64, in mass order.
        let (g, mask) = gravity.map_or((V::ZERO, 0), |g| (g.acceleration, g.groups));
        let n = self.len();
        sum_blocks(
            (0..n)
                .step_by(BLOCK)
                .map(|start| self.block_energy(start..(start + BLOCK).min(n), g, mask)),
        )
    }

    /// [`MassTable::motion_energy`] on `par`'s threads, with its bits: each member sums its
    /// share of the blocks, and the blocks' sums are added in mass order as on one thread.
    /// On one thread, or below [`MIN_PARALLEL_LEN`](crate::parallel::MIN_PARALLEL_LEN)
    /// masses, the one-thread pass.
    pub fn motion_energy_on(
        &self,
        gravity: Option<GravityField<V>>,
        par: &Parallelism,
    ) -> MotionEnergy {
        let n = self.len();
        if par.threads() < 2 || n < MIN_PARALLEL_LEN {
            return self.motion_energy(gravity);
        }
        let (g, mask) = gravity.map_or((V::ZERO, 0), |g| (g.acceleration, g.groups));
        let blocks = n.div_ceil(BLOCK);
        let mut sums = vec![(0.0_f32, 0.0_f32); blocks];
        let out = Shared(sums.as_mut_ptr());
        par.members(|t, threads| {
            for b in share(blocks, threads, t, 1) {
                let range = b * BLOCK..((b + 1) * BLOCK).min(n);
                // SAFETY: `b < blocks`; each member writes its own blocks' entries.
                unsafe { *out.at(b) = self.block_energy(range, g, mask) };
            }
        });
        sum_blocks(sums.into_iter())
    }

    /// The kinetic energy and gravity's potential of the masses `range`, in f32 (the pass runs
    /// every step; f64 a term cost what the kinetic energy alone used to), each summed
    /// coordinate by coordinate — `m v_c² / 2` and `−m g_c x_c` — so that there is no dot
    /// product a mass and the coordinates' chains of additions run side by side.
    fn block_energy(&self, range: Range<usize>, g: V, mask: u32) -> (f32, f32) {
        let (mut t, mut u) = (V::ZERO, V::ZERO);
        let rows = self.state[range.clone()]
            .iter()
            .zip(&self.mass[range.clone()]);
        let rows = rows
            .zip(&self.inv_mass[range.clone()])
            .zip(&self.groups[range]);
        for (((s, &m), &w), &groups) in rows {
            if w > 0.0 {
                t += s.velocity.mul_each(s.velocity) * (0.5 * m);
                if groups & mask != 0 {
                    u -= g.mul_each(s.position) * m;
                }
            }
        }
        (t.sum_coords(), u.sum_coords())
    }

    /// `Σ m` over the mobile masses gravity acts on.
    pub fn gravity_mass(&self, gravity: GravityField<V>) -> f64 {
        (0..self.len())
            .filter(|&i| feels(self.inv_mass[i], self.groups[i], gravity.groups))
            .map(|i| f64::from(self.mass[i]))
            .sum()
    }

    /// `m v² / 2` of mass `i` (0 for a fixed point).
    #[inline]
    fn kinetic_energy_of(&self, i: usize) -> f64 {
        if self.inv_mass[i] > 0.0 {
            0.5 * f64::from(self.mass[i]) * f64::from(self.state[i].velocity.length_squared())
        } else {
            0.0
        }
    }

    /// `−m g·x` of mass `i` if gravity acts on it.
    #[inline]
    fn gravity_potential_of(&self, i: usize, gravity: Option<GravityField<V>>) -> f64 {
        match gravity {
            Some(g) if feels(self.inv_mass[i], self.groups[i], g.groups) => {
                -f64::from(self.mass[i]) * f64::from(g.acceleration.dot(self.state[i].position))
            }
            _ => 0.0,
        }
    }

    /// Work over a step of `h` of the forces accumulated so far on the mobile masses, gravity's
    /// part left out (its potential counts it): called before the links add theirs, the work of
    /// the macro-links and external forces. Each force `F` on a mass at `v` works
    /// `h F·(v + h F / 2m)`: the kinetic energy it would give alone in one kick, so that a mass
    /// pushed from rest is given, step by step, what it gains.
    pub fn external_work(&self, h: f32, gravity: Option<GravityField<V>>) -> f64 {
        let (g, mask) = gravity.map_or((V::ZERO, 0), |g| (g.acceleration, g.groups));
        let mut sums = [0.0_f64; SUMS];
        let rows = self.state.iter().zip(&self.force).zip(&self.mass);
        let rows = rows.zip(&self.inv_mass).zip(&self.groups);
        for (i, ((((s, &f), &m), &w), &groups)) in rows.enumerate() {
            if w <= 0.0 {
                continue;
            }
            let f = if groups & mask != 0 { f - g * m } else { f };
            let v = s.velocity + f * (0.5 * h * w);
            sums[i % SUMS] += f64::from(f.dot(v));
        }
        sums.iter().sum::<f64>() * f64::from(h)
    }
}

/// The blocks' f32 sums of the energy pass, added in f64 in their order.
fn sum_blocks(blocks: impl Iterator<Item = (f32, f32)>) -> MotionEnergy {
    let mut e = MotionEnergy::default();
    for (t, u) in blocks {
        e.kinetic += f64::from(t);
        e.gravity_potential += f64::from(u);
    }
    e
}

impl<V: Vector> Model<V> {
    /// Everything the model holds: kinetic energy, gravity's potential and the potential of
    /// the links that acted at the last step.
    pub fn total_energy(&self, gravity: Option<GravityField<V>>) -> f64 {
        let motion = self.masses.motion_energy(gravity);
        let links: f64 = (0..self.links.len()).map(|l| self.link_energy(l)).sum();
        motion.kinetic + motion.gravity_potential + links
    }

    /// The part of [`Model::total_energy`] that masses `around` take part in: their kinetic
    /// energy and gravity potential, and the potential of every link touching one of them.
    /// The energy an edit of those masses adds is this after the edit minus this before.
    pub fn local_energy(&mut self, around: &[usize], gravity: Option<GravityField<V>>) -> f64 {
        self.refresh_incidence();
        let mut links: Vec<u32> = around
            .iter()
            .filter(|&&i| i < self.masses.len())
            .flat_map(|&i| self.incidence.of(i).iter().map(|&entry| entry >> 1))
            .collect();
        links.sort_unstable();
        links.dedup();
        let masses: f64 = around
            .iter()
            .filter(|&&i| i < self.masses.len())
            .map(|&i| {
                self.masses.kinetic_energy_of(i) + self.masses.gravity_potential_of(i, gravity)
            })
            .sum();
        masses
            + links
                .iter()
                .map(|&l| self.link_energy(l as usize))
                .sum::<f64>()
    }

    /// Potential energy of link `l` if it acted at the last step.
    fn link_energy(&self, l: usize) -> f64 {
        if !self.links.active[l] || self.links.activity[l] == Activity::Broken {
            return 0.0;
        }
        let [a, b] = self.links.ends[l];
        let s = &self.masses.state;
        let delta = s[b as usize].position - s[a as usize].position;
        f64::from(self.links.law[l].potential_energy(delta))
    }
}

#[cfg(test)]
mod tests {
    use super::GravityField;
    use crate::law::LinkLaw;
    use crate::model::Model;
    use glam::Vec2;

    /// A mass 2 m above the origin at rest on a stretched spring: `m g h + k s² / 2`.
    #[test]
    fn total_energy_counts_gravity_and_springs() {
        let mut m = Model::<Vec2>::new();
        let anchor = m.add_fixed(Vec2::new(0.0, 3.0)).unwrap();
        let bob = m
            .add_particle(0.5, Vec2::new(0.0, 2.0), Vec2::X * 4.0)
            .unwrap();
        m.add_link(anchor, bob, LinkLaw::spring(10.0, 0.8)).unwrap();
        m.links.active[0] = true;
        let g = Some(GravityField {
            acceleration: Vec2::NEG_Y * 9.81,
            groups: u32::MAX,
        });
        let expected = 0.5 * 0.5 * 16.0 + 0.5 * 9.81 * 2.0 + 0.5 * 10.0 * 0.2 * 0.2;
        assert!((m.total_energy(g) - expected).abs() < 1e-5);
        // The bob's own part is all of it (the anchor holds none).
        assert!((m.local_energy(&[bob as usize], g) - expected).abs() < 1e-5);
        assert!((m.local_energy(&[anchor as usize], g) - 0.5 * 10.0 * 0.2 * 0.2).abs() < 1e-6);
    }

    /// The energy pass on two threads (and on a team that runs its members one after the
    /// other, the second first) gives the one-thread pass's bits: 20,001 masses, some fixed,
    /// some outside gravity's groups, the last block short.
    #[test]
    fn the_energy_pass_has_one_bits_on_any_threads() {
        use crate::parallel::Parallelism;
        use glam::Vec3A;
        let mut m = Model::<Vec3A>::new();
        for i in 0..20_001_u32 {
            let f = i as f32;
            let x = Vec3A::new(f.sin(), 0.001 * f, f.cos());
            let v = Vec3A::new((0.37 * f).sin(), (0.11 * f).cos(), 0.3);
            if i % 97 == 0 {
                m.add_fixed(x).unwrap();
            } else {
                m.add_particle(0.5 + (i % 7) as f32, x, v).unwrap();
            }
            if i % 5 == 0 {
                m.masses.groups[i as usize] = 2;
            }
        }
        let g = Some(GravityField {
            acceleration: Vec3A::NEG_Y * 9.81,
            groups: 1,
        });
        let one = m.masses.motion_energy(g);
        let bits = |e: super::MotionEnergy| (e.kinetic.to_bits(), e.gravity_potential.to_bits());
        let serial = Parallelism::Team(std::sync::Arc::new(crate::team::Team::serial_reversed(2)));
        for par in [Parallelism::with_threads(2).unwrap(), serial] {
            assert_eq!(bits(m.masses.motion_energy_on(g, &par)), bits(one));
        }
        // A number the pass must find: Σ m v² / 2 over the mobile masses, in f64.
        let kinetic: f64 = (0..m.masses.len())
            .filter(|&i| !m.masses.is_fixed(i))
            .map(|i| {
                0.5 * f64::from(m.masses.mass[i])
                    * f64::from(m.masses.state[i].velocity.length_squared())
            })
            .sum();
        assert!(
            (one.kinetic - kinetic).abs() < 1e-5 * kinetic,
            "{} vs {kinetic}",
            one.kinetic
        );
    }

    /// Gravity's own force is left out of the work (its potential counts it); what is left
    /// works `h F·(v + h F / 2m)`, the kinetic energy one kick of it gives.
    #[test]
    fn external_work_leaves_gravity_out() {
        let mut m = Model::<Vec2>::new();
        m.add_particle(2.0, Vec2::ZERO, Vec2::new(1.0, -3.0))
            .unwrap();
        let g = GravityField {
            acceleration: Vec2::NEG_Y * 9.81,
            groups: u32::MAX,
        };
        let push = Vec2::new(5.0, 1.0);
        m.masses.force[0] = g.acceleration * 2.0 + push;
        let h = 0.01_f32;
        let v = Vec2::new(1.0, -3.0);
        let after = v + push * (h / 2.0);
        let expected = 0.5 * 2.0 * (after.length_squared() - v.length_squared());
        let work = m.masses.external_work(h, Some(g));
        assert!(
            (work - f64::from(expected)).abs() < 1e-5,
            "{work} vs {expected}"
        );
    }
}
