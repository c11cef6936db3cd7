//! Rupture links: a bar pulled at a known rate breaks at the step where its length (or force)
//! first passes the threshold, the event fires once, and the rest of the model keeps going.

use crate::common::*;
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_mass_spring::prelude::*;

const PULL_SPEED: f64 = 1.0; // m/s
const FE: f32 = 1000.0;

#[derive(Resource)]
struct Bar {
    puller: Entity,
    link: Entity,
    /// (step, length, |force|) seen after the links computed their forces.
    seen: Vec<(u64, f32, f32)>,
}

/// Drives the puller (a fixed point the test moves): x = 1 + u t.
fn pull(clock: Res<MassSpringClock>, bar: Res<Bar>, mut pmats: Query<&mut PMat<f32>>) {
    let t = clock.steps() as f64 / f64::from(FE);
    pmats.get_mut(bar.puller).unwrap().position = (1.0 + PULL_SPEED * t) as f32;
}

fn watch(
    clock: Res<MassSpringClock>,
    solver: Res<MassSpringSolver<f32>>,
    mut bar: ResMut<Bar>,
    links: Query<&LinkIndex>,
) {
    let link = bar.link;
    let Ok(index) = links.get(link) else { return };
    let (Some(f), true) = (
        solver.link_force(*index),
        solver.link_active(*index) == Some(true),
    ) else {
        return;
    };
    let p = solver.state(bar.puller).unwrap().position;
    let step = clock.steps();
    bar.seen.push((step, p, f.abs()));
}

fn bar_app(link: impl Fn(Entity, Entity) -> Link) -> (App, Entity, Entity) {
    let mut app = headless_app::<f32>(FE, 1);
    app.world_mut()
        .resource_mut::<MassSpringClock>()
        .per_step_components = true;
    collect_messages::<LinkBroken>(&mut app);
    let anchor = spawn(&mut app, PMat::fixed(0.0_f32));
    let puller = spawn(&mut app, PMat::fixed(1.0_f32));
    let bar = spawn(&mut app, link(anchor, puller));
    // Something else, to check the model keeps simulating after the break.
    let ball = spawn(&mut app, PMat::particle(1.0, 5.0_f32).with_velocity(1.0));
    app.insert_resource(Bar {
        puller,
        link: bar,
        seen: Vec::new(),
    })
    // The puller is a component moved at every step: components in and out every step.
    .add_systems(MassSpringSchedule, pull.before(MassSpringSystems::SyncIn))
    .add_systems(
        MassSpringSubstepSchedule,
        watch
            .after(MassSpringSubstepSystems::Links)
            .before(MassSpringSubstepSystems::Integrate),
    );
    (app, bar, ball)
}

#[test]
fn breaks_when_its_length_first_passes_break_distance() {
    let (mut app, bar, ball) = bar_app(|a, b| {
        Link::spring(a, b)
            .stiffness(50.0)
            .rest_length(1.0)
            .break_distance(1.5)
    });
    run_until(&mut app, 1000);
    let seen = &app.world().resource::<Bar>().seen;
    let expected = seen
        .iter()
        .find(|s| s.1 > 1.5)
        .expect("the bar got past 1.5")
        .0;
    assert_eq!(
        expected, 501,
        "d = 1 + 1 m/s × n h is 1.5 at n = 500, past it at 501"
    );
    let broken = collected::<LinkBroken>(&app);
    assert_eq!(broken.len(), 1, "the event fires once");
    let event = broken[0];
    assert_eq!(event.link, bar);
    assert_eq!(
        event.step, expected,
        "breaks at the step the threshold is passed"
    );
    assert!(matches!(event.cause, BreakCause::Distance(d) if d > 1.5 && d < 1.5 + 2e-3));
    // It never acts again, and is kept, marked broken.
    assert_eq!(seen.last().unwrap().0, expected, "no force after the break");
    assert!(app.world().get::<Link>(bar).unwrap().broken);
    let x = app.world().get::<PMat<f32>>(ball).unwrap().position;
    assert!(
        (x - (5.0 + steps(&app) as f32 / FE)).abs() < 1e-4,
        "the rest keeps simulating"
    );
}

#[test]
fn breaks_when_its_force_first_passes_break_force() {
    let (mut app, bar, _) = bar_app(|a, b| {
        Link::spring(a, b)
            .stiffness(200.0)
            .rest_length(1.0)
            .break_force(30.0)
            .despawn_on_break()
    });
    run_until(&mut app, 1000);
    let seen = &app.world().resource::<Bar>().seen;
    // |F| = k (d - 1) = 200 × t passes 30 N after 0.15 s.
    let expected = seen.iter().find(|s| s.2 > 30.0).unwrap().0;
    assert!((150..=151).contains(&expected), "{expected}");
    let broken = collected::<LinkBroken>(&app);
    assert_eq!(broken.len(), 1);
    assert_eq!(broken[0].step, expected);
    assert!(matches!(broken[0].cause, BreakCause::Force(f) if f > 30.0 && f < 30.5));
    assert!(app.world().get_entity(bar).is_err(), "despawned on break");
}

#[test]
fn a_pulled_chain_breaks_at_its_most_stressed_link() {
    // A hanging chain of rupture links: the top link carries the most weight and goes first.
    let mut app = headless_app::<Vec2>(1000.0, 1);
    collect_messages::<LinkBroken>(&mut app);
    app.insert_resource(Gravity::new(Vec2::new(0.0, -9.81)));
    let mut chain = vec![spawn(&mut app, PMat::fixed(Vec2::ZERO))];
    let mut links = Vec::new();
    for i in 1..=6 {
        chain.push(spawn(
            &mut app,
            PMat::particle(1.0, Vec2::new(0.0, -0.1 * i as f32)),
        ));
        let (a, b) = (chain[i - 1], chain[i]);
        // Tension in link i (from the top) is (7 - i) m g at rest: 58.9 N at the top.
        links.push(spawn(
            &mut app,
            Link::spring_damper(a, b)
                .stiffness(2e4)
                .damping(20.0)
                .break_force(55.0),
        ));
    }
    run_until(&mut app, 3000);
    let broken = collected::<LinkBroken>(&app);
    assert!(!broken.is_empty());
    assert_eq!(broken[0].link, links[0], "the top link breaks first");
    assert!(
        broken.iter().all(|b| b.link != links[5]),
        "the bottom one holds"
    );
}

/// A 1D chain flung apart, its links breaking one after the other (each at its own length),
/// run at `Fe × substeps` for `steps` clock steps: the positions and, per broken link, the
/// clock step it broke at.
fn flung_chain(plugin: MassSpringPlugin1d, steps: u64) -> (Vec<u32>, Vec<(Entity, u64)>) {
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, plugin.headless(1)))
        .insert_resource(TimeUpdateStrategy::ManualDuration(FRAME));
    collect_messages::<LinkBroken>(&mut app);
    let masses: Vec<Entity> = (0..8)
        .map(|i| {
            let x = i as f32;
            spawn(&mut app, PMat::particle(1.0, x).with_velocity(x))
        })
        .collect();
    let links: Vec<Entity> = masses
        .windows(2)
        .enumerate()
        .map(|(i, m)| {
            let link = Link::spring_damper(m[0], m[1])
                .stiffness(30.0)
                .damping(0.05)
                .break_distance(1.05 + 0.013 * i as f32);
            spawn(&mut app, link)
        })
        .collect();
    run_until(&mut app, steps);
    let positions = masses
        .iter()
        .map(|&m| app.world().get::<PMat<f32>>(m).unwrap().position.to_bits())
        .collect();
    let broken = collected::<LinkBroken>(&app)
        .iter()
        .map(|b| (b.link, b.step))
        .collect();
    assert!(
        links
            .iter()
            .all(|l| app.world().get::<Link>(*l).unwrap().broken)
    );
    (positions, broken)
}

#[test]
fn ruptures_are_decided_every_substep() {
    // 4 substeps at 1000 Hz = 4000 Hz, to the bit, ruptures included: a link that passes its
    // length in the second substep of a clock step breaks then, not at the clock step's end.
    let (sub, broken_sub) = flung_chain(
        MassSpringPlugin1d::default()
            .sample_rate(1000.0)
            .substeps(4),
        400,
    );
    let (full, broken_full) = flung_chain(MassSpringPlugin1d::default().sample_rate(4000.0), 1600);
    assert_eq!(sub, full);
    assert_eq!(broken_sub.len(), 7);
    // The same links break, in the same order, and in the same clock step (4 fine steps each).
    let in_clock_steps: Vec<(Entity, u64)> = broken_full.iter().map(|&(l, s)| (l, s / 4)).collect();
    assert_eq!(broken_sub, in_clock_steps);
}
