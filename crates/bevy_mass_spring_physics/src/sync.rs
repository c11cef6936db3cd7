//! `SyncIn`: component edits and topology changes reach the dense tables at the start of every
//! clock step, looking only at what changed. A different number of PMats or Links (a spawn or a
//! despawn), a change of groups or wind surfaces, or an edited component of an entity the tables
//! do not know rebuilds the tables from the components (`compile.rs`) — which
//! loses nothing, since the components hold the state. Other edits are copied in place. Every
//! entity carries its dense index ([`MassIndex`], [`LinkIndex`]), so no step looks an entity up
//! by hash. When the model changed, the stability predictor runs again.

use bevy::prelude::*;
use mass_spring_core::energy::GravityField;
use mass_spring_core::stability::energy_allowance;
use mass_spring_core::{Integrator, State, Vector, validate_mass};

use crate::clock::MassSpringClock;
use crate::compile::{ModelComponents, is_foreign, valid_radius};
use crate::dimension::PhysicsVector;
use crate::divergence::StabilityWarning;
use crate::gravity::Gravity;
use crate::link::LinkIndex;
use crate::pmat::PMat;
use crate::solver::MassSpringSolver;

/// `SyncIn`: brings component edits and topology changes into the dense tables, re-runs the
/// stability predictor when the model changed, and asks for this world's force passes.
pub(crate) fn sync_in<V: PhysicsVector>(
    mut solver: ResMut<MassSpringSolver<V>>,
    mut clock: ResMut<MassSpringClock>,
    mut components: ModelComponents<V>,
    mut warnings: MessageWriter<StabilityWarning>,
    gravity: Option<Res<Gravity<V>>>,
) {
    let solver = &mut *solver;
    solver.count_gravity(gravity.map(|g| GravityField {
        acceleration: g.acceleration.to_dense(),
        groups: g.groups,
    }));
    clock.request_passes(solver.passes());
    let h = clock.h() / solver.substeps as f32;
    let mut relaw = solver.h != h;
    solver.h = h;
    let c = &mut components;
    // A spawn or a despawn changes a count; a spawn also shows as a change of an unknown entity.
    let mut rebuild = core::mem::take(&mut solver.rebuild)
        || c.pmats.p1().count() != solver.mass_entities.len()
        || c.links.p1().count() != solver.link_count;
    rebuild |= c.extras.changed();
    if solver.frozen && (rebuild || !c.pmats.p0().is_empty()) {
        // Edited after a divergence (a reset, say): it steps again.
        solver.frozen = false;
    }
    if !rebuild {
        match solver.apply_mass_edits(c) {
            Some(mass_changed) => relaw |= mass_changed,
            None => rebuild = true,
        }
    }
    rebuild = rebuild || !solver.reresolve_links(c, relaw);
    if rebuild {
        let calm = solver.sleep.calm_by_entity(&solver.mass_entities);
        solver.rebuild_tables(c);
        solver
            .sleep
            .renumber(&calm, &solver.mass_entities, &solver.mass_index);
        // What the tables start from is the state a runaway goes back to.
        solver.watch.save_good(&solver.model.masses.state);
    }
    let recheck = core::mem::take(&mut solver.recheck);
    solver.gravity_kick = match (solver.integrator, solver.gravity) {
        (Integrator::ExplicitEuler, Some(g)) => {
            let kick = f64::from(g.acceleration.length() * h);
            0.5 * solver.model.masses.gravity_mass(g) * kick * kick
        }
        _ => 0.0,
    };
    if rebuild || relaw || recheck {
        solver.rerun_predictor(clock.steps(), &mut warnings);
        // The model changed: what it holds now is at least what it was given.
        let held = solver.model.total_energy(solver.gravity);
        solver.watch.hold(held);
    }
}

impl<V: PhysicsVector> MassSpringSolver<V> {
    /// Copies every edited PMat into its mass. `None` when the tables must be rebuilt instead,
    /// else whether a mass value changed (algorithmic link parameters depend on it).
    /// The energy the edits add (or take) joins the divergence watch's budget.
    fn apply_mass_edits(&mut self, c: &mut ModelComponents<V>) -> Option<bool> {
        let edited = c.pmats.p0();
        if edited.is_empty() {
            return Some(false);
        }
        let mut indices = Vec::new();
        for (entity, _, &index) in &edited {
            indices.push(self.mass_of(entity, index)?);
        }
        let before = self.model.local_energy(&indices, self.gravity);
        let mut mass_changed = false;
        for ((_, pmat, _), &i) in edited.iter().zip(&indices) {
            mass_changed |= self.apply_mass_edit(i, pmat).ok()?;
        }
        let after = self.model.local_energy(&indices, self.gravity);
        self.watch.supply(after - before);
        Some(mass_changed)
    }

    /// Brings the watch's gravity up to date: a changed gravity changes the potential of
    /// every mass it acts on, which the budget follows.
    fn count_gravity(&mut self, gravity: Option<GravityField<V::Dense>>) {
        if gravity == self.gravity {
            return;
        }
        let masses = &self.model.masses;
        let change = masses.motion_energy(gravity).gravity_potential
            - masses.motion_energy(self.gravity).gravity_potential;
        self.watch.supply(change);
        self.gravity = gravity;
    }

    /// Copies an edited PMat into mass `i`. Returns `Err` when the tables must be rebuilt,
    /// `Ok(true)` when the mass value changed (algorithmic link parameters depend on it).
    fn apply_mass_edit(&mut self, i: usize, pmat: &PMat<V>) -> Result<bool, ()> {
        let valid = validate_mass(pmat.mass).is_ok()
            && pmat.position.is_finite()
            && pmat.velocity.is_finite()
            && valid_radius(pmat.radius);
        if !valid || self.inert[i] {
            return Err(());
        }
        let masses = &mut self.model.masses;
        masses.radius[i] = pmat.radius;
        // A velocity set by the user is synchronous: LeapFrog restarts with a half step.
        masses.fresh[i] |= masses.state[i].velocity != pmat.velocity.to_dense();
        masses.state[i] = State {
            position: pmat.position.to_dense(),
            velocity: pmat.velocity.to_dense(),
        };
        let changed = masses.mass[i] != pmat.mass;
        if changed {
            masses.mass[i] = pmat.mass;
            masses.inv_mass[i] = 1.0 / pmat.mass;
        }
        Ok(changed)
    }

    /// Re-resolves the links whose law may have changed: the edited ones, or every link when
    /// `h` or a mass changed (`relaw`). False when the tables must be rebuilt instead (a changed
    /// end, a link not in the tables, an invalid value, a rupture added or removed).
    fn reresolve_links(&mut self, c: &mut ModelComponents<V>, relaw: bool) -> bool {
        let edited: Vec<(Entity, LinkIndex)> = c.links.p0().iter().map(|(e, i)| (e, *i)).collect();
        // An edited law may move the stability verdict.
        self.recheck |= !edited.is_empty();
        let pmats = c.pmats.p1();
        let links = c.links.p1();
        let todo: Vec<(Entity, LinkIndex)> = if relaw {
            // Every link in the tables, and the edited ones (a new link among them rebuilds
            // the tables); links left out stay out until edited: they were reported.
            let all = links.iter().map(|(e, _, i)| (e, *i));
            let indexed = all.filter(|(_, i)| *i != LinkIndex::NONE);
            let new = edited
                .iter()
                .copied()
                .filter(|(_, i)| *i == LinkIndex::NONE);
            indexed.chain(new).collect()
        } else {
            edited
        };
        for (entity, index) in todo {
            let link = links.get(entity).ok().map(|(_, link, _)| link);
            if link.is_some_and(|link| is_foreign(link, |e| pmats.contains(e), c.entities)) {
                continue;
            }
            let end = |e: Entity| {
                let (_, _, index, _) = pmats.get(e).ok()?;
                self.mass_of(e, *index)
            };
            let resolved = link.and_then(|link| self.resolve(link, end).ok());
            let l = index.0 as usize;
            let table = &mut self.model.links;
            let Some(r) = resolved.filter(|r| table.ends().get(l) == Some(&r.ends)) else {
                return false;
            };
            table.set_law(l, r.law);
            table.set_activity(l, r.activity);
            let slot = table
                .ruptures()
                .binary_search_by_key(&(l as u32), |&(k, _)| k);
            match (slot, r.rupture) {
                (Ok(k), Some(rupture)) => table.set_break_thresholds(k, rupture),
                (Err(_), None) => {}
                // A rupture added or removed: the sparse table changes shape.
                _ => return false,
            }
        }
        true
    }

    /// The predictor on the model as it now is: Gershgorin first (linear cost), Lanczos only
    /// when that is inconclusive; an unstable verdict is logged and written.
    fn rerun_predictor(&mut self, step: u64, warnings: &mut MessageWriter<StabilityWarning>) {
        let report = self.predict_stability();
        if !report.stable {
            warn!("mass-spring: {}", report.advice);
            warnings.write(StabilityWarning {
                step,
                report: report.clone(),
            });
        }
        // The allowance (≈ 1.6 ms for an undamped LeapFrog mode) depends on the highest mode
        // only: a spawn or an edit that leaves it where it was reuses it.
        let mode = (
            self.integrator,
            report.highest_mode_ka,
            report.highest_mode_za,
        );
        if self.allowance_mode != Some(mode) {
            self.watch.allowance = energy_allowance(mode.0, mode.1, mode.2);
            self.allowance_mode = Some(mode);
        }
        self.stability = Some(report);
        self.revision += 1;
    }
}
