//! Parallel and deterministic: the state after 500 steps has the same hash on 1 and 2 threads,
//! on a model large enough that the stages really split across threads; a world below the
//! plugin's cut-off steps on one thread, one past it on two, with the same bits.

use crate::common::*;
use bevy::prelude::*;
use bevy_mass_spring::mass_spring_core::parallel::{MIN_PARALLEL_LEN, MIN_PARALLEL_LINKS};
use bevy_mass_spring::prelude::*;
use bevy_mass_spring::solver::MIN_FRAME_WORK;

/// A 130 × 130 cloth pinned along its top edge, under gravity.
fn cloth(threads: usize) -> App {
    cloth_of(130, threads)
}

/// An `n` × `n` cloth pinned along its top edge, under gravity: `n²` masses and
/// `2n(n − 1) + (n − 1)²` links (along, across, one diagonal).
fn cloth_of(n: usize, threads: usize) -> App {
    cloth_in(headless_app::<Vec3>(1000.0, threads), n)
}

/// The `n` × `n` cloth of [`cloth_of`] in `app`.
fn cloth_in(mut app: App, n: usize) -> App {
    app.insert_resource(Gravity::new(Vec3::NEG_Y * 9.81));
    let mut ids = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let x = Vec3::new(i as f32 * 0.02, 0.0, j as f32 * 0.02);
            let pmat = if j == 0 {
                PMat::fixed(x)
            } else {
                PMat::particle(0.01, x)
            };
            ids.push(spawn(&mut app, pmat));
        }
    }
    for j in 0..n {
        for i in 0..n {
            let here = ids[j * n + i];
            if i + 1 < n {
                spawn(
                    &mut app,
                    Link::spring_damper(here, ids[j * n + i + 1])
                        .ka(0.2)
                        .za(0.01),
                );
            }
            if j + 1 < n {
                spawn(
                    &mut app,
                    Link::spring_damper(here, ids[(j + 1) * n + i])
                        .ka(0.2)
                        .za(0.01),
                );
            }
            if i + 1 < n && j + 1 < n {
                spawn(
                    &mut app,
                    Link::spring(here, ids[(j + 1) * n + i + 1]).ka(0.05),
                );
            }
        }
    }
    app
}

#[test]
fn state_hash_is_the_same_for_1_and_2_threads() {
    let mut one = cloth(1);
    let mut two = cloth(2);
    run_until(&mut one, 500);
    run_until(&mut two, 500);
    assert_eq!(steps(&one), steps(&two));
    let solver = two.world().resource::<MassSpringSolver<Vec3>>();
    assert_eq!(solver.threads(), 2);
    assert!(
        solver.model().masses.len() >= MIN_PARALLEL_LEN
            && solver.model().links.len() >= MIN_PARALLEL_LINKS,
        "large enough to split"
    );
    let moved = two
        .world_mut()
        .query::<&PMat<Vec3>>()
        .iter(two.world())
        .map(|p| p.position.y)
        .fold(0.0_f32, f32::min);
    assert!(moved < -0.01, "the cloth fell ({moved})");
    assert_eq!(state_hash::<Vec3>(&mut one), state_hash::<Vec3>(&mut two));
}

/// The plugin's cut-off: a 41 × 41 cloth (work 3 × 6,561 = 19,683, below
/// [`MIN_FRAME_WORK`]) steps on one thread of its two, a 42 × 42 one (20,667) on both — with the
/// bits of one thread.
#[test]
fn a_world_splits_from_the_plugins_cut_off() {
    let work = |n: usize| 3 * (2 * n * (n - 1) + (n - 1) * (n - 1) + n * n);
    assert!(work(41) < MIN_FRAME_WORK && work(42) >= MIN_FRAME_WORK);
    for (n, threads) in [(41, 1), (42, 2)] {
        let mut two = cloth_of(n, 2);
        let mut one = cloth_of(n, 1);
        run_until(&mut two, 100);
        run_until(&mut one, 100);
        let solver = two.world().resource::<MassSpringSolver<Vec3>>();
        assert_eq!(solver.model().links.len() + n * n, work(n) / 3);
        assert_eq!(solver.step_threads(), threads, "{n} × {n}");
        assert_eq!(solver.model().fused_threads(), threads, "{n} × {n}, as run");
        assert_eq!(state_hash::<Vec3>(&mut one), state_hash::<Vec3>(&mut two));
    }
}

/// A world whose helpers spin through the gaps between frames
/// ([`MassSpringPlugin::helper_spin`]): its team spins what it was given, and its cloth,
/// stepped on both threads, has the bits of one thread.
#[test]
fn helpers_spinning_through_the_frames_give_one_threads_bits() {
    let spin = std::time::Duration::from_millis(30);
    let plugin = MassSpringPlugin3d::default()
        .sample_rate(1000.0)
        .threads(2)
        .helper_spin(spin);
    let mut two = cloth_in(headless_app_of(plugin), 42);
    let mut one = cloth_of(42, 1);
    run_until(&mut two, 100);
    run_until(&mut one, 100);
    let solver = two.world().resource::<MassSpringSolver<Vec3>>();
    assert_eq!(solver.helper_spin(), Some(spin));
    assert_eq!(solver.model().fused_threads(), 2);
    assert_eq!(state_hash::<Vec3>(&mut one), state_hash::<Vec3>(&mut two));
}
