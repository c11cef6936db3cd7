//! A force pass runs fused — weights, links and integration in one call — only while nothing
//! can tell: no system but the plugin's in the pass schedule, no macro-link but gravity, drag
//! and the ground (which start the forces), a one-pass integrator, no stage timing. Fused or
//! not, the states have the same bits.

use crate::common::*;
use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

/// How the app differs from the bare one.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Extra {
    /// A system of the game's between `Links` and `Integrate` (it reads the forces).
    probe: bool,
    /// Drag and a floor just under the net's lowest row: they start the forces with gravity,
    /// in the fused pass too.
    drag_and_floor: bool,
    /// Wind on masses: it starts the forces with gravity.
    wind: bool,
    /// Wind on surfaces (none here), a macro-link system between the start of the forces and
    /// the links.
    surface_wind: bool,
    /// The stage timer.
    stage_times: bool,
}

/// Forces seen by the probe, summed over the run.
#[derive(Resource, Default)]
struct Seen(f32);

fn probe(solver: Res<MassSpringSolver<Vec3>>, mut seen: ResMut<Seen>) {
    seen.0 += solver
        .model()
        .masses
        .force
        .iter()
        .map(|f| f.length())
        .sum::<f32>();
}

/// A hanging net of 12 × 12 masses (structural and shear spring-dampers, the top row fixed)
/// after `steps` steps on `threads` threads: the bits of every state and of the divergence
/// watch's budget ratio (the energy it was given: the wind's work), the fused passes, the
/// forces the probe saw.
fn run(extra: Extra, threads: usize, steps: u64) -> ((Vec<[u32; 6]>, u64), u64, f32) {
    let mut app = headless_app::<Vec3>(1000.0, threads);
    app.insert_resource(Gravity::new(Vec3::new(0.0, -9.81, 0.0)))
        .init_resource::<Seen>();
    if extra.probe {
        use MassSpringSubstepSystems::*;
        app.add_systems(
            MassSpringSubstepSchedule,
            probe.after(Links).before(Integrate),
        );
    }
    if extra.drag_and_floor {
        app.insert_resource(Drag::new(0.02))
            .insert_resource(Ground::<Vec3>::floor(-1.15, 50.0, 0.1).with_friction(0.3));
    }
    if extra.wind || extra.surface_wind {
        let mut wind = Wind::constant(Vec3::new(0.0, 0.0, 2.0), 0.001);
        // Gusts: the wind of each pass is read at its own time.
        wind.gust = Some(Gust {
            amplitude: 0.5,
            period: 0.05,
        });
        wind.surfaces = extra.surface_wind;
        app.insert_resource(wind);
    }
    if extra.stage_times {
        app.init_resource::<StageTimes>();
    }
    let side = 12;
    let ids: Vec<Entity> = (0..side * side)
        .map(|k| {
            let (i, j) = (k % side, k / side);
            let x = Vec3::new(i as f32 * 0.1, -(j as f32) * 0.1, 0.02 * (i % 3) as f32);
            let pmat = if j == 0 {
                PMat::fixed(x)
            } else {
                PMat::particle(0.01, x)
            };
            spawn(&mut app, pmat)
        })
        .collect();
    let link = |a: usize, b: usize| {
        Link::spring_damper(ids[a], ids[b])
            .stiffness(40.0)
            .damping(0.01)
    };
    for j in 0..side {
        for i in 0..side {
            let k = j * side + i;
            if i + 1 < side {
                spawn(&mut app, link(k, k + 1));
            }
            if j + 1 < side {
                spawn(&mut app, link(k, k + side));
                if i + 1 < side {
                    spawn(&mut app, link(k, k + side + 1));
                    spawn(&mut app, link(k + 1, k + side));
                }
            }
        }
    }
    run_until(&mut app, steps);
    let world = app.world();
    let solver = world.resource::<MassSpringSolver<Vec3>>();
    let bits = ids
        .iter()
        .map(|&e| {
            let s = solver.state(e).unwrap();
            let (x, v) = (s.position.to_array(), s.velocity.to_array());
            [x[0], x[1], x[2], v[0], v[1], v[2]].map(f32::to_bits)
        })
        .collect();
    let budget = solver.energy_budget_ratio().to_bits();
    (
        (bits, budget),
        solver.fused_passes(),
        world.resource::<Seen>().0,
    )
}

#[test]
fn a_pass_runs_fused_only_while_nothing_can_tell_with_the_same_bits() {
    let steps = 125; // 8 frames of 15.625 steps
    let none = Extra::default();
    let probed = Extra {
        probe: true,
        ..none
    };
    let dragged = Extra {
        drag_and_floor: true,
        ..none
    };
    for threads in [1, 2] {
        let (fused, passes, _) = run(none, threads, steps);
        // The first step initialises the pass schedule: from the second, every pass is fused.
        assert_eq!(
            passes,
            steps - 1,
            "{threads} threads: the bare app's passes"
        );
        let (apart, passes, seen) = run(probed, threads, steps);
        assert_eq!(passes, 0, "a system of the game's in the pass schedule");
        // The probe saw forces (it ran between the stages), and the bits did not move.
        assert!(seen > 0.0, "the probe saw the forces of every pass");
        assert!(apart == fused, "{threads} threads: fused and apart differ");
        let (_, passes, _) = run(
            Extra {
                stage_times: true,
                ..none
            },
            threads,
            steps,
        );
        assert_eq!(passes, 0, "the stage timer times each stage");
        // Drag and a floor start the forces with gravity: still fused, the same bits as apart.
        let (fused_drag, passes, _) = run(dragged, threads, steps);
        assert_eq!(passes, steps - 1, "drag and a floor run fused");
        let (apart_drag, passes, _) = run(
            Extra {
                probe: true,
                ..dragged
            },
            threads,
            steps,
        );
        assert_eq!(passes, 0);
        assert!(
            apart_drag == fused_drag,
            "{threads} threads: drag fused and apart differ"
        );
        assert!(fused_drag != fused, "drag and the floor changed the motion");
        // Wind on masses starts the forces with them, and the fused step finds the work the
        // watch reads from those forces: fused, the same bits as apart — the states and the
        // watch's budget — and the wind acts.
        let windy = Extra {
            wind: true,
            ..dragged
        };
        let (blown, passes, _) = run(windy, threads, steps);
        assert_eq!(passes, steps - 1, "wind runs fused");
        let (blown_apart, passes, _) = run(
            Extra {
                probe: true,
                ..windy
            },
            threads,
            steps,
        );
        assert_eq!(passes, 0);
        assert!(
            blown_apart == blown,
            "{threads} threads: wind fused and apart differ"
        );
        assert!(blown != fused_drag, "the wind changed the motion");
        // Wind on surfaces acts between the start of the forces and the links: apart.
        let (_, passes, _) = run(
            Extra {
                surface_wind: true,
                ..dragged
            },
            threads,
            steps,
        );
        assert_eq!(passes, 0, "wind on surfaces keeps the stages apart");
    }
}

/// A system the game adds to the pass schedule before the plugin runs too (the plugin keeps
/// the schedule it finds), once a pass, and keeps the stages apart.
#[test]
fn a_system_added_before_the_plugin_runs_every_pass() {
    #[derive(Resource, Default)]
    struct Passes(u64);
    let mut app = App::new();
    app.init_resource::<Passes>().add_systems(
        MassSpringSubstepSchedule,
        (|mut n: ResMut<Passes>| n.0 += 1)
            .after(MassSpringSubstepSystems::Links)
            .before(MassSpringSubstepSystems::Integrate),
    );
    app.add_plugins((
        MinimalPlugins,
        MassSpringPlugin::<Vec3>::default().sample_rate(1000.0),
    ))
    .insert_resource(bevy::time::TimeUpdateStrategy::ManualDuration(FRAME))
    .insert_resource(Gravity::new(Vec3::NEG_Y * 9.81));
    let anchor = spawn(&mut app, PMat::fixed(Vec3::ZERO));
    let bob = spawn(&mut app, PMat::particle(1.0, Vec3::new(0.1, 0.0, 0.0)));
    spawn(&mut app, Link::spring_damper(anchor, bob).stiffness(100.0));
    run_until(&mut app, 125);
    let steps = steps(&app);
    assert_eq!(app.world().resource::<Passes>().0, steps, "one pass a step");
    let solver = app.world().resource::<MassSpringSolver<Vec3>>();
    assert_eq!(
        solver.fused_passes(),
        0,
        "the game's system keeps the stages apart"
    );
}
