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
//! The operations are the separate stages', on the same elements, in the same order: the bits
//! are those of one thread (tested in `stages.rs` with the stages apart and together), wherever
//! the bounds between the members' shares fall — and they move, to follow the members' measured
//! speeds ([`crate::shares`]).
//!
//! The divergence watch's sums ([`Model::tally_motion_energy`], [`Model::tally_external_work`])
//! are each member's for its own masses: the work terms as it starts their forces, the energy
//! of the whole blocks of its share as it integrates them; the blocks across a bound between
//! two shares are summed after the region.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use crate::columns::copy_states;
use crate::energy::{BLOCK, BlockTally, find_works, sum_blocks, work_sum};
use crate::integrator::{Integrator, kick_drift_all};
use crate::macro_links::MassField;
use crate::model::Model;
use crate::parallel::{Parallelism, Shared};
use crate::shares::Shares;
use crate::stages::OwnedLinks;
use crate::vector::Vector;

impl<V: Vector> Model<V> {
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
        self.refresh_incidence();
        let Model {
            masses,
            links,
            incidence,
            columns,
            field_mass_by_mass,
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
        // The state's columns for the link runs: each member copies its own masses' states,
        // and after a barrier every member's links read them. In 2D; a 3D region reads its
        // runs from the rows, faster on two threads than the copy's phase and barrier (medians
        // of 16 alternated runs, 0.31 / 0.335 / 0.345 against 0.345 / 0.355 / 0.36 naive
        // steps at 128² / 256² / 316²: `docs/perf`, change 48).
        let reads_columns = plan.reads_columns::<V>(n) && (V::DIM == 2 || plan.region_columns);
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
                let walk = OwnedLinks {
                    // SAFETY: no one writes a state before the barrier.
                    state: unsafe { core::slice::from_raw_parts(state.ptr(), n) },
                    force: Shared(force.ptr()),
                    active: Shared(active.ptr()),
                    ends,
                    law,
                    activity,
                    plan,
                    // The columns were written before the barrier, and are only read now.
                    columns: reads_columns.then(|| columns.read()),
                };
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
        if reads_columns {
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
