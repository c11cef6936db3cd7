//! The watch catches every divergence, not only the fastest (`theory.md` §8): a model whose
//! kinetic energy holds ten times all the energy it was ever given is diverging, at any rate of
//! growth — and a driven or conservative run never comes near that.

use crate::common::*;
use bevy::prelude::*;
use bevy_mass_spring::mass_spring_core::Integrator;
use bevy_mass_spring::mass_spring_core::divergence::BUDGET_FACTOR;
use bevy_mass_spring::mass_spring_core::stability::{amplification, step_matrix};
use bevy_mass_spring::prelude::*;

/// A 1D mass on a spring-damper of `(ka, za)` to a fixed point, displaced by 1e-3 of its rest
/// length 1 (so that, at ten times its energy, every pass of every scheme keeps it far from
/// the anchor: the law stays linear).
fn oscillator(ka: f32, za: f32, integrator: Integrator) -> App {
    let mut app = headless_app::<f32>(1000.0, 1);
    collect_messages::<SimulationDiverged>(&mut app);
    app.insert_resource(DivergencePolicy::Pause);
    app.world_mut()
        .resource_mut::<MassSpringSolver<f32>>()
        .set_integrator(integrator);
    let anchor = spawn(&mut app, PMat::fixed(0.0_f32));
    let bob = spawn(&mut app, PMat::particle(1.0, 1.001_f32));
    spawn(
        &mut app,
        Link::spring_damper(anchor, bob)
            .ka(ka)
            .za(za)
            .rest_length(1.0),
    );
    app
}

/// The step of the first divergence within `n` steps, if any.
fn first_divergence(app: &mut App, n: u64) -> Option<u64> {
    while steps(app) < n && collected::<SimulationDiverged>(app).is_empty() {
        app.update();
    }
    collected::<SimulationDiverged>(app).first().map(|d| d.step)
}

/// The step at which the watch must call the runaway, from the scheme's own one-step matrix
/// on `(x, w = h v)` started where [`oscillator`] starts: the first step whose kinetic energy
/// `w² / 2` exceeds `BUDGET_FACTOR` times the energy given, `Ka x₀² / 2` (an unstable model's
/// allowance is 1).
fn predicted_step(integrator: Integrator, ka: f32, za: f32) -> Option<u64> {
    let [[a, b], [c, d]] = step_matrix(integrator, ka, za);
    let (mut x, mut w) = (1e-3_f64, 0.0_f64);
    let given = 0.5 * f64::from(ka) * x * x;
    (1..=5000).find(|&n| {
        (x, w) = if n == 1 && integrator == Integrator::LeapFrog {
            // LeapFrog's half-step start: v(h/2) = v0 + (h/2) a0.
            let w = -0.5 * f64::from(ka) * x;
            (x + w, w)
        } else {
            (a * x + b * w, c * x + d * w)
        };
        0.5 * w * w > BUDGET_FACTOR * given
    })
}

/// Caught at the predicted step, give or take round-off in the energies compared.
fn assert_caught_when_predicted(integrator: Integrator, ka: f32, za: f32, caught: Option<u64>) {
    let predicted = predicted_step(integrator, ka, za).expect("an unstable point grows");
    let slack = 1 + predicted / 100;
    assert!(
        caught.is_some_and(|s| s.abs_diff(predicted) <= slack),
        "{integrator:?} ({ka}, {za}), |r| = {:.4}: caught at {caught:?}, predicted {predicted}",
        amplification(integrator, ka, za)
    );
}

#[test]
fn the_issues_slow_cases_are_caught() {
    // Issue 12's three cases, which ran 3,000 steps to thousands of times their energy
    // without a word: LeapFrog at (3, 0.6) and (2, 1.2), RK4 at Ka = 8.6.
    for (ka, za, integrator) in [
        (3.0, 0.6, Integrator::LeapFrog),
        (2.0, 1.2, Integrator::LeapFrog),
        (8.6, 0.0, Integrator::Rk4),
    ] {
        let mut app = oscillator(ka, za, integrator);
        let caught = first_divergence(&mut app, 3000);
        assert_caught_when_predicted(integrator, ka, za, caught);
    }
}

/// Every integrator's stability map on a grid: each unstable point whose energy grows by at
/// least ×1.01 a step is caught at the step the scheme's matrix predicts (a few hundred steps
/// at ×1.01), each stable point runs 1,500 steps without an alarm.
#[test]
fn every_unstable_point_of_each_stability_map_is_caught_and_no_stable_one() {
    let kas = [
        0.05_f32, 0.3, 1.0, 2.0, 3.0, 3.6, 3.9, 4.2, 5.0, 7.5, 8.2, 12.0,
    ];
    let zas = [0.0_f32, 0.05, 0.3, 0.6, 1.0, 1.5, 1.9, 2.2];
    let mut caught = 0;
    let mut quiet = 0;
    for integrator in Integrator::ALL {
        for &ka in &kas {
            for &za in &zas {
                let rho = amplification(integrator, ka, za);
                let unstable = rho > 1.0 + 1e-9;
                if unstable && rho * rho < 1.01 {
                    continue; // slower than the issue's ×1.01: caught later, not tested here
                }
                let mut app = oscillator(ka, za, integrator);
                if unstable {
                    let found = first_divergence(&mut app, 5000);
                    assert_caught_when_predicted(integrator, ka, za, found);
                    caught += 1;
                } else {
                    let step = first_divergence(&mut app, 1500);
                    assert_eq!(step, None, "{integrator:?} ({ka}, {za}) is stable");
                    quiet += 1;
                }
            }
        }
    }
    // The grid straddles every boundary: both kinds are well represented (270 and 304).
    assert!(
        caught > 250 && quiet > 250,
        "{caught} caught, {quiet} quiet"
    );
}

/// Runs `app` `n` steps and returns the largest energy-budget ratio seen after each frame.
fn largest_budget_ratio<V: PhysicsVector>(app: &mut App, n: u64) -> f64 {
    let mut most = 0.0_f64;
    while steps(app) < n {
        app.update();
        let ratio = app
            .world()
            .resource::<MassSpringSolver<V>>()
            .energy_budget_ratio();
        most = most.max(ratio);
    }
    assert!(collected::<SimulationDiverged>(app).is_empty());
    most
}

fn quiet_app<V: PhysicsVector>() -> App {
    let mut app = headless_app::<V>(1000.0, 1);
    collect_messages::<SimulationDiverged>(&mut app);
    app
}

#[test]
fn a_pendulum_never_trips_the_watch() {
    // A 10-mass rope released horizontally under gravity: gravity's potential is the budget.
    let mut app = quiet_app::<Vec2>();
    app.insert_resource(Gravity::new(Vec2::NEG_Y * 9.81));
    let mut prev = spawn(&mut app, PMat::fixed(Vec2::ZERO));
    for i in 1..=10 {
        let bob = spawn(&mut app, PMat::particle(0.1, Vec2::X * 0.1 * i as f32));
        spawn(
            &mut app,
            Link::spring_damper(prev, bob)
                .stiffness(2000.0)
                .damping(0.01)
                .rest_length(0.1),
        );
        prev = bob;
    }
    let ratio = largest_budget_ratio::<Vec2>(&mut app, 4000);
    // Kinetic energy is at most the potential it came from (the rope stores a little more).
    assert!(ratio < 1.0, "ratio {ratio}");
}

#[test]
fn a_cloth_in_gusty_wind_never_trips_the_watch() {
    // A 12 × 12 cloth pinned by its top corners, in a gusty wind with gravity: the wind's
    // work is the budget.
    let mut app = quiet_app::<Vec3>();
    app.insert_resource(Gravity::new(Vec3::NEG_Y * 9.81));
    let mut wind = Wind::constant(Vec3::new(3.0, 0.0, 6.0), 0.02);
    wind.gust = Some(Gust {
        amplitude: 0.8,
        period: 0.7,
    });
    app.insert_resource(wind);
    let n = 12;
    let spacing = 0.05;
    let mut grid = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let x = Vec3::new(i as f32 * spacing, -(j as f32) * spacing, 0.0);
            let pinned = j == 0 && (i == 0 || i == n - 1);
            let pmat = if pinned {
                PMat::fixed(x)
            } else {
                PMat::particle(0.01, x)
            };
            grid.push(spawn(&mut app, pmat));
        }
    }
    let at = |i: usize, j: usize| grid[j * n + i];
    for j in 0..n {
        for i in 0..n {
            let mut link = |a: Entity, b: Entity, rest: f32| {
                spawn(
                    &mut app,
                    Link::spring_damper(a, b)
                        .stiffness(400.0)
                        .damping(0.02)
                        .rest_length(rest),
                );
            };
            if i + 1 < n {
                link(at(i, j), at(i + 1, j), spacing);
            }
            if j + 1 < n {
                link(at(i, j), at(i, j + 1), spacing);
            }
            if i + 1 < n && j + 1 < n {
                link(at(i, j), at(i + 1, j + 1), spacing * 2f32.sqrt());
            }
        }
    }
    let ratio = largest_budget_ratio::<Vec3>(&mut app, 4000);
    assert!(ratio < 1.0, "ratio {ratio}");
}

#[test]
fn a_dropped_jelly_never_trips_the_watch() {
    // A 4 × 4 × 4 soft cube dropped from 0.5 m onto a stiff damped floor.
    let mut app = quiet_app::<Vec3>();
    app.insert_resource(Gravity::new(Vec3::NEG_Y * 9.81));
    app.insert_resource(Ground::<Vec3>::floor(0.0, 2000.0, 2.0));
    let n = 4;
    let spacing = 0.05;
    let mut cube = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let x = Vec3::new(i as f32, j as f32 + 10.0, k as f32) * spacing;
                cube.push(spawn(&mut app, PMat::particle(0.02, x).with_radius(0.01)));
            }
        }
    }
    let index = |i: usize, j: usize, k: usize| (k * n + j) * n + i;
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                for (di, dj, dk) in [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (0, 1, 1)] {
                    let (i2, j2, k2) = (i + di, j + dj, k + dk);
                    if i2 < n && j2 < n && k2 < n {
                        let rest = spacing * ((di + dj + dk) as f32).sqrt();
                        spawn(
                            &mut app,
                            Link::spring_damper(cube[index(i, j, k)], cube[index(i2, j2, k2)])
                                .stiffness(300.0)
                                .damping(0.05)
                                .rest_length(rest),
                        );
                    }
                }
            }
        }
    }
    let ratio = largest_budget_ratio::<Vec3>(&mut app, 3000);
    assert!(ratio < 1.0, "ratio {ratio}");
}

#[test]
fn a_struck_lattice_never_trips_the_watch() {
    // A 2D 10 × 10 lattice with a fixed rim, struck three times at its centre (a velocity
    // set by the game between frames): each strike's energy joins the budget.
    let mut app = quiet_app::<Vec2>();
    let n = 10;
    let mut grid = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let x = Vec2::new(i as f32, j as f32) * 0.1;
            let rim = i == 0 || j == 0 || i == n - 1 || j == n - 1;
            let pmat = if rim {
                PMat::fixed(x)
            } else {
                PMat::particle(0.05, x)
            };
            grid.push(spawn(&mut app, pmat));
        }
    }
    for j in 0..n {
        for i in 0..n {
            for (di, dj) in [(1, 0), (0, 1)] {
                if i + di < n && j + dj < n {
                    spawn(
                        &mut app,
                        Link::spring_damper(grid[j * n + i], grid[(j + dj) * n + i + di])
                            .stiffness(500.0)
                            .damping(0.001)
                            .rest_length(0.1),
                    );
                }
            }
        }
    }
    let centre = grid[5 * n + 5];
    let mut most = 0.0_f64;
    for strike in 0..3 {
        app.world_mut()
            .get_mut::<PMat<Vec2>>(centre)
            .unwrap()
            .velocity = Vec2::new(2.0, 1.0 + strike as f32);
        let until = steps(&app) + 1000;
        most = most.max(largest_budget_ratio::<Vec2>(&mut app, until));
    }
    // The lattice starts at rest: without the strikes counted, its budget would be zero and
    // the first strike a runaway.
    assert!(most < 1.0, "ratio {most}");
}
