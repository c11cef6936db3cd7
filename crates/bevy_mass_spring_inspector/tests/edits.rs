//! The inspector without its panel, headless: the edits its sliders write, carried out by the
//! same systems; the stable ranges it shows, against LeapFrog's known limit; and what it plots,
//! against the physics.

use std::time::Duration;

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_mass_spring_inspector::{
    Change, EnergyHistory, HighestMode, InspectorEdit, LISTENED_SAMPLES, ListenedMass, MacroParam,
    MassSpringInspectorCorePlugin, StrainHistogram,
};
use bevy_mass_spring_physics::prelude::*;
use bevy_mass_spring_render::main_link_family;

/// A headless App at 1 kHz with the inspector's core, 1/64 s a frame.
fn app() -> App {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        MassSpringPlugin2d::default().sample_rate(1000.0),
        MassSpringInspectorCorePlugin::<Vec2>::default(),
    ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_micros(
        15_625,
    )));
    app
}

/// A 1 kg bob on an undamped spring of `ka` to a fixed point, displaced 0.1 along x.
fn oscillator(app: &mut App, ka: f32) -> (Entity, Entity) {
    let anchor = app.world_mut().spawn(PMat::fixed(Vec2::ZERO)).id();
    let bob = app
        .world_mut()
        .spawn(PMat::particle(1.0, Vec2::new(1.1, 0.0)))
        .id();
    let link = app
        .world_mut()
        .spawn(Link::spring(anchor, bob).ka(ka).rest_length(1.0))
        .id();
    (bob, link)
}

fn edit(app: &mut App, change: Change) {
    app.world_mut()
        .write_message(InspectorEdit::<Vec2>::new(change));
    app.update();
}

fn report(app: &App) -> StabilityReport {
    app.world()
        .resource::<MassSpringSolver<Vec2>>()
        .stability()
        .cloned()
        .expect("the predictor ran")
}

#[test]
fn a_family_edit_moves_its_ka_and_the_verdict_follows_at_leapfrogs_limit() {
    // One mass on one spring to a fixed point: the highest mode is the spring's own, Ka_max =
    // Ka, and undamped LeapFrog loses it at Ka = 4 exactly. The range the panel shows is 4
    // (from the Lanczos estimate: the predictor's own report holds the Gershgorin bound 2 Ka,
    // safe but twice too low here), and edits just below and just above it give the verdicts
    // the limit says.
    let mut app = app();
    oscillator(&mut app, 0.1);
    app.update();
    app.update();
    let mode = app.world().resource::<HighestMode<Vec2>>();
    let (families, ranges) = (mode.families.clone(), mode.ranges.clone());
    assert_eq!(families.len(), 1);
    assert!((mode.ka - 0.1).abs() < 1e-6, "{}", mode.ka);
    assert_eq!(mode.limit, 4.0);
    assert!((ranges.ka_max[0] - 4.0).abs() < 1e-4, "{ranges:?}");
    // Fe: Ka ∝ 1/Fe², so Ka = 4 at Fe = 1000 · sqrt(0.1 / 4) = 158.1 Hz.
    assert!((ranges.fe_min - 158.11).abs() < 0.05, "{ranges:?}");
    assert_eq!(ranges.substeps_min, 1);

    edit(
        &mut app,
        Change::FamilyKa {
            family: families[0],
            ka: 0.99 * ranges.ka_max[0],
        },
    );
    app.update();
    let solver = app.world().resource::<MassSpringSolver<Vec2>>();
    let family = main_link_family(solver.model(), solver.h()).unwrap();
    assert!((family.ka - 3.96).abs() < 1e-3, "{family:?}");
    assert!(report(&app).stable);
    let mode = app.world().resource::<HighestMode<Vec2>>();
    assert!(
        (mode.ranges.ka_max[0] - 4.0).abs() < 1e-3,
        "{:?}",
        mode.ranges
    );

    edit(
        &mut app,
        Change::FamilyKa {
            family,
            ka: 1.01 * ranges.ka_max[0],
        },
    );
    app.update();
    let r = report(&app);
    assert!(!r.stable, "Ka 4.04 past LeapFrog's 4: {r:?}");
}

#[test]
fn clock_and_scheme_edits_reach_the_clock_and_the_solver() {
    let mut app = app();
    oscillator(&mut app, 0.1);
    app.update();
    edit(&mut app, Change::SampleRate(500.0));
    let clock = app.world().resource::<MassSpringClock>();
    assert_eq!((clock.sample_rate, clock.max_steps_per_frame), (500.0, 50));
    edit(&mut app, Change::Integrator(Integrator::Rk4));
    edit(&mut app, Change::Substeps(3));
    app.update();
    let solver = app.world().resource::<MassSpringSolver<Vec2>>();
    assert_eq!(solver.integrator(), Integrator::Rk4);
    assert_eq!(solver.substeps(), 3);
    assert!((solver.h() - 1.0 / 1500.0).abs() < 1e-9);
    // Not a rate: ignored, nothing reaches the clock.
    edit(&mut app, Change::SampleRate(f32::NAN));
    assert_eq!(app.world().resource::<MassSpringClock>().sample_rate, 500.0);
}

#[test]
fn macro_link_edits_keep_the_direction_and_skip_absent_resources() {
    let mut app = app();
    app.insert_resource(Gravity::new(Vec2::new(0.0, -9.81)));
    oscillator(&mut app, 0.1);
    app.update();
    edit(&mut app, Change::Macro(MacroParam::GravityMagnitude, 1.62));
    let g = app.world().resource::<Gravity<Vec2>>().acceleration;
    assert!((g - Vec2::new(0.0, -1.62)).length() < 1e-6, "{g}");
    // No Drag resource: the edit does nothing, and inserts nothing.
    edit(&mut app, Change::Macro(MacroParam::DragCoefficient, 0.5));
    assert!(app.world().get_resource::<Drag>().is_none());
    edit(&mut app, Change::Macro(MacroParam::GravityMagnitude, -1.0));
    let g = app.world().resource::<Gravity<Vec2>>().acceleration;
    assert!(
        (g.length() - 1.62).abs() < 1e-6,
        "a negative magnitude is refused"
    );
}

#[test]
fn the_energy_plot_holds_the_solvers_energies_over_its_window() {
    let mut app = app();
    let (bob, _) = oscillator(&mut app, 0.1);
    app.world_mut().resource_mut::<EnergyHistory<Vec2>>().window = 0.25;
    for _ in 0..64 {
        app.update();
    }
    let history = app.world().resource::<EnergyHistory<Vec2>>();
    let samples: Vec<_> = history.samples().copied().collect();
    let (first, last) = (samples[0], *samples.last().unwrap());
    // A quarter of a second kept, one sample a frame of 1/64 s (15 or 16 steps of 1 ms).
    assert!(
        last.t - first.t <= 0.25 && last.t - first.t > 0.23,
        "{first:?} {last:?}"
    );
    assert!((16..=17).contains(&samples.len()), "{}", samples.len());
    assert!(samples.windows(2).all(|w| w[1].t > w[0].t));
    // The last sample is the bob's ½ m v² and the spring's ½ k (d − l0)², k = Ka m Fe².
    let solver = app.world().resource::<MassSpringSolver<Vec2>>();
    let s = solver.state(bob).unwrap();
    let kinetic = 0.5 * s.velocity.length_squared() as f64;
    let k = 0.1 * 1000.0 * 1000.0;
    let potential = 0.5 * k * (s.position.length() as f64 - 1.0).powi(2);
    assert!((last.energies.kinetic - kinetic).abs() < 1e-6 * (kinetic + potential));
    assert!((last.energies.links - potential).abs() < 1e-4 * (kinetic + potential));
    assert_eq!(last.energies.gravity, 0.0);
}

#[test]
fn the_listened_mass_rings_at_leapfrogs_frequency() {
    // Ka = 0.1 at 1 kHz: LeapFrog's oscillator rings at acos(1 − Ka/2) Fe / 2π = 50.43 Hz.
    let mut app = app();
    let (bob, _) = oscillator(&mut app, 0.1);
    app.world_mut().resource_mut::<ListenedMass<Vec2>>().entity = Some(bob);
    for _ in 0..300 {
        app.update();
    }
    let listened = app.world().resource::<ListenedMass<Vec2>>();
    assert_eq!(listened.samples().len(), LISTENED_SAMPLES);
    let spectrum = listened.spectrum().unwrap();
    let (f, _) = spectrum.peaks(0.0, 1)[0];
    let predicted = (1.0 - 0.05_f32).acos() * 1000.0 / std::f32::consts::TAU;
    assert!(
        (f - predicted).abs() < 0.1 * spectrum.bin_hz(),
        "{f} Hz against {predicted} Hz (bins {} Hz)",
        spectrum.bin_hz()
    );
}

#[test]
fn the_strain_histogram_puts_each_link_in_its_bin() {
    // Three links of rest length 1 at lengths 0.968, 1.021 and 1.2: strains −3.2 %, +2.1 %,
    // +20 %, in 40 bins of 0.25 % over ±5 %: bins 7, 28 and the last.
    // A stiffness of 1 N/m on 1 kg: in the two frames before the count the masses move by
    // 1e-5 at most, far inside a bin (0.25 %).
    let mut app = app();
    for (k, d) in [0.968_f32, 1.021, 1.2].into_iter().enumerate() {
        let y = k as f32;
        let a = app.world_mut().spawn(PMat::fixed(Vec2::new(0.0, y))).id();
        let b = app
            .world_mut()
            .spawn(PMat::particle(1.0, Vec2::new(d, y)))
            .id();
        app.world_mut()
            .spawn(Link::spring(a, b).stiffness(1.0).rest_length(1.0));
    }
    app.update();
    app.update();
    let solver = app.world().resource::<MassSpringSolver<Vec2>>();
    let h = StrainHistogram::of(solver.model(), 40, 0.05);
    assert_eq!(h.links, 3);
    let bins: Vec<usize> = (0..40).filter(|&k| h.counts[k] > 0).collect();
    assert_eq!(bins, [7, 28, 39]);
    assert!((h.centre(28) - 0.02125).abs() < 1e-6);
    // The panel's automatic range: the largest strain.
    assert!((StrainHistogram::largest(solver.model()) - 0.2).abs() < 1e-4);
}
