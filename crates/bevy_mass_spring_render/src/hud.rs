//! The heads-up display every example shows: sample rate and integrator, `Ka`/`Za` of the main
//! link family, model size, milliseconds per physics step and steps per frame, energy, the
//! stability predictor's verdict, and the last divergence, in red.

use core::marker::PhantomData;

use bevy::platform::collections::HashMap;
use bevy::prelude::*;
use bevy_mass_spring_physics::{
    Contacts, MassSpringClock, MassSpringSolver, PhysicsVector, SimulationDiverged, Stage,
    StageTimes,
};
use mass_spring_core::units::reference_mass;
use mass_spring_core::{Model, Vector};

use crate::controls::Tuning;

/// Lines an example adds to the HUD: its title, its own keys (a resource).
#[derive(Resource, Clone, Debug, Default)]
pub struct HudExtra(pub String);

/// The links sharing the most common `(Ka, Za)` pair (to 3 significant digits).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkFamily {
    /// `Ka = h² k / m`, `m` the lighter mobile end.
    pub ka: f32,
    /// `Za = h z / m`.
    pub za: f32,
    /// Links in the family.
    pub links: usize,
}

fn round3(x: f32) -> f32 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let scale = 10f32.powi(2 - x.abs().log10().floor() as i32);
    (x * scale).round() / scale
}

/// Link `l`'s `(Ka, Za)` at step `h`, to 3 significant digits, the reference mass being its
/// lighter mobile end; `None` between two fixed points.
pub fn link_family_key<V: Vector>(model: &Model<V>, h: f32, l: usize) -> Option<(f32, f32)> {
    let [a, b] = model.links.ends()[l];
    let m = reference_mass(model.masses.mass[a as usize], model.masses.mass[b as usize])?;
    let law = &model.links.law()[l];
    Some((
        round3(h * h * law.elastic.stiffness() / m),
        round3(h * law.damping / m),
    ))
}

/// Every link family of a model stepped at `h`: the links sharing a `(Ka, Za)` pair (to 3
/// significant digits), among links with a mobile end, the largest first (ties: the first
/// seen first).
pub fn link_families<V: Vector>(model: &Model<V>, h: f32) -> Vec<LinkFamily> {
    let mut counts: HashMap<(u32, u32), (usize, usize)> = HashMap::default();
    for l in 0..model.links.len() {
        let Some((ka, za)) = link_family_key(model, h, l) else {
            continue;
        };
        let entry = counts.entry((ka.to_bits(), za.to_bits())).or_insert((0, l));
        entry.0 += 1;
    }
    let mut families: Vec<_> = counts.into_iter().collect();
    families.sort_by(|x, y| y.1.0.cmp(&x.1.0).then(x.1.1.cmp(&y.1.1)));
    families
        .into_iter()
        .map(|((ka, za), (links, _))| LinkFamily {
            ka: f32::from_bits(ka),
            za: f32::from_bits(za),
            links,
        })
        .collect()
}

/// The main link family of a model stepped at `h`: the most common `(Ka, Za)` among links
/// with a mobile end (ties go to the first seen). `None` without such links.
pub fn main_link_family<V: Vector>(model: &Model<V>, h: f32) -> Option<LinkFamily> {
    link_families(model, h).into_iter().next()
}

/// Shows the HUD for the world of dimension `V` (`H` hides it).
pub struct MassSpringHudPlugin<V: PhysicsVector>(PhantomData<fn() -> V>);

impl<V: PhysicsVector> Default for MassSpringHudPlugin<V> {
    fn default() -> Self {
        MassSpringHudPlugin(PhantomData)
    }
}

impl<V: PhysicsVector> Plugin for MassSpringHudPlugin<V> {
    fn build(&self, app: &mut App) {
        app.init_resource::<HudExtra>()
            .init_resource::<Tuning>()
            .init_resource::<HudState>()
            // What each stage costs, for the HUD's split (two clock reads a stage).
            .init_resource::<StageTimes>()
            .add_systems(Startup, spawn_hud)
            .add_systems(Update, (watch_divergence, update_hud::<V>).chain());
    }
}

#[derive(Component)]
struct HudText;

#[derive(Component)]
struct HudAlert;

#[derive(Resource, Default)]
struct HudState {
    family: Option<LinkFamily>,
    /// Fixed points, and the lightest mobile mass (for the contacts' `Ka`, `Za`).
    fixed: usize,
    lightest: f32,
    revision: Option<u64>,
    diverged: Option<String>,
    frame_seconds: f32,
    /// The last split of a step's cost by stage, refreshed every quarter second.
    stages: String,
    stages_age: f32,
}

fn spawn_hud(mut commands: Commands) {
    let font = TextFont {
        font_size: FontSize::Px(14.0),
        ..default()
    };
    commands
        .spawn((
            Node {
                position_type: PositionType::Absolute,
                top: Val::Px(8.0),
                left: Val::Px(8.0),
                flex_direction: FlexDirection::Column,
                padding: UiRect::all(Val::Px(6.0)),
                ..default()
            },
            BackgroundColor(Color::srgba(0.0, 0.0, 0.0, 0.45)),
        ))
        .with_children(|hud| {
            hud.spawn((HudText, Text::new(""), font.clone()));
            hud.spawn((
                HudAlert,
                Text::new(""),
                font,
                TextColor(Color::srgb(1.0, 0.35, 0.3)),
            ));
        });
}

fn watch_divergence(
    mut diverged: MessageReader<SimulationDiverged>,
    mut resets: MessageReader<crate::controls::ResetSimulation>,
    mut state: ResMut<HudState>,
) {
    if resets.read().count() > 0 {
        state.diverged = None;
    }
    if let Some(d) = diverged.read().last() {
        state.diverged = Some(format!(
            "DIVERGED at step {} ({}): {}",
            d.step,
            d.cause.name(),
            d.cause.advice()
        ));
    }
}

#[allow(clippy::too_many_arguments)]
fn update_hud<V: PhysicsVector>(
    input: Res<ButtonInput<KeyCode>>,
    time: Res<Time>,
    clock: Res<MassSpringClock>,
    solver: Res<MassSpringSolver<V>>,
    tuning: Res<Tuning>,
    extra: Res<HudExtra>,
    contacts: Option<Res<Contacts>>,
    times: Option<ResMut<StageTimes>>,
    mut state: ResMut<HudState>,
    mut text: Query<(&mut Text, &ChildOf), With<HudText>>,
    mut alert: Query<&mut Text, (With<HudAlert>, Without<HudText>)>,
    mut visibility: Query<&mut Visibility, With<Node>>,
) {
    let Ok((mut text, parent)) = text.single_mut() else {
        return;
    };
    if input.just_pressed(KeyCode::KeyH)
        && let Ok(mut v) = visibility.get_mut(parent.parent())
    {
        *v = match *v {
            Visibility::Hidden => Visibility::Inherited,
            _ => Visibility::Hidden,
        };
    }
    // Smoothed frame time, so the numbers can be read.
    let dt = time.delta_secs();
    state.frame_seconds = if state.frame_seconds == 0.0 {
        dt
    } else {
        0.95 * state.frame_seconds + 0.05 * dt
    };
    let model = solver.model();
    // This world's own rate: the clock's times its substeps.
    let substeps = solver.substeps();
    let h = clock.h() / substeps as f32;
    if state.revision != Some(solver.revision()) {
        state.revision = Some(solver.revision());
        // Counted again only when the model changes, not every frame.
        state.family = main_link_family(model, h);
        state.fixed = (0..model.masses.len())
            .filter(|&i| model.masses.is_fixed(i))
            .count();
        state.lightest = model
            .masses
            .mass
            .iter()
            .copied()
            .filter(|m| m.is_finite())
            .fold(f32::INFINITY, f32::min);
    }
    let (fixed, lightest) = (state.fixed, state.lightest);
    let mut family = state.family.map_or("no links".to_string(), |f| {
        format!(
            "Ka {} Za {} ({} of {} links)",
            f.ka,
            f.za,
            f.links,
            model.links.len()
        )
    });
    if let Some(contacts) = contacts {
        // Contacts are links too, made on the fly (the predictor does not count them): their
        // Ka, Za against the lightest mobile mass, the stiffest case.
        if lightest.is_finite() {
            family.push_str(&format!(
                "  |  contacts Ka {} Za {} (lightest mass)",
                round3(h * h * contacts.stiffness / lightest),
                round3(h * contacts.damping / lightest)
            ));
        }
    }
    // Obstacles and ground: the stiffest contact against the lightest mobile mass (the
    // predictor counts them).
    let walls = solver.contact_springs();
    if lightest.is_finite() && !walls.is_empty() {
        let per = |c: &mass_spring_core::stability::ContactSpring| {
            let m = if c.per_kg { 1.0 } else { lightest };
            (h * h * c.stiffness / m, h * c.damping / m)
        };
        let (ka, za) = walls
            .iter()
            .map(per)
            .fold((0.0_f32, 0.0_f32), |a, b| if b.0 > a.0 { b } else { a });
        family.push_str(&format!(
            "  |  obstacles Ka {} Za {} (stiffest)",
            round3(ka),
            round3(za)
        ));
    }
    let tuned = if tuning.stiffness_scale != 1.0 || tuning.damping_scale != 1.0 {
        format!(
            "  [tuned: k x{:.3}, z x{:.3}]",
            tuning.stiffness_scale, tuning.damping_scale
        )
    } else {
        String::new()
    };
    let seen = if walls.is_empty() {
        "links"
    } else {
        "links, obstacles"
    };
    let verdict = solver
        .stability()
        .map_or("predictor: not run yet".to_string(), |r| {
            if r.stable && r.by_gershgorin {
            format!(
                "predictor ({seen}): stable, highest mode Ka <= {:.4} (Gershgorin bound) < limit {:.3}",
                r.highest_mode_ka, r.limit
            )
        } else if r.stable {
            format!(
                "predictor ({seen}): stable, highest mode Ka {:.4}, Za {:.4} < limit {:.3} (margin {:.1} %)",
                r.highest_mode_ka,
                r.highest_mode_za,
                r.limit,
                100.0 * r.margin
            )
        } else {
            // Bevy's default font has no '×'.
            format!("predictor ({seen}): UNSTABLE: {}", r.advice.replace('×', "x"))
        }
    });
    let ms_step = 1e3 * clock.seconds_per_step();
    // The split by stage, averaged over a quarter second of frames so that it can be read.
    state.stages_age += dt;
    if let Some(mut times) = times
        && times.steps() > 0
        && (state.stages_age >= 0.25 || state.stages.is_empty())
    {
        // Short names: the line fits the HUD's width.
        let short = |s: Stage| match s {
            Stage::SyncIn => "sync",
            Stage::MacroLinks => "macro",
            Stage::Links => "links",
            Stage::Integrate => "integrate",
            Stage::Topology => "topology",
            Stage::Writeback => "write",
        };
        let parts: Vec<String> = Stage::ALL
            .iter()
            .map(|&s| format!("{} {:.3}", short(s), 1e3 * times.per_step(s)))
            .collect();
        state.stages = format!("ms/step: {}\n", parts.join("  "));
        state.stages_age = 0.0;
        times.reset();
    }
    let stages = state.stages.clone();
    let status = if clock.paused {
        "  PAUSED"
    } else if clock.is_behind() {
        "  (behind real time)"
    } else {
        ""
    };
    let header = if extra.0.is_empty() {
        String::new()
    } else {
        format!("{}\n", extra.0)
    };
    let (asleep_masses, asleep_links) = solver.sleeping_counts();
    let asleep = if asleep_masses + asleep_links > 0 {
        format!("  |  asleep: {asleep_masses} masses, {asleep_links} links")
    } else {
        String::new()
    };
    text.0 = format!(
        "{header}{} at Fe {} Hz (h = {:.3} ms)  |  {} masses ({fixed} fixed), {} links awake{asleep}\n\
         {family}{tuned}\n\
         {verdict}\n\
         {:.4} ms/step x {} steps this frame  |  frame {:.1} ms  |  t = {:.2} s{status}\n\
         {stages}\
         energy {:.5} J (kinetic + links)\n\
         Space pause  S step  R reset  K/D/F (+Shift) stiffness/damping/Fe  I integrator  H hide  drag: mouse",
        solver.integrator().name(),
        clock.sample_rate * substeps as f32,
        1e3 * h,
        model.masses.len(),
        model.links.len(),
        ms_step,
        clock.steps_this_frame(),
        1e3 * state.frame_seconds,
        clock.simulated_seconds(),
        solver.energy(),
    );
    if let Ok(mut alert) = alert.single_mut() {
        let message = state.diverged.clone().unwrap_or_default();
        if alert.0 != message {
            alert.0 = message;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mass_spring_core::LinkLaw;

    #[test]
    fn main_family_is_the_most_common_ka_za() {
        // A rope of 4 links at Ka 0.01, Za 0.001, plus 2 stiffer links; h = 1 ms, m = 2 kg.
        let h = 1e-3;
        let m = 2.0;
        let mut model = Model::<f32>::new();
        let fixed = model.add_fixed(0.0).unwrap();
        let masses: Vec<u32> = (1..=6)
            .map(|i| model.add_particle(m, i as f32, 0.0).unwrap())
            .collect();
        let law = |ka: f32, za: f32| LinkLaw::spring_damper(ka * m / (h * h), za * m / h, 1.0);
        let mut prev = fixed;
        for &i in &masses[..4] {
            model.add_link(prev, i, law(0.01, 0.001)).unwrap();
            prev = i;
        }
        model.add_link(masses[3], masses[4], law(0.5, 0.0)).unwrap();
        model.add_link(masses[4], masses[5], law(0.5, 0.0)).unwrap();
        let family = main_link_family(&model, h).unwrap();
        assert_eq!(family.links, 4);
        assert!((family.ka - 0.01).abs() < 1e-6, "{family:?}");
        assert!((family.za - 0.001).abs() < 1e-7, "{family:?}");
        assert_eq!(round3(0.0123456), 0.0123);
        assert_eq!(round3(1234.5), 1230.0);
    }
}
