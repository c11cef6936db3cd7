//! Inter-particle contacts: the seed's fully connected conditional link — every pair of masses
//! with a radius interacts through a spring-damper of rest length `r_i + r_j` while
//! `d < r_i + r_j` — made `O(n)` by a uniform grid stored as a spatial hash.
//!
//! The grid's cells are `2 r_max` wide, so a pair in contact always lies in neighbouring cells.
//! Masses are counting-sorted by hashed cell; each mass then gathers the forces of the masses in
//! its own and neighbouring cells, in a fixed order: the result does not depend on the thread
//! count, and equals the brute-force `O(n²)` sum up to float reassociation.

use crate::model::{Incidence, MassTable};
use crate::parallel::Parallelism;
use crate::vector::Vector;

/// The contact law: a spring-damper of rest length `r_i + r_j`, acting while `d < r_i + r_j`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactLaw {
    /// `k`, N/m.
    pub stiffness: f32,
    /// `z`, N·s/m, on the full relative velocity (as the seed's spring-damper).
    pub damping: f32,
}

impl ContactLaw {
    /// Force on `i` from `j`, if they touch.
    #[inline]
    fn force<V: Vector>(&self, xi: V, vi: V, ri: f32, xj: V, vj: V, rj: f32) -> Option<V> {
        let delta = xj - xi;
        let reach = ri + rj;
        let d2 = delta.length_squared();
        if d2 >= reach * reach {
            return None;
        }
        let d = d2.sqrt();
        let spring = if d > 0.0 {
            delta * (self.stiffness * (d - reach) / d)
        } else {
            V::ZERO
        };
        Some(spring + (vj - vi) * self.damping)
    }
}

/// True when `i` takes part in contacts: it has a radius and is in the groups.
#[inline]
fn takes_part<V: Vector>(masses: &MassTable<V>, i: usize, mask: u32) -> bool {
    masses.radius[i] > 0.0 && masses.groups[i] & mask != 0
}

/// True when masses `i` and `j` are joined by a link.
#[inline]
fn linked(incidence: &Incidence, ends: &[[u32; 2]], i: usize, j: u32) -> bool {
    incidence.of(i).iter().any(|&e| {
        let [a, b] = ends[(e >> 1) as usize];
        if e & 1 == 0 { b == j } else { a == j }
    })
}

/// The spatial hash, kept between steps so that its tables are reused.
#[derive(Clone, Debug, Default)]
pub struct ContactGrid {
    /// Cell of each mass (unused coordinates 0); meaningful for participants only.
    cell: Vec<[i32; 3]>,
    /// Bucket `b` holds `sorted[start[b]..start[b + 1]]`.
    start: Vec<u32>,
    sorted: Vec<u32>,
    bucket_of: Vec<u32>,
    /// Pairs tested at the last call (candidates in neighbouring cells), for benchmarks.
    pub candidates: u64,
}

impl ContactGrid {
    /// An empty grid.
    pub fn new() -> Self {
        Self::default()
    }

    #[inline]
    fn hash(cell: [i32; 3], mask: usize) -> usize {
        let h = (cell[0] as u32).wrapping_mul(73_856_093)
            ^ (cell[1] as u32).wrapping_mul(19_349_663)
            ^ (cell[2] as u32).wrapping_mul(83_492_791);
        h as usize & mask
    }

    /// Adds the contact forces to every mobile mass with a radius in `mask`. With `exclude`
    /// (the model's incidence and link ends), masses joined by a link do not touch.
    pub fn apply<V: Vector>(
        &mut self,
        masses: &mut MassTable<V>,
        law: ContactLaw,
        mask: u32,
        exclude: Option<(&Incidence, &[[u32; 2]])>,
        par: &Parallelism,
    ) {
        let n = masses.len();
        let mut r_max = 0.0_f32;
        let mut participants = 0usize;
        for i in 0..n {
            if takes_part(masses, i, mask) {
                r_max = r_max.max(masses.radius[i]);
                participants += 1;
            }
        }
        self.candidates = 0;
        if participants < 2 || !r_max.is_finite() {
            return;
        }
        let size = (participants * 2).next_power_of_two();
        let hash_mask = size - 1;
        let inv_cell = 1.0 / (2.0 * r_max);

        // Cells, then a counting sort of the participants by bucket (stable: mass order).
        self.cell.resize(n, [0; 3]);
        self.bucket_of.resize(n, u32::MAX);
        self.start.clear();
        self.start.resize(size + 1, 0);
        for i in 0..n {
            if !takes_part(masses, i, mask) {
                self.bucket_of[i] = u32::MAX;
                continue;
            }
            let x = masses.state[i].position;
            let mut c = [0i32; 3];
            for (d, cd) in c.iter_mut().enumerate().take(V::DIM) {
                *cd = (x.coord(d) * inv_cell).floor() as i32;
            }
            self.cell[i] = c;
            let b = Self::hash(c, hash_mask);
            self.bucket_of[i] = b as u32;
            self.start[b + 1] += 1;
        }
        for b in 0..size {
            self.start[b + 1] += self.start[b];
        }
        self.sorted.resize(participants, 0);
        let mut fill = self.start.clone();
        for i in 0..n {
            let b = self.bucket_of[i];
            if b != u32::MAX {
                self.sorted[fill[b as usize] as usize] = i as u32;
                fill[b as usize] += 1;
            }
        }

        // Gather: each mobile participant sums the forces of its neighbours, in cell order.
        let (cell, start, sorted) = (&self.cell, &self.start, &self.sorted);
        let (state, radius, inv_mass, bucket_of) = (
            &masses.state,
            &masses.radius,
            &masses.inv_mass,
            &self.bucket_of,
        );
        let span = |d: usize| if d < V::DIM { -1..=1 } else { 0..=0 };
        let candidates = std::sync::atomic::AtomicU64::new(0);
        par.for_each(&mut masses.force, |i, f| {
            if bucket_of[i] == u32::MAX || inv_mass[i] <= 0.0 {
                return;
            }
            let (si, ri, ci) = (state[i], radius[i], cell[i]);
            let mut acc = V::ZERO;
            let mut tested = 0u64;
            for ox in span(0) {
                for oy in span(1) {
                    for oz in span(2) {
                        let c = [ci[0] + ox, ci[1] + oy, ci[2] + oz];
                        let b = Self::hash(c, hash_mask);
                        for &j in &sorted[start[b] as usize..start[b + 1] as usize] {
                            let ju = j as usize;
                            // Another cell in the same bucket, or `i` itself.
                            if ju == i || cell[ju] != c {
                                continue;
                            }
                            tested += 1;
                            let sj = state[ju];
                            let Some(fij) = law.force(
                                si.position,
                                si.velocity,
                                ri,
                                sj.position,
                                sj.velocity,
                                radius[ju],
                            ) else {
                                continue;
                            };
                            if let Some((incidence, ends)) = exclude
                                && linked(incidence, ends, i, j)
                            {
                                continue;
                            }
                            acc += fij;
                        }
                    }
                }
            }
            candidates.fetch_add(tested, std::sync::atomic::Ordering::Relaxed);
            *f += acc;
        });
        self.candidates = candidates.into_inner();
    }
}

/// The same forces by testing every pair (`O(n²)`): the reference the grid is checked against.
pub fn brute_force_contacts<V: Vector>(
    masses: &mut MassTable<V>,
    law: ContactLaw,
    mask: u32,
    exclude: Option<(&Incidence, &[[u32; 2]])>,
    par: &Parallelism,
) {
    let n = masses.len();
    let parts: Vec<u32> = (0..n as u32)
        .filter(|&i| takes_part(masses, i as usize, mask))
        .collect();
    let (state, radius, inv_mass) = (&masses.state, &masses.radius, &masses.inv_mass);
    par.for_each(&mut masses.force, |i, f| {
        if inv_mass[i] <= 0.0 || !parts.binary_search(&(i as u32)).is_ok() {
            return;
        }
        let si = state[i];
        let mut acc = V::ZERO;
        for &j in &parts {
            let ju = j as usize;
            if ju == i {
                continue;
            }
            let sj = state[ju];
            if let Some(fij) = law.force(
                si.position,
                si.velocity,
                radius[i],
                sj.position,
                sj.velocity,
                radius[ju],
            ) && !exclude.is_some_and(|(inc, ends)| linked(inc, ends, i, j))
            {
                acc += fij;
            }
        }
        *f += acc;
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Model;
    use glam::{Vec2, Vec3};

    /// A deterministic pseudo-random sequence in [0, 1).
    fn lcg(seed: &mut u64) -> f32 {
        *seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((*seed >> 40) as f32) / (1u64 << 24) as f32
    }

    fn random_model<V: Vector>(n: usize, side: f32, seed: u64) -> Model<V> {
        let mut s = seed;
        let mut m = Model::new();
        for _ in 0..n {
            let p = V::from_vec3(Vec3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * side);
            let v = V::from_vec3(Vec3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s)) - 0.5);
            let i = m.add_particle(1.0, p, v).unwrap() as usize;
            m.masses.radius[i] = 0.02 + 0.03 * lcg(&mut s);
        }
        m
    }

    fn compare<V: Vector>(n: usize, side: f32) -> (f32, u64) {
        let law = ContactLaw {
            stiffness: 1000.0,
            damping: 0.5,
        };
        let mut grid_model = random_model::<V>(n, side, 7);
        let mut brute_model = grid_model.clone();
        let mut grid = ContactGrid::new();
        let par = Parallelism::Sequential;
        grid.apply(&mut grid_model.masses, law, u32::MAX, None, &par);
        brute_force_contacts(&mut brute_model.masses, law, u32::MAX, None, &par);
        let mut worst = 0.0_f32;
        let mut touching = 0;
        for (g, b) in grid_model
            .masses
            .force
            .iter()
            .zip(&brute_model.masses.force)
        {
            worst = worst.max((*g - *b).length() / (1.0 + b.length()));
            if b.length() > 0.0 {
                touching += 1;
            }
        }
        assert!(touching > n / 10, "the test has contacts ({touching})");
        (worst, grid.candidates)
    }

    #[test]
    fn grid_equals_brute_force_on_1k_random_particles_2d() {
        let (worst, candidates) = compare::<Vec2>(1000, 1.0);
        assert!(worst < 1e-5, "relative difference {worst}");
        assert!(
            candidates < 1000 * 999 / 10,
            "the grid prunes ({candidates} pairs tested)"
        );
    }

    #[test]
    fn grid_equals_brute_force_on_1k_random_particles_3d() {
        let (worst, _) = compare::<Vec3>(1000, 0.4);
        assert!(worst < 1e-5, "relative difference {worst}");
    }

    #[test]
    fn thread_count_does_not_change_the_bits() {
        let law = ContactLaw {
            stiffness: 1000.0,
            damping: 0.5,
        };
        let run = |par: Parallelism| {
            let mut m = random_model::<Vec2>(40_000, 6.0, 3);
            ContactGrid::new().apply(&mut m.masses, law, u32::MAX, None, &par);
            m.masses.force
        };
        let one = run(Parallelism::Sequential);
        let two = run(Parallelism::with_threads(2).unwrap());
        assert!(
            one.iter()
                .zip(&two)
                .all(|(a, b)| a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits))
        );
    }

    #[test]
    fn linked_masses_can_be_excluded() {
        let law = ContactLaw {
            stiffness: 1000.0,
            damping: 0.0,
        };
        let mut m = Model::<Vec2>::new();
        let a = m.add_particle(1.0, Vec2::ZERO, Vec2::ZERO).unwrap();
        let b = m
            .add_particle(1.0, Vec2::new(0.05, 0.0), Vec2::ZERO)
            .unwrap();
        m.masses.radius = vec![0.04, 0.04];
        m.add_link(a, b, crate::LinkLaw::damper(0.0)).unwrap();
        let ends = m.links.ends.clone();
        let inc = m.incidence().clone();
        let mut grid = ContactGrid::new();
        grid.apply(
            &mut m.masses,
            law,
            u32::MAX,
            Some((&inc, &ends)),
            &Parallelism::Sequential,
        );
        assert_eq!(m.masses.force, vec![Vec2::ZERO; 2]);
        grid.apply(&mut m.masses, law, u32::MAX, None, &Parallelism::Sequential);
        // Overlap 0.03: 30 N apart.
        assert!((m.masses.force[0] - Vec2::new(-30.0, 0.0)).length() < 1e-3);
        assert_eq!(m.masses.force[0], -m.masses.force[1]);
    }
}
