//! The stages of one step, as functions over the dense tables (Box2D v3 style):
//! clear forces → macro-links → link forces → gather → integrate.
//!
//! Every mass sums the forces of its links in link order, from what the macro-links put there,
//! whatever the thread count: on one thread the links scatter as they go; on several, each
//! thread owns a range of masses and walks the links that touch them, keeping the forces on its
//! own masses only (or, for a table in no particular order, every link writes its force and
//! every mass gathers its own). No element is written by two threads, so the bits do not
//! depend on the thread count.

use core::ops::Range;

use crate::integrator::Integrator;
use crate::kernel::{LinkPlan, plain_group, scatter_octets};
use crate::lanes::LANES;
use crate::law::LinkLaw;
use crate::macro_links::{MassField, apply_gravity, clear_forces_to_gravity};
use crate::model::{ALL_GROUPS, Activity, LinkTable, Model, State};
use crate::parallel::{Parallelism, Shared};
use crate::vector::Vector;

impl<V: Vector> Model<V> {
    /// Resets every mass's force accumulator to zero (start of a step).
    pub fn clear_forces(&mut self, par: &Parallelism) {
        par.for_each(&mut self.masses.force, |_, f| *f = V::ZERO);
    }

    /// Every link computes its force from the current state; every mass adds the forces of its
    /// links (`+F` at end `a`, `-F` at end `b`) to what the macro-links already put there.
    ///
    /// Links go in groups of four, in link order: plain spring-dampers through the specialised
    /// kernel, the others through their general law ([`crate::kernel`]). On one thread the
    /// forces are scattered as they are computed (and recorded in `links.force` for the rupture
    /// links only); on several, each group writes its links' forces, then each mass gathers its
    /// links' forces. Both sum every mass's forces in link order, so the bits are the same.
    pub fn distribute_link_forces(&mut self, par: &Parallelism) {
        let (masses, links, incidence) = self.parts_mut();
        links.refresh_plan();
        let split = par.splits_links(links.len());
        if split {
            let (threads, n) = (par.threads(), links.len());
            links.plan.shares(threads, masses.len(), n, incidence);
        }
        let state = &masses.state;
        // The mass table is public: a caller who shrank it would leave links pointing past it.
        assert!(
            links.plan.fits(state.len()) && masses.force.len() == state.len(),
            "a link names a mass the table no longer has ({} masses, {} forces)",
            state.len(),
            masses.force.len()
        );
        let (ends, law, activity, plan) = (&links.ends, &links.law, &links.activity, &links.plan);
        let link_force =
            |l: usize, active: &mut bool| force_of(state, ends, law, activity, l, active);
        if !split {
            let force: &mut [V] = &mut masses.force;
            let active: &mut [bool] = &mut links.active;
            // SAFETY: the plan is fresh and fits the state and the forces (checked above).
            unsafe {
                scatter_links(
                    state,
                    force,
                    active,
                    ends,
                    law,
                    activity,
                    plan,
                    0..ends.len(),
                    None,
                )
            };
            links.record_rupture_forces(state);
            return;
        }
        let shares = plan.shares.as_ref().expect("built above");
        if shares.worth {
            // Each thread owns a range of masses and walks, in link order, the links that touch
            // them, adding each force to the ends it owns only: every mass still sums its links
            // in link order, from what the macro-links put there, so the bits are the
            // one-thread loop's. No thread writes another's masses.
            let walk = OwnedLinks {
                state,
                force: Shared(masses.force.as_mut_ptr()),
                active: Shared(links.active.as_mut_ptr()),
                ends,
                law,
                activity,
                plan,
                columns: None,
            };
            // SAFETY: each member writes its own masses only (`OwnedLinks::walk`).
            par.members(|t, threads| unsafe { walk.walk(t, threads) });
            links.record_rupture_forces(state);
            return;
        }
        par.for_each_chunk_zip(
            &mut links.force,
            &mut links.active,
            LANES,
            |g, out, active| {
                let l = g * LANES;
                if out.len() == LANES && plan.is_plain(g) {
                    // SAFETY: as in the sequential loop; `out` is a whole group.
                    out.copy_from_slice(&unsafe { plain_group(state, ends, plan, l) });
                } else {
                    for (j, (out, active)) in out.iter_mut().zip(active).enumerate() {
                        *out = link_force(l + j, active);
                    }
                }
            },
        );
        let link_force = &links.force;
        par.for_each(&mut masses.force, |i, f| {
            let mut acc = *f;
            for &entry in incidence.of(i) {
                let lf = link_force[(entry >> 1) as usize];
                if entry & 1 == 0 {
                    acc += lf;
                } else {
                    acc -= lf;
                }
            }
            *f = acc;
        });
    }

    /// One whole step without Bevy: for each of the scheme's passes, forces (gravity `g` if
    /// given, then links) and integration. Returns false if the state became non-finite.
    pub fn step(
        &mut self,
        h: f32,
        integrator: Integrator,
        par: &Parallelism,
        gravity: Option<V>,
    ) -> bool {
        let field = MassField::gravity(gravity.map(|g| (g, ALL_GROUPS)));
        if let Some(finite) = self.step_fused(h, integrator, par, &field) {
            return finite;
        }
        let mut finite = true;
        for pass in 0..integrator.passes() {
            match gravity {
                // The clear and gravity in one pass: `ZERO + g m`, their bits.
                Some(g) if !self.stages_apart => {
                    clear_forces_to_gravity(&mut self.masses, g, ALL_GROUPS, par);
                }
                Some(g) => {
                    self.clear_forces(par);
                    apply_gravity(&mut self.masses, g, ALL_GROUPS, par);
                }
                None => self.clear_forces(par),
            }
            self.distribute_link_forces(par);
            finite &= integrator.integrate_pass(self, pass, h, par);
        }
        finite
    }
}

/// Adds the forces of the links `links` to their ends on one thread, link by link in order
/// (`+F` at end `a`, `−F` at end `b`), as they are computed: plain spring-dampers through the
/// specialised kernels (eight links at once where pairs of plain groups follow each other, four
/// otherwise), the others through their general law. `links` starts at a whole group; it ends
/// at one, or at the table's end.
///
/// # Safety
/// `plan` is a fresh plan of this table that fits `state` and `force` (`LinkPlan::fits`);
/// `columns`, when given, hold the state of every end of the runs among `links`
/// ([`crate::columns`]).
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) unsafe fn scatter_links<V: Vector>(
    state: &[State<V>],
    force: &mut [V],
    active: &mut [bool],
    ends: &[[u32; 2]],
    law: &[LinkLaw],
    activity: &[Activity],
    plan: &LinkPlan,
    links: core::ops::Range<usize>,
    columns: Option<&crate::columns::ColumnsRead>,
) {
    debug_assert!(links.start.is_multiple_of(LANES) && links.end <= ends.len());
    // Slices, not the `Vec`s: the scatter's stores cannot move a slice's pointer, so it stays
    // in a register.
    // SAFETY: every end is below the plan's bound, which fits `force` (the caller's contract).
    let scatter = |force: &mut [V], [a, b]: [u32; 2], f: V| unsafe {
        *force.get_unchecked_mut(a as usize) += f;
        *force.get_unchecked_mut(b as usize) -= f;
    };
    let link_force = |l: usize, active: &mut bool| force_of(state, ends, law, activity, l, active);
    // Whole groups up to `links.end`; the links after the last whole group one by one.
    let groups = (links.end / LANES).min(ends.len() / LANES);
    let mut g = links.start / LANES;
    while g < groups {
        let l = g * LANES;
        let run = plan.octet_run(g, groups);
        if run > g {
            // SAFETY: as below, for whole groups; `octet_run` checked `octets`; the force
            // table is this loop's alone.
            unsafe {
                let force = force.as_mut_ptr();
                scatter_octets(state, force, ends, plan, l..run * LANES, None, columns)
            };
            g = run;
            continue;
        }
        if plan.is_plain(g) {
            // SAFETY: a fresh plan of this table, checked to fit it; a whole group.
            let f = unsafe { plain_group(state, ends, plan, l) };
            for (j, f) in f.into_iter().enumerate() {
                scatter(force, ends[l + j], f);
            }
        } else {
            for l in l..l + LANES {
                scatter(force, ends[l], link_force(l, &mut active[l]));
            }
        }
        g += 1;
    }
    for l in (groups * LANES).max(links.start)..links.end {
        scatter(force, ends[l], link_force(l, &mut active[l]));
    }
}

impl<V: Vector> Model<V> {
    /// One step of a one-pass scheme (LeapFrog, symplectic Euler) with the macro-links of
    /// `field` (gravity, drag, ground planes) as its only macro-links, its stages fused: on
    /// several threads one parallel region, on one a single sweep. Returns whether the state
    /// stayed finite, or `None` — nothing done — when the stages must run apart (another
    /// scheme, a table in no particular order on several threads, [`Model::keep_stages_apart`]).
    /// The bits are the stages' either way.
    pub fn step_fused(
        &mut self,
        h: f32,
        integrator: Integrator,
        par: &Parallelism,
        field: &MassField<'_, V>,
    ) -> Option<bool> {
        // What a step before summed, if no one took it, is not this step's.
        self.tally.last = None;
        self.tally.last_work = None;
        let region = self.step_in_one_region(h, integrator, par, field);
        if region.is_some() {
            self.fused_threads = par.threads();
            return region;
        }
        let sweep = self.step_in_one_sweep(h, integrator, par, field);
        if sweep.is_some() {
            self.fused_threads = 1;
        }
        sweep
    }

    /// The threads the last fused step ([`Model::step_fused`]) ran on: those of its
    /// [`Parallelism`] when it ran in one region, 1 in one sweep; 0 before any.
    pub fn fused_threads(&self) -> usize {
        self.fused_threads
    }
}

/// The force on end `a` of link `l` at `state`, zero when the link's condition keeps it
/// inactive (`active` says which): the general law, which every kernel's bits equal.
#[inline]
fn force_of<V: Vector>(
    state: &[State<V>],
    ends: &[[u32; 2]],
    law: &[LinkLaw],
    activity: &[Activity],
    l: usize,
    active: &mut bool,
) -> V {
    let [a, b] = ends[l];
    let (sa, sb) = (state[a as usize], state[b as usize]);
    let delta = sb.position - sa.position;
    *active = match activity[l] {
        Activity::Always => true,
        condition => condition.allows(delta.length()),
    };
    if *active {
        law[l].force(delta, sb.velocity - sa.velocity)
    } else {
        V::ZERO
    }
}

impl<V: Vector> LinkTable<V> {
    /// Records the forces of the rupture links that may break by force, from `state` (the
    /// state the link stage reads): the only link forces read again after the stage (a break
    /// by force), recorded for them alone instead of 16 bytes for every link.
    ///
    /// Reads the plan's list of them (`LinkPlan::force_limited`, refreshed before every link
    /// stage and step that calls this): a lattice of 150,000 rupture links that break by
    /// distance alone scanned all their thresholds serially at every step, 1.8 MB read while
    /// the other members waited.
    pub(crate) fn record_rupture_forces(&mut self, state: &[State<V>]) {
        for &l in &self.plan.force_limited {
            let l = l as usize;
            let mut active = false;
            self.force[l] = force_of(state, &self.ends, &self.law, &self.activity, l, &mut active);
        }
    }
}

/// What a member of several threads needs to add the forces of the links touching its own
/// masses to those masses, and to no others ([`OwnedLinks::walk`]).
pub(crate) struct OwnedLinks<'a, V> {
    pub(crate) state: &'a [State<V>],
    pub(crate) force: Shared<V>,
    pub(crate) active: Shared<bool>,
    pub(crate) ends: &'a [[u32; 2]],
    pub(crate) law: &'a [LinkLaw],
    pub(crate) activity: &'a [Activity],
    pub(crate) plan: &'a LinkPlan,
    /// The state's columns, when they hold every end of the runs ([`crate::columns`]).
    pub(crate) columns: Option<crate::columns::ColumnsRead>,
}

// SAFETY: the columns are only read during a walk, while no one writes them.
unsafe impl<V: Send + Sync> Sync for OwnedLinks<'_, V> {}

impl<V: Vector> OwnedLinks<'_, V> {
    /// The force on end `a` of link `l`, zero when its condition keeps it inactive.
    #[inline]
    fn link_force(&self, l: usize, active: &mut bool) -> V {
        force_of(self.state, self.ends, self.law, self.activity, l, active)
    }

    /// Member `t` of `threads`: walks, in link order, the links touching the masses it owns
    /// (`shares.masses(t)`, [`crate::shares`]) and adds each force to the ends in that range only (and
    /// sets a link's activity flag when it owns the link's end `a`).
    ///
    /// # Safety
    /// The plan was built for these tables with `threads` shares and fits the state (as
    /// `distribute_link_forces` checks); while this runs no other thread writes this member's
    /// masses' forces or those flags, nor any state.
    pub(crate) unsafe fn walk(&self, t: usize, threads: usize) {
        let shares = self
            .plan
            .shares
            .as_ref()
            .expect("shares built for the walk");
        debug_assert_eq!(shares.links.len(), threads);
        let range = shares.links[t].clone();
        // SAFETY: as this function's.
        unsafe { self.walk_links(range.start / LANES, range.end, shares.masses(t)) };
    }

    /// Walks, in link order, the groups of [`LANES`] links from group `from` to the one holding
    /// link `to - 1`, adding each force to the ends in `mine` only (and setting a link's
    /// activity flag when `mine` holds its end `a`); returns the group it stopped at, where a
    /// walk over more of the table goes on (the links of a group are walked once).
    ///
    /// # Safety
    /// The plan fits the state (as `distribute_link_forces` checks); while this runs no other
    /// thread writes the forces of `mine`, the flags of the links whose end `a` it holds, nor
    /// any state this walk reads.
    pub(crate) unsafe fn walk_links(&self, from: usize, to: usize, mine: Range<usize>) -> usize {
        let (state, force, active, ends, plan) =
            (self.state, &self.force, &self.active, self.ends, self.plan);
        let n_links = ends.len();
        let owns = |i: u32| mine.contains(&(i as usize));
        // SAFETY: a thread writes only the masses of its own share, and a link's flag only
        // when it owns the link's end `a`: no element has two writers.
        let add = |[a, b]: [u32; 2], f: V| unsafe {
            if owns(a) {
                *force.at(a as usize) += f;
            }
            if owns(b) {
                *force.at(b as usize) -= f;
            }
        };
        let to = to.min(n_links);
        let mut g = from;
        while g * LANES < to {
            let l = g * LANES;
            // Whole pairs of plain groups, up to the end of this member's links.
            let run = plan.octet_run(g, to.div_ceil(LANES).min(n_links / LANES));
            if run > g {
                // SAFETY: as in the one-thread loop; only this member's masses are written.
                unsafe {
                    scatter_octets(
                        state,
                        force.at(0),
                        ends,
                        plan,
                        l..run * LANES,
                        Some(mine.clone()),
                        self.columns.as_ref(),
                    )
                };
                g = run;
                continue;
            }
            if l + LANES <= n_links && plan.is_plain(g) {
                // SAFETY: as in the one-thread loop.
                let f = unsafe { plain_group(state, ends, plan, l) };
                for (j, f) in f.into_iter().enumerate() {
                    add(ends[l + j], f);
                }
            } else {
                for (l, &end) in ends.iter().enumerate().take(n_links.min(l + LANES)).skip(l) {
                    let mut acts = false;
                    let f = self.link_force(l, &mut acts);
                    if owns(end[0]) {
                        // SAFETY: see `add`.
                        unsafe { *active.at(l) = acts };
                    }
                    add(end, f);
                }
            }
            g += 1;
        }
        g
    }
}

#[cfg(test)]
mod tests {
    use crate::Integrator;
    use crate::law::LinkLaw;
    use crate::model::{Activity, Model};
    use crate::parallel::{MIN_REGION_WORK, Parallelism};
    use crate::vector::Vector;
    use glam::{Vec3, Vec3A};

    /// A 1D mass on a spring to a fixed point follows the course notes' recurrence
    /// `x(n+1) = (2 - Ka - Za) x(n) - (1 - Za) x(n-1)` (displacements from rest).
    #[test]
    fn leapfrog_follows_the_seed_recurrence() {
        let (ka, za, h) = (0.3_f32, 0.05_f32, 1e-3_f32);
        let mut m = Model::<f32>::new();
        let anchor = m.add_fixed(0.0).unwrap();
        let bob = m.add_particle(1.0, 1.0, 0.0).unwrap();
        let law = LinkLaw::spring_damper(ka / (h * h), za / h, 1.0);
        m.add_link(anchor, bob, law).unwrap();
        m.masses.state[1].position = 1.1;
        let par = Parallelism::Sequential;
        let mut x = vec![0.1_f64];
        for _ in 0..40 {
            m.step(h, Integrator::LeapFrog, &par, None);
            x.push(f64::from(m.masses.state[1].position) - 1.0);
        }
        for n in 1..x.len() - 1 {
            let predicted =
                (2.0 - f64::from(ka) - f64::from(za)) * x[n] - (1.0 - f64::from(za)) * x[n - 1];
            assert!(
                (x[n + 1] - predicted).abs() < 2e-6,
                "step {n}: {} vs {predicted}",
                x[n + 1]
            );
        }
    }

    #[test]
    fn one_and_two_threads_give_the_same_bits() {
        same_bits_on_any_threads::<Vec3>();
        // The eight-lane kernel's path (owned ranges inside the octets).
        same_bits_on_any_threads::<glam::Vec3A>();
        same_bits_on_any_threads::<glam::Vec2>();
    }

    /// A LeapFrog step on a team splits from [`MIN_REGION_WORK`] — `(links + masses)` times
    /// the dimension — and stays on one thread below it, in 1D as in 3D; the same bits as one
    /// thread either side, on a team of three too (shares of a few hundred masses).
    #[test]
    fn a_step_splits_from_the_measured_work() {
        fn run<V: Vector>(n: usize, threads: usize) -> (bool, Vec<[u32; 3]>) {
            let mut m = Model::<V>::new();
            for i in 0..n {
                let x = V::from_vec3(Vec3::new(i as f32 * 0.1, 0.0, 0.0));
                let mass = 1.0 + (i % 3) as f32;
                // A plucked string: its first mass held, a few displaced.
                let v = V::from_vec3(Vec3::splat(if i % 97 == 5 { 0.3 } else { 0.0 }));
                if i == 0 {
                    m.add_fixed(x)
                } else {
                    m.add_particle(mass, x, v)
                }
                .unwrap();
            }
            for i in 0..n as u32 - 1 {
                let law = LinkLaw::spring_damper(100.0, 0.1, 0.1);
                m.add_link(i, i + 1, law).unwrap();
            }
            let par = Parallelism::with_threads(threads).unwrap();
            for _ in 0..50 {
                assert!(m.step(1e-3, Integrator::LeapFrog, &par, None));
            }
            let bits = |v: V| v.to_vec3().to_array().map(f32::to_bits);
            let moved = m.masses.state.iter().map(|s| bits(s.position)).collect();
            (m.links.plan.shares.is_some(), moved)
        }
        assert_eq!(
            MIN_REGION_WORK, 8_000,
            "the sizes below sit either side of it"
        );
        // 1D: 3,999 + 4,000 = 7,999 below; 4,000 + 4,001 = 8,001 at the cut.
        // 3D: 3 × (1,332 + 1,333) = 7,995 below; 3 × (1,333 + 1,334) = 8,001 at the cut.
        for (name, below, at) in [
            ("1D", run::<f32>(4_000, 2), run::<f32>(4_001, 2)),
            ("3D", run::<Vec3A>(1_333, 2), run::<Vec3A>(1_334, 2)),
        ] {
            assert!(
                !below.0,
                "{name}: below the cut the step stays on one thread"
            );
            assert!(at.0, "{name}: from the cut the step runs in one region");
        }
        for (name, two, one, three) in [
            (
                "1D",
                run::<f32>(4_001, 2).1,
                run::<f32>(4_001, 1).1,
                run::<f32>(4_001, 3).1,
            ),
            (
                "3D",
                run::<Vec3A>(1_334, 2).1,
                run::<Vec3A>(1_334, 1).1,
                run::<Vec3A>(1_334, 3).1,
            ),
        ] {
            assert!(
                two == one && three == one,
                "{name}: the threads changed the bits"
            );
        }
    }

    /// A chain with a second neighbour, one rupture link and a mass whose velocity is set
    /// mid-run, stepped on one thread (in one sweep and in three passes), on teams of two and three with the step in one region
    /// and with its stages apart, and on a rayon pool: the same states and the same recorded
    /// rupture force, to the bit.
    fn same_bits_on_any_threads<V: Vector>() {
        let build = || {
            let mut m = Model::<V>::new();
            // Above the link stage's cut-off (two links a mass).
            let n = 21_000;
            for i in 0..n {
                let x = V::from_vec3(Vec3::new(i as f32 * 0.1, (i % 7) as f32 * 0.01, 0.0));
                if i == 0 {
                    m.add_fixed(x).unwrap();
                } else {
                    m.add_particle(1.0 + (i % 3) as f32, x, V::ZERO).unwrap();
                }
            }
            for i in 0..n - 1 {
                let law = LinkLaw::spring_damper(100.0, 0.1, 0.09);
                m.add_link(i, i + 1, law).unwrap();
                if i + 5 < n {
                    m.add_link(i, i + 5, law).unwrap();
                }
            }
            // A finite force limit, never reached: its force is recorded at every step.
            let never = crate::BreakThresholds {
                break_distance: 1e6,
                break_force: 1e9,
            };
            let law = LinkLaw::spring_damper(50.0, 0.2, 0.3);
            m.add_conditional_link(10_000, 10_003, law, Activity::Always, Some(never))
                .unwrap();
            m
        };
        let bits = |v: V| v.to_vec3().to_array().map(f32::to_bits);
        let run = |par: Parallelism, apart: bool| {
            let mut m = build();
            if apart {
                m.keep_stages_apart();
            }
            // One thread: the sweep unless the stages are apart (then three passes).
            let g = Some(V::from_vec3(Vec3::NEG_Y * 9.81));
            for step in 0..200 {
                if step == 100 {
                    m.masses.state[7_000].velocity = V::from_vec3(Vec3::X);
                    m.masses.fresh[7_000] = true;
                }
                assert!(m.step(1e-3, Integrator::LeapFrog, &par, g));
            }
            let states: Vec<_> = m
                .masses
                .state
                .iter()
                .map(|s| (bits(s.position), bits(s.velocity)))
                .collect();
            let last = m.links.len() - 1;
            (states, bits(m.links.force[last]))
        };
        let one = run(Parallelism::Sequential, false);
        for (name, par, apart) in [
            ("one, three passes", Parallelism::Sequential, true),
            (
                "two, one region",
                Parallelism::with_threads(2).unwrap(),
                false,
            ),
            (
                "two, stages apart",
                Parallelism::with_threads(2).unwrap(),
                true,
            ),
            (
                "three, one region",
                Parallelism::with_threads(3).unwrap(),
                false,
            ),
            ("rayon", Parallelism::rayon(2).unwrap(), false),
        ] {
            assert!(run(par, apart) == one, "{name} threads changed the bits");
        }
    }
}
