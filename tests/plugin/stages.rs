//! Stage order: a user system placed between two sets sees the state of that point of the step.

use crate::common::*;
use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

#[derive(Resource, Default)]
struct Seen {
    /// (stage, solver force on the bob, solver position, component position)
    log: Vec<(&'static str, f32, f32, f32)>,
    bob: Option<Entity>,
}

/// A system recording what it sees, labelled `stage`.
#[allow(clippy::type_complexity)]
fn probe(
    stage: &'static str,
) -> impl FnMut(ResMut<Seen>, Res<MassSpringSolver<f32>>, Query<&PMat<f32>>) {
    move |mut seen, solver, pmats| {
        let bob = seen.bob.unwrap();
        let force = solver.force(bob).unwrap();
        let state = solver.state(bob).unwrap();
        let component = pmats.get(bob).unwrap().position;
        seen.log.push((stage, force, state.position, component));
    }
}

#[test]
fn systems_between_sets_see_each_stage() {
    use MassSpringSubstepSystems::*;
    use MassSpringSystems::*;
    let (fe, k, m, g) = (1000.0_f32, 50.0_f32, 2.0_f32, -9.81_f32);
    let mut app = headless_app::<f32>(fe, 1);
    // Components in and out at every step, so that "after Writeback" sees them caught up.
    app.world_mut()
        .resource_mut::<MassSpringClock>()
        .per_step_components = true;
    app.insert_resource(Gravity::new(g)).init_resource::<Seen>();
    // Once per step around the substeps, once per pass between the stages of a pass.
    app.add_systems(
        MassSpringSchedule,
        (
            probe("after SyncIn").after(SyncIn).before(Substeps),
            probe("after Writeback").after(Writeback),
        ),
    )
    .add_systems(
        MassSpringSubstepSchedule,
        (
            probe("after MacroLinks").after(MacroLinks).before(Links),
            probe("after Links").after(Links).before(Integrate),
            probe("after Integrate").after(Integrate).before(Topology),
        )
            .chain(),
    );
    let anchor = spawn(&mut app, PMat::fixed(0.0_f32));
    let bob = spawn(&mut app, PMat::particle(m, 1.25_f32));
    spawn(
        &mut app,
        Link::spring(anchor, bob).stiffness(k).rest_length(1.0),
    );
    app.world_mut().resource_mut::<Seen>().bob = Some(bob);
    run_until(&mut app, 1);

    let log = &app.world().resource::<Seen>().log;
    let first: Vec<_> = log.iter().take(5).collect();
    let names: Vec<_> = first.iter().map(|e| e.0).collect();
    assert_eq!(
        names,
        [
            "after SyncIn",
            "after MacroLinks",
            "after Links",
            "after Integrate",
            "after Writeback"
        ]
    );
    let x0 = 1.25_f32;
    // SyncIn: state copied in; no force yet.
    assert_eq!(*first[0], ("after SyncIn", 0.0, x0, x0));
    // MacroLinks: the weight only.
    assert_eq!(first[1].1, m * g);
    // Links: weight + spring, F = -k (d - l0) on the bob (end b).
    let spring = -k * (x0 - 1.0);
    assert!((first[2].1 - (m * g + spring)).abs() < 1e-4);
    // Integrate: the solver moved (LeapFrog's half-step start: v = (h/2) F/m), the component
    // has not yet.
    let h = 1.0 / fe;
    let v = 0.5 * h * (m * g + spring) / m;
    assert!((first[3].2 - (x0 + h * v)).abs() < 1e-6);
    assert_eq!(first[3].3, x0);
    // Writeback: the component caught up.
    assert_eq!(first[4].3, first[4].2);
}

/// By default the components are read at the first step of a run and written at its last: in
/// between, the solver is the truth and `PMat` keeps the state of the last run's end.
#[test]
fn components_are_written_once_per_run_by_default() {
    #[derive(Resource, Default)]
    struct Written(Vec<(bool, bool)>);
    let mut app = headless_app::<f32>(1000.0, 1);
    app.insert_resource(Gravity::new(-9.81_f32))
        .init_resource::<Written>();
    let ball = spawn(&mut app, PMat::particle(1.0, 0.0_f32));
    app.add_systems(
        MassSpringSchedule,
        (move |solver: Res<MassSpringSolver<f32>>,
               clock: Res<MassSpringClock>,
               pmats: Query<&PMat<f32>>,
               mut out: ResMut<Written>| {
            let caught_up =
                pmats.get(ball).unwrap().position == solver.state(ball).unwrap().position;
            out.0.push((caught_up, clock.is_last_step_of_run()));
        })
        .after(MassSpringSystems::Writeback),
    );
    for _ in 0..5 {
        app.update();
    }
    let written = &app.world().resource::<Written>().0;
    // 1/64 s frames at 1 kHz: 15 or 16 steps a run (Bevy's first frame runs none).
    let runs = written.iter().filter(|w| w.1).count();
    assert!(runs >= 4, "{runs} runs");
    assert!(written.len() >= 15 * runs, "{} steps", written.len());
    // The component is the solver's state exactly at the last step of each run, and stale
    // (the previous run's end) at every other.
    assert!(
        written.iter().all(|&(caught_up, last)| caught_up == last),
        "{written:?}"
    );
}
