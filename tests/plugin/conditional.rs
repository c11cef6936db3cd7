//! Conditional links (the course notes' "liaisons conditionnelles"): a law with an activity test.
//! The test switches the link on and off at its threshold, both ways, and activity is visible.

use crate::common::*;
use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

/// (link active at this step, distance between the ends when the force was computed)
#[derive(Resource, Default)]
struct Activity(Vec<(bool, f32)>);

fn record(
    solver: Res<MassSpringSolver<f32>>,
    links: Query<(&Link, &LinkIndex)>,
    mut out: ResMut<Activity>,
) {
    for (link, index) in &links {
        let (a, b) = (solver.state(link.a).unwrap(), solver.state(link.b).unwrap());
        let active = solver.link_active(*index).unwrap();
        out.0.push((active, (b.position - a.position).abs()));
    }
}

fn run(
    link: impl Fn(Entity, Entity) -> Link,
    start: f32,
    velocity: f32,
    steps: u64,
) -> Vec<(bool, f32)> {
    let mut app = headless_app::<f32>(1000.0, 1);
    app.init_resource::<Activity>().add_systems(
        MassSpringSubstepSchedule,
        record
            .after(MassSpringSubstepSystems::Links)
            .before(MassSpringSubstepSystems::Integrate),
    );
    let wall = spawn(&mut app, PMat::fixed(0.0_f32));
    let ball = spawn(&mut app, PMat::particle(1.0, start).with_velocity(velocity));
    spawn(&mut app, link(wall, ball));
    run_until(&mut app, steps);
    app.world_mut().remove_resource::<Activity>().unwrap().0
}

fn transitions(log: &[(bool, f32)]) -> (usize, usize) {
    let on = log.windows(2).filter(|w| !w[0].0 && w[1].0).count();
    let off = log.windows(2).filter(|w| w[0].0 && !w[1].0).count();
    (on, off)
}

#[test]
fn contact_link_acts_only_below_its_threshold() {
    // A ball flies at a wall; the contact (a stiff spring-damper, the course notes' "butée") acts only
    // while closer than 1: it switches on at impact and off when the ball leaves.
    let log = run(
        |w, b| {
            Link::spring_damper(w, b)
                .stiffness(1e4)
                .damping(1.0)
                .rest_length(1.0)
                .active_below(1.0)
        },
        1.5,
        -2.0,
        1000,
    );
    for (n, &(active, d)) in log.iter().enumerate() {
        assert_eq!(active, d < 1.0, "step {n}: d = {d}, active = {active}");
    }
    assert_eq!(transitions(&log), (1, 1), "on at impact, off at release");
    let last = log.last().unwrap();
    assert!(last.1 > 1.0 && !last.0, "the ball bounced away");
}

#[test]
fn tension_only_link_pulls_but_never_pushes() {
    // A rope segment of rest length 1: starting slack (d < 1) it does nothing, and the ball
    // moving away is caught once the segment is taut (t = 0.5 s), thrown back after half a
    // period (π/10 s), flies slack through the anchor (1D) and is caught again on the other side
    // (t ≈ 2.8 s), released again (≈ 3.1 s).
    let log = run(
        |w, b| {
            Link::spring(w, b)
                .stiffness(100.0)
                .rest_length(1.0)
                .tension_only()
        },
        0.5,
        1.0,
        3500,
    );
    for (n, &(active, d)) in log.iter().enumerate() {
        assert_eq!(active, d > 1.0, "step {n}: d = {d}");
    }
    let (on, off) = transitions(&log);
    assert!(
        on >= 2 && off >= 2,
        "taut, slack, taut again: {on} on, {off} off"
    );
    assert!(log.iter().all(|&(_, d)| d < 1.5), "the rope held the ball");
}
