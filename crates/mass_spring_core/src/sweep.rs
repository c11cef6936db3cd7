//! One step on one thread in one sweep: the clear, the links and the integration behind two
//! frontiers, so that each mass is touched while it is still in the cache.
//!
//! [`Model::step`] otherwise makes three passes: one over the masses (every force set to its
//! weight, or to what gravity, drag and the ground put there: [`MassField`]), one over the
//! links (each force added to its ends), one over the masses again (LeapFrog). On a large model
//! the second pass over the masses reads back from the far cache what the first wrote and the
//! links read. Here the links run in chunks of [`CHUNK`] links; before a chunk, the masses its
//! links may touch get their starting force (every mass up to the largest end so far:
//! `Frontiers::weighed`); after it, the masses no later link touches are integrated (every mass
//! below the smallest end of the links still to come: `Frontiers::settled`). A model built in
//! order (a rope, a cloth row by row) integrates each mass about one row after its force was
//! started; a table in no particular order degrades to the three passes.
//!
//! The operations are the three passes', on the same elements, in the same order: each force
//! is `0 + m g` (then the drag and the ground's contacts), then its links in link order, before
//! its mass is integrated from the state the links read. The bits are the passes' (tested here,
//! in `stages.rs` with the stages apart and together, and in `macro_links/field.rs`).
//!
//! A dense 3D net — two links a mass or more ([`DENSE_LINKS_PER_MASS`]: a cloth has four, a
//! rope one) — runs its links in one pass instead, from the state's rows, between the masses'
//! two passes: its link tables outweigh its masses, and the chunks' interleaved walks over five
//! tables and the columns' copy cost more than a second pass over the masses saves once the
//! tables come from memory (the 316² cloth 0.59 → 0.56 and 0.53 → 0.47 naive steps in two runs
//! of `benches/step.rs`, the same at 128²; a rope of 10⁶ masses keeps its chunks: 0.70 against
//! 0.77 in three passes). The watch's sums stay in the passes.
//!
//! When the divergence watch asks ([`Model::tally_motion_energy`],
//! [`Model::tally_external_work`]), the sweep also sums the energy of motion of each block of
//! masses once its last mass is settled, and finds each mass's work term as its force is
//! started: the passes' sums, with their bits, while the masses are in the cache.

use crate::columns::copy_states;
use crate::energy::{BlockTally, find_works, work_sum};
use crate::integrator::{Integrator, kick_drift_all};
use crate::kernel::LinkPlan;
use crate::lanes::LANES;
use crate::macro_links::MassField;
use crate::model::{Model, State};
use crate::parallel::Parallelism;
use crate::parallel::Shared;
use crate::stages::scatter_links;
use crate::vector::Vector;

/// Links a chunk of the sweep runs between two moves of the frontiers (a multiple of the
/// eight-lane kernel's width): about two rows of a 128-wide cloth (256 measured the same).
pub(crate) const CHUNK: usize = 1024;

/// Links a mass from which the sweep runs its links in one pass, not in chunks.
pub(crate) const DENSE_LINKS_PER_MASS: usize = 2;

/// Whether `links` links over `masses` masses of `V` make a dense 3D net, whose sweep runs its
/// links in one pass between the masses' two instead of in chunks.
pub(crate) fn dense_3d<V: Vector>(links: usize, masses: usize) -> bool {
    V::DIM == 3 && links >= DENSE_LINKS_PER_MASS * masses
}

/// Where the frontiers stand after each chunk of links, derived from the link ends.
#[derive(Clone, Debug, Default)]
pub(crate) struct Frontiers {
    /// Per chunk `c`: one past the largest end of the links up to the end of chunk `c` (the
    /// masses that must have their weight before it runs).
    pub(crate) weighed: Vec<u32>,
    /// Per chunk `c`: the smallest end of the links after chunk `c` (every mass below it is
    /// final once chunk `c` has run; the mass count after the last chunk).
    pub(crate) settled: Vec<u32>,
    /// The most masses whose columns are needed at once ([`crate::columns`]): before chunk
    /// `c`, those from the smallest end of the links from chunk `c` on to one past the largest
    /// end up to its end (`weighed[c] − settled[c − 1]`).
    pub(crate) span: usize,
}

impl Frontiers {
    /// The frontiers of `ends` over `masses` masses.
    pub(crate) fn new(ends: &[[u32; 2]], masses: usize) -> Self {
        let chunks = ends.len().div_ceil(CHUNK);
        let mut weighed = Vec::with_capacity(chunks);
        let mut most = 0;
        for chunk in ends.chunks(CHUNK) {
            most = chunk.iter().fold(most, |m, &[a, b]| m.max(a.max(b) + 1));
            weighed.push(most);
        }
        let mut settled = vec![masses as u32; chunks];
        let mut least = masses as u32;
        for c in (0..chunks).rev() {
            settled[c] = least;
            let chunk = &ends[c * CHUNK..((c + 1) * CHUNK).min(ends.len())];
            least = chunk.iter().fold(least, |m, &[a, b]| m.min(a.min(b)));
        }
        let span = (0..chunks)
            .map(|c| weighed[c] - if c == 0 { 0 } else { settled[c - 1] })
            .max()
            .unwrap_or(0) as usize;
        Frontiers {
            weighed,
            settled,
            span,
        }
    }
}

impl LinkPlan {
    /// Builds the sweep's frontiers for `ends` over `masses` masses, unless they are built
    /// (the plan, and they with it, is rebuilt when the link table changes; the mass count may
    /// change alone).
    pub(crate) fn build_frontiers(&mut self, ends: &[[u32; 2]], masses: usize) {
        let fresh = self.frontiers.as_ref().is_some_and(|f| {
            f.weighed.len() == ends.len().div_ceil(CHUNK)
                && f.settled.last().is_none_or(|&s| s as usize == masses)
        });
        if !fresh {
            self.frontiers = Some(Frontiers::new(ends, masses));
        }
    }
}

impl<V: Vector> Model<V> {
    /// Runs a one-thread [`Model::step`] as three passes (weights, links, integration) instead
    /// of one sweep: the baseline of `benches/step.rs` (the same bits either way).
    pub fn keep_to_three_passes(&mut self) {
        self.three_passes = true;
    }

    /// Keeps the one-thread sweep's state columns for every mass instead of a ring of the
    /// masses needed at once ([`crate::columns`]): the baseline of `benches/step.rs` (the same
    /// bits either way).
    pub fn keep_columns_whole(&mut self) {
        self.whole_columns = true;
    }

    /// Runs a dense 3D net's sweep (two links a mass or more) in chunks between the frontiers,
    /// as a rope's, instead of its links in one pass between the masses' two: the baseline of
    /// `benches/step.rs` (the same bits either way).
    pub fn keep_sweep_in_chunks(&mut self) {
        self.sweep_in_chunks = true;
    }

    /// The step in one sweep, when it applies: a one-pass scheme and a link stage on one
    /// thread. Returns whether the state stayed finite, or `None` when the separate stages
    /// must run instead.
    pub(crate) fn step_in_one_sweep(
        &mut self,
        h: f32,
        integrator: Integrator,
        par: &Parallelism,
        field: &MassField<'_, V>,
    ) -> Option<bool> {
        let half_start = integrator.kick_drift_half_start()?;
        if self.stages_apart || self.three_passes || par.splits_links(self.links.len()) {
            return None;
        }
        let Model {
            masses,
            links,
            columns,
            whole_columns,
            sweep_in_chunks,
            field_mass_by_mass,
            tally,
            ..
        } = self;
        let lanes = !*field_mass_by_mass;
        links.refresh_plan();
        let n = masses.len();
        // The mass table is public: a caller who shrank it would leave links pointing past it.
        assert!(
            links.plan.fits(n) && masses.force.len() == n,
            "a link names a mass the table no longer has ({n} masses, {} forces)",
            masses.force.len()
        );
        // The rupture links' forces, recorded from the state before it moves.
        links.record_rupture_forces(&masses.state);
        let n_links = links.len();
        // A dense 3D net: its links in one chunk, from the state's rows. (A 2D net's rows cost
        // twice the loads of its columns, which keep paying: 0.375 against 0.39 naive steps
        // on the 128² cloth in 2D, medians of eight alternated runs.)
        let dense = dense_3d::<V>(n_links, n);
        let in_chunks = *sweep_in_chunks || *whole_columns || !dense;
        if in_chunks {
            links.plan.build_frontiers(&links.ends, n);
        }
        // One chunk: every mass weighed before it, every mass settled after it.
        let every_mass = [n as u32];
        let (weighed, settled, span): (&[u32], &[u32], usize) = match &links.plan.frontiers {
            Some(f) if in_chunks => (&f.weighed, &f.settled, f.span),
            _ => (&every_mass, &every_mass, n),
        };
        let (ends, law, activity, plan) = (&links.ends, &links.law, &links.activity, &links.plan);
        // The state's columns, for the link runs: copied with each mass's starting force, into
        // a ring of the masses needed at once.
        let reads_columns = in_chunks && plan.reads_columns::<V>(n);
        if reads_columns {
            if *whole_columns {
                columns.resize(n);
            } else {
                columns.ring(n, span);
            }
        }
        let columns = columns.pointers();
        let read = columns.read();
        let read = reads_columns.then_some(&read);
        let active: &mut [bool] = &mut links.active;
        let (mass, inv_mass, groups, fresh) = (
            &masses.mass,
            &masses.inv_mass,
            &masses.groups,
            &masses.fresh,
        );
        let radius = &masses.radius;
        let mut energy = tally
            .wanted
            .then(|| BlockTally::new(mass, inv_mass, groups, tally.gravity));
        // The work of the starting forces, each mass's term as its force is started.
        let (work, gravity) = (tally.work_wanted, tally.gravity);
        if work {
            tally.works.resize(n, 0.0);
        }
        let works = Shared(tally.works.as_mut_ptr());
        let (state, force) = (&mut masses.state[..], &mut masses.force[..]);
        // Zipped slices, no index: the loops carry no bounds check.
        let weigh = |state: &[State<V>], force: &mut [V], range: core::ops::Range<usize>| {
            let r = range.clone();
            field.set_forces(
                &state[range.clone()],
                &mut force[r.clone()],
                &mass[r.clone()],
                &inv_mass[r.clone()],
                &groups[r.clone()],
                &radius[r],
                lanes,
            );
            if work {
                // SAFETY: `works` holds the `n` masses; this loop alone writes it.
                let out = unsafe { works.slice(range.clone()) };
                let r = range.start;
                let (m, w, k) = (&mass[r..], &inv_mass[r..], &groups[r..]);
                find_works(out, &state[r..], &force[r..], m, w, k, gravity, h);
            }
        };
        let settle = |state: &mut [State<V>], force: &[V], range: core::ops::Range<usize>| {
            let r = range.clone();
            kick_drift_all(
                &mut state[range],
                &force[r.clone()],
                &inv_mass[r.clone()],
                &fresh[r],
                h,
                half_start,
            )
        };
        let (mut weighed_to, mut settled_to, mut finite) = (0, 0, true);
        for (c, (&w, &s)) in weighed.iter().zip(settled).enumerate() {
            let w = w as usize;
            if w > weighed_to {
                weigh(state, force, weighed_to..w);
                if reads_columns {
                    // SAFETY: the columns have room for the `n` masses, or are a ring of
                    // `span` or more, which this copy's masses and those the links
                    // from this chunk on read fit in; only those links read them.
                    unsafe { copy_states(&columns, state, weighed_to..w) };
                }
                weighed_to = w;
            }
            let chunk = if in_chunks {
                c * CHUNK..((c + 1) * CHUNK).min(n_links)
            } else {
                0..n_links
            };
            debug_assert!(chunk.start.is_multiple_of(LANES));
            // SAFETY: the plan is fresh and fits the state and the forces (asserted above).
            unsafe { scatter_links(state, force, active, ends, law, activity, plan, chunk, read) };
            let s = (s as usize).min(weighed_to);
            if s > settled_to {
                finite &= settle(state, force, settled_to..s);
                settled_to = s;
                if let Some(energy) = &mut energy {
                    energy.reach(state, settled_to);
                }
            }
        }
        weigh(state, force, weighed_to..n);
        finite &= settle(state, force, settled_to..n);
        if let Some(mut energy) = energy {
            energy.reach(state, n);
            tally.last = Some(energy.energy());
        }
        if work {
            tally.last_work = Some(work_sum(&tally.works, h));
        }
        masses.fresh.fill(false);
        Some(finite)
    }
}

#[cfg(test)]
mod tests {
    use super::{CHUNK, Frontiers};
    use crate::law::LinkLaw;
    use crate::model::{Activity, Model};
    use crate::parallel::Parallelism;
    use crate::vector::Vector;
    use crate::{BreakThresholds, Integrator};
    use glam::{Vec2, Vec3, Vec3A};

    /// A chain built in order: after chunk `c` the links up to `(c + 1) CHUNK` have run, the
    /// largest end so far is `(c + 1) CHUNK` and every mass below `(c + 1) CHUNK` is final.
    #[test]
    fn a_chain_in_order_settles_one_chunk_behind_the_links() {
        let n = 10 * CHUNK + 37;
        let ends: Vec<[u32; 2]> = (0..n as u32 - 1).map(|i| [i, i + 1]).collect();
        let f = Frontiers::new(&ends, n);
        assert_eq!(f.weighed.len(), 11);
        for c in 0..10 {
            assert_eq!(f.weighed[c] as usize, (c + 1) * CHUNK + 1);
            assert_eq!(f.settled[c] as usize, (c + 1) * CHUNK);
        }
        assert_eq!(f.weighed[10] as usize, n);
        assert_eq!(f.settled[10] as usize, n);
    }

    /// A link from the first mass to the last at the end of the table holds both back to the
    /// end: nothing below mass 0 settles early, and every mass is weighed at the first chunk.
    #[test]
    fn a_link_from_first_to_last_holds_the_frontiers() {
        let n = 3 * CHUNK;
        let mut ends: Vec<[u32; 2]> = (1..n as u32 - 1).map(|i| [i, i + 1]).collect();
        ends.insert(0, [0, n as u32 - 1]);
        ends.push([0, 1]);
        let f = Frontiers::new(&ends, n);
        assert!(f.weighed.iter().all(|&w| w as usize == n));
        assert!(f.settled[..f.settled.len() - 1].iter().all(|&s| s == 0));
    }

    /// The cloth below in 2D (the x–y plane, hanging along y): its runs are read from the
    /// state's columns too. The sweep (its columns a ring), the sweep with columns for every
    /// mass, the three passes and two threads give one set of bits, a mass thrown mid-run.
    #[test]
    fn a_2d_cloth_in_runs_gives_the_passes_bits() {
        let side = 105;
        let build = || {
            let mut m = Model::<Vec2>::new();
            let id = |i: usize, j: usize| (j * side + i) as u32;
            for j in 0..side {
                for i in 0..side {
                    let x = Vec2::new(i as f32, -(j as f32)) * 0.1;
                    let x = x + Vec2::new(0.0, 0.01 * (i % 3) as f32);
                    if j == 0 {
                        m.add_fixed(x).unwrap();
                    } else {
                        m.add_particle(0.01, x, Vec2::ZERO).unwrap();
                    }
                }
            }
            let mut add = |a: u32, b: u32| {
                let l0 = m.masses.state[a as usize]
                    .position
                    .distance(m.masses.state[b as usize].position);
                m.add_link(a, b, LinkLaw::spring_damper(50.0, 0.01, 0.98 * l0))
                    .unwrap();
            };
            for j in 0..side {
                (0..side - 1).for_each(|i| add(id(i, j), id(i + 1, j)));
                if j + 1 < side {
                    (0..side).for_each(|i| add(id(i, j), id(i, j + 1)));
                    (0..side - 1).for_each(|i| add(id(i, j), id(i + 1, j + 1)));
                    (0..side - 1).for_each(|i| add(id(i + 1, j), id(i, j + 1)));
                }
            }
            m
        };
        let run_in = |chunks: bool, whole: bool, three_passes: bool, threads: usize| {
            let mut m = build();
            if chunks {
                m.keep_sweep_in_chunks();
            }
            if whole {
                m.keep_columns_whole();
            }
            if three_passes {
                m.keep_to_three_passes();
            }
            let par = Parallelism::with_threads(threads).unwrap();
            for step in 0..50 {
                if step == 20 {
                    m.masses.state[700].velocity = Vec2::new(3.0, 1.0);
                    m.masses.fresh[700] = true;
                }
                assert!(m.step(1e-3, Integrator::LeapFrog, &par, Some(Vec2::NEG_Y * 9.81)));
            }
            let bits: Vec<_> = m
                .masses
                .state
                .iter()
                .map(|s| (s.position.to_array(), s.velocity.to_array()))
                .map(|(x, v)| (x.map(f32::to_bits), v.map(f32::to_bits)))
                .collect();
            (bits, m)
        };
        let run = |whole: bool, three_passes: bool, threads: usize| {
            run_in(true, whole, three_passes, threads)
        };
        let (swept, m) = run(false, false, 1);
        // In 2D a dense net keeps its chunks and columns (only a 3D one runs its links in
        // one pass).
        let (default, m_default) = run_in(false, false, false, 1);
        assert!(swept == default && m_default.columns.bytes() == m.columns.bytes());
        if m.links.plan.octets {
            assert!(m.links.plan.reads_columns::<Vec2>(m.masses.len()));
            let ring = m
                .links
                .plan
                .frontiers
                .as_ref()
                .unwrap()
                .span
                .next_power_of_two();
            assert_eq!(m.columns.bytes(), 6 * 4 * (ring + 8), "a ring");
        }
        assert!(swept == run(true, false, 1).0, "the ring changed the bits");
        assert!(
            swept == run(false, true, 1).0,
            "the columns changed the bits"
        );
        assert!(
            swept == run(false, false, 2).0,
            "two threads changed the bits"
        );
    }

    /// A cloth whose links run row by row, a kind at a time (along the row, down, both
    /// diagonals): most octets are runs, read from the state's columns, the row's own a chain.
    /// The sweep, and the region on two threads (each copying its own masses' columns), give
    /// the three passes' bits, a mass thrown and another moved mid-run, wherever the bound
    /// between the two shares falls.
    #[test]
    fn a_cloth_in_runs_gives_the_passes_bits() {
        // Past the parallel cut-off: 43,680 links.
        let side = 105;
        let build = || {
            let mut m = Model::<Vec3A>::new();
            let id = |i: usize, j: usize| (j * side + i) as u32;
            for j in 0..side {
                for i in 0..side {
                    let x = Vec3A::new(i as f32, 0.1 * (i % 3) as f32, j as f32) * 0.1;
                    if j == 0 {
                        m.add_fixed(x).unwrap();
                    } else {
                        m.add_particle(0.01, x, Vec3A::ZERO).unwrap();
                    }
                }
            }
            let law = |a: u32, b: u32, m: &Model<Vec3A>| {
                let l0 = m.masses.state[a as usize]
                    .position
                    .distance(m.masses.state[b as usize].position);
                // Every link stretched from the first step: a force crosses each share's
                // boundary (at rest, none would reach the middle rows in 50 steps).
                LinkLaw::spring_damper(50.0, 0.01, 0.98 * l0)
            };
            let add = |m: &mut Model<Vec3A>, a: u32, b: u32| {
                m.add_link(a, b, law(a, b, m)).unwrap();
            };
            for j in 0..side {
                for i in 0..side - 1 {
                    add(&mut m, id(i, j), id(i + 1, j));
                }
                if j + 1 < side {
                    for i in 0..side {
                        add(&mut m, id(i, j), id(i, j + 1));
                    }
                    for i in 0..side - 1 {
                        add(&mut m, id(i, j), id(i + 1, j + 1));
                    }
                    for i in 0..side - 1 {
                        add(&mut m, id(i + 1, j), id(i, j + 1));
                    }
                }
            }
            m
        };
        // The sweep's columns and chunks are what this test checks: a dense net's sweep in
        // chunks (its default, one pass of links, is compared below).
        let build_dense = build;
        let build = || {
            let mut m = build_dense();
            m.keep_sweep_in_chunks();
            m
        };
        // `bounds`: the split the region keeps from its second step on.
        let run_on = |three_passes: bool, par: &Parallelism, bounds: Option<&[usize]>| {
            let mut m = build();
            if three_passes {
                m.keep_to_three_passes();
            }
            let g = Some(Vec3A::NEG_Y * 9.81);
            for step in 0..50 {
                if let (1, Some(bounds)) = (step, bounds) {
                    let (_, links, incidence) = m.parts_mut();
                    let n = links.len();
                    links.plan.fix_shares_at(bounds.to_vec(), n, incidence);
                }
                if step == 20 {
                    m.masses.state[700].velocity = Vec3A::new(0.0, 3.0, 1.0);
                    m.masses.fresh[700] = true;
                    // Moved, not thrown: a column copied a step ago would be stale.
                    m.masses.state[1_000].position += Vec3A::new(0.0, 0.05, 0.0);
                }
                assert!(m.step(1e-3, Integrator::LeapFrog, par, g));
            }
            let bits = |v: Vec3A| v.to_array().map(f32::to_bits);
            let states: Vec<_> = m
                .masses
                .state
                .iter()
                .map(|s| (bits(s.position), bits(s.velocity)))
                .collect();
            (states, m)
        };
        let run = |three_passes: bool, threads: usize| {
            run_on(
                three_passes,
                &Parallelism::with_threads(threads).unwrap(),
                None,
            )
        };
        let (swept, m) = run(false, 1);
        if m.links.plan.octets {
            let runs = m.links.plan.heads.iter().filter(|h| h.is_run()).count();
            let groups = m.links.len() / 4;
            assert!(runs * 10 > groups * 7, "{runs} runs of {groups} groups");
            assert!(m.links.plan.reads_columns::<Vec3A>(m.masses.len()));
        }
        assert!(swept == run(true, 1).0, "the columns changed the bits");
        // The default for a dense net: its links in one pass, from the state's rows, the
        // same perturbations.
        let mut one_pass = build_dense();
        for step in 0..50 {
            if step == 20 {
                one_pass.masses.state[700].velocity = Vec3A::new(0.0, 3.0, 1.0);
                one_pass.masses.fresh[700] = true;
                one_pass.masses.state[1_000].position += Vec3A::new(0.0, 0.05, 0.0);
            }
            let g = Some(Vec3A::NEG_Y * 9.81);
            assert!(one_pass.step(1e-3, Integrator::LeapFrog, &Parallelism::Sequential, g));
        }
        let bits = |v: Vec3A| v.to_array().map(f32::to_bits);
        let one_pass_states: Vec<_> = (one_pass.masses.state.iter())
            .map(|s| (bits(s.position), bits(s.velocity)))
            .collect();
        assert!(
            swept == one_pass_states,
            "the links in one pass changed the bits"
        );
        assert_eq!(one_pass.columns.bytes(), 0, "no columns");
        // The sweep's columns are a ring of a few rows' masses, which runs pass the end of
        // (eleven thousand masses through 512 or 1024 slots): the bits of columns for every
        // mass.
        let span = m.links.plan.frontiers.as_ref().unwrap().span;
        assert!((2 * side..10 * side).contains(&span), "span {span}");
        let ring = span.next_power_of_two();
        assert_eq!(m.columns.bytes(), 6 * 4 * (ring + 8));
        let mut whole = build();
        whole.keep_columns_whole();
        for _ in 0..50 {
            whole.step(1e-3, Integrator::LeapFrog, &Parallelism::Sequential, None);
        }
        let mut ringed = build();
        for _ in 0..50 {
            ringed.step(1e-3, Integrator::LeapFrog, &Parallelism::Sequential, None);
        }
        assert_eq!(whole.columns.bytes(), 6 * 4 * side * side);
        assert!(
            whole.masses.state == ringed.masses.state,
            "the ring changed the state"
        );
        // The two members one after the other, the second first: a member that wrote the
        // other's forces is caught whatever the timing.
        let serial = Parallelism::Team(std::sync::Arc::new(crate::team::Team::serial_reversed(2)));
        let (region, m) = run_on(false, &serial, None);
        assert!(m.links.plan.shares.is_some(), "the region ran");
        assert!(swept == region, "a member wrote another's forces");
        assert!(swept == run(false, 2).0, "two threads changed the bits");
        // The region's runs from its copy of the columns (the baseline): the same bits, a
        // column copied by the other member, or a step ago, would show.
        for par in [serial.clone(), Parallelism::with_threads(2).unwrap()] {
            let mut m = build();
            m.links.read_region_columns();
            for step in 0..50 {
                if step == 20 {
                    m.masses.state[700].velocity = Vec3A::new(0.0, 3.0, 1.0);
                    m.masses.fresh[700] = true;
                    m.masses.state[1_000].position += Vec3A::new(0.0, 0.05, 0.0);
                }
                assert!(m.step(1e-3, Integrator::LeapFrog, &par, Some(Vec3A::NEG_Y * 9.81)));
            }
            let bits = |v: Vec3A| v.to_array().map(f32::to_bits);
            let states: Vec<_> = m
                .masses
                .state
                .iter()
                .map(|s| (bits(s.position), bits(s.velocity)))
                .collect();
            assert!(swept == states, "the region's columns changed the bits");
            if m.links.plan.octets {
                assert_eq!(
                    m.columns.bytes(),
                    6 * 4 * side * side,
                    "the region's columns"
                );
            }
        }
        // Uneven splits, as the shares take when they follow the members' speeds: on a
        // multiple of eight, mid-row and not, a small share and a large one.
        let masses = side * side;
        for split in [1_000, 5_517, 8_000] {
            let bounds = [0, split, masses];
            let (uneven, m) = run_on(false, &serial, Some(&bounds));
            let shares = m.links.plan.shares.as_ref().expect("the region ran");
            assert_eq!(shares.masses(0), 0..split);
            assert!(swept == uneven, "a split at {split} changed the bits");
        }
    }

    /// Links in no particular order, masses no link touches (among them the last ones), plain
    /// and general links, a conditional link and a rupture link recorded by force, and a mass
    /// thrown mid-run: the sweep gives the three passes' bits, in 1D, 2D and 3D.
    fn sweep_gives_the_passes_bits<V: Vector>() {
        let build = || {
            let mut m = Model::<V>::new();
            let mut seed = 11_u32;
            let mut r = || {
                seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (seed >> 8) as f32 / (1 << 24) as f32
            };
            let n = 3_000;
            for i in 0..n {
                let x = V::from_vec3(Vec3::new(r(), r(), r()) * 10.0);
                if i % 97 == 0 {
                    m.add_fixed(x).unwrap();
                } else {
                    m.add_particle(0.5 + r(), x, V::ZERO).unwrap();
                }
            }
            // A chain in order, then links at random among the first 2,900 masses.
            for i in 0..2_000 {
                m.add_link(i, i + 1, LinkLaw::spring_damper(80.0, 0.05, 0.5))
                    .unwrap();
            }
            for l in 0..1_500 {
                let (a, b) = ((r() * 2_900.0) as u32, (r() * 2_900.0) as u32);
                let law = if l % 3 == 0 {
                    LinkLaw::spring(40.0, 1.0)
                } else {
                    LinkLaw::spring_damper(60.0, 0.1, 2.0)
                };
                match l {
                    700 => m
                        .add_conditional_link(a, b, law, Activity::Below(3.0), None)
                        .unwrap(),
                    900 => {
                        let limits = BreakThresholds {
                            break_distance: 1e6,
                            break_force: 1e9,
                        };
                        m.add_conditional_link(a, b, law, Activity::Always, Some(limits))
                            .unwrap()
                    }
                    _ => m.add_link(a, b, law).unwrap(),
                };
            }
            m
        };
        let bits = |v: V| v.to_vec3().to_array().map(f32::to_bits);
        let run = |three_passes: bool, integrator: Integrator| {
            let mut m = build();
            if three_passes {
                m.keep_to_three_passes();
            }
            let g = Some(V::from_vec3(Vec3::NEG_Y * 9.81));
            for step in 0..60 {
                if step == 30 {
                    m.masses.state[1_234].velocity = V::from_vec3(Vec3::X);
                    m.masses.fresh[1_234] = true;
                }
                assert!(m.step(1e-3, integrator, &Parallelism::Sequential, g));
            }
            let states: Vec<_> = m
                .masses
                .state
                .iter()
                .map(|s| (bits(s.position), bits(s.velocity)))
                .collect();
            let forces: Vec<_> = m.masses.force.iter().map(|&f| bits(f)).collect();
            let active = m.links.active.clone();
            (
                states,
                forces,
                active,
                m.links.force.iter().map(|&f| bits(f)).collect::<Vec<_>>(),
            )
        };
        for integrator in [Integrator::LeapFrog, Integrator::SymplecticEuler] {
            let swept = run(false, integrator);
            assert!(
                swept == run(true, integrator),
                "{integrator:?}: the sweep changed the bits"
            );
            // The masses moved: the comparison is not of a model at rest.
            assert!(
                swept
                    .0
                    .iter()
                    .zip(&build().masses.state)
                    .any(|(s, s0)| s.0 != bits(s0.position))
            );
        }
    }

    #[test]
    fn sweep_gives_the_passes_bits_in_every_dimension() {
        sweep_gives_the_passes_bits::<f32>();
        sweep_gives_the_passes_bits::<Vec2>();
        sweep_gives_the_passes_bits::<Vec3>();
        sweep_gives_the_passes_bits::<Vec3A>();
    }
}
