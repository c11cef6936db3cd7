//! Two worlds in one App (1D and 2D): each solver simulates only its own links, and with
//! `DivergencePolicy::Freeze` a diverging world stops while the other runs on, unchanged.

use crate::common::*;
use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

/// An oscillator in each world: 1D at `ka_1d`, 2D at `ka_2d` (along x), undamped, displaced 0.1.
fn two_oscillators(ka_1d: f32, ka_2d: f32) -> (App, [Entity; 2], [Entity; 2]) {
    two_oscillators_with(ka_1d, ka_2d, Integrator::LeapFrog)
}

fn two_oscillators_with(
    ka_1d: f32,
    ka_2d: f32,
    integrator_2d: Integrator,
) -> (App, [Entity; 2], [Entity; 2]) {
    let mut app = headless_app::<f32>(1000.0, 1);
    app.add_plugins(MassSpringPlugin2d::default().integrator(integrator_2d))
        .insert_resource(DivergencePolicy::Freeze);
    collect_messages::<ModelError>(&mut app);
    collect_messages::<SimulationDiverged>(&mut app);
    let a1 = spawn(&mut app, PMat::fixed(0.0f32));
    let b1 = spawn(&mut app, PMat::particle(1.0, 1.1f32));
    let l1 = spawn(&mut app, Link::spring(a1, b1).ka(ka_1d).rest_length(1.0));
    let a2 = spawn(&mut app, PMat::fixed(Vec2::ZERO));
    let b2 = spawn(&mut app, PMat::particle(1.0, Vec2::new(1.1, 0.0)));
    let l2 = spawn(&mut app, Link::spring(a2, b2).ka(ka_2d).rest_length(1.0));
    (app, [b1, b2], [l1, l2])
}

#[test]
fn each_world_simulates_its_own_links_only() {
    let (mut app, _, [l1, l2]) = two_oscillators(0.1, 0.2);
    run_until(&mut app, 100);
    assert!(
        collected::<ModelError>(&app).is_empty(),
        "{:?}",
        collected::<ModelError>(&app)
    );
    let one = app.world().resource::<MassSpringSolver<f32>>();
    let two = app.world().resource::<MassSpringSolver<Vec2>>();
    assert_eq!((one.simulated_links(), two.simulated_links()), (1, 1));
    assert_eq!(one.link_entity(0), Some(l1));
    assert_eq!(two.link_entity(0), Some(l2));
    // Each world's predictor sees its own link only: the Gershgorin bound (2 Ka for a mass on a
    // spring to a fixed point, where the exact mode is Ka) follows each world's own Ka.
    let (r1, r2) = (one.stability().unwrap(), two.stability().unwrap());
    assert!(r1.by_gershgorin && r2.by_gershgorin);
    let (k1, k2) = (r1.highest_mode_ka, r2.highest_mode_ka);
    assert!(
        (k1 - 0.2).abs() < 1e-5 && (k2 - 0.4).abs() < 1e-5,
        "{k1} {k2}"
    );
}

#[test]
fn a_frozen_world_stops_while_the_other_runs_on() {
    // 1D: Ka = 6, past LeapFrog's limit 4. 2D: Ka = 0.1, period 2π / acos(1 − Ka/2) samples.
    let (mut app, [b1, b2], [l1, _]) = two_oscillators(6.0, 0.1);
    trace::<Vec2>(&mut app, b2);
    run_until(&mut app, 2000);

    let diverged = collected::<SimulationDiverged>(&app);
    assert_eq!(diverged.len(), 1, "{diverged:?}");
    assert_eq!(diverged[0].cause, DivergenceCause::TooStiff);
    assert_eq!(diverged[0].masses, vec![b1]);
    assert!(!app.world().resource::<MassSpringClock>().paused);
    assert!(app.world().resource::<MassSpringSolver<f32>>().is_frozen());

    // Frozen: the 1D mass holds a finite state and no longer moves.
    let frozen_at = app.world().get::<PMat<f32>>(b1).unwrap().position;
    assert!(frozen_at.is_finite());
    run_more(&mut app, 500);
    assert_eq!(
        app.world().get::<PMat<f32>>(b1).unwrap().position,
        frozen_at
    );

    // The 2D world never noticed: its period is LeapFrog's exact one.
    let xs: Vec<f64> = traced::<Vec2>(&app)
        .iter()
        .map(|p| f64::from(p.x))
        .collect();
    let expected = core::f64::consts::TAU / (1.0 - 0.1f64 / 2.0).acos();
    let period = measured_period(&xs, 1.0);
    assert!(
        ((period - expected) / expected).abs() < 1e-4,
        "{period} vs {expected}"
    );

    // An edit thaws it: a stable stiffness and a new start, and it oscillates again.
    app.world_mut().get_mut::<Link>(l1).unwrap().stiffness = Some(Param::Algorithmic(0.1));
    {
        let mut p = app.world_mut().get_mut::<PMat<f32>>(b1).unwrap();
        p.position = 1.1;
        p.velocity = 0.0;
    }
    run_more(&mut app, 50);
    assert!(!app.world().resource::<MassSpringSolver<f32>>().is_frozen());
    let x = app.world().get::<PMat<f32>>(b1).unwrap().position;
    assert!(x < 1.1 && x > 0.9, "{x}");
    assert!(collected::<ModelError>(&app).is_empty());
}

#[test]
fn a_one_pass_world_beside_a_four_pass_world_is_still_watched() {
    // RK4 makes the schedule run four passes a step; the LeapFrog world acts in the first only,
    // and its divergence watch must run there. RK4 at Ka = 0.1 is stable and unaffected.
    let (mut app, [b1, b2], _) = two_oscillators_with(6.0, 0.1, Integrator::Rk4);
    run_until(&mut app, 200);
    let diverged = collected::<SimulationDiverged>(&app);
    assert_eq!(diverged.len(), 1, "{diverged:?}");
    assert_eq!(diverged[0].masses, vec![b1]);
    assert!(diverged[0].step < 50, "{}", diverged[0].step);
    assert!(app.world().resource::<MassSpringSolver<f32>>().is_frozen());
    // RK4 loses energy by |r|² = 1 − (ωh)⁶/72 + (ωh)⁸/576 per step (ωh = √Ka), nothing more.
    let x = app.world().get::<PMat<Vec2>>(b2).unwrap().position.x;
    assert!((0.9..=1.1 + 1e-4).contains(&x), "{x}");
    let e = f64::from(app.world().resource::<MassSpringSolver<Vec2>>().energy());
    let wh2 = 0.1f64;
    let per_step = 1.0 - wh2.powi(3) / 72.0 + wh2.powi(4) / 576.0;
    let e0 = 0.5 * (0.1 * 1e6) * 0.1 * 0.1; // ½ k A², k = Ka m Fe²
    let expected = e0 * per_step.powi(steps(&app) as i32);
    assert!(
        ((e - expected) / expected).abs() < 2e-4,
        "{e} vs {expected}"
    );
}

/// A damped chain under gravity, physical parameters, stepped `steps` times by `run_steps`.
fn chain_positions(plugin: MassSpringPlugin<Vec2>, steps: u32) -> (Vec<Vec2>, f32) {
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, plugin))
        .insert_resource(Gravity::new(Vec2::new(0.0, -9.81)));
    let mut previous = spawn(&mut app, PMat::fixed(Vec2::ZERO));
    let mut masses = Vec::new();
    for i in 1..=6 {
        let m = spawn(
            &mut app,
            PMat::particle(0.1, Vec2::new(0.1 * i as f32, 0.0)),
        );
        spawn(
            &mut app,
            Link::spring_damper(previous, m)
                .stiffness(400.0)
                .damping(0.05),
        );
        masses.push(m);
        previous = m;
    }
    bevy_mass_spring::run_steps(app.world_mut(), steps);
    let h = app.world().resource::<MassSpringSolver<Vec2>>().h();
    let positions = masses
        .iter()
        .map(|&m| app.world().get::<PMat<Vec2>>(m).unwrap().position)
        .collect();
    (positions, h)
}

#[test]
fn substeps_make_a_world_run_at_a_multiple_of_the_sample_rate() {
    // 2 substeps at 1000 Hz for 500 clock steps = 1000 steps at 2000 Hz, to the bit.
    let (sub, h_sub) = chain_positions(
        MassSpringPlugin2d::default()
            .sample_rate(1000.0)
            .substeps(2),
        500,
    );
    let (full, h_full) = chain_positions(MassSpringPlugin2d::default().sample_rate(2000.0), 1000);
    assert_eq!(h_sub, h_full);
    assert_eq!(h_sub, 0.0005);
    assert_eq!(sub, full);
    // And not the same as 500 steps at 1000 Hz.
    let (coarse, _) = chain_positions(MassSpringPlugin2d::default().sample_rate(1000.0), 500);
    assert_ne!(sub, coarse);
}

#[test]
fn substeps_beside_a_base_rate_world() {
    // The same oscillator, k past LeapFrog's limit at 1000 Hz (Ka = 6) but within it at 2000 Hz
    // (Ka = 1.5): the base-rate world diverges and freezes, the 2-substep world runs on.
    let mut app = headless_app::<f32>(1000.0, 1);
    app.add_plugins(MassSpringPlugin2d::default().substeps(2))
        .insert_resource(DivergencePolicy::Freeze);
    collect_messages::<SimulationDiverged>(&mut app);
    let a1 = spawn(&mut app, PMat::fixed(0.0f32));
    let b1 = spawn(&mut app, PMat::particle(1.0, 1.1f32));
    spawn(
        &mut app,
        Link::spring(a1, b1).stiffness(6e6).rest_length(1.0),
    );
    let a2 = spawn(&mut app, PMat::fixed(Vec2::ZERO));
    let b2 = spawn(&mut app, PMat::particle(1.0, Vec2::new(1.1, 0.0)));
    spawn(
        &mut app,
        Link::spring(a2, b2).stiffness(6e6).rest_length(1.0),
    );
    // The solver's state after every substep's integration.
    #[derive(Resource, Default)]
    struct Substeps(Vec<f64>);
    app.init_resource::<Substeps>().add_systems(
        MassSpringSubstepSchedule,
        (move |solver: Res<MassSpringSolver<Vec2>>, mut out: ResMut<Substeps>| {
            if let Some(s) = solver.state(b2) {
                out.0.push(f64::from(s.position.x));
            }
        })
        .after(MassSpringSubstepSystems::Integrate),
    );
    run_until(&mut app, 300);
    let diverged = collected::<SimulationDiverged>(&app);
    assert_eq!(diverged.len(), 1, "{diverged:?}");
    assert_eq!(diverged[0].masses, vec![b1]);
    let two = app.world().resource::<MassSpringSolver<Vec2>>();
    assert!(!two.is_frozen());
    // Its predictor works at its own h: Gershgorin's bound 2 Ka = 3 for Ka = 1.5, stable.
    let report = two.stability().unwrap();
    assert!(
        report.stable && (report.highest_mode_ka - 3.0).abs() < 1e-3,
        "{report:?}"
    );
    // LeapFrog's exact period at Ka = 1.5: 2π/acos(1 − Ka/2) substeps, two per clock step.
    let xs = &app.world().resource::<Substeps>().0;
    assert!(xs.len() >= 600, "{}", xs.len());
    let expected = core::f64::consts::TAU / (1.0 - 1.5f64 / 2.0).acos();
    let period = measured_period(xs, 1.0);
    assert!(
        ((period - expected) / expected).abs() < 1e-3,
        "{period} vs {expected}"
    );
}
