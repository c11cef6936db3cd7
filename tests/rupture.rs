//! Rupture links: a bar pulled at a known rate breaks at the step where its length (or force)
//! first passes the threshold, the event fires once, and the rest of the model keeps going.

mod common;

use bevy::prelude::*;
use bevy_mass_spring::prelude::*;
use common::*;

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
    .add_systems(
        MassSpringSchedule,
        (
            pull.before(MassSpringSystems::SyncIn),
            watch
                .after(MassSpringSystems::Links)
                .before(MassSpringSystems::Integrate),
        ),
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
    app.insert_resource(Gravity(Vec2::new(0.0, -9.81)));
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
