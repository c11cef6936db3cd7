//! Sleeping (`SleepSettings`): a settled part leaves the tables after `time_to_sleep` and
//! keeps its state; a slow mode ringing above the threshold keeps its part awake; a sleeping
//! rope struck by a particle, grabbed by a drag link, or hung from a hook that moves, moves at
//! the step it is touched.

use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

use crate::common::{FRAME, collect_messages, collected, headless_app, spawn};

const G: f32 = 9.81;
const H: f32 = 1e-3;

/// A rope of `n` masses of 0.1 kg on 200 N/m links of 0.1 m, hung from a hook at `x`, placed
/// where it hangs at rest (each link stretched by the weight below it).
struct Rope {
    hook: Entity,
    masses: Vec<Entity>,
    links: Vec<Entity>,
    rest: Vec<Vec3>,
}

fn hang_rope(app: &mut App, x: f32, n: usize, radius: f32) -> Rope {
    let (m, k, l0) = (0.1f32, 200.0f32, 0.1f32);
    let hook = spawn(app, PMat::fixed(Vec3::new(x, 0.0, 0.0)));
    let (mut masses, mut links, mut rest) = (Vec::new(), Vec::new(), Vec::new());
    let (mut above, mut y) = (hook, 0.0f32);
    for i in 0..n {
        y -= l0 + (n - i) as f32 * m * G / k;
        let p = Vec3::new(x, y, 0.0);
        let mut pmat = PMat::particle(m, p);
        pmat.radius = radius;
        let mass = spawn(app, pmat);
        let link = Link::spring_damper(above, mass)
            .stiffness(k)
            .damping(0.5)
            .rest_length(l0);
        links.push(spawn(app, link));
        masses.push(mass);
        rest.push(p);
        above = mass;
    }
    Rope {
        hook,
        masses,
        links,
        rest,
    }
}

fn app_with_sleep() -> App {
    let mut app = headless_app::<Vec3>(1000.0, 1);
    app.insert_resource(Gravity::new(Vec3::NEG_Y * G))
        .insert_resource(SleepSettings::default());
    app
}

fn asleep(app: &App, e: Entity) -> bool {
    app.world().get::<Sleeping>(e).is_some()
}

fn seconds(app: &App) -> f64 {
    app.world()
        .resource::<MassSpringClock>()
        .simulated_seconds()
}

fn pmat(app: &App, e: Entity) -> PMat<Vec3> {
    *app.world().get::<PMat<Vec3>>(e).unwrap()
}

fn solver(app: &App) -> &MassSpringSolver<Vec3> {
    app.world().resource::<MassSpringSolver<Vec3>>()
}

/// Runs frames until every mass of `rope` sleeps; the simulated time then.
fn until_asleep(app: &mut App, rope: &Rope, limit: f64) -> f64 {
    while !rope.masses.iter().all(|&e| asleep(app, e)) {
        assert!(seconds(app) < limit, "not asleep after {limit} s");
        app.update();
    }
    seconds(app)
}

#[test]
fn a_settled_rope_falls_asleep_after_time_to_sleep_and_leaves_the_tables() {
    let mut app = app_with_sleep();
    let rope = hang_rope(&mut app, 0.0, 10, 0.0);
    let t = until_asleep(&mut app, &rope, 5.0);
    // Calm from the first step, it sleeps at the end of the run in which its calm time
    // reaches 0.5 s: within a frame of it (two, for the calm time's f32 sum).
    let frame = FRAME.as_secs_f64();
    assert!(
        (0.5..=0.5 + 2.0 * frame).contains(&t),
        "fell asleep at {t} s"
    );
    assert!(rope.links.iter().all(|&e| asleep(&app, e)));
    app.update();
    let s = solver(&app);
    // Only the hook is left to compute.
    assert_eq!((s.model().masses.len(), s.model().links.len()), (1, 0));
    assert_eq!(s.sleeping_counts(), (10, 10));
    assert_eq!(s.drawn_masses(), 11);
    let frozen: Vec<Vec3> = rope
        .masses
        .iter()
        .map(|&e| pmat(&app, e).position)
        .collect();
    for (p, r) in frozen.iter().zip(&rope.rest) {
        assert!(p.distance(*r) < 1e-5, "{p} moved from its rest {r}");
    }
    assert!(
        rope.masses
            .iter()
            .all(|&e| pmat(&app, e).velocity == Vec3::ZERO)
    );
    // Asleep, it does not move, while the clock goes on.
    let steps = app.world().resource::<MassSpringClock>().steps();
    for _ in 0..64 {
        app.update();
    }
    assert!(app.world().resource::<MassSpringClock>().steps() >= steps + 990);
    let now: Vec<Vec3> = rope
        .masses
        .iter()
        .map(|&e| pmat(&app, e).position)
        .collect();
    assert_eq!(now, frozen);
    assert!(rope.masses.iter().all(|&e| asleep(&app, e)));
}

#[test]
fn a_slow_mode_keeps_its_part_awake_while_it_rings_above_the_threshold() {
    // 1 kg on 1 N/m (ω0 = 1 rad/s, a period of 6.3 s, far longer than time_to_sleep), lightly
    // damped (σ = z / 2m = 0.025 /s), let go from 15 mm at rest: its speed
    // v(t) = −A ω0²/ωd e^{−σt} sin(ωd t) has the envelope S(t) = A ω0²/ωd e^{−σt}, 1.5× the
    // 1 cm/s threshold at the start. Its speed passes below the threshold for 1.5 s around
    // each turning point, so a test on the speed alone would put it to sleep in the first
    // seconds; a test on `|v| + |a| T` too (`|a| T` is half the envelope at a turning point).
    let mut app = headless_app::<Vec3>(1000.0, 1);
    app.insert_resource(SleepSettings::default());
    let (amplitude, z) = (0.015f64, 0.05f64);
    let wall = spawn(&mut app, PMat::fixed(Vec3::ZERO));
    let bob = spawn(
        &mut app,
        PMat::particle(1.0, Vec3::new(1.0 + amplitude as f32, 0.0, 0.0)),
    );
    spawn(
        &mut app,
        Link::spring_damper(wall, bob)
            .stiffness(1.0)
            .damping(z as f32)
            .rest_length(1.0),
    );
    let sigma = z / 2.0;
    let omega_d = (1.0 - sigma * sigma).sqrt();
    let envelope = |t: f64| amplitude / omega_d * (-sigma * t).exp();
    let threshold = f64::from(SleepSettings::default().speed_threshold);
    // The envelope reaches the threshold at t1; 5 % below it at t2.
    let t1 = (amplitude / omega_d / threshold).ln() / sigma;
    let t2 = (1.05 * amplitude / omega_d / threshold).ln() / sigma;
    while !asleep(&app, bob) {
        assert!(
            seconds(&app) < t2 + 2.0,
            "still awake at {} s",
            seconds(&app)
        );
        app.update();
    }
    let t = seconds(&app);
    // Asleep only once the mode rings below the threshold (within the 2.5 % the damping
    // force's share of `a` may hide), and soon after: calm for time_to_sleep, plus a frame.
    assert!(
        envelope(t) <= 1.025 * threshold,
        "asleep at {t} s with the mode at {} m/s (t1 = {t1} s)",
        envelope(t)
    );
    assert!(
        t <= t2 + 0.5 + 2.0 * FRAME.as_secs_f64(),
        "asleep at {t} s, t2 = {t2}"
    );
}

/// The position of each entity after every step, as the solver gives it (a sleeping one's:
/// where it sleeps).
#[derive(Resource, Default)]
struct Steps(Vec<(Entity, Vec<Vec3>)>);

fn record_steps(mut steps: ResMut<Steps>, solver: Res<MassSpringSolver<Vec3>>) {
    for (e, out) in &mut steps.0 {
        out.push(solver.state(*e).expect("simulated or asleep").position);
    }
}

fn record(app: &mut App, entities: &[Entity]) {
    app.insert_resource(Steps(entities.iter().map(|&e| (e, Vec::new())).collect()))
        .add_systems(
            MassSpringSchedule,
            record_steps.after(MassSpringSystems::Substeps),
        );
}

#[test]
fn a_sleeping_rope_struck_by_a_particle_moves_at_the_step_of_contact() {
    // A ball in the scene from the start, 0.3 m beside the rope's sixth mass, at rest and
    // without gravity (a group gravity does not act on); both fall asleep. Then the ball is
    // thrown at the rope: only the contact test can wake the rope.
    let mut app = app_with_sleep();
    let (radius, stiffness) = (0.02, 2e4);
    app.insert_resource(Contacts::new(stiffness, 1.0));
    let rope = hang_rope(&mut app, 0.0, 10, radius);
    let target = rope.masses[5];
    let at = rope.rest[5];
    let mut ball = PMat::particle(0.1, at + Vec3::new(-0.3, 0.0, 0.0));
    ball.radius = radius;
    let ball = spawn(&mut app, (ball, MacroLinkGroups(2)));
    app.insert_resource(Gravity {
        acceleration: Vec3::NEG_Y * G,
        groups: 1,
    });
    until_asleep(&mut app, &rope, 5.0);
    app.update();
    assert!(asleep(&app, ball), "the ball at rest sleeps too");
    let at = pmat(&app, target).position;
    record(&mut app, &[ball, target]);
    // Throwing it is an edit of the ball: it wakes; the rope stays asleep until the ball may
    // reach it within a run.
    app.world_mut()
        .get_mut::<PMat<Vec3>>(ball)
        .unwrap()
        .velocity = Vec3::new(3.0, 0.0, 0.0);
    app.update();
    assert!(!asleep(&app, ball));
    assert!(
        asleep(&app, target),
        "a ball 0.3 m away at 3 m/s wakes nothing yet"
    );
    for _ in 0..12 {
        app.update();
    }
    let steps = &app.world().resource::<Steps>().0;
    let (balls, struck) = (&steps[0].1, &steps[1].1);
    let touch = (1..balls.len())
        .find(|&k| balls[k - 1].distance(struck[k - 1]) < 2.0 * radius)
        .expect("the ball reaches the rope");
    for (k, p) in struck[..touch].iter().enumerate() {
        assert!(
            p.distance(at) < 1e-6,
            "step {k}: moved {} before the contact",
            p.distance(at)
        );
    }
    // At that step the contact's spring alone (its damper pushes the same way) moves the mass
    // by at least k δ h² / 2m (half a kick if it had just woken): δ the overlap the step starts
    // with, m = 0.1 kg.
    let overlap = 2.0 * radius - balls[touch - 1].distance(struck[touch - 1]);
    let least = stiffness * overlap / 0.1 * H * H / 2.0;
    let moved = struck[touch].x - at.x;
    assert!(
        moved >= 0.9 * least && moved > 0.0,
        "step {touch} of contact: moved {moved}, at least {least}"
    );
}

#[test]
fn a_sleeping_rope_grabbed_by_a_drag_link_moves_at_its_first_step() {
    // What the renderer's drag does: a fixed point under the cursor and a spring to the mass.
    let mut app = app_with_sleep();
    collect_messages::<ModelError>(&mut app);
    let rope = hang_rope(&mut app, 0.0, 10, 0.0);
    until_asleep(&mut app, &rope, 5.0);
    app.update();
    let target = *rope.masses.last().unwrap();
    let at = pmat(&app, target).position;
    let (k, m, pull) = (50.0f32, 0.1f32, 0.2f32);
    let cursor = spawn(&mut app, PMat::fixed(at + Vec3::new(pull, 0.0, 0.0)));
    spawn(
        &mut app,
        Link::spring(cursor, target).stiffness(k).rest_length(0.0),
    );
    record(&mut app, &[target]);
    app.update();
    assert!(rope.masses.iter().all(|&e| !asleep(&app, e)));
    assert!(collected::<ModelError>(&app).is_empty());
    let first = app.world().resource::<Steps>().0[0].1[0];
    // At the first step the spring's k · pull acts on the mass at rest (the rope's own forces
    // balance): LeapFrog's half-step start moves it by a h² / 2 towards the cursor.
    let dx = f64::from(first.x - at.x);
    let expected = f64::from(k * pull / m * H * H / 2.0);
    assert!(
        (dx - expected).abs() < 0.05 * expected,
        "moved {dx} at the first step, expected {expected}"
    );
}

#[test]
fn moving_the_hook_wakes_the_ropes_hanging_from_it_and_no_other() {
    let mut app = app_with_sleep();
    let left = hang_rope(&mut app, 0.0, 8, 0.0);
    let right = hang_rope(&mut app, 1.0, 8, 0.0);
    until_asleep(&mut app, &left, 5.0);
    until_asleep(&mut app, &right, 5.0);
    app.update();
    assert_eq!(solver(&app).sleeping_counts(), (16, 16));
    let hook = left.hook;
    app.world_mut()
        .get_mut::<PMat<Vec3>>(hook)
        .unwrap()
        .position = Vec3::new(0.05, 0.0, 0.0);
    app.update();
    assert!(left.masses.iter().all(|&e| !asleep(&app, e)));
    assert!(right.masses.iter().all(|&e| asleep(&app, e)));
    assert_eq!(solver(&app).sleeping_counts(), (8, 8));
    // The left rope swings towards the hook: its top mass moved in +x.
    let top = pmat(&app, left.masses[0]).position;
    assert!(top.x > 0.0, "{top}");
    // Removing the settings wakes everything.
    app.world_mut().remove_resource::<SleepSettings>();
    app.update();
    assert!(right.masses.iter().all(|&e| !asleep(&app, e)));
    assert_eq!(solver(&app).sleeping_counts(), (0, 0));
    assert_eq!(solver(&app).model().masses.len(), 18);
}
