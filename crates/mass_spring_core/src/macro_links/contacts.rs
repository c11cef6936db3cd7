//! Inter-particle contacts: the course notes' fully connected conditional link — every pair of masses
//! with a radius interacts through a spring-damper of rest length `r_i + r_j` while
//! `d < r_i + r_j` — made `O(n)` by a uniform grid stored as a spatial hash.
//!
//! The grid's cells are `2 r_max` wide, so a pair in contact always lies in neighbouring cells.
//! Masses are counting-sorted by hashed cell; each mass then gathers the forces of the masses in
//! its own and neighbouring cells, in a fixed order: the result does not depend on the thread
//! count, and equals the brute-force `O(n²)` sum up to float reassociation.

use crate::macro_links::exclusion::Exclusion;
use crate::model::MassTable;
use crate::parallel::Parallelism;
use crate::vector::Vector;

/// The contact law: a spring-damper of rest length `r_i + r_j`, acting while `d < r_i + r_j`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactLaw {
    /// `k`, N/m.
    pub stiffness: f32,
    /// `z`, N·s/m, on the full relative velocity (as the course notes' spring-damper).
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

/// `x.floor() as i32` without the library call `floor` is on x86-64 without SSE4.1 (5 % of a
/// cloth's contact pass): truncation, one less for negative non-integers. Saturates as `as`
/// does (NaN gives 0).
#[inline]
fn floor_to_i32(x: f32) -> i32 {
    let t = x as i32;
    t.saturating_sub(i32::from(x < t as f32))
}

/// True when `i` takes part in contacts: it has a radius and is in the groups.
#[inline]
fn takes_part<V: Vector>(masses: &MassTable<V>, i: usize, mask: u32) -> bool {
    masses.radius[i] > 0.0 && masses.groups[i] & mask != 0
}

/// The contact grid, kept between steps so that its tables are reused.
///
/// Participants (masses with a radius, in the groups) are counting-sorted by cell and copied in
/// that order, so that neighbours are close in memory. Cells are keyed densely (row-major over
/// the bounding box, one empty cell of padding around it) when the box has at most 32 cells per
/// participant, plus a few thousand (a cloth, a sheet across a 3D box, stays dense: twice as fast
/// as the hash for the `drape` scene); a scattered set falls back to a spatial hash. In the dense case the three
/// cells of a row are one contiguous range of the sorted arrays.
#[derive(Clone, Debug, Default)]
pub struct ContactGrid {
    /// Mass index of each participant, in cell order.
    sorted: Vec<u32>,
    /// Per participant in cell order: position, velocity, radius, cell.
    pos: Vec<[f32; 3]>,
    vel: Vec<[f32; 3]>,
    rad: Vec<f32>,
    cell: Vec<[i32; 3]>,
    key: Vec<u32>,
    /// Cell (or bucket) `c` holds sorted participants `start[c]..start[c + 1]`.
    start: Vec<u32>,
    /// Force gathered by each participant, in cell order, and the pairs it tested.
    acc: Vec<([f32; 3], u32)>,
    /// Pairs tested at the last call (candidates in neighbouring cells), for benchmarks.
    pub candidates: u64,
}

/// How cells map to keys.
#[derive(Clone, Copy)]
enum Keys {
    /// Row-major over the padded bounding box `lo - 1 ..= hi + 1`.
    Dense { lo: [i32; 3], stride: [i64; 3] },
    /// A hash into `mask + 1` buckets.
    Hashed { mask: usize },
}

impl Keys {
    #[inline]
    fn of(self, c: [i32; 3]) -> usize {
        match self {
            Keys::Dense { lo, stride } => {
                let k: i64 = (0..3)
                    .map(|d| i64::from(c[d] - lo[d] + 1) * stride[d])
                    .sum();
                k as usize
            }
            Keys::Hashed { mask } => {
                let h = (c[0] as u32).wrapping_mul(73_856_093)
                    ^ (c[1] as u32).wrapping_mul(19_349_663)
                    ^ (c[2] as u32).wrapping_mul(83_492_791);
                h as usize & mask
            }
        }
    }
}

impl ContactGrid {
    /// An empty grid.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds the contact forces to every mobile mass with a radius in `mask`. With `exclude`,
    /// the pairs it lists do not touch (masses joined by a link, or by a chain of `k` links:
    /// [`Exclusion::within_links`]).
    pub fn apply<V: Vector>(
        &mut self,
        masses: &mut MassTable<V>,
        law: ContactLaw,
        mask: u32,
        exclude: Option<&Exclusion>,
        par: &Parallelism,
    ) {
        let n = masses.len();
        self.candidates = 0;
        let mut r_max = 0.0_f32;
        let mut count = 0usize;
        for i in 0..n {
            if takes_part(masses, i, mask) {
                r_max = r_max.max(masses.radius[i]);
                count += 1;
            }
        }
        if count < 2 || !r_max.is_finite() {
            return;
        }
        // Any pair in contact is closer than 2 r_max: it lies in neighbouring cells.
        let inv_cell = 1.0 / (2.0 * r_max);
        let cell_of = |x: V| {
            let mut c = [0i32; 3];
            for (d, cd) in c.iter_mut().enumerate().take(V::DIM) {
                // `as` saturates: far-away masses share the extreme cells, still correct.
                *cd = floor_to_i32(x.coord(d) * inv_cell).clamp(-(1 << 28), 1 << 28);
            }
            c
        };
        let (mut lo, mut hi) = ([i32::MAX; 3], [i32::MIN; 3]);
        for i in 0..n {
            if takes_part(masses, i, mask) {
                let c = cell_of(masses.state[i].position);
                for d in 0..3 {
                    lo[d] = lo[d].min(c[d]);
                    hi[d] = hi[d].max(c[d]);
                }
            }
        }
        let ext: [i64; 3] = core::array::from_fn(|d| i64::from(hi[d]) - i64::from(lo[d]) + 3);
        let cells = ext[0].saturating_mul(ext[1]).saturating_mul(ext[2]);
        let keys = if cells <= 32 * count as i64 + 4096 {
            Keys::Dense {
                lo,
                stride: [1, ext[0], ext[0] * ext[1]],
            }
        } else {
            Keys::Hashed {
                mask: (count * 2).next_power_of_two() - 1,
            }
        };
        let buckets = match keys {
            Keys::Dense { .. } => cells as usize,
            Keys::Hashed { mask } => mask + 1,
        };

        // Counting sort by key (stable: mass order within a cell).
        self.key.clear();
        self.start.clear();
        self.start.resize(buckets + 1, 0);
        let mut members = Vec::with_capacity(count);
        for i in 0..n {
            if takes_part(masses, i, mask) {
                let k = keys.of(cell_of(masses.state[i].position));
                self.key.push(k as u32);
                self.start[k + 1] += 1;
                members.push(i as u32);
            }
        }
        for b in 0..buckets {
            self.start[b + 1] += self.start[b];
        }
        self.sorted.resize(count, 0);
        let mut fill = self.start.clone();
        for (&i, &k) in members.iter().zip(&self.key) {
            self.sorted[fill[k as usize] as usize] = i;
            fill[k as usize] += 1;
        }
        let at = |i: u32| {
            let s = masses.state[i as usize];
            (
                s.position.to_vec3().to_array(),
                s.velocity.to_vec3().to_array(),
            )
        };
        self.pos.clear();
        self.vel.clear();
        self.rad.clear();
        self.cell.clear();
        for &i in &self.sorted {
            let (p, v) = at(i);
            self.pos.push(p);
            self.vel.push(v);
            self.rad.push(masses.radius[i as usize]);
            self.cell.push(cell_of(masses.state[i as usize].position));
        }

        // Gather, in cell order: each participant sums its neighbours' forces, row by row.
        self.acc.clear();
        self.acc.resize(count, ([0.0; 3], 0));
        let (sorted, pos, vel, rad, cell, start) = (
            &self.sorted,
            &self.pos,
            &self.vel,
            &self.rad,
            &self.cell,
            &self.start,
        );
        let inv_mass = &masses.inv_mass;
        let span = |d: usize| if d < V::DIM { -1..=1 } else { 0..=0 };
        let vec = |a: [f32; 3]| V::from_vec3(a.into());
        par.for_each(&mut self.acc, |k, out| {
            let i = sorted[k];
            if inv_mass[i as usize] <= 0.0 {
                return;
            }
            let (xi, vi, ri, ci) = (vec(pos[k]), vec(vel[k]), rad[k], cell[k]);
            let mut acc = V::ZERO;
            let mut local = 0u32;
            let mut visit = |range: core::ops::Range<usize>, check: Option<[i32; 3]>| {
                for m in range {
                    if m == k || check.is_some_and(|c| cell[m] != c) {
                        continue;
                    }
                    local += 1;
                    let Some(f) = law.force(xi, vi, ri, vec(pos[m]), vec(vel[m]), rad[m]) else {
                        continue;
                    };
                    if let Some(exclusion) = exclude
                        && exclusion.excludes(i as usize, sorted[m])
                    {
                        continue;
                    }
                    acc += f;
                }
            };
            for oz in span(2) {
                for oy in span(1) {
                    match keys {
                        Keys::Dense { .. } => {
                            // Cells x-1, x, x+1 of this row are consecutive keys.
                            let row = keys.of([ci[0], ci[1] + oy, ci[2] + oz]);
                            visit(start[row - 1] as usize..start[row + 2] as usize, None);
                        }
                        Keys::Hashed { .. } => {
                            for ox in span(0) {
                                let c = [ci[0] + ox, ci[1] + oy, ci[2] + oz];
                                let b = keys.of(c);
                                // Another cell may share the bucket: check it.
                                visit(start[b] as usize..start[b + 1] as usize, Some(c));
                            }
                        }
                    }
                }
            }
            *out = (acc.to_vec3().to_array(), local);
        });
        self.candidates = 0;
        for (&i, &(f, tested)) in self.sorted.iter().zip(&self.acc) {
            masses.force[i as usize] += vec(f);
            self.candidates += u64::from(tested);
        }
    }
}

/// The same forces by testing every pair (`O(n²)`): the reference the grid is checked against.
pub fn brute_force_contacts<V: Vector>(
    masses: &mut MassTable<V>,
    law: ContactLaw,
    mask: u32,
    exclude: Option<&Exclusion>,
    par: &Parallelism,
) {
    let n = masses.len();
    let parts: Vec<u32> = (0..n as u32)
        .filter(|&i| takes_part(masses, i as usize, mask))
        .collect();
    let (state, radius, inv_mass) = (&masses.state, &masses.radius, &masses.inv_mass);
    par.for_each(&mut masses.force, |i, f| {
        if inv_mass[i] <= 0.0 || parts.binary_search(&(i as u32)).is_err() {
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
            ) && !exclude.is_some_and(|x| x.excludes(i, j))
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

    fn compare<V: Vector>(n: usize, side: f32, outlier: bool) -> (f32, u64) {
        let law = ContactLaw {
            stiffness: 1000.0,
            damping: 0.5,
        };
        let mut grid_model = random_model::<V>(n, side, 7);
        if outlier {
            // A far-away mass makes the bounding box too sparse for dense keys: the hash path.
            let far = V::from_vec3(Vec3::splat(1e5));
            let i = grid_model.add_particle(1.0, far, V::ZERO).unwrap() as usize;
            grid_model.masses.radius[i] = 0.01;
        }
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
        for outlier in [false, true] {
            let (worst, candidates) = compare::<Vec2>(1000, 1.0, outlier);
            assert!(worst < 1e-5, "relative difference {worst}");
            assert!(
                candidates < 1000 * 999 / 10,
                "the grid prunes ({candidates} pairs tested)"
            );
        }
    }

    #[test]
    fn grid_equals_brute_force_on_1k_random_particles_3d() {
        for outlier in [false, true] {
            let (worst, _) = compare::<Vec3>(1000, 0.4, outlier);
            assert!(worst < 1e-5, "relative difference {worst}");
        }
    }

    #[test]
    fn fast_floor_is_floor() {
        for x in [
            -2.5_f32,
            -2.0,
            -1e-7,
            0.0,
            0.3,
            1.0,
            7.9,
            3e9,
            -3e9,
            f32::NAN,
        ] {
            assert_eq!(floor_to_i32(x), x.floor() as i32, "{x}");
        }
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
        let exclusion = Exclusion::within_links(2, m.links.ends(), 1);
        let mut grid = ContactGrid::new();
        grid.apply(
            &mut m.masses,
            law,
            u32::MAX,
            Some(&exclusion),
            &Parallelism::Sequential,
        );
        assert_eq!(m.masses.force, vec![Vec2::ZERO; 2]);
        grid.apply(&mut m.masses, law, u32::MAX, None, &Parallelism::Sequential);
        // Overlap 0.03: 30 N apart.
        assert!((m.masses.force[0] - Vec2::new(-30.0, 0.0)).length() < 1e-3);
        assert_eq!(m.masses.force[0], -m.masses.force[1]);
    }
}
