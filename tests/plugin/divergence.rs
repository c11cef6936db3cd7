//! Divergence diagnosis: a model tuned past the limit is stopped within 50 steps with the cause
//! in the course notes' terms, and no NaN ever reaches a component or a `Transform`.

use crate::common::*;
use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

/// A mass on a spring-damper to a fixed point, displaced by 0.1 from rest.
fn oscillator(ka: f32, za: f32, policy: DivergencePolicy) -> (App, Entity) {
    let mut app = headless_app::<Vec3>(1000.0, 1);
    collect_messages::<SimulationDiverged>(&mut app);
    app.insert_resource(policy);
    let anchor = spawn(&mut app, PMat::fixed(Vec3::ZERO));
    let bob = spawn(
        &mut app,
        (
            PMat::particle(1.0, Vec3::X * 1.1),
            Transform::from_xyz(1.1, 0.0, 0.0),
        ),
    );
    spawn(
        &mut app,
        Link::spring_damper(anchor, bob)
            .ka(ka)
            .za(za)
            .rest_length(1.0),
    );
    (app, bob)
}

fn diagnosis(app: &mut App) -> SimulationDiverged {
    for _ in 0..20 {
        app.update();
    }
    let found = collected::<SimulationDiverged>(app);
    assert_eq!(found.len(), 1, "diagnosed once: {found:?}");
    found[0].clone()
}

#[test]
fn too_stiff_is_diagnosed_within_50_steps() {
    // Ka = 6 > 4: LeapFrog's modes grow by |r| = 2 + √3 per step.
    let (mut app, bob) = oscillator(6.0, 0.0, DivergencePolicy::Pause);
    let d = diagnosis(&mut app);
    assert_eq!(d.cause, DivergenceCause::TooStiff);
    assert!(d.step < 50, "at step {}", d.step);
    assert_eq!(d.masses, vec![bob]);
    assert_eq!(d.links.len(), 1);
    assert!(app.world().resource::<MassSpringClock>().paused);
    let p = app.world().get::<PMat<Vec3>>(bob).unwrap();
    let t = app.world().get::<Transform>(bob).unwrap();
    assert!(p.position.is_finite() && t.translation.is_finite());
}

#[test]
fn too_viscous_is_diagnosed_within_50_steps() {
    // Za = 2.5 > 2: a real root r ≈ -1.5, the course notes' "explodes at once".
    let (mut app, _) = oscillator(0.01, 2.5, DivergencePolicy::Pause);
    let d = diagnosis(&mut app);
    assert_eq!(d.cause, DivergenceCause::TooViscous);
    assert!(d.step < 50, "at step {}", d.step);
}

#[test]
fn reset_restores_the_state_from_before_the_runaway() {
    let (mut app, bob) = oscillator(6.0, 0.0, DivergencePolicy::Reset);
    diagnosis(&mut app);
    let x = app.world().get::<PMat<Vec3>>(bob).unwrap().position.x;
    // The runaway grows by 3.7 per step; the state restored is from its first steps.
    assert!((x - 1.0).abs() < 0.5, "back near the start: {x}");
    assert!(app.world().resource::<MassSpringClock>().paused);
}

#[test]
fn continue_reports_and_keeps_going() {
    let (mut app, _) = oscillator(6.0, 0.0, DivergencePolicy::Continue);
    for _ in 0..3 {
        app.update();
    }
    assert!(!app.world().resource::<MassSpringClock>().paused);
    assert!(!collected::<SimulationDiverged>(&app).is_empty());
}

#[test]
fn a_non_finite_state_is_diagnosed_and_never_written() {
    let mut app = headless_app::<Vec2>(1000.0, 1);
    collect_messages::<SimulationDiverged>(&mut app);
    // 1e20 N on 1e-30 kg: the velocity overflows to infinity at the first step.
    let speck = spawn(
        &mut app,
        (
            PMat::particle(1e-30, Vec2::ZERO),
            ExternalForce(Vec2::new(1e20, 0.0)),
            Transform::default(),
        ),
    );
    run_until(&mut app, 1);
    app.update();
    let d = collected::<SimulationDiverged>(&app);
    assert_eq!(d[0].cause, DivergenceCause::NonFinite);
    assert_eq!(d[0].step, 0);
    assert_eq!(
        app.world().get::<PMat<Vec2>>(speck).unwrap().position,
        Vec2::ZERO
    );
    assert_eq!(
        app.world().get::<Transform>(speck).unwrap().translation,
        Vec3::ZERO
    );
}

#[test]
fn a_stable_model_near_its_limit_is_not_flagged() {
    // Ka = 3.9, Za = 0: marginal but bounded; a falling, swinging chain has growing but
    // non-geometric energy. Neither is a runaway.
    let (mut app, _) = oscillator(3.9, 0.0, DivergencePolicy::Pause);
    app.insert_resource(Gravity::new(Vec3::NEG_Y * 9.81));
    run_until(&mut app, 5000);
    assert!(collected::<SimulationDiverged>(&app).is_empty());
}

#[test]
fn the_predictor_warns_when_a_model_is_built_past_the_limit() {
    let (mut app, _) = oscillator(6.0, 0.0, DivergencePolicy::Continue);
    collect_messages::<StabilityWarning>(&mut app);
    run_until(&mut app, 1);
    let warnings = collected::<StabilityWarning>(&app);
    assert_eq!(warnings.len(), 1, "warned once, when built");
    let report = &warnings[0].report;
    assert!(!report.stable);
    assert!(
        (report.highest_mode_ka - 6.0).abs() < 1e-3,
        "{}",
        report.highest_mode_ka
    );
    assert!((report.limit - 4.0).abs() < 1e-3);
    assert!(report.advice.contains("raise Fe"), "{}", report.advice);

    // Raising Fe as advised (×1.23 > sqrt(6/4)) makes it stable, and the predictor says so.
    app.world_mut()
        .resource_mut::<MassSpringClock>()
        .sample_rate = 1000.0;
    let fe = 1000.0 * 1.3;
    {
        // The link was given in algorithmic units: make it physical so that Fe matters.
        let mut q = app.world_mut().query::<&mut Link>();
        let mut link = q.single_mut(app.world_mut()).unwrap();
        link.stiffness = Some(Param::Physical(6.0 * 1e6));
    }
    app.world_mut()
        .resource_mut::<MassSpringClock>()
        .sample_rate = fe;
    run_more(&mut app, 1);
    let report = app
        .world()
        .resource::<MassSpringSolver<Vec3>>()
        .stability()
        .unwrap()
        .clone();
    assert!(report.stable, "{}", report.advice);
    assert!(
        (report.highest_mode_ka - 6.0 / 1.69).abs() < 1e-2,
        "{}",
        report.highest_mode_ka
    );
}

#[test]
fn editing_a_link_reruns_the_predictor() {
    // Stable as built (Ka 1); the edit to Ka 5 alone (no rebuild, same Fe) must be re-checked.
    let (mut app, _) = oscillator(1.0, 0.0, DivergencePolicy::Continue);
    collect_messages::<StabilityWarning>(&mut app);
    run_until(&mut app, 10);
    let solver = app.world().resource::<MassSpringSolver<Vec3>>();
    let (rebuilds, revision) = (solver.rebuilds(), solver.revision());
    assert!(solver.stability().unwrap().stable);
    {
        let mut q = app.world_mut().query::<&mut Link>();
        let mut link = q.single_mut(app.world_mut()).unwrap();
        link.stiffness = link.stiffness.map(|k| k.scaled(5.0));
    }
    run_more(&mut app, 1);
    let solver = app.world().resource::<MassSpringSolver<Vec3>>();
    assert_eq!(solver.rebuilds(), rebuilds, "an edit is applied in place");
    assert_eq!(solver.revision(), revision + 1);
    let report = solver.stability().unwrap();
    assert!(!report.stable);
    assert!((report.highest_mode_ka - 5.0).abs() < 1e-3, "{report:?}");
    assert_eq!(collected::<StabilityWarning>(&app).len(), 1);
}
