//! The sample rate is first-class: exactly `Fe` steps per simulated second whatever the frame
//! rate, a cap on steps per frame that reports falling behind, pause and single-step.

use std::time::Duration;

use crate::common::*;
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_mass_spring::prelude::*;

fn app_in_update(fe: f32, frame: Duration) -> App {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        MassSpringPlugin1d::new(Update).sample_rate(fe),
    ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(frame));
    app
}

#[test]
fn fe_steps_per_second_of_fixed_update() {
    let mut app = headless_app::<f32>(1000.0, 1);
    for _ in 0..200 {
        app.update();
    }
    let fixed = app
        .world()
        .resource::<Time<Fixed>>()
        .elapsed()
        .as_secs_f64();
    assert!(fixed > 3.0);
    assert_eq!(steps(&app), (fixed * 1000.0).floor() as u64);
}

#[test]
fn step_count_does_not_depend_on_the_frame_rate() {
    let fe = 997.0; // not a multiple of any frame rate
    let mut counts = Vec::new();
    for fps in [30_u32, 60, 144] {
        let mut app = app_in_update(fe, Duration::from_secs(1) / fps);
        // Time's first update has no delta: run 2 simulated seconds after it.
        app.update();
        for _ in 0..2 * fps {
            app.update();
        }
        let elapsed = app.world().resource::<Time>().elapsed().as_secs_f64();
        assert_eq!(
            steps(&app),
            (elapsed * f64::from(fe)).floor() as u64,
            "{fps} fps"
        );
        counts.push(steps(&app));
    }
    // Duration rounding of 1/fps (1 ns per frame) may cost one step at most.
    assert!(
        counts.iter().all(|&c| c.abs_diff(2 * 997) <= 1),
        "{counts:?}"
    );
}

#[test]
fn a_frame_runs_at_most_max_steps_and_reports_falling_behind() {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        MassSpringPlugin1d::new(Update)
            .sample_rate(1000.0)
            .max_steps_per_frame(5),
    ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_millis(
        20,
    )));
    collect_messages::<SimulationBehind>(&mut app);
    app.update();
    let before = steps(&app);
    for _ in 0..10 {
        app.update();
        assert!(app.world().resource::<MassSpringClock>().steps_this_frame() <= 5);
    }
    let clock = app.world().resource::<MassSpringClock>();
    assert_eq!(steps(&app) - before, 50, "5 steps per frame, not 20");
    assert_eq!(clock.dropped_steps(), 150, "15 steps dropped per frame");
    assert!(clock.is_behind());
    let reports = collected::<SimulationBehind>(&app);
    let dropped: u64 = reports.iter().map(|m| m.dropped_steps).sum();
    assert_eq!(reports.len(), 10, "one report per late frame");
    assert_eq!(dropped, 150, "the lag is reported");

    // Back to a light load: the flag clears.
    app.insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_millis(4)));
    app.update();
    app.update();
    assert!(!app.world().resource::<MassSpringClock>().is_behind());
}

#[test]
fn pause_and_single_step() {
    let mut app = headless_app::<f32>(1000.0, 1);
    let ball = spawn(&mut app, PMat::particle(1.0, 0.0_f32).with_velocity(1.0));
    run_until(&mut app, 100);
    let paused_at = steps(&app);
    app.world_mut().resource_mut::<MassSpringClock>().pause();
    for _ in 0..20 {
        app.update();
    }
    assert_eq!(steps(&app), paused_at, "no step while paused");
    let x = app.world().get::<PMat<f32>>(ball).unwrap().position;
    app.world_mut()
        .resource_mut::<MassSpringClock>()
        .single_step();
    app.update();
    app.update();
    assert_eq!(steps(&app), paused_at + 1, "exactly one step");
    let x1 = app.world().get::<PMat<f32>>(ball).unwrap().position;
    assert!(
        (x1 - x - 1e-3).abs() < 1e-6,
        "that step moved the ball by h v"
    );
    app.world_mut().resource_mut::<MassSpringClock>().resume();
    app.update();
    assert!(steps(&app) - paused_at - 1 <= 16, "no burst after resuming");
}
