//! Every bad input of issue 12's list, each reported once with a message naming the entity and
//! what to change, the entity left out and untouched, the rest of the model running exactly.

use crate::common::*;
use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

/// A good particle falling freely beside the bad entities: LeapFrog from rest gives
/// `y = 1 − g t²/2` exactly, so the rest of the model is seen to run unaffected.
fn assert_the_rest_runs(app: &App, good: Entity) {
    let y = app.world().get::<PMat<Vec3>>(good).unwrap().position.y;
    let n = steps(app) as f32;
    let expected = 1.0 - 9.81 * 1e-6 * n * n / 2.0;
    assert!((y - expected).abs() < 1e-4, "{y} vs {expected}");
}

#[test]
fn each_bad_value_is_named_with_what_to_change() {
    let mut app = headless_app::<Vec3>(1000.0, 1);
    collect_messages::<ModelError>(&mut app);
    app.insert_resource(Gravity::new(Vec3::NEG_Y * 9.81))
        .insert_resource(Contacts::new(100.0, 0.1));
    let anchor = spawn(&mut app, PMat::fixed(Vec3::ZERO));
    let good = spawn(&mut app, PMat::particle(1.0, Vec3::Y));
    let other = spawn(&mut app, PMat::fixed(Vec3::new(3.0, 0.0, 0.0)));
    let zero = spawn(&mut app, PMat::particle(0.0, Vec3::X));
    let nan_mass = spawn(&mut app, PMat::particle(f32::NAN, Vec3::X));
    let nan_velocity = spawn(
        &mut app,
        PMat::particle(1.0, Vec3::X).with_velocity(Vec3::new(0.0, f32::NAN, 0.0)),
    );
    let negative_radius = spawn(&mut app, PMat::particle(1.0, Vec3::X).with_radius(-0.1));
    let negative_k = spawn(&mut app, Link::spring(anchor, other).stiffness(-5.0));
    let negative_z = spawn(&mut app, Link::damper(anchor, other).damping(-0.5));
    let negative_l0 = spawn(&mut app, Link::spring(anchor, other).rest_length(-1.0));
    let early_break = spawn(
        &mut app,
        Link::spring(anchor, other)
            .rest_length(3.0)
            .break_distance(2.0),
    );
    let to_itself = spawn(&mut app, Link::spring(other, other));
    let not_a_pmat = spawn(&mut app, Name::new("a lamp"));
    let to_lamp = spawn(&mut app, Link::spring(anchor, not_a_pmat));
    run_until(&mut app, 64);

    let errors = collected::<ModelError>(&app);
    let text = |e: Entity| {
        let found: Vec<String> = errors
            .iter()
            .filter(|m| m.entity == e)
            .map(|m| m.to_string())
            .collect();
        assert_eq!(found.len(), 1, "{e}: reported once: {found:?}");
        assert!(
            found[0].contains(&format!("{e}")),
            "names the entity: {}",
            found[0]
        );
        found[0].clone()
    };
    for (entity, says) in [
        (zero, "mass 0 is invalid (must be > 0; use PMat::fixed"),
        (nan_mass, "mass NaN is invalid (must be > 0"),
        (nan_velocity, "position or velocity is not finite"),
        (
            negative_radius,
            "radius -0.1 is invalid (must be finite and >= 0)",
        ),
        (
            negative_k,
            "stiffness Physical(-5.0) is invalid: it must be finite and >= 0",
        ),
        (
            negative_z,
            "damping Physical(-0.5) is invalid: it must be finite and >= 0",
        ),
        (
            negative_l0,
            "rest length -1 is invalid: it must be finite and >= 0",
        ),
        (
            early_break,
            "break distance 2 is not above the rest length 3: the link would break at its first step (raise the break distance or lower the rest length)",
        ),
        (to_itself, "both ends are the same PMat"),
        (to_lamp, "has no PMat component of this world's dimension"),
    ] {
        let t = text(entity);
        assert!(t.contains(says), "{t}\n  should say: {says}");
    }
    assert_eq!(errors.len(), 10, "{errors:?}");
    // Left out and untouched: the components are as the user wrote them.
    let world = app.world();
    assert_eq!(world.get::<PMat<Vec3>>(zero).unwrap().position, Vec3::X);
    assert!(
        world
            .get::<PMat<Vec3>>(nan_velocity)
            .unwrap()
            .velocity
            .y
            .is_nan()
    );
    assert_eq!(
        world.get::<Link>(negative_l0).unwrap().rest_length,
        Some(-1.0)
    );
    let solver = world.resource::<MassSpringSolver<Vec3>>();
    assert_eq!(solver.simulated_links(), 0);
    assert_the_rest_runs(&app, good);
}

#[test]
fn a_link_to_a_despawned_pmat_goes_with_it_and_the_rest_runs() {
    let mut app = headless_app::<Vec3>(1000.0, 1);
    app.insert_resource(Gravity::new(Vec3::NEG_Y * 9.81));
    let good = spawn(&mut app, PMat::particle(1.0, Vec3::Y));
    let anchor = spawn(&mut app, PMat::fixed(Vec3::ZERO));
    let doomed = spawn(&mut app, PMat::particle(1.0, Vec3::X));
    let link = spawn(&mut app, Link::spring(anchor, doomed));
    run_until(&mut app, 32);
    assert_eq!(
        app.world()
            .resource::<MassSpringSolver<Vec3>>()
            .simulated_links(),
        1
    );
    app.world_mut().despawn(doomed);
    run_more(&mut app, 32);
    assert!(
        app.world().get_entity(link).is_err(),
        "the link went with its PMat"
    );
    assert_eq!(
        app.world()
            .resource::<MassSpringSolver<Vec3>>()
            .simulated_links(),
        0
    );
    assert_the_rest_runs(&app, good);
}

#[test]
fn an_invalid_sample_rate_stops_nothing_but_the_clock_and_a_fix_resumes_it() {
    for bad in [0.0, -1000.0, f32::NAN] {
        let mut app = headless_app::<Vec3>(1000.0, 1);
        app.insert_resource(Gravity::new(Vec3::NEG_Y * 9.81));
        let good = spawn(&mut app, PMat::particle(1.0, Vec3::Y));
        run_until(&mut app, 16);
        let before = steps(&app);
        app.world_mut()
            .resource_mut::<MassSpringClock>()
            .sample_rate = bad;
        assert!(!app.world().resource::<MassSpringClock>().is_valid());
        for _ in 0..5 {
            app.update();
        }
        assert_eq!(steps(&app), before, "Fe = {bad}: no step, no NaN");
        let p = app.world().get::<PMat<Vec3>>(good).unwrap();
        assert!(p.position.is_finite() && p.velocity.is_finite());
        app.world_mut()
            .resource_mut::<MassSpringClock>()
            .sample_rate = 1000.0;
        run_more(&mut app, 32);
        assert_the_rest_runs(&app, good);
    }
}

#[test]
fn zero_substeps_mean_one() {
    let mut app = headless_app::<Vec3>(1000.0, 1);
    app.world_mut()
        .resource_mut::<MassSpringSolver<Vec3>>()
        .set_substeps(0);
    assert_eq!(
        app.world().resource::<MassSpringSolver<Vec3>>().substeps(),
        1
    );
}
