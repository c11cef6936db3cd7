//! Spawning or despawning takes effect at the next step; despawning a PMat removes its links;
//! component edits teleport or drive a mass; bad input is reported, never a panic or a NaN.

use crate::common::*;
use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

fn errors(app: &App) -> Vec<ModelError> {
    collected::<ModelError>(app)
}

#[test]
fn spawned_mass_moves_from_the_next_step() {
    let mut app = headless_app::<Vec2>(1000.0, 1);
    run_until(&mut app, 10);
    let ball = spawn(
        &mut app,
        PMat::particle(1.0, Vec2::ZERO).with_velocity(Vec2::X),
    );
    let before = steps(&app);
    app.update();
    let ran = steps(&app) - before;
    let x = app.world().get::<PMat<Vec2>>(ball).unwrap().position.x;
    assert!(
        (x - ran as f32 * 1e-3).abs() < 1e-6,
        "{x} after {ran} steps"
    );
}

#[test]
fn despawning_a_pmat_removes_its_links() {
    let mut app = headless_app::<Vec3>(1000.0, 1);
    collect_messages::<ModelError>(&mut app);
    let a = spawn(&mut app, PMat::fixed(Vec3::ZERO));
    let b = spawn(&mut app, PMat::particle(1.0, Vec3::X));
    let c = spawn(&mut app, PMat::particle(1.0, Vec3::X * 2.0));
    let ab = spawn(&mut app, Link::spring_damper(a, b));
    let bc = spawn(&mut app, Link::spring_damper(b, c));
    let ac = spawn(&mut app, Link::spring(a, c));
    app.insert_resource(Gravity::new(Vec3::NEG_Y * 9.81));
    run_until(&mut app, 50);
    assert_eq!(
        app.world()
            .resource::<MassSpringSolver<Vec3>>()
            .simulated_links(),
        3
    );

    app.world_mut().despawn(b);
    app.update();
    app.update();
    let world = app.world();
    assert!(
        world.get_entity(ab).is_err() && world.get_entity(bc).is_err(),
        "b's links are gone"
    );
    assert!(world.get_entity(ac).is_ok(), "the other link stays");
    let solver = world.resource::<MassSpringSolver<Vec3>>();
    assert_eq!(solver.simulated_links(), 1);
    assert_eq!(solver.model().masses.len(), 2);
    let y = world.get::<PMat<Vec3>>(c).unwrap().position.y;
    run_more(&mut app, 20);
    assert_ne!(
        app.world().get::<PMat<Vec3>>(c).unwrap().position.y,
        y,
        "c keeps simulating"
    );
    assert!(errors(&app).is_empty(), "a despawn is not an error");
}

#[test]
fn writing_a_component_teleports_a_mass() {
    let mut app = headless_app::<Vec3>(1000.0, 1);
    let anchor = spawn(&mut app, PMat::fixed(Vec3::ZERO));
    let bob = spawn(&mut app, PMat::particle(1.0, Vec3::X));
    spawn(&mut app, Link::spring(anchor, bob).stiffness(100.0));
    run_until(&mut app, 20);
    {
        let mut p = app.world_mut().get_mut::<PMat<Vec3>>(bob).unwrap();
        p.position = Vec3::new(0.0, 5.0, 0.0);
        p.velocity = Vec3::ZERO;
    }
    // Drive the anchor too: it is a fixed point, the user moves it.
    app.world_mut()
        .get_mut::<PMat<Vec3>>(anchor)
        .unwrap()
        .position = Vec3::Y * 4.0;
    app.update();
    let p = app.world().get::<PMat<Vec3>>(bob).unwrap();
    assert!(
        (p.position - Vec3::new(0.0, 5.0, 0.0)).length() < 0.01,
        "{}",
        p.position
    );
    let a = app.world().get::<PMat<Vec3>>(anchor).unwrap();
    assert_eq!(
        a.position,
        Vec3::Y * 4.0,
        "the driven fixed point stays where it was put"
    );
}

#[test]
fn bad_input_is_reported_and_the_rest_simulates() {
    let mut app = headless_app::<Vec3>(1000.0, 1);
    collect_messages::<ModelError>(&mut app);
    app.insert_resource(Gravity::new(Vec3::NEG_Y * 9.81));
    let anchor = spawn(&mut app, PMat::fixed(Vec3::ZERO));
    let negative = spawn(&mut app, PMat::particle(-1.0, Vec3::X));
    let nan = spawn(&mut app, PMat::particle(1.0, Vec3::new(f32::NAN, 0.0, 0.0)));
    let good = spawn(&mut app, PMat::particle(1.0, Vec3::Y));
    let not_a_pmat = spawn(&mut app, Transform::default());
    let self_link = spawn(&mut app, Link::spring(good, good));
    let to_negative = spawn(&mut app, Link::spring(anchor, negative));
    let to_nothing = spawn(&mut app, Link::spring(anchor, not_a_pmat));
    let bad_k = spawn(&mut app, Link::spring(anchor, good).stiffness(f32::NAN));
    let no_law = spawn(
        &mut app,
        Link {
            stiffness: None,
            damping: None,
            ..Link::spring(anchor, good)
        },
    );
    run_until(&mut app, 100);

    let errors = errors(&app);
    let kind = |e: Entity| {
        errors
            .iter()
            .find(|m| m.entity == e)
            .map(|m| m.kind.clone())
    };
    assert_eq!(kind(negative), Some(ModelErrorKind::InvalidMass(-1.0)));
    assert_eq!(kind(nan), Some(ModelErrorKind::NonFiniteState));
    assert_eq!(kind(self_link), Some(ModelErrorKind::SelfLink));
    assert_eq!(
        kind(to_negative),
        Some(ModelErrorKind::EndInvalid(negative))
    );
    assert_eq!(
        kind(to_nothing),
        Some(ModelErrorKind::EndNotAPMat(not_a_pmat))
    );
    assert!(matches!(
        kind(bad_k),
        Some(ModelErrorKind::InvalidParameter(_))
    ));
    assert_eq!(kind(no_law), Some(ModelErrorKind::NoLaw));
    assert_eq!(
        errors.len(),
        7,
        "each error is reported once, not every step: {errors:?}"
    );
    let text = errors
        .iter()
        .find(|m| m.entity == negative)
        .unwrap()
        .to_string();
    assert!(text.contains("mass -1") && text.contains("> 0"), "{text}");

    // The bad entities are untouched and nothing is lost.
    let world = app.world();
    assert_eq!(world.get::<PMat<Vec3>>(negative).unwrap().position, Vec3::X);
    assert!(world.get::<PMat<Vec3>>(nan).unwrap().position.x.is_nan());
    for link in [self_link, to_negative, to_nothing, bad_k, no_law] {
        assert!(
            world.get::<Link>(link).is_some(),
            "an invalid link is kept for the user to fix"
        );
    }
    // The good particle falls freely.
    let y = world.get::<PMat<Vec3>>(good).unwrap().position.y;
    let n = steps(&app) as f32;
    // LeapFrog from rest: y = 1 - g t² / 2 exactly.
    let expected = 1.0 - 9.81 * 1e-6 * n * n / 2.0;
    assert!((y - expected).abs() < 1e-4, "{y} vs {expected}");

    // Fixing the mass brings it (and its link) into the simulation.
    app.world_mut()
        .get_mut::<PMat<Vec3>>(negative)
        .unwrap()
        .mass = 1.0;
    app.update();
    let solver = app.world().resource::<MassSpringSolver<Vec3>>();
    assert!(solver.index_of(negative).is_some());
    assert_eq!(solver.simulated_links(), 1);
}

#[test]
fn a_link_whose_ends_coincide_gives_no_nan() {
    let mut app = headless_app::<Vec3>(1000.0, 1);
    let a = spawn(&mut app, PMat::particle(1.0, Vec3::ONE));
    let b = spawn(&mut app, PMat::particle(1.0, Vec3::ONE));
    // d = 0 at the start and a rest length of 0.5: the direction is undefined, the force zero.
    spawn(
        &mut app,
        Link::spring_damper(a, b)
            .stiffness(100.0)
            .damping(1.0)
            .rest_length(0.5),
    );
    spawn(&mut app, Link::attractor(a, b, 1.0, 0.0));
    run_until(&mut app, 100);
    for e in [a, b] {
        let p = app.world().get::<PMat<Vec3>>(e).unwrap();
        assert_eq!(p.position, Vec3::ONE, "no force, no motion, no NaN");
    }
}
