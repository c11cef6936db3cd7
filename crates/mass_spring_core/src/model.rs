//! The model: the course notes' two tables, one of masses and one of links, stored densely.
//!
//! Masses are stored as structure-of-arrays (state, force, mass); links as their two end indices
//! and a law. A mass knows nothing of its links; the incidence table (which links touch which
//! mass, in link order) exists only so that forces can be gathered per mass in parallel without
//! two threads ever writing the same mass.

use core::ops::Range;

use crate::kernel::LinkPlan;
use crate::law::LinkLaw;
use crate::parallel::{Parallelism, Shared};
use crate::team::share;
use crate::vector::Vector;

/// Position and velocity of one mass, stored together because links read both (in this order:
/// the eight-lane kernel reads a `State<Vec3A>` as one 32-byte register).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C)]
pub struct State<V> {
    /// Position `x`.
    pub position: V,
    /// Velocity `v`, as the integrator defines it (LeapFrog: the half step behind `x`).
    pub velocity: V,
}

/// The masses (PMats) of a model.
#[derive(Clone, Debug, Default)]
pub struct MassTable<V> {
    /// Position and velocity of each mass.
    pub state: Vec<State<V>>,
    /// Force accumulated on each mass during the current step.
    pub force: Vec<V>,
    /// Mass of each PMat; `f32::INFINITY` for a fixed point.
    pub mass: Vec<f32>,
    /// `1/m`; 0 for a fixed point, which the integrator then leaves where it is.
    pub inv_mass: Vec<f32>,
    /// Radius of each mass, for contacts (0: a point).
    pub radius: Vec<f32>,
    /// Macro-link groups of each mass (a bit mask; a macro-link acts on `groups & mask != 0`).
    pub groups: Vec<u32>,
    /// True for a mass whose velocity was just set (added or edited): LeapFrog gives it the
    /// half-step start.
    pub fresh: Vec<bool>,
    /// Scratch tables of the integrators.
    pub scratch: Scratch<V>,
}

impl<V: Vector> MassTable<V> {
    /// Number of masses.
    pub fn len(&self) -> usize {
        self.state.len()
    }

    /// True when the table holds no mass.
    pub fn is_empty(&self) -> bool {
        self.state.is_empty()
    }

    /// True when mass `i` is a fixed point.
    pub fn is_fixed(&self, i: usize) -> bool {
        self.inv_mass[i] == 0.0
    }

    /// True when a macro-link with group mask `mask` acts on mass `i` (mobile and in a group).
    #[inline]
    pub fn feels(&self, i: usize, mask: u32) -> bool {
        crate::macro_links::feels(self.inv_mass[i], self.groups[i], mask)
    }
}

/// Scratch tables of the multi-pass and implicit schemes.
#[derive(Clone, Debug, Default)]
pub struct Scratch<V> {
    /// State at the start of the step.
    pub start: Vec<State<V>>,
    /// Weighted sum of the RK4 slopes.
    pub sum: Vec<State<V>>,
    /// The conjugate-gradient vectors of implicit Euler.
    pub(crate) cg: [Vec<V>; 4],
}

/// Every macro-link group: the default of masses and macro-links alike.
pub const ALL_GROUPS: u32 = u32::MAX;

/// When a link acts: the course notes' conditional links are any law with such a test.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Activity {
    /// Always (an ordinary link).
    #[default]
    Always,
    /// While `d < threshold` (the inter-particle link, a "butée": contact within a distance).
    Below(f32),
    /// While `d > threshold` (`threshold = l0`: a tension-only rope segment).
    Above(f32),
    /// Never again (a broken rupture link).
    Broken,
}

impl Activity {
    /// Whether a link of length `d` acts.
    #[inline]
    pub fn allows(self, d: f32) -> bool {
        match self {
            Activity::Always => true,
            Activity::Below(t) => d < t,
            Activity::Above(t) => d > t,
            Activity::Broken => false,
        }
    }
}

/// Thresholds past which a rupture link breaks for good.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BreakThresholds {
    /// Breaks when its length exceeds this (`f32::INFINITY`: never by length).
    pub break_distance: f32,
    /// Breaks when its force's magnitude exceeds this (`f32::INFINITY`: never by force).
    pub break_force: f32,
}

/// The squared length below which a link whose limit is `limit` is certainly not longer than
/// it (by more than `f32`'s rounding of the square and the root can blur): the rupture
/// decision's prefilter.
#[inline]
pub(crate) fn near_limit_squared(limit: f32) -> f32 {
    limit * limit * (1.0 - 1e-6)
}

/// The rupture decision's prefilter over the entries of [`LinkTable::ruptures`]: eight
/// consecutive links that break by distance alone (`LinkPlan::rupture_octet`) are cleared at
/// once when all their squared lengths are below their prefilters' (most steps, most links);
/// any other entry is left to the decision.
struct Sift<'a, V> {
    ends: &'a [[u32; 2]],
    ruptures: &'a [(u32, BreakThresholds)],
    octet: &'a [bool],
    near: &'a [f32],
    state: &'a [State<V>],
    /// Every end is within the state.
    fits: bool,
}

impl<V: Vector> Sift<'_, V> {
    /// Passes to `left`, in order, the ranges of the entries from `entries.start` that it
    /// cannot clear: an octet starting before `entries.end` whole, even past it.
    fn run(&self, entries: Range<usize>, mut left: impl FnMut(Range<usize>)) {
        let mut i = entries.start;
        while i < entries.end {
            if self.fits && self.octet[i] {
                if self.near_limit(i) {
                    left(i..i + 8);
                }
                i += 8;
            } else {
                left(i..i + 1);
                i += 1;
            }
        }
    }

    /// Whether a link of the octet at entry `i` is as long as its prefilter's length:
    /// their squared lengths compared without a branch.
    #[inline]
    fn near_limit(&self, i: usize) -> bool {
        let l = self.ruptures[i].0 as usize;
        let (ends, near) = (&self.ends[l..l + 8], &self.near[i..i + 8]);
        let mut near_limit = false;
        for (&[a, b], &near) in ends.iter().zip(near) {
            // SAFETY: every end is below the plan's bound, which fits the state (`fits`).
            let delta = unsafe {
                self.state.get_unchecked(b as usize).position
                    - self.state.get_unchecked(a as usize).position
            };
            near_limit |= delta.length_squared() > near;
        }
        near_limit
    }
}

/// Why a rupture link broke.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BreakCause {
    /// Its length passed `break_distance`; the length then.
    Distance(f32),
    /// Its force passed `break_force`; the force's magnitude then.
    Force(f32),
}

/// The links of a model.
///
/// Laws, conditions and rupture thresholds are read through [`LinkTable::law`],
/// [`LinkTable::activity`] and [`LinkTable::ruptures`] and changed through the setters, so
/// that the link kernels' plan (which links take the specialised loop) follows every edit.
#[derive(Clone, Debug, Default)]
pub struct LinkTable<V> {
    /// Indices of the two masses of each link (`a`, `b`), each checked against the mass table
    /// when the link was added (the kernels rely on it).
    pub(crate) ends: Vec<[u32; 2]>,
    /// Force law of each link.
    pub(crate) law: Vec<LinkLaw>,
    /// When each link acts.
    pub(crate) activity: Vec<Activity>,
    /// Whether each link acted at the last step.
    pub active: Vec<bool>,
    /// Force on end `a` computed by each link at the last step (end `b` received the opposite):
    /// kept for the rupture links (a break by force reads it) and, on several threads, for all;
    /// [`Model::link_force`] gives any link's force at the current state.
    pub force: Vec<V>,
    /// The rupture links and their thresholds, in link order (sparse: most links never break).
    pub(crate) ruptures: Vec<(u32, BreakThresholds)>,
    /// Which groups of links take the plain spring-damper kernel.
    pub(crate) plan: LinkPlan,
}

impl<V> LinkTable<V> {
    /// Indices of the two masses of each link (`a`, `b`).
    pub fn ends(&self) -> &[[u32; 2]] {
        &self.ends
    }

    /// The force law of each link.
    pub fn law(&self) -> &[LinkLaw] {
        &self.law
    }

    /// When each link acts.
    pub fn activity(&self) -> &[Activity] {
        &self.activity
    }

    /// The rupture links and their thresholds, in link order.
    pub fn ruptures(&self) -> &[(u32, BreakThresholds)] {
        &self.ruptures
    }

    /// Replaces the law of link `l` (it must be valid: see [`LinkLaw::is_valid`]).
    pub fn set_law(&mut self, l: usize, law: LinkLaw) {
        self.law[l] = law;
        self.plan.invalidate();
    }

    /// Replaces the condition of link `l`.
    pub fn set_activity(&mut self, l: usize, activity: Activity) {
        self.activity[l] = activity;
        self.plan.invalidate();
    }

    /// Replaces the thresholds of the rupture entry `slot` (an index into
    /// [`LinkTable::ruptures`]).
    pub fn set_break_thresholds(&mut self, slot: usize, thresholds: BreakThresholds) {
        self.ruptures[slot].1 = thresholds;
        self.plan.invalidate();
    }

    /// Number of links that take the plain spring-damper kernel, as of the last step.
    pub fn plain_links(&self) -> usize {
        self.plan.plain_links()
    }

    /// Number of links.
    pub fn len(&self) -> usize {
        self.ends.len()
    }

    /// True when the table holds no link.
    pub fn is_empty(&self) -> bool {
        self.ends.is_empty()
    }
}

/// For each mass, the links that touch it, in increasing link order, as `link << 1 | side`
/// (`side` 0 for end `a`, 1 for end `b`). Compressed rows: mass `i` owns
/// `entries[start[i]..start[i + 1]]`.
#[derive(Clone, Debug, Default)]
pub struct Incidence {
    start: Vec<u32>,
    entries: Vec<u32>,
}

impl Incidence {
    /// Builds the incidence of `ends` over `masses` masses.
    pub fn new(masses: usize, ends: &[[u32; 2]]) -> Self {
        let mut start = vec![0u32; masses + 1];
        for &[a, b] in ends {
            start[a as usize + 1] += 1;
            start[b as usize + 1] += 1;
        }
        for i in 0..masses {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut entries = vec![0u32; ends.len() * 2];
        // Links in increasing order, so each row is sorted: the gather sums in link order.
        for (l, &[a, b]) in ends.iter().enumerate() {
            let l = l as u32;
            entries[fill[a as usize] as usize] = l << 1;
            fill[a as usize] += 1;
            entries[fill[b as usize] as usize] = (l << 1) | 1;
            fill[b as usize] += 1;
        }
        Incidence { start, entries }
    }

    /// The entries of mass `i`.
    #[inline]
    pub fn of(&self, i: usize) -> &[u32] {
        &self.entries[self.start[i] as usize..self.start[i + 1] as usize]
    }

    /// Number of masses the incidence was built for.
    pub fn masses(&self) -> usize {
        self.start.len().saturating_sub(1)
    }
}

/// Why a mass or link cannot enter a model.
#[derive(Clone, Debug, PartialEq)]
pub enum TableError {
    /// A mass must be positive and not NaN (infinite means fixed).
    InvalidMass(f32),
    /// A position or velocity has a NaN or infinite coordinate.
    NonFiniteState,
    /// A link names a mass index the table does not have.
    NoSuchMass(u32),
    /// A link from a mass to itself.
    SelfLink(u32),
    /// A link parameter is negative, NaN or infinite.
    InvalidLaw(LinkLaw),
}

impl core::fmt::Display for TableError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            TableError::InvalidMass(m) => write!(
                f,
                "mass {m} is invalid: a mass must be > 0 (use a fixed point for an immobile one)"
            ),
            TableError::NonFiniteState => write!(f, "position or velocity is not finite"),
            TableError::NoSuchMass(i) => write!(f, "link end {i} is not a mass of the model"),
            TableError::SelfLink(i) => write!(f, "link from mass {i} to itself"),
            TableError::InvalidLaw(law) => write!(
                f,
                "link parameters must be finite and non-negative, got {law:?}"
            ),
        }
    }
}

impl std::error::Error for TableError {}

/// Checks a mass value: positive, or `f32::INFINITY` for a fixed point.
pub fn validate_mass(mass: f32) -> Result<(), TableError> {
    if mass > 0.0 {
        Ok(())
    } else {
        Err(TableError::InvalidMass(mass))
    }
}

/// A mass-interaction model: masses, links, and the incidence that joins them.
#[derive(Clone, Debug, Default)]
pub struct Model<V> {
    /// The PMat table.
    pub masses: MassTable<V>,
    /// The Link table.
    pub links: LinkTable<V>,
    pub(crate) incidence: Incidence,
    incidence_stale: bool,
    /// Set by [`Model::keep_stages_apart`]: [`Model::step`] runs one region per stage.
    pub(crate) stages_apart: bool,
    /// Set by [`Model::keep_to_three_passes`]: a one-thread step makes three passes, not one
    /// sweep.
    pub(crate) three_passes: bool,
    /// The state's columns, for the sweep's link runs ([`crate::columns`]).
    pub(crate) columns: crate::columns::Columns,
    /// Set by [`Model::keep_columns_whole`]: the sweep's columns hold every mass, not a ring.
    pub(crate) whole_columns: bool,
    /// Set by [`Model::keep_sweep_in_chunks`]: a dense net's sweep runs its links in chunks
    /// between the frontiers too.
    pub(crate) sweep_in_chunks: bool,
    /// Set by [`Model::keep_field_mass_by_mass`]: the fused step's field (drag, planes) sets
    /// the forces of a 2D or 3D model mass by mass, not eight at a time.
    pub(crate) field_mass_by_mass: bool,
    /// Set by [`Model::keep_region_in_passes`]: each member of a one-region step makes its
    /// three passes, not a sweep.
    pub(crate) region_passes: bool,
    /// Set by the tests: the members of a one-region step sweep their shares of a 3D rope
    /// whatever its size (not from `MIN_SWEPT_REGION_BYTES` only).
    #[cfg(test)]
    pub(crate) region_swept: bool,
    /// The energy of motion the fused steps sum ([`Model::tally_motion_energy`]).
    pub(crate) tally: crate::energy::MotionTally<V>,
    /// The threads the last fused step ran on ([`Model::fused_threads`]).
    pub(crate) fused_threads: usize,
}

impl<V: Vector> Model<V> {
    /// An empty model (it simulates: nothing happens).
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a mobile particle of mass `mass` and returns its index.
    pub fn add_particle(&mut self, mass: f32, position: V, velocity: V) -> Result<u32, TableError> {
        if !mass.is_finite() {
            return Err(TableError::InvalidMass(mass));
        }
        self.add_mass(mass, position, velocity)
    }

    /// Adds a fixed point (infinite mass) and returns its index.
    pub fn add_fixed(&mut self, position: V) -> Result<u32, TableError> {
        self.add_mass(f32::INFINITY, position, V::ZERO)
    }

    /// Adds a mass (`f32::INFINITY` for a fixed point) and returns its index.
    pub fn add_mass(&mut self, mass: f32, position: V, velocity: V) -> Result<u32, TableError> {
        validate_mass(mass)?;
        if !position.is_finite() || !velocity.is_finite() {
            return Err(TableError::NonFiniteState);
        }
        let i = self.masses.len() as u32;
        self.masses.state.push(State { position, velocity });
        self.masses.force.push(V::ZERO);
        self.masses.mass.push(mass);
        self.masses.inv_mass.push(1.0 / mass);
        self.masses.radius.push(0.0);
        self.masses.groups.push(ALL_GROUPS);
        self.masses.fresh.push(true);
        self.incidence_stale = true;
        Ok(i)
    }

    /// Adds a link between masses `a` and `b` and returns its index.
    ///
    /// Each mass sums its links' forces in link order. Eight plain links in a row joining
    /// masses `a … a + 7` to `b … b + 7` (a run: a cloth built row by row, a kind of link at a
    /// time) are read from per-coordinate copies of the state, without a transpose: faster.
    pub fn add_link(&mut self, a: u32, b: u32, law: LinkLaw) -> Result<u32, TableError> {
        self.add_conditional_link(a, b, law, Activity::Always, None)
    }

    /// Adds a link that acts only when `activity` allows, and breaks past `rupture`.
    pub fn add_conditional_link(
        &mut self,
        a: u32,
        b: u32,
        law: LinkLaw,
        activity: Activity,
        rupture: Option<BreakThresholds>,
    ) -> Result<u32, TableError> {
        let n = self.masses.len() as u32;
        for end in [a, b] {
            if end >= n {
                return Err(TableError::NoSuchMass(end));
            }
        }
        if a == b {
            return Err(TableError::SelfLink(a));
        }
        if !law.is_valid() {
            return Err(TableError::InvalidLaw(law));
        }
        let l = self.links.len() as u32;
        self.links.ends.push([a, b]);
        self.links.law.push(law);
        self.links.activity.push(activity);
        self.links.active.push(activity != Activity::Broken);
        self.links.force.push(V::ZERO);
        if let Some(rupture) = rupture {
            self.links.ruptures.push((l, rupture));
        }
        self.links.plan.invalidate();
        self.incidence_stale = true;
        Ok(l)
    }

    /// Distance between the two ends of link `l`.
    pub fn link_length(&self, l: usize) -> f32 {
        let [a, b] = self.links.ends[l];
        (self.masses.state[b as usize].position - self.masses.state[a as usize].position).length()
    }

    /// The incidence table, rebuilt first if masses or links were added since.
    pub fn incidence(&mut self) -> &Incidence {
        self.refresh_incidence();
        &self.incidence
    }

    pub(crate) fn refresh_incidence(&mut self) {
        if self.incidence_stale || self.incidence.masses() != self.masses.len() {
            self.incidence = Incidence::new(self.masses.len(), &self.links.ends);
            self.incidence_stale = false;
        }
    }

    pub(crate) fn parts_mut_scratch(&mut self) -> (&mut MassTable<V>, &LinkTable<V>, &Incidence) {
        self.refresh_incidence();
        (&mut self.masses, &self.links, &self.incidence)
    }

    /// The mass and link tables with the incidence (refreshed first), borrowed together.
    pub fn parts_mut(&mut self) -> (&mut MassTable<V>, &mut LinkTable<V>, &Incidence) {
        self.refresh_incidence();
        (&mut self.masses, &mut self.links, &self.incidence)
    }

    /// Kinetic energy `Σ m v² / 2` of the mobile masses.
    pub fn kinetic_energy(&self) -> f32 {
        self.masses
            .state
            .iter()
            .zip(&self.masses.mass)
            .filter(|(_, m)| m.is_finite())
            .map(|(s, m)| 0.5 * m * s.velocity.length_squared())
            .sum()
    }

    /// The force link `l` applies to its end `a` at the current state (zero while its condition
    /// keeps it inactive, or once broken); end `b` receives the opposite.
    pub fn link_force(&self, l: usize) -> V {
        let [a, b] = self.links.ends[l];
        let (sa, sb) = (self.masses.state[a as usize], self.masses.state[b as usize]);
        let delta = sb.position - sa.position;
        let acts = match self.links.activity[l] {
            Activity::Always => true,
            condition => condition.allows(delta.length()),
        };
        if acts {
            self.links.law[l].force(delta, sb.velocity - sa.velocity)
        } else {
            V::ZERO
        }
    }

    /// Potential energy stored in the links that acted at the last step.
    pub fn link_potential_energy(&self) -> f32 {
        let s = &self.masses.state;
        (0..self.links.len())
            .filter(|&l| self.links.active[l])
            .map(|l| {
                let [a, b] = self.links.ends[l];
                self.links.law[l].potential_energy(s[b as usize].position - s[a as usize].position)
            })
            .sum()
    }

    /// Decides the rupture links: every one whose length or last force passed its threshold
    /// breaks for good (its activity becomes [`Activity::Broken`]). Appends the links that broke
    /// now to `broken`, in link order.
    pub fn break_links(&mut self, broken: &mut Vec<(u32, BreakCause)>) {
        self.break_links_on(broken, &Parallelism::Sequential);
    }

    /// [`Model::break_links`], the prefilter of the rupture links split across `par`'s
    /// threads (each a range of them; the decisions, and their order in `broken`, are the
    /// one-thread call's).
    pub fn break_links_on(&mut self, broken: &mut Vec<(u32, BreakCause)>, par: &Parallelism) {
        let before = broken.len();
        self.links.refresh_plan();
        let LinkTable {
            ends,
            activity,
            force,
            ruptures,
            plan,
            ..
        } = &mut self.links;
        let state = &self.masses.state;
        let sift = Sift {
            ends,
            ruptures,
            octet: &plan.rupture_octet,
            near: &plan.rupture_near,
            state,
            // Every end within the state: the octets' reads need no check.
            fits: plan.fits(state.len()),
        };
        let decide = |entries: Range<usize>| {
            for (l, rupture) in ruptures[entries].iter().copied() {
                let l_us = l as usize;
                if activity[l_us] == Activity::Broken {
                    continue;
                }
                let [a, b] = ends[l_us];
                let delta = state[b as usize].position - state[a as usize].position;
                // Most links are far from their limit: their squared length, below the squared
                // limit by more than f32's rounding can blur, says so without a square root
                // (the decision is still `d > break_distance` on the rounded `d`). A negative
                // limit breaks any link, whose length is then reported.
                let limit = rupture.break_distance;
                let d = if limit < 0.0 || delta.length_squared() > near_limit_squared(limit) {
                    delta.length()
                } else {
                    0.0
                };
                let cause = if d > limit {
                    BreakCause::Distance(d)
                } else if rupture.break_force.is_finite()
                    && force[l_us].length() > rupture.break_force
                {
                    BreakCause::Force(force[l_us].length())
                } else {
                    continue;
                };
                activity[l_us] = Activity::Broken;
                broken.push((l, cause));
            }
        };
        let n = ruptures.len();
        if par.splits(n) && sift.fits {
            // Each member sifts its range (an octet whole, where it starts), and the entries
            // none could clear are decided here, in order. Where the step ran in one region,
            // a member's range starts at the first link its share walked, so that it sifts
            // the links it has just walked, in as much time as its share took (the split
            // follows the members' speeds); equal ranges otherwise.
            let threads = par.threads();
            let firsts: Option<Vec<usize>> =
                plan.shares
                    .as_ref()
                    .filter(|s| s.links.len() == threads)
                    .map(|s| {
                        (0..=threads)
                            .map(|t| match t {
                                0 => 0,
                                t if t == threads => n,
                                t => ruptures
                                    .partition_point(|&(l, _)| (l as usize) < s.links[t].start),
                            })
                            .collect()
                    })
                    .filter(|f: &Vec<usize>| f.windows(2).all(|w| w[0] <= w[1]));
            let mut left: Vec<Vec<Range<usize>>> = vec![Vec::new(); threads];
            let out = Shared(left.as_mut_ptr());
            par.members(|t, threads| {
                let mine = match &firsts {
                    Some(firsts) => firsts[t]..firsts[t + 1],
                    None => share(n, threads, t, 1),
                };
                // An octet that starts in the range before and reaches into this one is that
                // range's.
                let start = (1..8)
                    .filter(|&k| k <= mine.start)
                    .find(|&k| sift.octet[mine.start - k])
                    .map_or(mine.start, |k| mine.start - k + 8);
                // SAFETY: each member writes its own list.
                let list = unsafe { &mut *out.at(t) };
                sift.run(start..mine.end, |entries| list.push(entries));
            });
            left.into_iter().flatten().for_each(decide);
        } else {
            sift.run(0..n, decide);
        }
        if broken.len() > before {
            // A broken link leaves the plain kernel's groups.
            self.links.plan.invalidate();
        }
    }

    /// Bytes the model's tables hold per mass and per link (element sizes times lengths, the
    /// state's columns of the link runs included, not counting the integrators' scratch
    /// tables, which only multi-pass and implicit schemes fill): `(masses, links)` in bytes,
    /// for `docs/perf/`'s memory table.
    pub fn table_bytes(&self) -> (usize, usize) {
        use core::mem::size_of;
        let n = self.masses.len();
        let per_mass = size_of::<State<V>>()
            + size_of::<V>()
            + 3 * size_of::<f32>()
            + size_of::<u32>()
            + size_of::<bool>();
        // The incidence: one start offset per mass, two entries per link; the state's columns
        // where the sweep keeps them.
        let masses = n * (per_mass + size_of::<u32>()) + self.columns.bytes();
        let l = self.links.len();
        let per_link = size_of::<[u32; 2]>()
            + size_of::<LinkLaw>()
            + size_of::<Activity>()
            + size_of::<bool>()
            + size_of::<V>()
            + 2 * size_of::<u32>();
        let links = l * per_link
            + self.links.ruptures.len() * size_of::<(u32, BreakThresholds)>()
            + self.links.plan.bytes();
        (masses, links)
    }

    /// Total momentum `Σ m v` of the mobile masses.
    pub fn momentum(&self) -> V {
        let mut p = V::ZERO;
        for (s, &m) in self.masses.state.iter().zip(&self.masses.mass) {
            if m.is_finite() {
                p += s.velocity * m;
            }
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn incidence_rows_are_in_link_order() {
        let inc = Incidence::new(3, &[[0, 1], [1, 2], [2, 0]]);
        // entry = link << 1 | side (0: end a, 1: end b)
        let entry = |link: u32, side: u32| (link << 1) | side;
        assert_eq!(inc.of(0), &[entry(0, 0), entry(2, 1)]);
        assert_eq!(inc.of(1), &[entry(0, 1), entry(1, 0)]);
        assert_eq!(inc.of(2), &[entry(1, 1), entry(2, 0)]);
    }

    /// The rupture decisions prefiltered eight links at a time are each link's own: on a chain
    /// stretched at random, limits at the links' lengths, a hair above and below them,
    /// negative or at random, among them links that break by force and links already broken,
    /// the links that break, and why, in link order, are those of `d > break_distance` (or the
    /// force past `break_force`) decided link by link.
    #[test]
    fn the_rupture_decisions_by_octets_are_each_links_own() {
        use glam::Vec3A;
        let mut m = Model::<Vec3A>::new();
        let mut seed = 9_u32;
        let mut r = || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / (1 << 24) as f32
        };
        // Past the parallel cut-off: the prefilter splits across threads.
        let n = 20_000;
        let mut x = 0.0;
        for _ in 0..n {
            let p = Vec3A::new(x, 0.1 * r(), 0.0);
            m.add_particle(1.0, p, Vec3A::ZERO).unwrap();
            x += 0.5 + r();
        }
        let law = LinkLaw::spring_damper(10.0, 0.0, 0.5);
        for l in 0..n as u32 - 1 {
            let d = m.masses.state[l as usize + 1]
                .position
                .distance(m.masses.state[l as usize].position);
            let below = f32::from_bits(d.to_bits() - 1);
            let break_distance = match l % 13 {
                _ if l % 23 == 1 => -10.0,
                0 => d,
                2 => below,
                3 => f32::from_bits(d.to_bits() + 1),
                4 => d * (0.5 + r()),
                // Most far from their limits: whole octets of them pass the prefilter.
                _ => d * (2.0 + r()),
            };
            // The recorded force is zero: a negative limit breaks it.
            let break_force = if l % 37 == 5 { -1.0 } else { f32::INFINITY };
            let t = BreakThresholds {
                break_distance,
                break_force,
            };
            if l % 50 == 20 {
                // A link that never breaks, between two stretches of rupture links.
                m.add_link(l, l + 1, law).unwrap();
            } else {
                m.add_conditional_link(l, l + 1, law, Activity::Always, Some(t))
                    .unwrap();
            }
        }
        for l in [30, 101, 102, 250] {
            m.links.set_activity(l, Activity::Broken);
        }
        let mut expected = Vec::new();
        for &(l, t) in m.links.ruptures() {
            let [a, b] = m.links.ends()[l as usize];
            let d = (m.masses.state[b as usize].position - m.masses.state[a as usize].position)
                .length();
            if m.links.activity()[l as usize] == Activity::Broken {
                continue;
            } else if d > t.break_distance {
                expected.push((l, BreakCause::Distance(d)));
            } else if t.break_force.is_finite() && 0.0 > t.break_force {
                expected.push((l, BreakCause::Force(0.0)));
            }
        }
        assert!(expected.len() > 3_000, "{} breaks", expected.len());
        // One thread, two, and a team that runs its two members one after the other, the
        // second first; each team with equal ranges of entries, and with ranges that start at
        // the first link of a region's uneven shares.
        let serial =
            || Parallelism::Team(std::sync::Arc::new(crate::team::Team::serial_reversed(2)));
        for (par, uneven) in [
            (Parallelism::Sequential, false),
            (Parallelism::with_threads(2).unwrap(), false),
            (serial(), false),
            (Parallelism::with_threads(2).unwrap(), true),
            (serial(), true),
        ] {
            let mut m = m.clone();
            if uneven {
                m.links.refresh_plan();
                let (masses, links, incidence) = m.parts_mut();
                let (count, n) = (masses.len(), links.len());
                links.plan.shares(2, count, n, incidence);
                links
                    .plan
                    .fix_shares_at(vec![0, 6_008, count], n, incidence);
            }
            let mut broken = Vec::new();
            m.break_links_on(&mut broken, &par);
            let octets = m.links.plan.rupture_octet.iter().filter(|&&o| o).count();
            assert!(octets > 1_000, "{octets} octets");
            assert!(broken == expected, "{par:?}");
            // Broken for good: nothing breaks again.
            m.break_links_on(&mut broken, &par);
            assert_eq!(broken.len(), expected.len());
        }
    }

    #[test]
    fn bad_input_is_refused_with_a_reason() {
        let mut m = Model::<f32>::new();
        assert_eq!(
            m.add_particle(0.0, 0.0, 0.0),
            Err(TableError::InvalidMass(0.0))
        );
        assert_eq!(
            m.add_particle(-1.0, 0.0, 0.0),
            Err(TableError::InvalidMass(-1.0))
        );
        assert!(m.add_particle(f32::NAN, 0.0, 0.0).is_err());
        assert_eq!(
            m.add_particle(1.0, f32::NAN, 0.0),
            Err(TableError::NonFiniteState)
        );
        let a = m.add_fixed(0.0).unwrap();
        assert_eq!(
            m.add_link(a, a, LinkLaw::damper(1.0)),
            Err(TableError::SelfLink(a))
        );
        assert_eq!(
            m.add_link(a, 7, LinkLaw::damper(1.0)),
            Err(TableError::NoSuchMass(7))
        );
        let b = m.add_particle(1.0, 1.0, 0.0).unwrap();
        let bad = LinkLaw::damper(-1.0);
        assert_eq!(m.add_link(a, b, bad), Err(TableError::InvalidLaw(bad)));
        assert_eq!(m.masses.len(), 2);
        assert!(
            m.links.is_empty(),
            "a refused link leaves the table as it was"
        );
    }
}
