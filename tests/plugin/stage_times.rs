//! `StageTimes`: every stage of a step is timed, once a step, and the parts never add up to
//! more than the whole.

use std::time::Instant;

use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

use crate::common::{headless_app, spawn};

#[test]
fn every_stage_is_timed_and_the_parts_fit_in_the_whole() {
    let mut app = headless_app::<Vec2>(1000.0, 1);
    app.insert_resource(Gravity::new(Vec2::NEG_Y * 9.81))
        .init_resource::<StageTimes>();
    let mut previous = spawn(&mut app, PMat::fixed(Vec2::ZERO));
    for i in 1..=50 {
        let p = spawn(
            &mut app,
            PMat::particle(0.01, Vec2::new(0.02 * i as f32, 0.0)),
        );
        spawn(
            &mut app,
            Link::spring_damper(previous, p)
                .ka(0.05)
                .za(0.01)
                .break_distance(1.0),
        );
        previous = p;
    }
    let world = app.world_mut();
    world.flush();
    bevy_mass_spring::compile::<Vec2>(world);
    world.resource_mut::<StageTimes>().reset();
    let start = Instant::now();
    bevy_mass_spring::run_steps(world, 300);
    let whole = start.elapsed().as_secs_f64();
    let times = world.resource::<StageTimes>();
    assert_eq!(times.steps(), 300);
    let mut parts = 0.0;
    for stage in Stage::ALL {
        assert!(times.seconds(stage) > 0.0, "{} was not timed", stage.name());
        assert_eq!(times.per_step(stage), times.seconds(stage) / 300.0);
        parts += times.seconds(stage);
    }
    assert!(parts <= whole, "{parts} s of stages in {whole} s of steps");
}
