//! One parallel region per step: the course notes' structure — all links, a barrier, all
//! masses — for the one-pass schemes (LeapFrog, symplectic Euler) on several threads.
//!
//! [`Model::step`] otherwise runs each stage (clear, gravity, links, integration) as a stage of
//! its own: the team's helpers are woken and joined four times a step. Here they are woken once:
//! each member owns a range of masses; it sets their forces to what gravity, drag and the
//! ground put there (the clear and those macro-links fused: [`MassField`]), walks the links
//! that touch them adding each force to its own masses only ([`crate::stages::OwnedLinks`]),
//! waits at one barrier for the others (every force is final, and no state is read any more),
//! then integrates its own masses — still in its cache.
//!
//! Where the one-thread step sweeps its table in chunks ([`crate::sweep`]) and the states are
//! 3D (a rope: not a dense net, no columns), each member sweeps its share the same way instead —
//! its links in chunks, each of its masses integrated as soon as no later link touches it, its
//! forces and states still in the cache — but for the masses another member's walk reads
//! ([`Shares::early`](crate::shares::Shares)), integrated after the barrier.
//!
//! The operations are the separate stages', on the same elements, in the same order: the bits
//! are those of one thread (tested in `stages.rs` with the stages apart and together), wherever
//! the bounds between the members' shares fall — and they move, to follow the members' measured
//! speeds ([`crate::shares`]).
//!
//! The divergence watch's sums ([`Model::tally_motion_energy`], [`Model::tally_external_work`])
//! are each member's for its own masses: the work terms as it starts their forces, the energy
//! of the whole blocks of its share as it integrates them; the blocks across a bound between
//! two shares are summed after the region.

use core::ops::Range;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use crate::columns::copy_states;
use crate::energy::{BLOCK, BlockTally, find_works, sum_blocks, work_sum};
use crate::integrator::{Integrator, kick_drift_all};
use crate::lanes::LANES;
use crate::macro_links::MassField;
use crate::model::Model;
use crate::parallel::{MIN_SWEPT_REGION_BYTES, Parallelism, Shared};
use crate::shares::Shares;
use crate::stages::OwnedLinks;
use crate::sweep::{CHUNK, dense_3d};
use crate::vector::Vector;

impl<V: Vector> Model<V> {
    /// Makes each member of a one-region step make three passes over its share (its masses'
    /// starting forces, its links, its integration) instead of sweeping it where the
    /// one-thread step sweeps: the baseline of `benches/step.rs` (the same bits either way).
    pub fn keep_region_in_passes(&mut self) {
        self.region_passes = true;
    }

    /// Runs the stages of one [`Model::step`] apart — the clear and gravity as two passes, and
    /// on several threads one region a stage — as before they were fused (the baseline of
    /// `benches/step.rs`; the same bits either way).
    pub fn keep_stages_apart(&mut self) {
        self.stages_apart = true;
    }

    /// The step in one region, when it applies: a one-pass scheme, a step large enough to
    /// split over several threads ([`MIN_REGION_WORK`](crate::parallel::MIN_REGION_WORK)), and
    /// a link table ordered enough for owned ranges. Returns whether the
    /// state stayed finite, or `None` when the separate stages must run instead.
    pub(crate) fn step_in_one_region(
        &mut self,
        h: f32,
        integrator: Integrator,
        par: &Parallelism,
        field: &MassField<'_, V>,
    ) -> Option<bool> {
        let half_start = integrator.kick_drift_half_start()?;
        let (links, masses) = (self.links.len(), self.masses.len());
        if self.stages_apart || !par.splits_step(links, masses, V::DIM) {
            return None;
        }
        let threads = par.threads();
        #[cfg(test)]
        let self_swept = self.region_swept;
        self.refresh_incidence();
        let Model {
            masses,
            links,
            incidence,
            columns,
            field_mass_by_mass,
            region_passes,
            tally,
            ..
        } = self;
        let lanes = !*field_mass_by_mass;
        links.refresh_plan();
        let n = masses.len();
        if !links.plan.shares(threads, n, links.len(), incidence).worth {
            return None;
        }
        assert!(
            links.plan.fits(n) && masses.force.len() == n,
            "a link names a mass the table no longer has ({n} masses, {} forces)",
            masses.force.len()
        );
        // The rupture links' forces, recorded from the state before it moves.
        links.record_rupture_forces(&masses.state);
        // The state's columns for the link runs: each member copies its own masses' states,
        // and after a barrier every member's links read them. In 2D; a 3D region reads its
        // runs from the rows, faster on two threads than the copy's phase and barrier (medians
        // of 16 alternated runs, 0.31 / 0.335 / 0.345 against 0.345 / 0.355 / 0.36 naive
        // steps at 128² / 256² / 316²: `docs/perf`, change 48).
        let reads_columns =
            links.plan.reads_columns::<V>(n) && (V::DIM == 2 || links.plan.region_columns);
        // A member sweeps its share as the one-thread step sweeps the table (its links in
        // chunks, each mass integrated once no later link touches it), but for the masses
        // another member's walk reads, integrated after the barrier: where that saves trips to
        // memory (`MIN_SWEPT_REGION_BYTES`), in 3D, for a net that is not dense (a rope).
        let bytes =
            n * (core::mem::size_of::<crate::model::State<V>>() + core::mem::size_of::<V>());
        #[cfg(test)]
        let bytes = if self_swept { usize::MAX } else { bytes };
        let sweeps = V::DIM == 3
            && bytes >= MIN_SWEPT_REGION_BYTES
            && !dense_3d::<V>(links.len(), n)
            && !reads_columns
            && !*region_passes;
        if sweeps {
            links.plan.build_frontiers(&links.ends, n);
        }
        // One origin for every access to the state and the forces during the region: the
        // members read the state and write their forces through these in the first phase, and
        // write their states and read their forces in the second.
        let state = Shared(masses.state.as_mut_ptr());
        let force = Shared(masses.force.as_mut_ptr());
        let active = Shared(links.active.as_mut_ptr());
        let (ends, law, activity, plan) = (&links.ends, &links.law, &links.activity, &links.plan);
        let shares: &Shares = plan.shares.as_ref().expect("built above");
        // Each member's work, its waits at the barriers left out: what the split follows.
        let timed = |t: usize, work: &dyn Fn()| {
            let start = Instant::now();
            work();
            shares.record(t, start.elapsed().as_nanos() as u64);
        };
        let (mass, inv_mass, groups) = (&masses.mass, &masses.inv_mass, &masses.groups);
        let (fresh, radius) = (&masses.fresh, &masses.radius);
        if reads_columns {
            columns.resize(n);
        }
        let columns = columns.pointers();
        let copy = |t: usize, _| {
            timed(t, &|| {
                // SAFETY: no one writes a state in this phase; each member writes the columns
                // of its own masses, which have room for all `n`.
                unsafe {
                    let state = core::slice::from_raw_parts(state.ptr(), n);
                    copy_states(&columns, state, shares.masses(t));
                }
            })
        };
        // The work of the starting forces: each member finds its masses' terms as it starts
        // their forces.
        let (work, gravity) = (tally.work_wanted, tally.gravity);
        if work {
            tally.works.resize(n, 0.0);
        }
        let works = Shared(tally.works.as_mut_ptr());
        // The whole state table, read by the links: in the passes no one writes a state before
        // the barrier; while members sweep, the states one writes are those no other reads
        // (`Shares::early`), and its own it writes between its walks.
        let rows = || unsafe { core::slice::from_raw_parts(state.ptr(), n) };
        // A member's walk over the links (`OwnedLinks::walk_links`), reading `columns` too
        // where they hold the runs' ends.
        let walker = |columns: Option<crate::columns::ColumnsRead>| OwnedLinks {
            state: rows(),
            force: Shared(force.ptr()),
            active: Shared(active.ptr()),
            ends,
            law,
            activity,
            plan,
            columns,
        };
        let forces = |t: usize, threads: usize| {
            timed(t, &|| {
                let mine = shares.masses(t);
                {
                    // SAFETY: no one writes a state before the barrier; the forces of this
                    // member's share are its own (the slice ends before its walk writes them).
                    let (state, force) = unsafe {
                        (
                            core::slice::from_raw_parts(state.ptr(), n),
                            force.slice(mine.clone()),
                        )
                    };
                    let r = mine.clone();
                    field.set_forces(
                        &state[mine.clone()],
                        force,
                        &mass[r.clone()],
                        &inv_mass[r.clone()],
                        &groups[r.clone()],
                        &radius[r],
                        lanes,
                    );
                    if work {
                        // SAFETY: as the forces, this member's entries of `works` (room for
                        // the `n` masses) are its own.
                        let out = unsafe { works.slice(mine.clone()) };
                        let r = mine.start;
                        let (m, w, k) = (&mass[r..], &inv_mass[r..], &groups[r..]);
                        find_works(out, &state[r..], force, m, w, k, gravity, h);
                    }
                }
                // The columns were written before the barrier, and are only read now.
                let walk = walker(reads_columns.then(|| columns.read()));
                // SAFETY: this member writes its own masses' forces and flags only.
                unsafe { walk.walk(t, threads) };
            })
        };
        // The energy of motion, when tallied: each member sums the blocks inside its share
        // as it integrates them (while in its cache); the blocks across a bound between two
        // shares are summed after the region.
        let energy = tally
            .wanted
            .then(|| BlockTally::new(mass, inv_mass, groups, tally.gravity));
        let blocks = n.div_ceil(BLOCK);
        if energy.is_some() {
            tally.blocks.resize(blocks, (0.0, 0.0));
        }
        let sums = Shared(tally.blocks.as_mut_ptr());
        let finite = AtomicBool::new(true);
        let integrate = |t: usize, _| {
            timed(t, &|| {
                let mine = shares.masses(t);
                // The share in pieces that end on the blocks' bounds, so that each whole
                // block's sums are taken right after its integration.
                let mut start = mine.start;
                while start < mine.end {
                    let end = ((start / BLOCK + 1) * BLOCK).min(mine.end);
                    // SAFETY: the members' shares are disjoint; every force is final (the
                    // barrier): no one writes forces now, nor reads another's state.
                    let (part, forces) = unsafe {
                        (
                            state.slice(start..end),
                            core::slice::from_raw_parts(force.ptr().add(start), end - start),
                        )
                    };
                    let ok = kick_drift_all(
                        part,
                        forces,
                        &inv_mass[start..end],
                        &fresh[start..end],
                        h,
                        half_start,
                    );
                    if !ok {
                        finite.store(false, Ordering::Relaxed);
                    }
                    let whole = start.is_multiple_of(BLOCK) && (end - start == BLOCK || end == n);
                    if let (Some(energy), true) = (&energy, whole) {
                        // SAFETY: block `start / BLOCK` lies in this member's share, whose
                        // states are final and its own; its entry of `sums` is its alone.
                        unsafe {
                            let block = start / BLOCK;
                            let rows = core::slice::from_raw_parts(state.ptr(), n);
                            *sums.at(block) = energy.block(rows, block);
                        }
                    }
                    start = end;
                }
            })
        };
        // The sweeping members' phases: the forces of their shares and the integration of
        // the masses no other member reads, then, after the barrier, those others read.
        let start = |r: Range<usize>| {
            // SAFETY: the forces (and works) of a member's share are its own.
            let out = unsafe { force.slice(r.clone()) };
            let (m, w, k) = (&mass[r.clone()], &inv_mass[r.clone()], &groups[r.clone()]);
            let here = &rows()[r.clone()];
            field.set_forces(here, out, m, w, k, &radius[r.clone()], lanes);
            if work {
                // SAFETY: as the forces.
                let terms = unsafe { works.slice(r) };
                find_works(terms, here, out, m, w, k, gravity, h);
            }
        };
        let settle = |r: Range<usize>| {
            // SAFETY: these states are the member's own and final (their forces are); no one
            // else reads them now.
            let (part, forces) = unsafe {
                (
                    state.slice(r.clone()),
                    core::slice::from_raw_parts(force.ptr().add(r.start), r.len()),
                )
            };
            let (w, f) = (&inv_mass[r.clone()], &fresh[r]);
            if !kick_drift_all(part, forces, w, f, h, half_start) {
                finite.store(false, Ordering::Relaxed);
            }
        };
        // The energy of the whole blocks of `r`, integrated, from block `from` on; returns the
        // first block not summed.
        let sum_whole = |r: Range<usize>, from: usize| {
            let mut block = from.max(r.start.div_ceil(BLOCK));
            if let Some(energy) = &energy {
                while block * BLOCK < r.end && ((block + 1) * BLOCK).min(n) <= r.end {
                    // SAFETY: the block's states are final and this member's; its entry of
                    // `sums` is its alone.
                    unsafe { *sums.at(block) = energy.block(rows(), block) };
                    block += 1;
                }
            }
            block
        };
        let swept = |t: usize, _| {
            timed(t, &|| {
                let (own, early, walked) = (
                    shares.masses(t),
                    shares.early[t].clone(),
                    shares.links[t].clone(),
                );
                let frontiers = plan.frontiers.as_ref().expect("built above");
                let (mut weighed_to, mut settled_to) = (own.start, early.start);
                let (mut group, mut summed) = (walked.start / LANES, 0);
                for c in walked.start / CHUNK..walked.end.div_ceil(CHUNK) {
                    let w = (frontiers.weighed[c] as usize).clamp(own.start, own.end);
                    if w > weighed_to {
                        start(weighed_to..w);
                        weighed_to = w;
                    }
                    let walk = walker(None);
                    let to = ((c + 1) * CHUNK).min(walked.end);
                    // SAFETY: this member writes its own masses' forces and flags only.
                    group = unsafe { walk.walk_links(group, to, own.clone()) };
                    let s = (frontiers.settled[c] as usize)
                        .min(weighed_to)
                        .min(early.end);
                    if s > settled_to {
                        settle(settled_to..s);
                        settled_to = s;
                        summed = sum_whole(early.start..s, summed);
                    }
                }
                if weighed_to < own.end {
                    start(weighed_to..own.end);
                }
                if settled_to < early.end {
                    settle(settled_to..early.end);
                    sum_whole(early.start..early.end, summed);
                }
            })
        };
        let read_by_others = |t: usize, _| {
            timed(t, &|| {
                let (own, early) = (shares.masses(t), shares.early[t].clone());
                for r in [own.start..early.start, early.end..own.end] {
                    settle(r.clone());
                    sum_whole(r, 0);
                }
            })
        };
        if sweeps {
            par.members_in_phases([&swept, &read_by_others]);
        } else if reads_columns {
            par.members_in_phases([&copy, &forces, &integrate]);
        } else {
            par.members_in_phases([&forces, &integrate]);
        }
        if let Some(energy) = energy {
            // The blocks across a bound between two members' shares.
            for t in 1..threads {
                let bound = shares.masses(t).start;
                if !bound.is_multiple_of(BLOCK) && bound < n {
                    let block = bound / BLOCK;
                    tally.blocks[block] = energy.block(&masses.state, block);
                }
            }
            tally.last = Some(sum_blocks(tally.blocks.iter().copied()));
        }
        if work {
            tally.last_work = Some(work_sum(&tally.works, h));
        }
        masses.fresh.fill(false);
        let shares = links.plan.shares.as_mut().expect("built above");
        shares.balance(links.ends.len(), incidence);
        Some(finite.into_inner())
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use crate::energy::GravityField;
    use crate::team::Team;
    use crate::{Integrator, LinkLaw, Model, Parallelism, Vector};
    use glam::{Vec2, Vec3A};

    /// A rope of `n` masses, its first fixed, with a few longer links — within a share, and
    /// across the bound of an even split — so that what a member's walk reads of the other's
    /// share spans more than a block.
    fn rope<V: Vector>(n: u32) -> Model<V> {
        let mut m = Model::new();
        m.add_fixed(V::ZERO).unwrap();
        for i in 1..n {
            let x = V::from_vec3(glam::Vec3::new(0.1 * i as f32, 0.01 * (i % 7) as f32, 0.0));
            m.add_particle(0.5 + 0.001 * (i % 5) as f32, x, V::ZERO)
                .unwrap();
        }
        let law = LinkLaw::spring_damper(2_000.0, 0.5, 0.098);
        for i in 0..n - 1 {
            m.add_link(i, i + 1, law).unwrap();
            if i == 2_000 || i == n / 2 - 400 {
                m.add_link(i, i + 700, LinkLaw::spring_damper(50.0, 0.1, 69.0))
                    .unwrap();
            }
        }
        m
    }

    /// A rope on two members (that sweep their shares in 3D) gives the bits of one thread —
    /// states and the energy summed as the step integrates — with its members run together,
    /// one after the other in either order (a member that integrated early a mass the other's
    /// walk reads would show), with the shares at uneven bounds, and as the members' three
    /// passes did.
    fn members_give_one_threads_bits<V: Vector>() {
        let n = 20_000;
        let run = |par: &Parallelism, passes: bool, bounds: Option<Vec<usize>>| {
            let mut m = rope::<V>(n);
            if passes {
                m.keep_region_in_passes();
            } else {
                m.region_swept = true;
            }
            let g = V::from_vec3(glam::Vec3::NEG_Y * 9.81);
            m.tally_motion_energy(Some(GravityField {
                acceleration: g,
                groups: u32::MAX,
            }));
            let mut energies = Vec::new();
            for step in 0..40 {
                if let (1, Some(bounds)) = (step, bounds.clone()) {
                    let (_, links, incidence) = m.parts_mut();
                    let count = links.len();
                    links.plan.fix_shares_at(bounds, count, incidence);
                }
                if step == 15 {
                    m.masses.state[9_990].velocity = V::from_vec3(glam::Vec3::new(0.0, 4.0, 1.0));
                    m.masses.fresh[9_990] = true;
                }
                assert!(m.step(1e-4, Integrator::LeapFrog, par, Some(g)));
                energies.push(m.take_step_motion_energy());
            }
            let states: Vec<_> = m.masses.state.iter().map(|s| format!("{s:?}")).collect();
            (states, energies, m)
        };
        let (one, one_energy, _) = run(&Parallelism::Sequential, false, None);
        assert!(one_energy.iter().all(Option::is_some));
        let team = |t: Team| Parallelism::Team(Arc::new(t));
        for passes in [false, true] {
            for bounds in [
                None,
                Some(vec![0, 4_000, n as usize]),
                Some(vec![0, 13_008, n as usize]),
            ] {
                for (name, par) in [
                    ("two threads", Parallelism::with_threads(2).unwrap()),
                    ("in order", team(Team::serial_in_order(2))),
                    ("reversed", team(Team::serial_reversed(2))),
                ] {
                    let (states, energy, m) = run(&par, passes, bounds.clone());
                    let shares = m.links.plan.shares.as_ref().expect("the region ran");
                    if !passes {
                        // The members did integrate most of their masses before the barrier.
                        for t in 0..2 {
                            let (own, early) = (shares.masses(t), shares.early[t].clone());
                            assert!(
                                early.len() * 10 > own.len() * 9,
                                "{name}: {own:?} {early:?}"
                            );
                        }
                    }
                    assert!(states == one, "{name}, {bounds:?}, passes {passes}: states");
                    assert!(
                        energy == one_energy,
                        "{name}, {bounds:?}, passes {passes}: energy"
                    );
                }
            }
        }
    }

    #[test]
    fn a_regions_members_give_one_threads_bits_on_ropes_in_1d_2d_and_3d() {
        members_give_one_threads_bits::<f32>();
        members_give_one_threads_bits::<Vec2>();
        members_give_one_threads_bits::<Vec3A>();
    }
}
