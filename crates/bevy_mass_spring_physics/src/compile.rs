//! Compiling the components into the dense tables: each PMat becomes a mass, each Link a row of
//! the link table with its law resolved (physical or algorithmic units, `theory.md` §4) — or a
//! [`ModelError`] naming what is wrong, the entity left out and the rest simulated.

use bevy::ecs::entity::Entities;
use bevy::ecs::system::SystemParam;
use bevy::prelude::*;
use mass_spring_core::units::reference_mass;
use mass_spring_core::{Activity, BreakThresholds, LinkLaw, Model, Vector};

use crate::dimension::PhysicsVector;
use crate::errors::{ModelError, ModelErrorKind};
use crate::link::{Link, LinkIndex, Param};
use crate::macro_links::WindSurface;
use crate::pmat::{MacroLinkGroups, MassIndex, PMat};
use crate::sleep::Awake;
use crate::solver::MassSpringSolver;

/// The PMat query a rebuild reads.
pub(crate) type PMatRow<'a, V> = (
    Entity,
    &'a PMat<V>,
    &'a mut MassIndex,
    Option<&'a MacroLinkGroups>,
);

/// What, beside PMats and Links, shapes the tables: groups and wind surfaces.
#[derive(bevy::ecs::system::SystemParam)]
pub(crate) struct TopologyExtras<'w, 's> {
    groups_changed: Query<'w, 's, (), Changed<MacroLinkGroups>>,
    groups_removed: RemovedComponents<'w, 's, MacroLinkGroups>,
    pub(crate) surfaces: Query<'w, 's, Ref<'static, WindSurface>>,
    surfaces_removed: RemovedComponents<'w, 's, WindSurface>,
    /// Links removed (or despawned) since the last sync: a spawn and a despawn in one frame
    /// leave the count unchanged.
    links_removed: RemovedComponents<'w, 's, Link>,
}

impl TopologyExtras<'_, '_> {
    pub(crate) fn changed(&mut self) -> bool {
        let groups = !self.groups_changed.is_empty() || self.groups_removed.read().count() > 0;
        let surfaces = self.surfaces.iter().any(|s| s.is_changed())
            || self.surfaces_removed.read().count() > 0;
        let links = self.links_removed.read().count() > 0;
        groups | surfaces | links
    }
}

/// The components `SyncIn` reads: the edited ones, and all of them for a rebuild.
#[derive(SystemParam)]
#[allow(clippy::type_complexity)]
pub(crate) struct ModelComponents<'w, 's, V: PhysicsVector> {
    pub(crate) pmats: ParamSet<
        'w,
        's,
        (
            Query<
                'w,
                's,
                (Entity, &'static PMat<V>, &'static MassIndex),
                (Changed<PMat<V>>, Awake),
            >,
            Query<'w, 's, PMatRow<'static, V>, Awake>,
        ),
    >,
    pub(crate) links: ParamSet<
        'w,
        's,
        (
            Query<'w, 's, (Entity, &'static LinkIndex), (Changed<Link>, Awake)>,
            Query<'w, 's, (Entity, &'static mut Link, &'static mut LinkIndex), Awake>,
        ),
    >,
    pub(crate) extras: TopologyExtras<'w, 's>,
    pub(crate) entities: &'w Entities,
    pub(crate) commands: Commands<'w, 's>,
    pub(crate) errors: MessageWriter<'w, ModelError>,
}

/// A link compiled for the tables.
pub(crate) struct Resolved {
    pub(crate) ends: [u32; 2],
    pub(crate) law: LinkLaw,
    pub(crate) activity: Activity,
    pub(crate) rupture: Option<BreakThresholds>,
    pub(crate) rest_length: f32,
}

impl<V: PhysicsVector> MassSpringSolver<V> {
    pub(crate) fn report(
        &mut self,
        errors: &mut MessageWriter<ModelError>,
        entity: Entity,
        kind: ModelErrorKind,
    ) {
        // Once per error: again only when what is wrong changes (a fixed mass, say, that
        // reveals its link's own bad parameter).
        if self.reported.get(&entity) != Some(&kind) {
            self.reported.insert(entity, kind.clone());
            let error = ModelError { entity, kind };
            warn!("mass-spring: {error}");
            errors.write(error);
        }
    }

    /// Mass `i` if `index` is a valid, current index of `entity`.
    pub(crate) fn mass_of(&self, entity: Entity, index: MassIndex) -> Option<usize> {
        let i = index.0 as usize;
        (self.mass_entities.get(i) == Some(&entity)).then_some(i)
    }

    /// The dense ends, law and rest length of a link, or what is wrong with it. `end` gives the
    /// current mass index of a PMat entity.
    pub(crate) fn resolve(
        &self,
        link: &Link,
        end: impl Fn(Entity) -> Option<usize>,
    ) -> Result<Resolved, ModelErrorKind> {
        let end = |e: Entity| {
            let i = end(e).ok_or(ModelErrorKind::EndNotAPMat(e))?;
            if self.inert[i] {
                Err(ModelErrorKind::EndInvalid(e))
            } else {
                Ok(i as u32)
            }
        };
        let (a, b) = (end(link.a)?, end(link.b)?);
        if a == b {
            return Err(ModelErrorKind::SelfLink);
        }
        let masses = &self.model.masses;
        let rest_length = link.rest_length.unwrap_or_else(|| {
            (masses.state[b as usize].position - masses.state[a as usize].position).length()
        });
        // Two fixed ends: nothing moves, any finite reference mass will do.
        let m = reference_mass(masses.mass[a as usize], masses.mass[b as usize]).unwrap_or(1.0);
        check_parameters(link, rest_length)?;
        let law = link
            .law(m, self.h, rest_length)
            .ok_or(ModelErrorKind::NoLaw)?;
        if !law.is_valid() {
            return Err(ModelErrorKind::InvalidParameter(format!(
                "parameters resolve to {law:?} (each must be finite and >= 0)"
            )));
        }
        Ok(Resolved {
            ends: [a, b],
            law,
            activity: link.activity(rest_length),
            rupture: link.break_thresholds(),
            rest_length,
        })
    }

    /// Rebuilds the tables from every component: masses, wind surfaces, links.
    pub(crate) fn rebuild_tables(&mut self, c: &mut ModelComponents<V>) {
        self.compile_masses(&mut c.pmats.p1(), &mut c.errors);
        self.compile_surfaces(&c.pmats.p1(), &c.extras.surfaces);
        self.compile_links(c);
        self.rebuilds += 1;
    }

    /// Every PMat becomes a mass; an invalid one becomes an inert placeholder, reported.
    fn compile_masses(
        &mut self,
        pmats: &mut Query<PMatRow<V>, Awake>,
        errors: &mut MessageWriter<ModelError>,
    ) {
        // The masses already simulated keep their order (and LeapFrog's half-step flag); new
        // ones follow in query order. Archetype moves then never reorder the tables, so the
        // force sums — and the bits — do not depend on them, and a restored snapshot
        // (`snapshot.rs`) rebuilds the order it saved.
        let old_fresh = core::mem::take(&mut self.model.masses.fresh);
        let old_entities = core::mem::take(&mut self.mass_entities);
        let previous = |entity: Entity, index: MassIndex| {
            let i = index.0 as usize;
            (old_entities.get(i) == Some(&entity)).then_some(i)
        };
        let mut rows: Vec<_> = pmats.iter_mut().collect();
        rows.sort_by_key(|(entity, _, index, _)| previous(*entity, **index).unwrap_or(usize::MAX));
        self.model = Model::new();
        self.inert.clear();
        self.mass_index.clear();
        for (entity, pmat, mut index, groups) in rows {
            let was = previous(entity, *index);
            let added = if valid_radius(pmat.radius) {
                self.model.add_mass(
                    pmat.mass,
                    pmat.position.to_dense(),
                    pmat.velocity.to_dense(),
                )
            } else {
                Err(mass_spring_core::TableError::NonFiniteState)
            };
            let i = match added {
                Ok(i) => {
                    self.reported.remove(&entity);
                    self.inert.push(false);
                    let masses = &mut self.model.masses;
                    // A PMat never simulated before gets LeapFrog's half-step start; one
                    // simulated before keeps its flag (set while it has not stepped yet).
                    masses.fresh[i as usize] =
                        was.is_none_or(|j| old_fresh.get(j).copied().unwrap_or(true));
                    masses.radius[i as usize] = pmat.radius;
                    if let Some(groups) = groups {
                        masses.groups[i as usize] = groups.0;
                    }
                    i
                }
                Err(err) => {
                    let kind = match err {
                        mass_spring_core::TableError::InvalidMass(m) => {
                            ModelErrorKind::InvalidMass(m)
                        }
                        _ if !valid_radius(pmat.radius) => {
                            ModelErrorKind::InvalidRadius(pmat.radius)
                        }
                        _ => ModelErrorKind::NonFiniteState,
                    };
                    self.report(errors, entity, kind);
                    self.inert.push(true);
                    // A placeholder the integrator never moves and no link touches.
                    self.model
                        .add_mass(f32::INFINITY, V::Dense::ZERO, V::Dense::ZERO)
                        .unwrap_or_default()
                }
            };
            *index = MassIndex(i);
            self.mass_entities.push(entity);
            self.mass_index.insert(entity, i);
        }
    }

    /// The triangles of the wind surfaces whose three corners are simulated masses.
    fn compile_surfaces(
        &mut self,
        pmats: &Query<PMatRow<V>, Awake>,
        surfaces: &Query<Ref<WindSurface>>,
    ) {
        let end = |e: Entity| {
            let (_, _, index, _) = pmats.get(e).ok()?;
            self.mass_of(e, *index)
        };
        let triangles: Vec<[u32; 3]> = surfaces
            .iter()
            .flat_map(|s| s.triangles.clone())
            .filter_map(|t| {
                let [a, b, c] = t.map(end);
                Some([a? as u32, b? as u32, c? as u32])
            })
            .collect();
        self.surfaces = triangles;
    }

    /// Every Link of this world becomes a row of the link table (its rest length written back
    /// when it had none); a link to a despawned PMat is despawned; an invalid one is reported.
    fn compile_links(&mut self, c: &mut ModelComponents<V>) {
        // As for masses: links already simulated keep their order, so each mass sums its
        // links' forces in the same order after a rebuild.
        let old_entities = core::mem::take(&mut self.link_entities);
        self.link_count = 0;
        let pmats = c.pmats.p1();
        let pmats = pmats.as_readonly();
        let mut links = c.links.p1();
        let mut rows: Vec<_> = links.iter_mut().collect();
        rows.sort_by_key(|(entity, _, index)| {
            let l = index.0 as usize;
            if old_entities.get(l) == Some(entity) {
                l
            } else {
                usize::MAX
            }
        });
        for (entity, mut link, mut index) in rows {
            self.link_count += 1;
            if is_foreign(&link, |e| pmats.contains(e), c.entities) {
                // Both ends belong to another dimension's world: its solver owns the link.
                continue;
            }
            *index = LinkIndex::NONE;
            let end = |e: Entity| {
                let (_, _, index, _) = pmats.get(e).ok()?;
                self.mass_of(e, *index)
            };
            let added = self.resolve(&link, end).and_then(|r| {
                let l = (self.model)
                    .add_conditional_link(r.ends[0], r.ends[1], r.law, r.activity, r.rupture)
                    .map_err(|err| ModelErrorKind::InvalidParameter(err.to_string()))?;
                Ok((l, r.rest_length))
            });
            match added {
                Ok((l, rest_length)) => {
                    if link.rest_length.is_none() {
                        link.bypass_change_detection().rest_length = Some(rest_length);
                    }
                    self.reported.remove(&entity);
                    self.link_entities.push(entity);
                    *index = LinkIndex(l);
                }
                Err(ModelErrorKind::EndNotAPMat(end)) if !c.entities.contains_spawned(end) => {
                    // Its PMat was despawned: the link goes with it.
                    debug!("mass-spring: Link {entity}: end {end} despawned, despawning the link");
                    c.commands.entity(entity).try_despawn();
                }
                Err(kind) => self.report(&mut c.errors, entity, kind),
            }
        }
    }
}

/// True for a link whose two ends are live entities but not PMats of this world (they belong to
/// another dimension's world, which simulates the link).
pub(crate) fn is_foreign(
    link: &Link,
    is_pmat: impl Fn(Entity) -> bool,
    entities: &Entities,
) -> bool {
    [link.a, link.b]
        .iter()
        .all(|&e| !is_pmat(e) && entities.contains_spawned(e))
}

/// The link's own values, each checked by name with what to change: stiffness, damping and
/// rest length finite and non-negative, a rupture's break distance above the rest length.
fn check_parameters(link: &Link, rest_length: f32) -> Result<(), ModelErrorKind> {
    let bad = |what: String| Err(ModelErrorKind::InvalidParameter(what));
    for (name, param) in [("stiffness", link.stiffness), ("damping", link.damping)] {
        let value = match param {
            Some(Param::Physical(v) | Param::Algorithmic(v)) => v,
            Some(Param::Frequency(v) | Param::DampingRatio(v)) => v,
            None => continue,
        };
        if !(value.is_finite() && value >= 0.0) {
            return bad(format!(
                "{name} {param:?} is invalid: it must be finite and >= 0 (use no {name} for none)",
                param = param.expect("set")
            ));
        }
    }
    if !(rest_length.is_finite() && rest_length >= 0.0) {
        return bad(format!(
            "rest length {rest_length} is invalid: it must be finite and >= 0"
        ));
    }
    if let Some(d) = link.rupture.and_then(|r| r.break_distance)
        && d.partial_cmp(&rest_length) != Some(core::cmp::Ordering::Greater)
    {
        return bad(format!(
            "break distance {d} is not above the rest length {rest_length}: the link would break at \
             its first step (raise the break distance or lower the rest length)"
        ));
    }
    Ok(())
}

pub(crate) fn valid_radius(radius: f32) -> bool {
    radius.is_finite() && radius >= 0.0
}
