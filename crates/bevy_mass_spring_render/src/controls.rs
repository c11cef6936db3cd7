//! Keyboard controls of a running simulation: pause, single step, reset, and live tuning of the
//! links' stiffness (`Ka`) and damping (`Za`), the sample rate `Fe` and the integrator. The
//! stability predictor re-runs on every change, and the HUD shows its verdict.
//!
//! | key | action |
//! |---|---|
//! | `Space` | pause / resume |
//! | `S` | one step (while paused) |
//! | `R` | reset: every PMat back to its spawn state, broken links mended |
//! | `K` / `Shift+K` | stiffness of every link × / ÷ the tuning factor |
//! | `D` / `Shift+D` | damping of every link × / ÷ the tuning factor |
//! | `F` / `Shift+F` | `Fe` × / ÷ the tuning factor |
//! | `I` | next integrator |

use core::marker::PhantomData;

use bevy::ecs::entity::EntityHashMap;
use bevy::prelude::*;
use bevy_mass_spring_physics::{
    Integrator, Link, MassSpringClock, MassSpringSolver, PMat, PhysicsVector,
};

use crate::drag::DragHandle;

/// Asks for a reset (a message): the controls put every PMat back to the state it was spawned
/// with, mend the links broken since, and resume. Examples that spawn over time listen too.
#[derive(Message, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ResetSimulation;

/// Live tuning state (a resource): the step of each key press and what was applied so far.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct Tuning {
    /// Each press multiplies or divides by this.
    pub factor: f32,
    /// Product of the stiffness changes so far.
    pub stiffness_scale: f32,
    /// Product of the damping changes so far.
    pub damping_scale: f32,
}

impl Default for Tuning {
    fn default() -> Self {
        Tuning {
            factor: 1.25,
            stiffness_scale: 1.0,
            damping_scale: 1.0,
        }
    }
}

/// Keyboard controls for the world of dimension `V` (see the module table).
pub struct MassSpringControlsPlugin<V: PhysicsVector>(PhantomData<fn() -> V>);

impl<V: PhysicsVector> Default for MassSpringControlsPlugin<V> {
    fn default() -> Self {
        MassSpringControlsPlugin(PhantomData)
    }
}

impl<V: PhysicsVector> Plugin for MassSpringControlsPlugin<V> {
    fn build(&self, app: &mut App) {
        // The keys act once however many worlds there are; `I` cycles the first world's
        // integrator. Each world restores its own PMats on reset.
        if !app.world().contains_resource::<ControlKeys>() {
            app.insert_resource(ControlKeys)
                .add_message::<ResetSimulation>()
                .init_resource::<Tuning>()
                .add_systems(Update, (keys, integrator_key::<V>).before(ResetSystems));
        }
        app.init_resource::<SpawnState<V>>()
            .add_systems(PreUpdate, remember_spawn_state::<V>)
            .add_systems(Update, reset::<V>.in_set(ResetSystems));
    }
}

/// Present once the shared keys are installed.
#[derive(Resource)]
struct ControlKeys;

/// The systems that carry out [`ResetSimulation`], after the keys.
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct ResetSystems;

/// The state each PMat and Link was spawned with, for [`ResetSimulation`].
#[derive(Resource)]
struct SpawnState<V: PhysicsVector> {
    pmats: EntityHashMap<(V, V)>,
    links: EntityHashMap<bool>,
}

impl<V: PhysicsVector> Default for SpawnState<V> {
    fn default() -> Self {
        SpawnState {
            pmats: EntityHashMap::default(),
            links: EntityHashMap::default(),
        }
    }
}

#[allow(clippy::type_complexity)]
fn remember_spawn_state<V: PhysicsVector>(
    mut state: ResMut<SpawnState<V>>,
    pmats: Query<(Entity, &PMat<V>), (Added<PMat<V>>, Without<DragHandle>)>,
    links: Query<(Entity, &Link), (Added<Link>, Without<DragHandle>)>,
    mut removed_pmats: RemovedComponents<PMat<V>>,
    mut removed_links: RemovedComponents<Link>,
) {
    for e in removed_pmats.read() {
        state.pmats.remove(&e);
    }
    for e in removed_links.read() {
        state.links.remove(&e);
    }
    for (e, p) in &pmats {
        state.pmats.insert(e, (p.position, p.velocity));
    }
    for (e, l) in &links {
        state.links.insert(e, l.broken);
    }
}

/// Multiplies the stiffness and the damping of every link (but the drag spring) by the factors,
/// each in the unit it was given in ([`Param::scaled`](bevy_mass_spring_physics::Param::scaled)).
pub fn scale_links<'a>(
    links: impl IntoIterator<Item = Mut<'a, Link>>,
    stiffness_factor: f32,
    damping_factor: f32,
) {
    for mut link in links {
        if stiffness_factor != 1.0 {
            link.stiffness = link.stiffness.map(|k| k.scaled(stiffness_factor));
        }
        if damping_factor != 1.0 {
            link.damping = link.damping.map(|z| z.scaled(damping_factor));
        }
    }
}

fn keys(
    input: Res<ButtonInput<KeyCode>>,
    mut clock: ResMut<MassSpringClock>,
    mut tuning: ResMut<Tuning>,
    mut links: Query<&mut Link, Without<DragHandle>>,
    mut resets: MessageWriter<ResetSimulation>,
) {
    let shift = input.any_pressed([KeyCode::ShiftLeft, KeyCode::ShiftRight]);
    let factor = if shift {
        1.0 / tuning.factor
    } else {
        tuning.factor
    };
    if input.just_pressed(KeyCode::Space) {
        if clock.paused {
            clock.resume();
        } else {
            clock.pause();
        }
    }
    if input.just_pressed(KeyCode::KeyS) {
        clock.single_step();
    }
    if input.just_pressed(KeyCode::KeyR) {
        resets.write(ResetSimulation);
    }
    if input.just_pressed(KeyCode::KeyK) {
        scale_links(links.iter_mut(), factor, 1.0);
        tuning.stiffness_scale *= factor;
    }
    if input.just_pressed(KeyCode::KeyD) {
        scale_links(links.iter_mut(), 1.0, factor);
        tuning.damping_scale *= factor;
    }
    if input.just_pressed(KeyCode::KeyF) {
        let fe = clock.sample_rate * factor;
        clock.sample_rate = fe;
        // Keep the per-frame budget at a tenth of a second of simulated time.
        clock.max_steps_per_frame = (fe / 10.0).ceil().max(1.0) as u32;
    }
}

fn integrator_key<V: PhysicsVector>(
    input: Res<ButtonInput<KeyCode>>,
    mut solver: ResMut<MassSpringSolver<V>>,
) {
    if input.just_pressed(KeyCode::KeyI) {
        let all = Integrator::ALL;
        let next = all
            .iter()
            .position(|&i| i == solver.integrator())
            .map_or(all[0], |k| all[(k + 1) % all.len()]);
        solver.set_integrator(next);
        info!("mass-spring: integrator {}", next.name());
    }
}

fn reset<V: PhysicsVector>(
    mut resets: MessageReader<ResetSimulation>,
    state: Res<SpawnState<V>>,
    mut clock: ResMut<MassSpringClock>,
    mut pmats: Query<&mut PMat<V>, Without<DragHandle>>,
    mut links: Query<&mut Link, Without<DragHandle>>,
) {
    if resets.read().count() == 0 {
        return;
    }
    for (&e, &(position, velocity)) in &state.pmats {
        if let Ok(mut p) = pmats.get_mut(e) {
            p.position = position;
            p.velocity = velocity;
        }
    }
    for (&e, &broken) in &state.links {
        // Touch a link (and its change tick) only if its rupture state differs.
        if let Ok(mut l) = links.get_mut(e)
            && l.broken != broken
        {
            l.broken = broken;
        }
    }
    clock.resume();
    debug!("mass-spring: reset ({}D world)", V::DIM);
}
