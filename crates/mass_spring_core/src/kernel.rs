//! The link stage's kernels: a scene pays only for the laws it uses.
//!
//! Links are taken in groups of [`LANES`], in link order. At compile time (the first step after
//! the table changed) each group is classified: a group of four *plain spring-dampers* — Hooke
//! elastic part, always active (rupture links too, until they break) — runs the specialised
//! kernel [`plain_group`]: its
//! stiffnesses, rest lengths and viscosities in arrays of their own (12 bytes a link instead of
//! a 24-byte law and an 8-byte condition), no law dispatch, no activity test, no force recorded,
//! and the four square roots and divisions in one SIMD operation ([`crate::lanes`]). Any other
//! group runs each link's general law.
//!
//! Where the states are `Vec3A`, `Vec2` or `f32` and the processor has AVX, stretches of plain groups
//! run eight links at a time instead ([`crate::wide`], detected at run time), with the same bits.
//!
//! The plain kernel computes, link by link, exactly the operations of
//! [`crate::LinkLaw::force`] (`Δ · (k (d − l0) / d) + z Δv`, viscous force alone when `d = 0`), and
//! groups keep the link order, so the bits are those of the general path: which kernel ran never
//! shows in the result.

use crate::lanes::{LANES, tension_over_length};
use crate::law::{Elastic, LinkLaw};
use crate::model::{Activity, BreakThresholds, LinkTable, State, near_limit_squared};
use crate::shares::Shares;
use crate::vector::Vector;

/// The links' classification into groups and the plain groups' parameters, derived from the
/// link table and rebuilt when it changes.
#[derive(Clone, Debug, Default)]
pub(crate) struct LinkPlan {
    /// Whether group `g` (links `LANES g .. LANES g + LANES`) is four plain spring-dampers.
    plain: Vec<bool>,
    /// Per rupture entry `i` ([`LinkTable::ruptures`]): whether entries `i .. i + 8` are eight
    /// consecutive links, none broken, that break by distance alone (a limit ≥ 0, no finite
    /// force limit): `Model::break_links` then prefilters their decisions eight at a time.
    pub(crate) rupture_octet: Vec<bool>,
    /// Per rupture entry: its prefilter's squared length (`model::near_limit_squared`).
    pub(crate) rupture_near: Vec<f32>,
    /// The rupture links that may break by force (a finite force limit), in link order: the
    /// only links whose forces are recorded apart.
    pub(crate) force_limited: Vec<u32>,
    /// Per group `g`: how many plain groups follow each other from `g` on (`g` itself
    /// included), so that a stretch of octets is found without walking its flags.
    plain_from: Vec<u32>,
    /// `k` of each link (read for plain groups only).
    stiffness: Vec<f32>,
    /// `l0` of each link.
    rest_length: Vec<f32>,
    /// `z` of each link.
    damping: Vec<f32>,
    /// One past the largest mass index any link names.
    mass_bound: usize,
    /// The masses and links each of several threads owns (see [`crate::shares`]).
    pub(crate) shares: Option<Shares>,
    /// The last plan's bounds, for this one's split to start from.
    pub(crate) kept_bounds: Option<Vec<usize>>,
    /// True: the split stays equal instead of following the members' speeds (the baseline of
    /// `benches/step.rs`).
    pub(crate) equal_shares: bool,
    /// True: a 3D region copies the state's columns for its runs, as the sweep does, instead
    /// of reading the runs from the state's rows (the baseline of `benches/step.rs`).
    pub(crate) region_columns: bool,
    /// The one-thread sweep's frontiers ([`crate::sweep`]), built at its first step.
    pub(crate) frontiers: Option<crate::sweep::Frontiers>,
    /// False when the table changed since the plan was built.
    built: bool,
    /// True when pairs of plain groups run through the eight-lane kernel
    /// ([`scatter_octets`]: `Vec3A`, `Vec2` or `f32` states on a processor with AVX).
    pub(crate) octets: bool,
    /// Per group `g`: what the eight-lane kernel reads of links `4g .. 4g + 8` before their
    /// states ([`OctetHead`]).
    pub(crate) heads: Vec<OctetHead>,
    /// The `[k, z]` that all eight links of an octet share, for the heads that name one.
    pub(crate) shared_parameters: Vec<[f32; 2]>,
    /// How many octets are runs, counted as the eight-lane kernel takes them (an octet starts
    /// at every other group of a stretch).
    run_octets: usize,
}

impl LinkPlan {
    /// Whether the runs are worth the state's columns for `masses` masses (the eight-lane
    /// kernel runs for `Vec3A`, and there is a run of eight links for every four masses at
    /// least): a sweep in chunks then keeps them, copying every state once a step. A cloth in
    /// runs has one for every two masses; in 2D its columns pay, in 3D its sweep now runs its
    /// links in one pass from the rows instead (`sweep::DENSE_LINKS_PER_MASS`); a rope, one
    /// for every eight, loses what the copy costs (×1.03–1.3, `benches/step.rs`).
    pub(crate) fn reads_columns<V: Vector>(&self, masses: usize) -> bool {
        self.octets && V::DIM >= 2 && 4 * self.run_octets >= masses.max(1)
    }

    /// Marks the plan for a rebuild before the next link stage.
    pub(crate) fn invalidate(&mut self) {
        self.built = false;
    }

    /// Whether group `g` is plain.
    #[inline]
    pub(crate) fn is_plain(&self, g: usize) -> bool {
        self.plain[g]
    }

    /// True when every link end indexes a table of `masses` masses: what the kernels' unchecked
    /// reads and writes require.
    #[inline]
    pub(crate) fn fits(&self, masses: usize) -> bool {
        self.mass_bound <= masses
    }

    /// Bytes of the plan's own tables.
    pub(crate) fn bytes(&self) -> usize {
        let groups = self.plain.len() + core::mem::size_of_val(self.heads.as_slice());
        let parameters = self.stiffness.len()
            + self.rest_length.len()
            + self.damping.len()
            + 2 * self.shared_parameters.len();
        let ruptures =
            self.rupture_octet.len() + 4 * (self.rupture_near.len() + self.force_limited.len());
        groups + 4 * (parameters + self.plain_from.len()) + ruptures
    }

    /// Number of plain links (for reports and benchmarks).
    pub(crate) fn plain_links(&self) -> usize {
        self.plain.iter().filter(|&&p| p).count() * LANES
    }
}

/// What the eight-lane kernel reads of the links `4g .. 4g + 8` before their states, in 12
/// bytes: the ends of the first, whether the eight are a run or a chain, and where their `k`
/// and `z` are when all eight share them. A cloth's or a rope's octets are nearly all runs of
/// one material, so that the kernel streams 7 bytes a link from memory (the head and `l0`)
/// instead of 20 (ends, `k`, `l0`, `z`): ×0.9 on the 316² cloth (`docs/perf/`). Rest lengths
/// are rarely the same to the bit (a cloth's are computed from its positions) and stay each
/// link's; so do the ends of the octets that are not runs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C)]
pub(crate) struct OctetHead {
    /// The ends of link `4g`.
    pub(crate) ends: [u32; 2],
    /// [`OctetHead::RUN`], with [`OctetHead::CHAIN`] when the run is a chain.
    shape: u16,
    /// Index of the eight links' `[k, z]` in [`LinkPlan::shared_parameters`], or
    /// [`OctetHead::OWN_PARAMETERS`].
    pub(crate) parameters: u16,
}

impl OctetHead {
    /// Link `j` joins masses `a + j` and `b + j`: from the state's columns
    /// ([`crate::columns`]), the kernel loads twelve registers and transposes nothing, and it
    /// writes the forces at addresses known without the ends.
    const RUN: u16 = 1;
    /// A run from mass `a` to mass `a + 1` (a rope): the kernel loads nine states instead of
    /// sixteen and writes each of nine forces once.
    const CHAIN: u16 = 2;
    /// The eight links' parameters differ: the kernel reads each link's.
    pub(crate) const OWN_PARAMETERS: u16 = u16::MAX;

    /// Whether the eight links are a run.
    #[inline(always)]
    pub(crate) fn is_run(self) -> bool {
        self.shape & Self::RUN != 0
    }

    /// Whether the eight links are a stretch of chain.
    #[inline(always)]
    pub(crate) fn is_chain(self) -> bool {
        self.shape & Self::CHAIN != 0
    }
}

/// The heads of the `n` links `ends` whose `[k, l0, z]` are `parameters(l)` (eight links from
/// each group of four, while eight remain), and the parameters octets share.
fn octet_heads(
    ends: &[[u32; 2]],
    parameters: impl Fn(usize) -> [f32; 2],
) -> (Vec<OctetHead>, Vec<[f32; 2]>) {
    let n = ends.len();
    let mut shared: Vec<[f32; 2]> = Vec::new();
    // Compared by their bits: the kernel broadcasts what each link would have loaded.
    let mut index: std::collections::HashMap<[u32; 2], u16> = std::collections::HashMap::new();
    let mut last_found: Option<([u32; 2], u16)> = None;
    let heads = (0..n / LANES)
        .map(|g| {
            let l = g * LANES;
            let [a, b] = ends[l];
            let whole = l + 2 * LANES <= n;
            let run = whole
                && (0..2 * LANES as u32)
                    .all(|j| ends[l + j as usize] == [a.wrapping_add(j), b.wrapping_add(j)]);
            let bits = |l: usize| parameters(l).map(f32::to_bits);
            let first = bits(l);
            let mut parameters = OctetHead::OWN_PARAMETERS;
            if whole && (l + 1..l + 2 * LANES).all(|l| bits(l) == first) {
                let next = shared.len();
                // Most octets share the last one's material: no lookup (a plan is rebuilt at
                // each break of a fracture).
                if let Some((last, i)) = last_found
                    && last == first
                {
                    parameters = i;
                } else if let Some(&i) = index.get(&first) {
                    parameters = i;
                } else if next < usize::from(OctetHead::OWN_PARAMETERS) {
                    index.insert(first, next as u16);
                    shared.push(first.map(f32::from_bits));
                    parameters = next as u16;
                }
                if parameters != OctetHead::OWN_PARAMETERS {
                    last_found = Some((first, parameters));
                }
            }
            let shape = if run && b == a.wrapping_add(1) {
                OctetHead::RUN | OctetHead::CHAIN
            } else if run {
                OctetHead::RUN
            } else {
                0
            };
            OctetHead {
                ends: [a, b],
                shape,
                parameters,
            }
        })
        .collect();
    (heads, shared)
}

/// Per group: how many plain groups follow each other from it on (itself included).
fn plain_from(plain: &[bool]) -> Vec<u32> {
    let mut from = vec![0_u32; plain.len()];
    for g in (0..plain.len()).rev() {
        if plain[g] {
            from[g] = 1 + from.get(g + 1).copied().unwrap_or(0);
        }
    }
    from
}

/// The rupture entries' octets and prefilters (`LinkPlan::rupture_octet`, `rupture_near`),
/// octets taken greedily in entry order.
fn rupture_octets(
    ruptures: &[(u32, BreakThresholds)],
    activity: &[Activity],
) -> (Vec<bool>, Vec<f32>) {
    let by_distance = |&(l, t): &(u32, BreakThresholds)| {
        t.break_distance >= 0.0
            && !t.break_force.is_finite()
            && activity[l as usize] != Activity::Broken
    };
    let mut octet = vec![false; ruptures.len()];
    let mut i = 0;
    while i + 8 <= ruptures.len() {
        let eight = &ruptures[i..i + 8];
        let l = eight[0].0;
        if eight
            .iter()
            .enumerate()
            .all(|(j, r)| r.0 == l + j as u32 && by_distance(r))
        {
            octet[i] = true;
            i += 8;
        } else {
            i += 1;
        }
    }
    let near = ruptures
        .iter()
        .map(|(_, t)| near_limit_squared(t.break_distance))
        .collect();
    (octet, near)
}

/// Whether a link takes the plain kernel: a Hooke spring (any viscosity), always active.
fn is_plain(law: &LinkLaw, activity: Activity) -> bool {
    matches!(law.elastic, Elastic::Hooke { .. }) && activity == Activity::Always
}

impl<V: Vector> LinkTable<V> {
    /// Whether pairs of plain groups run through the eight-lane kernel (`Vec3A`, `Vec2` or `f32` on a
    /// processor with AVX), as of the last step.
    pub fn eight_lane_kernel(&self) -> bool {
        self.plan.octets
    }

    /// Runs the plain groups four links at a time even where the eight-lane kernel could run:
    /// the baseline of `benches/step.rs`. The forces are the same to the bit either way; the
    /// next change to the table restores the default.
    pub fn keep_to_four_lanes(&mut self) {
        self.refresh_plan();
        self.plan.octets = false;
    }

    /// Runs stretches of chain through the general eight-lane kernel (sixteen states loaded an
    /// octet) instead of the chain's (nine): the baseline of `benches/step.rs`. The same bits
    /// either way; the next change to the table restores the default.
    pub fn keep_chains_general(&mut self) {
        self.refresh_plan();
        for head in &mut self.plan.heads {
            head.shape &= !OctetHead::CHAIN;
        }
    }

    /// Has the eight-lane kernel read every link's `k` and `z` instead of broadcasting those
    /// an octet's links share (its head): the baseline of `benches/step.rs`. The same bits
    /// either way; the next change to the table restores the default.
    pub fn keep_parameters_per_link(&mut self) {
        self.refresh_plan();
        for head in &mut self.plan.heads {
            head.parameters = OctetHead::OWN_PARAMETERS;
        }
    }

    /// Reads the runs from the state's rows, as other octets, instead of from its columns
    /// ([`crate::columns`]): the baseline of `benches/step.rs`. The same bits either way; the
    /// next change to the table restores the default.
    pub fn keep_runs_in_rows(&mut self) {
        self.refresh_plan();
        self.plan.run_octets = 0;
    }

    /// Has a 3D model's region on several threads copy the state's columns for its runs, in a
    /// phase and a barrier of their own, instead of reading the runs from the state's rows:
    /// the baseline of `benches/step.rs` (the copy costs the region more than it saves, where
    /// the one-thread sweep's ring gains). The same bits either way; the next change to the
    /// table restores the default.
    pub fn read_region_columns(&mut self) {
        self.refresh_plan();
        self.plan.region_columns = true;
    }

    /// Keeps the link region's shares equal instead of following the members' measured
    /// speeds ([`crate::shares`]): the baseline of `benches/step.rs`. The same bits either
    /// way; the next change to the table restores the default.
    pub fn keep_shares_equal(&mut self) {
        self.refresh_plan();
        self.plan.equal_shares = true;
        self.plan.shares = None;
    }

    /// Rebuilds the plan if the table changed since it was built.
    pub(crate) fn refresh_plan(&mut self) {
        if self.plan.built && self.plan.stiffness.len() == self.len() {
            return;
        }
        let n = self.len();
        // A rupture link with a plain law is plain until it breaks (its activity then changes
        // and the plan is rebuilt): its length is checked after the step, from the state, and
        // its force recorded apart only when it may break by force.
        let plain_link = |l: usize| is_plain(&self.law[l], self.activity[l]);
        let plain: Vec<bool> = (0..n / LANES)
            .map(|g| (g * LANES..(g + 1) * LANES).all(plain_link))
            .collect();
        let (mut stiffness, mut rest_length) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for law in &self.law {
            let (k, l0) = match law.elastic {
                Elastic::Hooke {
                    stiffness,
                    rest_length,
                } => (stiffness, rest_length),
                _ => (0.0, 0.0),
            };
            stiffness.push(k);
            rest_length.push(l0);
        }
        // A plain link always acts: its flag is set once here, not at every step.
        for (g, _) in plain.iter().enumerate().filter(|(_, p)| **p) {
            self.active[g * LANES..(g + 1) * LANES].fill(true);
        }
        let damping: Vec<f32> = self.law.iter().map(|law| law.damping).collect();
        let (heads, shared_parameters) = octet_heads(&self.ends, |l| [stiffness[l], damping[l]]);
        // An octet starts at every other group of a stretch: about half the runs' groups.
        let run_octets = heads.iter().filter(|h| h.is_run()).count() / 2;
        let (rupture_octet, rupture_near) = rupture_octets(&self.ruptures, &self.activity);
        let force_limited = self
            .ruptures
            .iter()
            .filter(|(_, limits)| limits.break_force.is_finite())
            .map(|&(l, _)| l)
            .collect();
        self.plan = LinkPlan {
            rupture_octet,
            rupture_near,
            force_limited,
            plain_from: plain_from(&plain),
            plain,
            stiffness,
            rest_length,
            damping,
            mass_bound: self
                .ends
                .iter()
                .map(|&[a, b]| a.max(b) as usize + 1)
                .max()
                .unwrap_or(0),
            shares: None,
            kept_bounds: self.plan.bounds_to_keep(),
            equal_shares: false,
            region_columns: false,
            frontiers: None,
            built: true,
            octets: octets_available::<V>(),
            heads,
            shared_parameters,
            run_octets,
        };
    }
}

/// The forces on end `a` of the plain links `l .. l + LANES` (end `b` receives the opposite).
///
/// # Safety
/// `plan` was built for `ends` (a fresh plan of the same table), `plan.fits(state.len())`,
/// and `l + LANES <= ends.len()`: the ends' state is then read without bounds checks.
#[inline(always)]
pub(crate) unsafe fn plain_group<V: Vector>(
    state: &[State<V>],
    ends: &[[u32; 2]],
    plan: &LinkPlan,
    l: usize,
) -> [V; LANES] {
    let mut delta = [V::ZERO; LANES];
    let mut delta_v = [V::ZERO; LANES];
    // Squared lengths in 2D and 3D, lengths in 1D (where `|Δ|` is the length, as in the law).
    let mut x = [0.0_f32; LANES];
    for j in 0..LANES {
        // SAFETY: `l + j < ends.len()`, and every end is below `plan.mass_bound <= state.len()`.
        let [a, b] = unsafe { *ends.get_unchecked(l + j) };
        let (sa, sb) = unsafe {
            (
                *state.get_unchecked(a as usize),
                *state.get_unchecked(b as usize),
            )
        };
        delta[j] = sb.position - sa.position;
        delta_v[j] = sb.velocity - sa.velocity;
        x[j] = if V::DIM == 1 {
            delta[j].length()
        } else {
            delta[j].length_squared()
        };
    }
    // Coincident ends have no direction: their lanes compute on 1 and are discarded below.
    let safe = x.map(|x| if x > 0.0 { x } else { 1.0 });
    let k = &plan.stiffness[l..l + LANES];
    let l0 = &plan.rest_length[l..l + LANES];
    let s = if V::DIM == 1 {
        tension_over_length::<false>(safe, k, l0)
    } else {
        tension_over_length::<true>(safe, k, l0)
    };
    core::array::from_fn(|j| {
        let viscous = delta_v[j] * plan.damping[l + j];
        if x[j] > 0.0 {
            delta[j] * s[j] + viscous
        } else {
            viscous
        }
    })
}

/// True when `V` is `Vec3A`, `Vec2` or `f32` and this processor runs the eight-lane kernel.
fn octets_available<V: Vector>() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        use core::any::TypeId;
        let v = TypeId::of::<V>();
        [
            TypeId::of::<glam::Vec3A>(),
            TypeId::of::<glam::Vec2>(),
            TypeId::of::<f32>(),
        ]
        .contains(&v)
            && crate::wide::available()
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Adds the forces of the plain links `links` — whole pairs of plain groups — to their ends
/// through the eight-lane kernel, link by link in order (all ends, or with `owned` the ends in
/// that range of masses): the bits of [`plain_group`] and the scatter, group by group.
///
/// # Safety
/// As [`plain_group`] for every group of `links`, `force` points to a table of every mass the
/// links name, written by no one else (or, with `owned`, in that range), and `plan.octets` (so
/// `V` is `Vec3A`, `Vec2` or `f32` and AVX runs); `columns`, when given, hold every end of the runs
/// among `links` ([`crate::columns`], `V` then `Vec3A`).
#[inline(always)]
pub(crate) unsafe fn scatter_octets<V: Vector>(
    state: &[State<V>],
    force: *mut V,
    ends: &[[u32; 2]],
    plan: &LinkPlan,
    links: core::ops::Range<usize>,
    owned: Option<core::ops::Range<usize>>,
    columns: Option<&crate::columns::ColumnsRead>,
) {
    #[cfg(target_arch = "x86_64")]
    {
        use core::any::TypeId;
        debug_assert!(plan.octets);
        let tables = crate::wide::OctetTables {
            ends,
            heads: &plan.heads,
            shared: &plan.shared_parameters,
            k: &plan.stiffness,
            l0: &plan.rest_length,
            z: &plan.damping,
        };
        // SAFETY: `V` is the type compared with, so the slice and the pointer are
        // reinterpreted as their own type; AVX runs (`plan.octets`) and the ends and parameters
        // are in range (the caller's contract).
        unsafe {
            if TypeId::of::<V>() == TypeId::of::<glam::Vec3A>() {
                let state = &*(core::ptr::from_ref(state) as *const [State<glam::Vec3A>]);
                let force = force.cast::<glam::Vec3A>();
                crate::wide::scatter_octets_3d(state, force, tables, columns, links, owned);
            } else if TypeId::of::<V>() == TypeId::of::<glam::Vec2>() {
                let state = &*(core::ptr::from_ref(state) as *const [State<glam::Vec2>]);
                let force = force.cast::<glam::Vec2>();
                crate::wide::scatter_octets_2d(state, force, tables, columns, links, owned);
            } else if TypeId::of::<V>() == TypeId::of::<f32>() {
                // 1D states are read directly: no columns (`reads_columns` needs two axes).
                let state = &*(core::ptr::from_ref(state) as *const [State<f32>]);
                crate::wide::scatter_octets_1d(state, force.cast::<f32>(), tables, links, owned);
            } else {
                unreachable!("the eight-lane kernel runs for Vec3A, Vec2 and f32 only");
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (state, force, ends, plan, links, owned, columns);
        unreachable!("no eight-lane kernel on this architecture")
    }
}

impl LinkPlan {
    /// The end (a group index) of the stretch of whole pairs of plain groups from group `g`,
    /// below `groups`; `g` itself when the eight-lane kernel does not run there.
    #[inline]
    pub(crate) fn octet_run(&self, g: usize, groups: usize) -> usize {
        if !self.octets || g >= groups {
            return g;
        }
        // Whole pairs of the plain groups from `g`, below `groups`.
        let plain = (self.plain_from[g] as usize).min(groups - g);
        g + plain / 2 * 2
    }
}

#[cfg(test)]
mod tests {
    use crate::law::LinkLaw;
    use crate::model::{Activity, BreakThresholds, Model};
    use crate::parallel::Parallelism;
    use crate::vector::Vector;
    use glam::{Vec2, Vec3, Vec3A};

    /// Masses at random with links between them of every kind: plain spring-dampers (with and
    /// without damping, coincident ends among them), springs at rest, a conditional link that
    /// makes its group general and a rupture link that does not.
    fn model<V: Vector>(mixed: bool, ordered: bool) -> Model<V> {
        let mut m = Model::new();
        let mut seed = 7_u32;
        let mut r = || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / (1 << 24) as f32
        };
        let n = if ordered { 31_000 } else { 37 };
        for i in 0..n {
            let p = V::from_vec3(Vec3::new(r(), r(), r()) * 2.0);
            let v = V::from_vec3(Vec3::new(r(), r(), r()) - 0.5);
            if i % 9 == 0 {
                m.add_fixed(p).unwrap();
            } else {
                m.add_particle(1.0 + r(), p, v).unwrap();
            }
        }
        // Two masses at the same place: a link between them has no direction.
        m.masses.state[5].position = m.masses.state[4].position;
        m.add_link(4, 5, LinkLaw::spring_damper(5.0, 0.3, 0.1))
            .unwrap();
        // Past the parallel cut-off, so that two threads split the stage; not a multiple of four.
        for l in 0..40_002_u32 {
            // Ordered: each link between near neighbours, 24 links of 32 a stretch of chain
            // (`a + j` to `a + j + 1`: its eight-lane kernel loads nine states; long enough to
            // hold whole octets however the octets fall), so that several threads own a
            // stretch each; or random: every thread's masses touched from end to end.
            let (a, b) = if ordered {
                let (base, j) = (l / 32 * 24, l % 32);
                if j < 24 {
                    (base + j, base + j + 1)
                } else {
                    (base + j - 24, base + j - 24 + 2 + l % 3)
                }
            } else {
                (l % n, (l * 7 + 1) % n)
            };
            let (a, b) = if a == b { (a, (b + 1) % n) } else { (a, b) };
            let z = if l % 5 == 0 { 0.0 } else { r() };
            let law = if ordered && l / 32 % 3 == 0 {
                // Every third block of 32 links shares one law (one of five): its octets'
                // heads name shared parameters.
                let i = (l / 96 % 5) as f32;
                LinkLaw::spring_damper(20.0 + 7.0 * i, 0.1 * i, 0.4 + 0.05 * i)
            } else {
                LinkLaw::spring_damper(10.0 + 100.0 * r(), z, r())
            };
            if mixed && l == 17 {
                m.add_conditional_link(a, b, law, Activity::Below(1.0), None)
                    .unwrap();
            } else if mixed && l == 90 {
                let t = BreakThresholds {
                    break_distance: 10.0,
                    break_force: f32::INFINITY,
                };
                m.add_conditional_link(a, b, law, Activity::Always, Some(t))
                    .unwrap();
            } else {
                m.add_link(a, b, law).unwrap();
            }
        }
        m
    }

    /// The forces every kernel scatters are those of each link's own law (`Model::link_force`)
    /// summed in link order, to the bit.
    fn same_bits_as_the_law<V: Vector>() {
        for (mixed, ordered) in [(false, false), (true, false), (false, true), (true, true)] {
            let mut m = model::<V>(mixed, ordered);
            // Forces already there (the macro-links'), so that the order of the additions on
            // each mass shows in the bits.
            let start: Vec<V> = (0..m.masses.len())
                .map(|i| V::from_vec3(Vec3::new(1.0, -2.0, 0.5) * (0.37 + (i % 17) as f32)))
                .collect();
            let mut expected = start.clone();
            for l in 0..m.links.len() {
                let f = m.link_force(l);
                let [a, b] = m.links.ends[l];
                expected[a as usize] += f;
                expected[b as usize] -= f;
            }
            // The eight-lane kernel runs for `Vec3A` wherever AVX does; on and off, same bits.
            m.links.refresh_plan();
            let octets = m.links.plan.octets;
            #[cfg(target_arch = "x86_64")]
            assert_eq!(
                octets,
                (V::DIM <= 2 || V::DIM == 3 && core::mem::size_of::<V>() == 16)
                    && std::arch::is_x86_feature_detected!("avx")
            );
            for (par, octets) in [
                (Parallelism::Sequential, octets),
                (Parallelism::Sequential, false),
                (Parallelism::with_threads(2).unwrap(), octets),
                (Parallelism::with_threads(2).unwrap(), false),
            ] {
                m.links.plan.octets = octets;
                m.masses.force.copy_from_slice(&start);
                m.distribute_link_forces(&par);
                let bits = |f: &[V]| -> Vec<u32> {
                    f.iter()
                        .flat_map(|v| v.to_vec3().to_array().map(f32::to_bits))
                        .collect()
                };
                assert_eq!(bits(&m.masses.force), bits(&expected), "mixed {mixed}");
                if par.threads() == 2 {
                    let worth = m.links.plan.shares.as_ref().unwrap().worth;
                    assert_eq!(worth, ordered, "each thread walks its own stretch");
                }
            }
            // A chain's windows of eight links take the chain kernel (the ordered tables).
            let chains = m.links.plan.heads.iter().filter(|h| h.is_chain()).count();
            assert_eq!(chains > 2_000, ordered, "{chains} stretches of chain");
            // The 417 blocks of one law (table links 1 + 32 i .. 33 + 32 i, after the link
            // between coincident masses): the six octets inside each name one of five shared
            // parameters; every other octet's links differ.
            let shared = (m.links.plan.heads.iter())
                .filter(|h| h.parameters != super::OctetHead::OWN_PARAMETERS)
                .count();
            if ordered {
                assert_eq!(m.links.plan.shared_parameters.len(), 5);
                assert_eq!(shared, 6 * 417);
            } else {
                assert_eq!(shared, 0, "random laws");
            }
            let plain = m.links.plain_links();
            // 40,003 links: 10,000 whole groups, one of them general when mixed (the
            // conditional link's; the rupture link's group stays plain until it breaks).
            assert_eq!(plain, if mixed { 40_000 - 4 } else { 40_000 });
        }
    }

    /// A rupture link with a plain law runs in the plain kernel until it breaks; then its group
    /// leaves it, and the broken link pulls no more.
    #[test]
    fn a_rupture_link_leaves_the_plain_kernel_when_it_breaks() {
        let mut m = Model::<glam::Vec3A>::new();
        for i in 0..9 {
            let x = glam::Vec3A::new(i as f32, 0.0, 0.0);
            m.add_particle(1.0, x, glam::Vec3A::ZERO).unwrap();
        }
        // Eight links of length 1 at rest length 0.5, stiffness 10: each pulls its ends
        // together with 5 N. Link 3 breaks past 0.9.
        let law = LinkLaw::spring_damper(10.0, 0.0, 0.5);
        for i in 0..8 {
            if i == 3 {
                let t = BreakThresholds {
                    break_distance: 0.9,
                    break_force: f32::INFINITY,
                };
                m.add_conditional_link(i, i + 1, law, Activity::Always, Some(t))
                    .unwrap();
            } else {
                m.add_link(i, i + 1, law).unwrap();
            }
        }
        let par = Parallelism::Sequential;
        m.clear_forces(&par);
        m.distribute_link_forces(&par);
        assert_eq!(m.links.plain_links(), 8);
        // Mass 3: −5 N from link 2 and +5 N from link 3.
        assert_eq!(m.masses.force[3], glam::Vec3A::ZERO);
        let mut broken = Vec::new();
        m.break_links(&mut broken);
        assert_eq!(broken.len(), 1);
        m.clear_forces(&par);
        m.distribute_link_forces(&par);
        assert_eq!(
            m.links.plain_links(),
            4,
            "the broken link's group is general"
        );
        assert_eq!(m.masses.force[3], glam::Vec3A::new(-5.0, 0.0, 0.0));
        assert_eq!(m.masses.force[4], glam::Vec3A::new(5.0, 0.0, 0.0));
    }

    /// The stretch of octets found from the plain groups' counts is the one their flags give
    /// (whole pairs of plain groups from `g`, below `groups`), from every group.
    #[test]
    fn a_stretch_of_octets_is_the_walk_of_the_plain_flags() {
        let mut seed = 5_u32;
        let plain: Vec<bool> = (0..600)
            .map(|_| {
                seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                seed >> 29 != 0
            })
            .collect();
        let plan = super::LinkPlan {
            plain_from: super::plain_from(&plain),
            plain: plain.clone(),
            octets: true,
            ..Default::default()
        };
        let mut stretches = 0;
        for groups in [600, 599, 377] {
            for g in 0..=groups {
                let mut end = g;
                while end + 1 < groups && plain[end] && plain[end + 1] {
                    end += 2;
                }
                assert_eq!(plan.octet_run(g, groups), end, "from {g} below {groups}");
                stretches += usize::from(end > g + 2);
            }
        }
        assert!(
            stretches > 200,
            "{stretches} stretches of two octets or more"
        );
    }

    #[test]
    fn plain_kernel_gives_the_laws_bits_in_every_dimension() {
        same_bits_as_the_law::<f32>();
        same_bits_as_the_law::<Vec2>();
        same_bits_as_the_law::<Vec3>();
        same_bits_as_the_law::<Vec3A>();
    }

    /// Editing a law through the table changes the kernel's parameters at the next step.
    #[test]
    fn an_edited_law_reaches_the_kernel() {
        let mut m = model::<Vec3A>(false, false);
        let par = Parallelism::Sequential;
        m.distribute_link_forces(&par);
        m.links.set_law(3, LinkLaw::spring_damper(1e4, 0.0, 0.0));
        m.clear_forces(&par);
        m.distribute_link_forces(&par);
        let f = m.link_force(3);
        assert_eq!(f.length(), 1e4 * m.link_length(3), "k d with l0 = 0");
        let [a, _] = m.links.ends[3];
        let mut expected = Vec3A::ZERO;
        for l in 0..m.links.len() {
            let [x, y] = m.links.ends[l];
            if x == a {
                expected += m.link_force(l);
            } else if y == a {
                expected -= m.link_force(l);
            }
        }
        assert_eq!(m.masses.force[a as usize], expected);
    }
}
