//! Every integrator runs through the ECS stages (multi-pass schemes run the schedule once per
//! force evaluation) and gives the very bits of the core solver stepping the same model.

use crate::common::*;
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_mass_spring::mass_spring_core::{Integrator, LinkLaw, Model, Parallelism};
use bevy_mass_spring::prelude::*;

const FE: f32 = 1000.0;
const K: f32 = 4000.0;
const Z: f32 = 2.0;

fn start() -> [(Vec2, Vec2); 3] {
    [
        (Vec2::ZERO, Vec2::ZERO),
        (Vec2::new(0.3, -0.1), Vec2::new(0.5, 0.0)),
        (Vec2::new(0.5, -0.4), Vec2::new(0.0, 1.0)),
    ]
}

fn plugin_run(integrator: Integrator, n: u64) -> Vec<(Vec2, Vec2)> {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        MassSpringPlugin2d::default()
            .sample_rate(FE)
            .threads(1)
            .integrator(integrator),
    ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(FRAME))
    .insert_resource(Gravity::new(Vec2::new(0.0, -9.81)));
    let ids: Vec<Entity> = start()
        .iter()
        .enumerate()
        .map(|(i, &(x, v))| {
            let pmat = if i == 0 {
                PMat::fixed(x)
            } else {
                PMat::particle(1.0, x).with_velocity(v)
            };
            spawn(&mut app, pmat)
        })
        .collect();
    for w in ids.windows(2) {
        spawn(
            &mut app,
            Link::spring_damper(w[0], w[1])
                .stiffness(K)
                .damping(Z)
                .rest_length(0.3),
        );
    }
    run_until(&mut app, n);
    assert_eq!(
        steps(&app),
        n,
        "FE / 64 Hz = 15.625 steps per frame: {n} ends a frame"
    );
    ids.iter()
        .map(|&e| {
            let p = app.world().get::<PMat<Vec2>>(e).unwrap();
            (p.position, p.velocity)
        })
        .collect()
}

/// The same model, in the core solver.
fn core_model() -> Model<Vec2> {
    let mut m = Model::<Vec2>::new();
    for (i, &(x, v)) in start().iter().enumerate() {
        if i == 0 {
            m.add_fixed(x).unwrap();
        } else {
            m.add_particle(1.0, x, v).unwrap();
        }
    }
    for i in 0..2 {
        m.add_link(i, i + 1, LinkLaw::spring_damper(K, Z, 0.3))
            .unwrap();
    }
    m
}

fn core_run(integrator: Integrator, steps: u64) -> Vec<(Vec2, Vec2)> {
    let mut m = core_model();
    let par = Parallelism::Sequential;
    for _ in 0..steps {
        m.step(1.0 / FE, integrator, &par, Some(Vec2::new(0.0, -9.81)));
    }
    m.masses
        .state
        .iter()
        .map(|s| (s.position, s.velocity))
        .collect()
}

#[test]
fn every_integrator_gives_the_core_bits_through_the_ecs() {
    for integrator in Integrator::ALL {
        let steps = 125; // 8 frames of 15.625 steps
        let ecs = plugin_run(integrator, steps);
        let core = core_run(integrator, steps);
        assert_eq!(ecs, core, "{integrator:?}");
        assert!(ecs[2].0 != start()[2].0, "{integrator:?} moved the masses");
    }
}

#[test]
fn rk4_is_far_more_accurate_than_leapfrog_at_the_same_step() {
    // Against a reference computed with RK4 at a 16× smaller step (the core, same model).
    let reference = {
        let mut m = core_model();
        let g = Some(Vec2::new(0.0, -9.81));
        for _ in 0..125 * 16 {
            m.step(
                1.0 / (16.0 * FE),
                Integrator::Rk4,
                &Parallelism::Sequential,
                g,
            );
        }
        m.masses.state[2].position
    };
    let err = |i| (plugin_run(i, 125)[2].0 - reference).length();
    let (rk4, leapfrog) = (err(Integrator::Rk4), err(Integrator::LeapFrog));
    assert!(
        rk4 * 100.0 < leapfrog,
        "RK4 error {rk4:e}, LeapFrog {leapfrog:e}"
    );
}
