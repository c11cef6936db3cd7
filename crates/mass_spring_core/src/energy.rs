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

use crate::model::{Activity, MassTable, Model, State};
use crate::parallel::{MIN_PARALLEL_LEN, Parallelism, Shared};
use crate::team::share;
use crate::vector::Vector;

/// Interleaved partial sums of the per-step passes.
const SUMS: usize = 4;
/// Masses a block of the energy pass sums in f32 before adding them in f64.
pub(crate) const BLOCK: usize = 256;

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

    /// [`block_energy`] of the masses `range`.
    fn block_energy(&self, range: Range<usize>, g: V, mask: u32) -> (f32, f32) {
        let r = range.clone();
        block_energy(
            &self.state[range],
            &self.mass[r.clone()],
            &self.inv_mass[r.clone()],
            &self.groups[r],
            g,
            mask,
        )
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
        let rows = self.state.iter().zip(&self.force).zip(&self.mass);
        let rows = rows.zip(&self.inv_mass).zip(&self.groups);
        let mut sums = [0.0_f64; SUMS];
        for (i, ((((s, &f), &m), &w), &groups)) in rows.enumerate() {
            sums[i % SUMS] += f64::from(work_of(s, f, m, w, groups, g, mask, h));
        }
        // `work_sum`'s order.
        sums.iter().sum::<f64>() * f64::from(h)
    }
}

/// Masses a block sums side by side: mass `i` goes to sum `i % SIDE`, as the eight lanes of a
/// register hold them — eight 1D masses, four 2D, two `Vec3A` (one `Vec3`, which has no wide
/// loop) — so that the sums have one set of bits with the wide loop or without it.
const fn side_by_side<V>() -> usize {
    match core::mem::size_of::<V>() {
        4 => 8,
        8 => 4,
        16 => 2,
        _ => 1,
    }
}

/// The kinetic energy and gravity's potential of one block of masses (the rows of its `state`,
/// `mass`, `inv_mass` and `groups`), in f32 (the pass runs every step; f64 a term cost what the
/// kinetic energy alone used to): each coordinate's `v_c² (m / 2)` and `−(g_c x_c) m` summed in
/// [`side_by_side`] sums (eight lanes wide where AVX runs), the sums added in order, then the
/// coordinates. A fixed point's factors are `+0`, as is a mass's `m` outside gravity's groups.
fn block_energy<V: Vector>(
    state: &[State<V>],
    mass: &[f32],
    inv_mass: &[f32],
    groups: &[u32],
    g: V,
    mask: u32,
) -> (f32, f32) {
    let wide = cfg!(target_arch = "x86_64") && crate::wide::available();
    block_energy_lanes(state, mass, inv_mass, groups, g, mask, wide)
}

/// [`block_energy`], eight lanes wide where `wide` (and `V` has a wide loop) or a mass at a
/// time: the same bits.
fn block_energy_lanes<V: Vector>(
    state: &[State<V>],
    mass: &[f32],
    inv_mass: &[f32],
    groups: &[u32],
    g: V,
    mask: u32,
    wide: bool,
) -> (f32, f32) {
    let side = side_by_side::<V>();
    let (mut t, mut u) = ([V::ZERO; 8], [V::ZERO; 8]);
    let mut from = 0;
    #[cfg(target_arch = "x86_64")]
    {
        use core::any::TypeId;
        let v = TypeId::of::<V>();
        let types = [
            TypeId::of::<f32>(),
            TypeId::of::<glam::Vec2>(),
            TypeId::of::<glam::Vec3A>(),
        ];
        if wide && types.contains(&v) && crate::wide::available() {
            let n = state.len();
            assert!(mass.len() >= n && inv_mass.len() >= n && groups.len() >= n);
            // SAFETY: `V` is the type compared with (the rows and `g` reinterpreted as their
            // own type); AVX runs; the rows are as long as the states (checked). The lanes
            // are `side` values of `V` (32 bytes either way), read unaligned.
            unsafe {
                let (lanes, whole) = if v == TypeId::of::<f32>() {
                    let state = &*(core::ptr::from_ref(state) as *const [State<f32>]);
                    let g = core::mem::transmute_copy::<V, f32>(&g);
                    crate::wide::energy_1d(state, mass, inv_mass, groups, g, mask)
                } else if v == TypeId::of::<glam::Vec2>() {
                    let state = &*(core::ptr::from_ref(state) as *const [State<glam::Vec2>]);
                    let g = core::mem::transmute_copy::<V, glam::Vec2>(&g);
                    crate::wide::energy_2d(state, mass, inv_mass, groups, g, mask)
                } else {
                    let state = &*(core::ptr::from_ref(state) as *const [State<glam::Vec3A>]);
                    let g = core::mem::transmute_copy::<V, glam::Vec3A>(&g);
                    crate::wide::energy_3d(state, mass, inv_mass, groups, g, mask)
                };
                for j in 0..side {
                    t[j] = lanes[0].as_ptr().cast::<V>().add(j).read_unaligned();
                    u[j] = lanes[1].as_ptr().cast::<V>().add(j).read_unaligned();
                }
                from = whole;
            }
        }
    }
    let rows = state.iter().zip(mass).zip(inv_mass).zip(groups);
    // `from` is a multiple of `side`: mass `i` goes to sum `i % side`.
    for (i, (((s, &m), &w), &groups)) in rows.enumerate().skip(from) {
        // `m / 2` and `m`, or `+0` where the mass is fixed (or, for `U`, outside gravity's
        // groups), as factors: the wide loop's terms.
        let mobile = w > 0.0;
        let kinetic = if mobile { 0.5 * m } else { 0.0 };
        let potential = if mobile && groups & mask != 0 { m } else { 0.0 };
        t[i % side] += s.velocity.mul_each(s.velocity) * kinetic;
        u[i % side] -= g.mul_each(s.position) * potential;
    }
    let t = t[1..side].iter().fold(t[0], |a, &b| a + b);
    let u = u[1..side].iter().fold(u[0], |a, &b| a + b);
    (t.sum_coords(), u.sum_coords())
}

/// What the fused steps sum as they integrate, for the divergence watch
/// ([`Model::tally_motion_energy`]).
#[derive(Clone, Debug, Default)]
pub(crate) struct MotionTally<V> {
    /// Whether the fused steps sum the energy of motion.
    pub(crate) wanted: bool,
    /// The gravity whose potential they sum.
    pub(crate) gravity: Option<GravityField<V>>,
    /// What the last step summed, until taken.
    pub(crate) last: Option<MotionEnergy>,
    /// The region's sums, a block each.
    pub(crate) blocks: Vec<(f32, f32)>,
    /// Whether the fused steps find the work of the forces that start them
    /// ([`Model::tally_external_work`]).
    pub(crate) work_wanted: bool,
    /// Each mass's term of that work ([`work_of`]), found as its force is started.
    pub(crate) works: Vec<f32>,
    /// The work the last step found, until taken.
    pub(crate) last_work: Option<f64>,
}

/// The work terms ([`work_of`]) of masses whose forces were just started: `out[j]` that of
/// the masses' row `j` of `state`, `force`, `mass`, `inv_mass` and `groups` (as long as `out`).
#[allow(clippy::too_many_arguments)]
pub(crate) fn find_works<V: Vector>(
    out: &mut [f32],
    state: &[State<V>],
    force: &[V],
    mass: &[f32],
    inv_mass: &[f32],
    groups: &[u32],
    gravity: Option<GravityField<V>>,
    h: f32,
) {
    let wide = cfg!(target_arch = "x86_64") && crate::wide::available();
    find_works_lanes(out, state, force, mass, inv_mass, groups, gravity, h, wide);
}

/// [`find_works`], eight lanes wide where `wide` (and `V` has a wide loop) or a mass at a
/// time: the same bits.
#[allow(clippy::too_many_arguments)]
fn find_works_lanes<V: Vector>(
    out: &mut [f32],
    state: &[State<V>],
    force: &[V],
    mass: &[f32],
    inv_mass: &[f32],
    groups: &[u32],
    gravity: Option<GravityField<V>>,
    h: f32,
    wide: bool,
) {
    let (g, mask) = gravity.map_or((V::ZERO, 0), |g| (g.acceleration, g.groups));
    let n = out.len();
    let (state, force, mass) = (&state[..n], &force[..n], &mass[..n]);
    let (inv_mass, groups) = (&inv_mass[..n], &groups[..n]);
    let mut from = 0;
    #[cfg(target_arch = "x86_64")]
    {
        use core::any::TypeId;
        let v = TypeId::of::<V>();
        if wide && crate::wide::available() {
            // SAFETY: `V` is the type compared with (the rows and `g` reinterpreted as their
            // own type); AVX runs; the rows are `n` long (sliced above).
            unsafe {
                if v == TypeId::of::<f32>() {
                    let state = &*(core::ptr::from_ref(state) as *const [State<f32>]);
                    let force = &*(core::ptr::from_ref(force) as *const [f32]);
                    let g = (core::mem::transmute_copy::<V, f32>(&g), mask);
                    from = crate::wide::works_1d(out, state, force, mass, inv_mass, groups, g, h);
                } else if v == TypeId::of::<glam::Vec2>() {
                    let state = &*(core::ptr::from_ref(state) as *const [State<glam::Vec2>]);
                    let force = &*(core::ptr::from_ref(force) as *const [glam::Vec2]);
                    let g = (core::mem::transmute_copy::<V, glam::Vec2>(&g), mask);
                    from = crate::wide::works_2d(out, state, force, mass, inv_mass, groups, g, h);
                } else if v == TypeId::of::<glam::Vec3A>() {
                    let state = &*(core::ptr::from_ref(state) as *const [State<glam::Vec3A>]);
                    let force = &*(core::ptr::from_ref(force) as *const [glam::Vec3A]);
                    let g = (core::mem::transmute_copy::<V, glam::Vec3A>(&g), mask);
                    from = crate::wide::works_3d(out, state, force, mass, inv_mass, groups, g, h);
                }
            }
        }
    }
    for (j, out) in out.iter_mut().enumerate().skip(from) {
        *out = work_of(
            &state[j],
            force[j],
            mass[j],
            inv_mass[j],
            groups[j],
            g,
            mask,
            h,
        );
    }
}

/// The energy of motion summed block by block while a step makes its masses final, each block
/// while it is still in the cache: [`MassTable::motion_energy`]'s blocks, added in its order,
/// so its bits.
pub(crate) struct BlockTally<'a, V> {
    mass: &'a [f32],
    inv_mass: &'a [f32],
    groups: &'a [u32],
    g: V,
    mask: u32,
    /// The masses below this are summed.
    summed: usize,
    energy: MotionEnergy,
}

impl<'a, V: Vector> BlockTally<'a, V> {
    /// A tally of the masses of `mass`, `inv_mass` and `groups` (a whole table's) under
    /// `gravity`.
    pub(crate) fn new(
        mass: &'a [f32],
        inv_mass: &'a [f32],
        groups: &'a [u32],
        gravity: Option<GravityField<V>>,
    ) -> Self {
        let (g, mask) = gravity.map_or((V::ZERO, 0), |g| (g.acceleration, g.groups));
        BlockTally {
            mass,
            inv_mass,
            groups,
            g,
            mask,
            summed: 0,
            energy: MotionEnergy::default(),
        }
    }

    /// Adds the blocks below `settled` not summed yet: the whole ones, and the last (shorter)
    /// block once `settled` is the table's end. `state` is the whole table's.
    pub(crate) fn reach(&mut self, state: &[State<V>], settled: usize) {
        let n = self.mass.len();
        while self.summed < n && (self.summed + BLOCK <= settled || settled == n) {
            let (t, u) = self.block(state, self.summed / BLOCK);
            self.energy.kinetic += f64::from(t);
            self.energy.gravity_potential += f64::from(u);
            self.summed += BLOCK;
        }
    }

    /// The sums of block `b` of `state` (the whole table's).
    pub(crate) fn block(&self, state: &[State<V>], b: usize) -> (f32, f32) {
        let range = b * BLOCK..((b + 1) * BLOCK).min(self.mass.len());
        let r = range.clone();
        block_energy(
            &state[range],
            &self.mass[r.clone()],
            &self.inv_mass[r.clone()],
            &self.groups[r],
            self.g,
            self.mask,
        )
    }

    /// The energy summed so far.
    pub(crate) fn energy(&self) -> MotionEnergy {
        self.energy
    }
}

/// `F·(v + h F / 2m)` of the force `f` on a mass at `s` ([`MassTable::external_work`]'s term,
/// before its factor `h`): gravity's part (`g m`, where its groups `mask` meet the mass's)
/// left out; `+0` for a fixed point.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn work_of<V: Vector>(
    s: &State<V>,
    f: V,
    m: f32,
    w: f32,
    groups: u32,
    g: V,
    mask: u32,
    h: f32,
) -> f32 {
    if w <= 0.0 {
        return 0.0;
    }
    let f = if groups & mask != 0 { f - g * m } else { f };
    f.dot(s.velocity + f * (0.5 * h * w))
}

/// The masses' [`work_of`] in mass order, summed in f64 (interleaved sums, as they cost less
/// than one chain), times `h`: one set of bits wherever the terms were found.
pub(crate) fn work_sum(works: &[f32], h: f32) -> f64 {
    let mut sums = [0.0_f64; SUMS];
    // Term `i` to sum `i % SUMS`, the sums in registers.
    let mut chunks = works.chunks_exact(SUMS);
    for chunk in &mut chunks {
        for (sum, &work) in sums.iter_mut().zip(chunk) {
            *sum += f64::from(work);
        }
    }
    for (sum, &work) in sums.iter_mut().zip(chunks.remainder()) {
        *sum += f64::from(work);
    }
    sums.iter().sum::<f64>() * f64::from(h)
}

/// The blocks' f32 sums of the energy pass, added in f64 in their order.
pub(crate) fn sum_blocks(blocks: impl Iterator<Item = (f32, f32)>) -> MotionEnergy {
    let mut e = MotionEnergy::default();
    for (t, u) in blocks {
        e.kinetic += f64::from(t);
        e.gravity_potential += f64::from(u);
    }
    e
}

impl<V: Vector> Model<V> {
    /// Makes every fused step ([`Model::step_fused`]: one sweep, or one region on threads) sum
    /// the energy of motion under `gravity` as it integrates, each block of masses while it is
    /// still in the cache: the divergence watch's sum without a pass over the masses of its
    /// own ([`Model::take_step_motion_energy`]).
    pub fn tally_motion_energy(&mut self, gravity: Option<GravityField<V>>) {
        self.tally.wanted = true;
        self.tally.gravity = gravity;
    }

    /// Makes the fused steps, while `wanted`, find the work of the forces that start them —
    /// the macro-links' and external forces' (wind, drag, the ground), gravity's left out:
    /// [`MassTable::external_work`] before the links add theirs, with its bits — each mass's
    /// term as its force is started, for [`Model::take_step_external_work`].
    pub fn tally_external_work(&mut self, wanted: bool) {
        self.tally.work_wanted = wanted;
    }

    /// The work [`Model::tally_external_work`] asked of the last step, under the gravity of
    /// [`Model::tally_motion_energy`], when that step was fused; `None` otherwise, or once taken.
    pub fn take_step_external_work(&mut self) -> Option<f64> {
        self.tally.last_work.take()
    }

    /// Stops what [`Model::tally_motion_energy`] started.
    pub fn stop_tallying_motion_energy(&mut self) {
        self.tally = MotionTally::default();
    }

    /// [`MassTable::motion_energy`] of the state the last step left, with its bits, when that
    /// step was fused and summed it ([`Model::tally_motion_energy`]); `None` otherwise, or
    /// once taken.
    pub fn take_step_motion_energy(&mut self) -> Option<MotionEnergy> {
        self.tally.last.take()
    }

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
    use super::{GravityField, block_energy, block_energy_lanes, find_works_lanes};
    use crate::law::LinkLaw;
    use crate::model::Model;
    use crate::model::State;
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

    /// The energy a fused step tallies as it integrates — in one sweep, and in one region on
    /// two and three threads and on a team that runs its members one after the other, the
    /// second first — is the pass's after the step, bits and all, step after step while the
    /// shares' bounds move: a rope of 41,003 masses (its last block short, the bounds of three
    /// equal shares inside blocks), some fixed, some outside gravity's groups, in 1D, 2D and
    /// 3D.
    fn the_tally_gives_the_pass_bits<V: crate::vector::Vector>() {
        use crate::integrator::Integrator;
        use crate::macro_links::{MassField, set_forces_to_field};
        use crate::parallel::Parallelism;
        use crate::team::Team;
        use glam::Vec3;
        let n = 41_003_u32;
        let build = || {
            let mut m = Model::<V>::new();
            for i in 0..n {
                let f = i as f32;
                let x = V::from_vec3(Vec3::new(0.01 * f, f.sin(), f.cos()));
                let v = V::from_vec3(Vec3::new((0.37 * f).sin(), (0.11 * f).cos(), 0.3));
                if i % 97 == 0 {
                    m.add_fixed(x).unwrap();
                } else {
                    m.add_particle(0.5 + (i % 7) as f32, x, v).unwrap();
                }
                if i % 5 == 0 {
                    m.masses.groups[i as usize] = 2;
                }
            }
            for i in 0..n - 1 {
                m.add_link(i, i + 1, LinkLaw::spring_damper(50.0, 0.02, 0.01))
                    .unwrap();
            }
            m
        };
        // Along the rope too: 1D keeps its `x`.
        let g = V::from_vec3(Vec3::new(-3.0, -9.81, 0.0));
        let gravity = Some(GravityField {
            acceleration: g,
            groups: 1,
        });
        // Drag too, whose work the steps find as they start the forces.
        let field = MassField {
            drag: Some((0.3, u32::MAX)),
            ..MassField::gravity(Some((g, 1)))
        };
        let bits = |e: super::MotionEnergy| (e.kinetic.to_bits(), e.gravity_potential.to_bits());
        let serial = Parallelism::Team(std::sync::Arc::new(Team::serial_reversed(2)));
        for par in [
            Parallelism::Sequential,
            Parallelism::with_threads(2).unwrap(),
            Parallelism::with_threads(3).unwrap(),
            serial,
        ] {
            let mut m = build();
            m.tally_motion_energy(gravity);
            for step in 0..40 {
                // Work asked of every other step; the pass's, from the forces drag and gravity
                // start the step at.
                let work = step % 2 == 0;
                m.tally_external_work(work);
                let mut started = m.masses.clone();
                set_forces_to_field(&mut started, &field, &Parallelism::Sequential);
                let expected = started.external_work(1e-3, gravity);
                let fused = m.step_fused(1e-3, Integrator::LeapFrog, &par, &field);
                assert_eq!(fused, Some(true), "{par:?}: the step was not fused");
                let tallied = m.take_step_motion_energy().expect("tallied");
                let pass = m.masses.motion_energy(gravity);
                assert_eq!(bits(tallied), bits(pass), "{par:?}, step {step}");
                assert!(pass.kinetic > 1_000.0 && pass.gravity_potential != 0.0);
                assert_eq!(m.take_step_motion_energy(), None, "taken once");
                let found = m.take_step_external_work();
                if work {
                    let found = found.expect("the work asked");
                    assert_eq!(found.to_bits(), expected.to_bits(), "{par:?}, step {step}");
                    // Drag takes about −h c Σ v² over the mobile masses (c = 0.3).
                    let v2: f64 = (0..started.len())
                        .filter(|&i| started.inv_mass[i] > 0.0)
                        .map(|i| f64::from(started.state[i].velocity.length_squared()))
                        .sum();
                    let drag = -1e-3 * 0.3 * v2;
                    assert!((found / drag - 1.0).abs() < 0.01, "{found} {drag}");
                } else {
                    assert_eq!(found, None);
                }
            }
            // A step that is not fused tallies nothing, and leaves nothing of the step before.
            m.tally_external_work(true);
            m.step_fused(1e-3, Integrator::LeapFrog, &par, &field);
            m.step_fused(1e-3, Integrator::Rk4, &par, &field);
            assert_eq!(m.take_step_motion_energy(), None);
            assert_eq!(m.take_step_external_work(), None);
            m.stop_tallying_motion_energy();
            m.step_fused(1e-3, Integrator::LeapFrog, &par, &field);
            assert_eq!(m.take_step_motion_energy(), None);
        }
    }

    /// 253 masses' rows (no multiple of a register) from a seeded source: states and forces
    /// at random, every 11th a fixed point, every 3rd in group 2 (outside gravity's group 1).
    struct Rows<V> {
        state: Vec<State<V>>,
        force: Vec<V>,
        mass: Vec<f32>,
        inv_mass: Vec<f32>,
        groups: Vec<u32>,
    }

    fn rows<V: crate::vector::Vector>(mut seed: u32) -> Rows<V> {
        let n = 253;
        let mut r = || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / (1 << 24) as f32 - 0.5
        };
        let mut pick = || V::from_vec3(glam::Vec3::new(r(), r(), r()));
        let state = (0..n)
            .map(|_| State {
                position: pick() * 10.0,
                velocity: pick() * 3.0,
            })
            .collect();
        let force = (0..n).map(|_| pick() * 50.0).collect();
        let mass: Vec<f32> = (0..n)
            .map(|i| {
                if i % 11 == 0 {
                    f32::INFINITY
                } else {
                    0.5 + (i % 5) as f32
                }
            })
            .collect();
        let inv_mass = mass.iter().map(|m| 1.0 / m).collect();
        let groups = (0..n).map(|i| if i % 3 == 0 { 2 } else { 1 }).collect();
        Rows {
            state,
            force,
            mass,
            inv_mass,
            groups,
        }
    }

    /// A block's sums eight lanes wide are those a mass at a time, bits and all, and the
    /// energy `Σ m v² / 2`, `−Σ m g·x` within f32's rounding: fixed points, masses outside
    /// gravity's groups, a block's length that is no multiple of a register.
    fn a_block_sums_one_bits_wide_or_not<V: crate::vector::Vector>() {
        use glam::Vec3;
        let Rows {
            state,
            mass,
            inv_mass,
            groups,
            ..
        } = rows::<V>(7);
        let n = state.len();
        let g = V::from_vec3(Vec3::new(-3.0, -9.81, 1.0));
        let sums = |wide| {
            let (t, u) = block_energy_lanes(&state, &mass, &inv_mass, &groups, g, 1, wide);
            (t.to_bits(), u.to_bits())
        };
        assert_eq!(sums(true), sums(false));
        let (t, u) = block_energy(&state, &mass, &inv_mass, &groups, g, 1);
        let mobile = (0..n).filter(|&i| inv_mass[i] > 0.0);
        let (mut kinetic, mut potential) = (0.0_f64, 0.0_f64);
        for i in mobile {
            let m = f64::from(mass[i]);
            kinetic += 0.5 * m * f64::from(state[i].velocity.length_squared());
            if groups[i] == 1 {
                potential -= m * f64::from(g.dot(state[i].position));
            }
        }
        assert!(
            (f64::from(t) - kinetic).abs() < 1e-5 * kinetic,
            "{t} {kinetic}"
        );
        assert!(
            (f64::from(u) - potential).abs() < 1e-4 * potential.abs(),
            "{u} {potential}"
        );
    }

    /// The work terms eight lanes wide are those a mass at a time, bits and all, and each is
    /// `F'·(v + h F' / 2m)` within f32's rounding (`F' = F − m g` where gravity acts, `0` for a
    /// fixed point): masses outside gravity's groups, a length that is no multiple of a
    /// register.
    fn the_work_terms_have_one_bits_wide_or_not<V: crate::vector::Vector>() {
        use glam::Vec3;
        let Rows {
            state,
            force,
            mass,
            inv_mass,
            groups,
        } = rows::<V>(3);
        let n = state.len();
        let g = V::from_vec3(Vec3::new(-3.0, -9.81, 1.0));
        let gravity = Some(GravityField {
            acceleration: g,
            groups: 1,
        });
        let h = 0.01;
        let works = |wide| {
            let mut out = vec![f32::NAN; n];
            let rows = (&state, &force, &mass, &inv_mass, &groups);
            find_works_lanes(
                &mut out, rows.0, rows.1, rows.2, rows.3, rows.4, gravity, h, wide,
            );
            out
        };
        let (wide, one) = (works(true), works(false));
        let bits = |w: &[f32]| w.iter().map(|w| w.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&wide), bits(&one));
        for i in 0..n {
            let expected = if inv_mass[i] > 0.0 {
                let f = if groups[i] == 1 {
                    force[i] - g * mass[i]
                } else {
                    force[i]
                };
                let v = state[i].velocity + f * (0.5 * h * inv_mass[i]);
                f64::from(f.dot(v))
            } else {
                0.0
            };
            assert!((f64::from(one[i]) - expected).abs() <= 1e-4 * expected.abs().max(1.0));
        }
        assert!(one.iter().filter(|w| **w != 0.0).count() > n * 8 / 10);
    }

    #[test]
    fn the_work_terms_have_one_bits_wide_or_not_in_every_dimension() {
        the_work_terms_have_one_bits_wide_or_not::<f32>();
        the_work_terms_have_one_bits_wide_or_not::<glam::Vec2>();
        the_work_terms_have_one_bits_wide_or_not::<glam::Vec3>();
        the_work_terms_have_one_bits_wide_or_not::<glam::Vec3A>();
    }

    #[test]
    fn a_block_sums_one_bits_wide_or_not_in_every_dimension() {
        a_block_sums_one_bits_wide_or_not::<f32>();
        a_block_sums_one_bits_wide_or_not::<glam::Vec2>();
        a_block_sums_one_bits_wide_or_not::<glam::Vec3>();
        a_block_sums_one_bits_wide_or_not::<glam::Vec3A>();
    }

    #[test]
    fn the_tally_gives_the_pass_bits_in_every_dimension() {
        the_tally_gives_the_pass_bits::<f32>();
        the_tally_gives_the_pass_bits::<glam::Vec2>();
        the_tally_gives_the_pass_bits::<glam::Vec3A>();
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
