//! A long run through the plugin: a fixed–fixed chain of unit masses under LeapFrog for a
//! million steps keeps the scheme's discrete energy invariant to round-off.
//!
//! For `u'' = −K u` (unit masses, `u` the displacements from rest) LeapFrog is
//! `u(n+1) = (2 − h²K) u(n) − u(n−1)`, which conserves exactly
//! `I = |u(n+1)|² + |u(n)|² − u(n)ᵀ (2 − h²K) u(n+1)` (`theory.md` §5 in matrix form).

use crate::common::*;
use bevy::prelude::*;
use bevy_mass_spring::prelude::*;
use bevy_mass_spring::run_steps;

const N: usize = 10;
const KA: f64 = 0.5;

#[derive(Resource)]
struct Invariant {
    masses: Vec<Entity>,
    previous: Option<Vec<f64>>,
    first: Option<f64>,
    worst: f64,
}

/// Displacements from rest (the springs have rest length 0: rest is every mass at the origin,
/// and positions carry f32's full relative precision).
fn displacements(solver: &MassSpringSolver<f32>, masses: &[Entity]) -> Vec<f64> {
    masses
        .iter()
        .map(|&e| f64::from(solver.state(e).unwrap().position))
        .collect()
}

/// `(2 − Ka L) u`, `L` the chain's Laplacian with fixed ends.
fn step_matrix(u: &[f64]) -> Vec<f64> {
    (0..u.len())
        .map(|i| {
            let left = if i > 0 { u[i - 1] } else { 0.0 };
            let right = u.get(i + 1).copied().unwrap_or(0.0);
            2.0 * u[i] - KA * (2.0 * u[i] - left - right)
        })
        .collect()
}

fn track(solver: Res<MassSpringSolver<f32>>, mut inv: ResMut<Invariant>) {
    let u1 = displacements(&solver, &inv.masses);
    if let Some(u0) = inv.previous.take() {
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let i = dot(&u1, &u1) + dot(&u0, &u0) - dot(&step_matrix(&u0), &u1);
        let first = *inv.first.get_or_insert(i);
        inv.worst = inv.worst.max(((i - first) / first).abs());
    }
    inv.previous = Some(u1);
}

#[test]
fn leapfrog_keeps_its_invariant_through_the_plugin_over_a_million_steps() {
    let mut app = headless_app::<f32>(1000.0, 1);
    let left = spawn(&mut app, PMat::fixed(0.0_f32));
    let mut masses = Vec::new();
    let mut prev = left;
    for i in 0..N {
        // A mix of modes: displacements of a few percent of the spacing.
        let u = 0.03 * ((i as f32 * 1.7).sin() + 0.5 * (i as f32 * 0.6).cos());
        let m = spawn(&mut app, PMat::particle(1.0, u));
        spawn(
            &mut app,
            Link::spring(prev, m).ka(KA as f32).rest_length(0.0),
        );
        masses.push(m);
        prev = m;
    }
    let right = spawn(&mut app, PMat::fixed(0.0_f32));
    spawn(
        &mut app,
        Link::spring(prev, right).ka(KA as f32).rest_length(0.0),
    );
    app.insert_resource(Invariant {
        masses,
        previous: None,
        first: None,
        worst: 0.0,
    })
    .add_systems(MassSpringSchedule, track.after(MassSpringSystems::Substeps));
    for _ in 0..1000 {
        run_steps(app.world_mut(), 1000);
    }
    assert_eq!(steps(&app), 1_000_000);
    let worst = app.world().resource::<Invariant>().worst;
    eprintln!("LeapFrog invariant through the plugin, 1e6 steps: worst relative drift {worst:e}");
    // Round-off only: f32 positions, and an invariant a few times smaller than its terms.
    assert!(worst < 1e-4, "relative drift of the invariant {worst:e}");
}
