//! Sleeping: the parts of a model that have settled stop being computed, and wake at once when
//! something touches them.
//!
//! A *part* is a connected piece of the model: mobile masses joined by links (fixed points do
//! not join parts: two ropes hanging from one hook are two parts), merged with the parts it
//! rests against when [`Contacts`] act. A mass is *calm* while its motion stays below
//! [`SleepSettings::speed_threshold`], its motion being the larger of
//! - `sqrt(v² + (a / ω)²)`, `ω = sqrt(k / m)` from the stiffness `k` of its links: the speed
//!   amplitude of the mass on its springs, which does not pass through zero at a turning point
//!   as the speed does — a slow mode ringing above the threshold keeps its part awake however
//!   long its period;
//! - `|v| + |a| min(T, 1/ω)`, `T` being [`SleepSettings::time_to_sleep`]: the speed it has
//!   plus the speed its force would give it within `T` (for a mass without links, and a mode
//!   slower than its own springs'), or within `1/ω` when its springs ring faster than that;
//!
//! A part whose masses have all been calm for `T` falls asleep at the end of a run of
//! steps: its PMats and Links get [`Sleeping`], its velocities are set to zero, and it leaves the
//! solver's tables — no stage loops over it, so a sleeping part costs nothing per step (Box2D v3
//! moves sleeping bodies out of its solver sets the same way). Its PMats keep its state.
//!
//! At the start of the next run a part wakes (its [`Sleeping`] removed, back in the tables at
//! that run's first step) when: one of its PMats, Links, or [`ExternalForce`]s is edited, or
//! the fixed point it hangs from; a link is spawned to it (a drag); one of its entities is
//! despawned, or its [`Sleeping`] removed by the game; an awake mass may reach it through
//! [`Contacts`] within the run; a moving [`Obstacle`](crate::Obstacle) may reach it; a
//! macro-link resource is added, changed or removed; or [`SleepSettings`] is removed.
//!
//! Sleeping is off unless the [`SleepSettings`] resource is present (absent, nothing is checked
//! and nothing costs). [`SleepingDisabled`] on a PMat keeps its part awake, as does a
//! [`ForceFn`] (its force may change with time), and a [`WindSurface`](crate::WindSurface)
//! corner while [`Wind`] blows (gusts change with time).

use bevy::ecs::entity::EntityHashMap;
use bevy::ecs::system::SystemParam;
use bevy::prelude::*;
use mass_spring_core::{Activity, Vector};

use crate::clock::MassSpringClock;
use crate::dimension::PhysicsVector;
use crate::gravity::Gravity;
use crate::link::{Link, LinkIndex};
use crate::macro_links::{Contacts, Drag, ExternalForce, ForceFn, Ground, Wind};
use crate::obstacles::ObstacleTrack;
use crate::pmat::{MacroLinkGroups, MassIndex, PMat};
use crate::solver::MassSpringSolver;

/// Sleeping of settled parts (a resource; absent, nothing sleeps).
///
/// ```
/// # use bevy::prelude::*;
/// # use bevy_mass_spring_physics::prelude::*;
/// App::new().insert_resource(SleepSettings::default());
/// ```
#[derive(Resource, Clone, Copy, Debug, PartialEq, Reflect)]
#[reflect(Resource)]
pub struct SleepSettings {
    /// A mass is calm while its motion (its speed amplitude on its springs, or its speed plus
    /// what its force adds within `time_to_sleep`: see the module) stays below this, in scene
    /// units per second.
    pub speed_threshold: f32,
    /// Seconds every mass of a part must stay calm before the part sleeps.
    pub time_to_sleep: f32,
}

impl Default for SleepSettings {
    /// 1 cm/s for half a second.
    fn default() -> Self {
        SleepSettings {
            speed_threshold: 0.01,
            time_to_sleep: 0.5,
        }
    }
}

/// On the PMats and Links of a sleeping part (set and removed by the plugin; remove it from
/// one of them to wake the whole part).
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq, Reflect)]
#[reflect(Component)]
pub struct Sleeping;

/// On a PMat: the part it belongs to never sleeps.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq, Reflect)]
#[reflect(Component)]
pub struct SleepingDisabled;

/// The filter of what the solver's tables hold: entities not asleep.
pub(crate) type Awake = Without<Sleeping>;

/// One end of a sleeping link, as drawn: a mass of the sleeping parts, or a fixed point in the
/// solver's tables.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SleepingEnd {
    /// Index into [`SleepingParts::positions`].
    Asleep(u32),
    /// Dense index of an awake (fixed) mass of the tables.
    Awake(u32),
}

/// What is asleep, for drawing and counting ([`MassSpringSolver::sleeping`]).
#[derive(Clone, Debug, Default)]
pub struct SleepingParts {
    /// Position of each sleeping mass (world space).
    pub positions: Vec<Vec3>,
    /// Radius of each sleeping mass.
    pub radius: Vec<f32>,
    /// The two ends of each sleeping link (a fixed end missing from the tables is left out).
    pub links: Vec<[SleepingEnd; 2]>,
    /// Rest length of each sleeping link (`None`: its law has none).
    pub rest_lengths: Vec<Option<f32>>,
    /// Number of sleeping parts.
    pub parts: usize,
}

/// One sleeping part: its entities and where it lies.
#[derive(Clone, Debug)]
struct Part {
    masses: Vec<Entity>,
    links: Vec<Entity>,
    /// Each link's ends: a mass of this part (index into `masses`), or a fixed point.
    ends: Vec<[PartEnd; 2]>,
    rest_lengths: Vec<Option<f32>>,
    positions: Vec<Vec3>,
    radius: Vec<f32>,
    /// Bounds of its masses, grown by their radii.
    lo: Vec3,
    hi: Vec3,
    /// Groups of its masses with a radius (those contacts act on); 0 when none has one.
    contact_groups: u32,
}

#[derive(Clone, Copy, Debug)]
enum PartEnd {
    Own(u32),
    Anchor(Entity),
}

/// The sleep bookkeeping of one world (in its solver).
#[derive(Default)]
pub(crate) struct SleepState {
    /// Seconds each mass of the tables has been calm, by dense index.
    calm: Vec<f32>,
    /// `k / m` of each mass (its links' stiffness over its mass), and the tables' rebuild and
    /// revision it was summed for.
    omega2: Vec<f32>,
    omega2_for: Option<(u64, u64)>,
    parts: Vec<Part>,
    /// Part of each sleeping PMat and Link.
    part_of: EntityHashMap<u32>,
    /// Sleeping parts hanging from each fixed PMat.
    anchors: EntityHashMap<Vec<u32>>,
    /// Index of each sleeping PMat in [`SleepingParts::positions`].
    drawn_index: EntityHashMap<u32>,
    drawn: SleepingParts,
    /// Which macro-link resources were present at the last look (a bit each).
    present: u8,
}

impl SleepState {
    /// Number of sleeping masses.
    pub(crate) fn masses(&self) -> usize {
        self.drawn.positions.len()
    }

    /// Number of sleeping links.
    pub(crate) fn links(&self) -> usize {
        self.parts.iter().map(|p| p.links.len()).sum()
    }

    pub(crate) fn drawn(&self) -> &SleepingParts {
        &self.drawn
    }

    /// Index of a sleeping PMat in [`SleepingParts::positions`].
    pub(crate) fn drawn_index(&self, entity: Entity) -> Option<usize> {
        self.drawn_index.get(&entity).map(|&k| k as usize)
    }

    /// The calm times by entity, before a rebuild renumbers the tables.
    pub(crate) fn calm_by_entity(&self, entities: &[Entity]) -> EntityHashMap<f32> {
        entities
            .iter()
            .zip(&self.calm)
            .filter(|(_, t)| **t > 0.0)
            .map(|(e, t)| (*e, *t))
            .collect()
    }

    /// After a rebuild: calm times in the new order, fixed ends at their new indices.
    pub(crate) fn renumber(
        &mut self,
        calm: &EntityHashMap<f32>,
        entities: &[Entity],
        index: &EntityHashMap<u32>,
    ) {
        self.calm.clear();
        self.calm
            .extend(entities.iter().map(|e| calm.get(e).copied().unwrap_or(0.0)));
        self.redraw(index);
    }

    /// Rebuilds the drawn view and the entity maps from the parts.
    fn redraw(&mut self, index: &EntityHashMap<u32>) {
        let d = &mut self.drawn;
        d.positions.clear();
        d.radius.clear();
        d.links.clear();
        d.rest_lengths.clear();
        d.parts = self.parts.len();
        self.part_of.clear();
        self.anchors.clear();
        self.drawn_index.clear();
        for (p, part) in self.parts.iter().enumerate() {
            let first = d.positions.len() as u32;
            d.positions.extend(&part.positions);
            d.radius.extend(&part.radius);
            for (k, e) in part.masses.iter().enumerate() {
                self.drawn_index.insert(*e, first + k as u32);
            }
            for e in part.masses.iter().chain(&part.links) {
                self.part_of.insert(*e, p as u32);
            }
            for (ends, &rest) in part.ends.iter().zip(&part.rest_lengths) {
                let drawn = ends.map(|end| match end {
                    PartEnd::Own(k) => Some(SleepingEnd::Asleep(first + k)),
                    PartEnd::Anchor(e) => index.get(&e).map(|&i| SleepingEnd::Awake(i)),
                });
                if let [Some(a), Some(b)] = drawn {
                    d.links.push([a, b]);
                    d.rest_lengths.push(rest);
                }
                for end in ends {
                    if let PartEnd::Anchor(e) = end {
                        let hung = self.anchors.entry(*e).or_default();
                        if hung.last() != Some(&(p as u32)) {
                            hung.push(p as u32);
                        }
                    }
                }
            }
        }
    }
}

/// The union-find of the parts: each mass's representative.
fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let up = parent[parent[i as usize] as usize];
        parent[i as usize] = up;
        i = up;
    }
    i
}

fn union(parent: &mut [u32], a: u32, b: u32) {
    let (a, b) = (find(parent, a), find(parent, b));
    if a != b {
        // The smaller index represents: the same parts whatever the link order.
        parent[a.max(b) as usize] = a.min(b);
    }
}

/// True when two boxes overlap.
fn overlap(lo: Vec3, hi: Vec3, lo2: Vec3, hi2: Vec3) -> bool {
    lo.cmple(hi2).all() && lo2.cmple(hi).all()
}

/// Seconds of simulated time between two looks (one run of steps, or one step with
/// per-step components).
fn look_interval(clock: &MassSpringClock) -> f32 {
    let steps = if clock.per_step_components {
        1
    } else {
        clock.step_in_run().1
    };
    clock.h() * steps as f32
}

/// `Writeback`, after the state went back: calm times advance, and the parts calm for long
/// enough fall asleep (they leave the tables at the next run's sync).
#[allow(clippy::too_many_arguments, clippy::type_complexity)] // a system's parameters
pub(crate) fn fall_asleep<V: PhysicsVector>(
    mut commands: Commands,
    mut solver: ResMut<MassSpringSolver<V>>,
    settings: Res<SleepSettings>,
    clock: Res<MassSpringClock>,
    wind: Option<Res<Wind<V>>>,
    contacts: Option<Res<Contacts>>,
    // Read: the PMats whose part must stay awake; written: those falling asleep.
    mut pmats: ParamSet<(
        Query<&MassIndex, Or<(With<SleepingDisabled>, With<ForceFn<V>>)>>,
        Query<(&mut PMat<V>, &mut MassIndex), Without<Sleeping>>,
    )>,
    mut links: Query<&mut LinkIndex, Without<Sleeping>>,
) {
    let solver = &mut *solver;
    if solver.frozen {
        return;
    }
    let dt = look_interval(&clock);
    let wait = settings.time_to_sleep.max(0.0);
    let threshold = settings.speed_threshold;
    let masses = &solver.model.masses;
    let n = masses.len();
    let sleep = &mut solver.sleep;
    sleep.calm.resize(n, 0.0);
    if sleep.omega2_for != Some((solver.rebuilds, solver.revision)) || sleep.omega2.len() != n {
        let table = &solver.model.links;
        sleep.omega2.clear();
        sleep.omega2.resize(n, 0.0);
        for (l, ends) in table.ends().iter().enumerate() {
            if table.activity()[l] != Activity::Broken {
                for &i in ends {
                    sleep.omega2[i as usize] += table.law()[l].stiffness();
                }
            }
        }
        for (w, inv) in sleep.omega2.iter_mut().zip(&masses.inv_mass) {
            *w *= inv;
        }
        sleep.omega2_for = Some((solver.rebuilds, solver.revision));
    }
    let mut ready = 0usize;
    for i in 0..n {
        let (v, a) = (
            masses.state[i].velocity.length(),
            masses.force[i].length() * masses.inv_mass[i],
        );
        let w2 = sleep.omega2[i];
        let (amplitude, horizon) = if w2 > 0.0 {
            ((v * v + a * a / w2).sqrt(), wait.min(w2.sqrt().recip()))
        } else {
            (0.0, wait)
        };
        // Within a period of its own springs a force only makes the mass ring about where it
        // is (a round-off force on a light mass on stiff springs): the horizon is that period.
        let motion = amplitude.max(v + a * horizon);
        // A fixed point or a left-out mass never holds a part awake.
        let calm = masses.inv_mass[i] == 0.0 || solver.inert[i] || motion < threshold;
        let t = &mut sleep.calm[i];
        *t = if calm { *t + dt } else { 0.0 };
        ready += usize::from(*t >= wait);
    }
    if ready == 0 {
        return;
    }
    // The parts: mobile masses joined by the links that still act.
    let mobile = |i: usize| masses.inv_mass[i] != 0.0 && !solver.inert[i];
    let mut parent: Vec<u32> = (0..n as u32).collect();
    let table = &solver.model.links;
    for (l, &[a, b]) in table.ends().iter().enumerate() {
        if table.activity()[l] != Activity::Broken && mobile(a as usize) && mobile(b as usize) {
            union(&mut parent, a, b);
        }
    }
    let mut asleep_ok = vec![true; n];
    for i in 0..n {
        if mobile(i) && sleep.calm[i] < wait {
            let r = find(&mut parent, i as u32);
            asleep_ok[r as usize] = false;
        }
    }
    let mut keep = |i: usize| {
        if i < n && mobile(i) {
            let r = find(&mut parent, i as u32);
            asleep_ok[r as usize] = false;
        }
    };
    for index in &pmats.p0() {
        keep(index.0 as usize);
    }
    if wind.is_some() {
        for &i in solver.surfaces.iter().flatten() {
            keep(i as usize);
        }
    }
    // Parts resting on each other through contacts sleep together or not at all.
    if let Some(contacts) = &contacts {
        let mut boxes: Vec<(Vec3, Vec3, u32)> = Vec::new();
        let mut by_root: Vec<Option<usize>> = vec![None; n];
        for i in 0..n {
            if !mobile(i) || masses.radius[i] <= 0.0 || !masses.feels(i, contacts.groups) {
                continue;
            }
            let r = find(&mut parent, i as u32) as usize;
            let p = masses.state[i].position.to_vec3();
            let grow = Vec3::splat(masses.radius[i] + threshold * wait);
            match by_root[r] {
                Some(k) => {
                    boxes[k].0 = boxes[k].0.min(p - grow);
                    boxes[k].1 = boxes[k].1.max(p + grow);
                }
                None => {
                    by_root[r] = Some(boxes.len());
                    boxes.push((p - grow, p + grow, r as u32));
                }
            }
        }
        boxes.sort_by(|a, b| a.0.x.total_cmp(&b.0.x));
        for k in 0..boxes.len() {
            for m in k + 1..boxes.len() {
                if boxes[m].0.x > boxes[k].1.x {
                    break;
                }
                if !overlap(boxes[k].0, boxes[k].1, boxes[m].0, boxes[m].1) {
                    continue;
                }
                let (a, b) = (find(&mut parent, boxes[k].2), find(&mut parent, boxes[m].2));
                if a != b {
                    let both = asleep_ok[a as usize] && asleep_ok[b as usize];
                    union(&mut parent, a, b);
                    asleep_ok[a.min(b) as usize] = both;
                }
            }
        }
    }
    // Gather each part that falls asleep: its slot by root, and each mass's part and place in it.
    let mut slot: Vec<Option<usize>> = vec![None; n];
    let mut place: Vec<Option<(usize, u32)>> = vec![None; n];
    let mut new_parts: Vec<Part> = Vec::new();
    for (i, at) in place.iter_mut().enumerate() {
        if !mobile(i) {
            continue;
        }
        let r = find(&mut parent, i as u32) as usize;
        if !asleep_ok[r] {
            continue;
        }
        let k = *slot[r].get_or_insert_with(|| {
            new_parts.push(Part {
                masses: Vec::new(),
                links: Vec::new(),
                ends: Vec::new(),
                rest_lengths: Vec::new(),
                positions: Vec::new(),
                radius: Vec::new(),
                lo: Vec3::INFINITY,
                hi: Vec3::NEG_INFINITY,
                contact_groups: 0,
            });
            new_parts.len() - 1
        });
        let part = &mut new_parts[k];
        let p = masses.state[i].position.to_vec3();
        let radius = masses.radius[i];
        part.lo = part.lo.min(p - radius);
        part.hi = part.hi.max(p + radius);
        if radius > 0.0 {
            part.contact_groups |= masses.groups[i];
        }
        *at = Some((k, part.masses.len() as u32));
        part.masses.push(solver.mass_entities[i]);
        part.positions.push(p);
        part.radius.push(radius);
    }
    if new_parts.is_empty() {
        return;
    }
    // A link goes with the part of either end; its other end, if not in the part, is fixed.
    for (l, &[a, b]) in table.ends().iter().enumerate() {
        let (pa, pb) = (place[a as usize], place[b as usize]);
        let Some((k, _)) = pa.or(pb) else {
            continue;
        };
        let end = |i: u32, p: Option<(usize, u32)>| match p {
            Some((_, own)) => PartEnd::Own(own),
            None => PartEnd::Anchor(solver.mass_entities[i as usize]),
        };
        let part = &mut new_parts[k];
        part.links.push(solver.link_entities[l]);
        part.ends.push([end(a, pa), end(b, pb)]);
        part.rest_lengths.push(table.law()[l].rest_length());
    }
    // Out of the tables at the next sync; their components keep the state, at rest.
    for part in &new_parts {
        for &e in &part.masses {
            if let Ok((mut pmat, mut index)) = pmats.p1().get_mut(e) {
                pmat.bypass_change_detection().velocity = V::ZERO;
                *index = MassIndex::NONE;
            }
            commands.entity(e).try_insert(Sleeping);
        }
        for &e in &part.links {
            if let Ok(mut index) = links.get_mut(e) {
                *index = LinkIndex::NONE;
            }
            commands.entity(e).try_insert(Sleeping);
        }
    }
    let sleep = &mut solver.sleep;
    sleep.parts.extend(new_parts);
    sleep.redraw(&solver.mass_index);
    solver.rebuild = true;
}

/// What may wake a sleeping part, read at the start of a run.
#[derive(SystemParam)]
#[allow(clippy::type_complexity)]
pub(crate) struct WakeSignals<'w, 's, V: PhysicsVector> {
    edited_pmats: Query<'w, 's, Entity, Changed<PMat<V>>>,
    edited_links: Query<'w, 's, (Entity, &'static Link), Changed<Link>>,
    forces: Query<
        'w,
        's,
        Entity,
        (
            With<Sleeping>,
            Or<(
                Changed<ExternalForce<V>>,
                With<ForceFn<V>>,
                Added<SleepingDisabled>,
                Changed<MacroLinkGroups>,
            )>,
        ),
    >,
    removed_pmats: RemovedComponents<'w, 's, PMat<V>>,
    removed_links: RemovedComponents<'w, 's, Link>,
    removed_sleeping: RemovedComponents<'w, 's, Sleeping>,
    gravity: Option<Res<'w, Gravity<V>>>,
    drag: Option<Res<'w, Drag>>,
    wind: Option<Res<'w, Wind<V>>>,
    ground: Option<Res<'w, Ground<V>>>,
    contacts: Option<Res<'w, Contacts>>,
}

/// `SyncIn`, first: the sleeping parts something touches wake (their [`Sleeping`] goes, and the
/// sync that follows puts them back in the tables for the whole run).
pub(crate) fn wake_parts<V: PhysicsVector>(
    mut commands: Commands,
    mut solver: ResMut<MassSpringSolver<V>>,
    settings: Option<Res<SleepSettings>>,
    clock: Res<MassSpringClock>,
    track: Res<ObstacleTrack<V>>,
    mut signals: WakeSignals<V>,
) {
    let solver = &mut *solver;
    let s = &mut signals;
    let present = [
        s.gravity.as_ref().map(|r| r.is_changed()),
        s.drag.as_ref().map(|r| r.is_changed()),
        s.wind.as_ref().map(|r| r.is_changed()),
        s.ground.as_ref().map(|r| r.is_changed()),
        s.contacts.as_ref().map(|r| r.is_changed()),
    ];
    let bits = present
        .iter()
        .enumerate()
        .map(|(k, p)| u8::from(p.is_some()) << k)
        .sum::<u8>();
    let resources_changed =
        bits != solver.sleep.present || present.iter().any(|p| p == &Some(true));
    solver.sleep.present = bits;
    // The removal lists are read every run, so that old removals are not seen later.
    let removed: Vec<Entity> = s
        .removed_pmats
        .read()
        .chain(s.removed_links.read())
        .chain(s.removed_sleeping.read())
        .collect();
    let sleep = &solver.sleep;
    if sleep.parts.is_empty() {
        return;
    }
    let count = sleep.parts.len();
    let mut wake = vec![false; count];
    if settings.is_none() || resources_changed {
        wake.fill(true);
    }
    let mut touch = |e: &Entity| {
        if let Some(&p) = sleep.part_of.get(e) {
            wake[p as usize] = true;
        }
        if let Some(hung) = sleep.anchors.get(e) {
            for &p in hung {
                wake[p as usize] = true;
            }
        }
    };
    for e in &s.edited_pmats {
        touch(&e);
    }
    for (e, link) in &s.edited_links {
        touch(&e);
        touch(&link.a);
        touch(&link.b);
    }
    for e in &s.forces {
        touch(&e);
    }
    for e in &removed {
        touch(e);
    }
    let seconds = look_interval(&clock);
    // Moving obstacles: a part within their reach over the run.
    for reach in track.moving_reach() {
        for (p, part) in sleep.parts.iter().enumerate() {
            let reached = reach.is_none_or(|(centre, r)| {
                let nearest = centre.clamp(part.lo, part.hi);
                nearest.distance_squared(centre) <= r * r
            });
            wake[p] |= reached;
        }
    }
    // Awake masses with a radius that may reach a part's masses through contacts in the run.
    if let Some(contacts) = &s.contacts {
        let masses = &solver.model.masses;
        let g = s.gravity.as_ref().map_or(0.0, |g| g.acceleration.length());
        let participant = |i: usize| masses.radius[i] > 0.0 && masses.feels(i, contacts.groups);
        let (mut speed, mut accel) = (0.0f32, g);
        let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
        for i in (0..masses.len()).filter(|&i| participant(i)) {
            speed = speed.max(masses.state[i].velocity.length());
            accel = accel.max(masses.force[i].length() * masses.inv_mass[i] + g);
            let p = masses.state[i].position.to_vec3();
            lo = lo.min(p - masses.radius[i]);
            hi = hi.max(p + masses.radius[i]);
        }
        // Twice the distance the fastest could cover: a margin for what the run adds.
        let margin = Vec3::splat(2.0 * (speed * seconds + 0.5 * accel * seconds * seconds));
        for (p, part) in sleep.parts.iter().enumerate() {
            if wake[p] || part.contact_groups & contacts.groups == 0 {
                continue;
            }
            let (plo, phi) = (part.lo - margin, part.hi + margin);
            if !overlap(lo, hi, plo, phi) {
                continue;
            }
            wake[p] = (0..masses.len()).filter(|&i| participant(i)).any(|i| {
                let q = masses.state[i].position.to_vec3();
                let r = Vec3::splat(masses.radius[i]);
                overlap(q - r, q + r, plo, phi)
            });
        }
    }
    if !wake.contains(&true) {
        return;
    }
    let sleep = &mut solver.sleep;
    let parts = core::mem::take(&mut sleep.parts);
    for (part, woken) in parts.into_iter().zip(wake) {
        if !woken {
            sleep.parts.push(part);
            continue;
        }
        for &e in part.masses.iter().chain(&part.links) {
            commands.entity(e).try_remove::<Sleeping>();
        }
    }
    sleep.redraw(&solver.mass_index);
    solver.rebuild = true;
}

/// Wakes every part now (before a snapshot is taken or restored: the snapshot then holds every
/// PMat as the components hold it).
pub(crate) fn wake_all<V: PhysicsVector>(world: &mut World) {
    let Some(mut solver) = world.get_resource_mut::<MassSpringSolver<V>>() else {
        return;
    };
    if solver.sleep.parts.is_empty() {
        return;
    }
    let solver = &mut *solver;
    let parts = core::mem::take(&mut solver.sleep.parts);
    solver.sleep.redraw(&solver.mass_index);
    solver.rebuild = true;
    for part in parts {
        for e in part.masses.into_iter().chain(part.links) {
            if let Ok(mut entity) = world.get_entity_mut(e) {
                entity.remove::<Sleeping>();
            }
        }
    }
}
