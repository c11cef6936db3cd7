//! Obstacles as components — shapes the game places and moves — and contacts within one cloth,
//! each against the number the physics predicts.

use crate::common::*;
use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

const G: f32 = 9.81;

/// A mass of `m` kg and radius `r` released at rest at `p`, under gravity and a little drag.
fn dropped(app: &mut App, m: f32, r: f32, p: Vec3) -> Entity {
    app.insert_resource(Gravity::new(Vec3::NEG_Y * G))
        .insert_resource(Drag::new(0.5 * m));
    let mut pmat = PMat::particle(m, p);
    pmat.radius = r;
    spawn(app, pmat)
}

fn position(app: &App, e: Entity) -> Vec3 {
    app.world().get::<PMat<Vec3>>(e).unwrap().position
}

#[test]
fn a_mass_resting_on_each_shape_sinks_by_m_g_over_k() {
    let (m, r, k) = (0.5_f32, 0.05_f32, 2000.0_f32);
    let turned = Quat::from_rotation_z(0.4);
    // Each shape with the height of its top above the centre along its turned normal.
    let cases = [
        (Shape::Sphere { radius: 0.3 }, Quat::IDENTITY, 0.3),
        (
            Shape::Box {
                half_extents: Vec3::new(0.5, 0.2, 0.5),
            },
            Quat::IDENTITY,
            0.2,
        ),
        // A capsule lying along x: its side is 0.15 above its axis.
        (
            Shape::Capsule {
                radius: 0.15,
                half_height: 0.4,
            },
            Quat::from_rotation_z(core::f32::consts::FRAC_PI_2),
            0.15,
        ),
        // A slope: a plane turned 0.4 rad, with friction enough to hold the mass.
        (Shape::Plane { normal: Vec3::Y }, turned, 0.0),
    ];
    for (shape, rotation, top) in cases {
        let mut app = headless_app::<Vec3>(1000.0, 1);
        let centre = Vec3::new(0.1, 1.0, -0.2);
        let normal = rotation * Vec3::Y;
        let slope = matches!(shape, Shape::Plane { .. });
        let up = if slope { normal } else { Vec3::Y };
        let start = centre + up * (top + r + 0.02);
        let ball = dropped(&mut app, m, r, start);
        app.world_mut().spawn((
            Obstacle::new(shape.clone(), k, 8.0).with_friction(if slope { 1.0 } else { 0.0 }),
            Transform::from_translation(centre).with_rotation(rotation),
        ));
        run_until(&mut app, 6000);
        let p = position(&app, ball);
        // Depth along the normal: the weight's normal part over k.
        let weight = m * G * up.dot(Vec3::Y);
        let height = (p - centre).dot(up);
        let expected = top + r - weight / k;
        assert!(
            (height - expected).abs() < 2e-3 * (weight / k) + 1e-6,
            "{shape:?}: rests {height} above the centre, expected {expected}"
        );
    }
}

#[test]
fn in_algorithmic_units_every_mass_sinks_by_g_h2_over_ka() {
    let (fe, ka) = (1000.0_f32, 0.05_f32);
    let h = 1.0 / fe;
    let mut app = headless_app::<Vec3>(fe, 1);
    let light = dropped(&mut app, 0.1, 0.05, Vec3::new(-1.0, 0.1, 0.0));
    let mut heavy = PMat::particle(10.0, Vec3::new(1.0, 0.1, 0.0));
    heavy.radius = 0.05;
    let heavy = spawn(&mut app, heavy);
    app.insert_resource(Drag::new(0.0));
    spawn(
        &mut app,
        (
            Obstacle::algorithmic(Shape::Plane { normal: Vec3::Y }, ka, 0.3),
            Transform::IDENTITY,
        ),
    );
    run_until(&mut app, 5000);
    let depth = G * h * h / ka;
    for e in [light, heavy] {
        let sunk = 0.05 - position(&app, e).y;
        assert!((sunk - depth).abs() < 1e-3 * depth, "{sunk} vs {depth}");
    }
}

/// Moves the obstacle entity at a constant velocity, once per frame (as a game does).
#[derive(Resource)]
struct Mover(Entity, Vec3);

fn move_obstacle(mover: Res<Mover>, time: Res<Time>, mut q: Query<&mut Transform>) {
    if let Ok(mut t) = q.get_mut(mover.0) {
        t.translation += mover.1 * time.delta_secs();
    }
}

#[test]
fn a_moving_paddle_carries_masses_at_its_own_speed() {
    // A board rising at 0.5 m/s and sliding at 1 m/s, moved once per frame: a mass on it rides
    // along (friction 0.8 > the slip it needs), sunk by m g / k under the top.
    let (m, r, k) = (0.2_f32, 0.05_f32, 4000.0_f32);
    let mut app = headless_app::<Vec3>(1000.0, 1);
    let ball = dropped(&mut app, m, r, Vec3::new(0.0, 0.1 + r, 0.0));
    app.insert_resource(Drag::new(0.0));
    let board = spawn(
        &mut app,
        (
            Obstacle::new(
                Shape::Box {
                    half_extents: Vec3::new(5.0, 0.1, 5.0),
                },
                k,
                20.0,
            )
            .with_friction(0.8),
            Transform::IDENTITY,
        ),
    );
    let v = Vec3::new(1.0, 0.5, 0.0);
    app.insert_resource(Mover(board, v))
        .add_systems(Update, move_obstacle);
    run_until(&mut app, 2000);
    let (p0, t0) = (position(&app, ball), steps(&app));
    run_until(&mut app, 3000);
    let pmat = *app.world().get::<PMat<Vec3>>(ball).unwrap();
    // Carried at the board's velocity (over the last second; within a run of steps the board
    // is swept at 15 or 16 steps a frame, so the mass's speed ripples by a few per cent).
    let carried = (pmat.position - p0) / ((steps(&app) - t0) as f32 / 1000.0);
    assert!((carried - v).length() < 0.01, "{carried}");
    assert!(
        (pmat.velocity - v).length() < 0.05 * v.length(),
        "{}",
        pmat.velocity
    );
    let top = app.world().get::<Transform>(board).unwrap().translation.y + 0.1;
    let expected = top + r - m * G / k;
    // The board moved at the end of the last frame, after the physics ran: one frame behind.
    let lag = v.y * FRAME.as_secs_f32();
    assert!(
        (pmat.position.y - (expected - lag)).abs() < 2e-3,
        "{} vs {}",
        pmat.position.y,
        expected - lag
    );
}

#[test]
fn the_reaction_on_an_obstacle_is_the_weight_it_carries() {
    let (m, r) = (0.3_f32, 0.05_f32);
    let mut app = headless_app::<Vec3>(1000.0, 1);
    dropped(&mut app, m, r, Vec3::new(0.02, 0.36, 0.0));
    app.insert_resource(Drag::new(0.0));
    let ball = spawn(
        &mut app,
        (
            Obstacle::new(Shape::Sphere { radius: 0.3 }, 5000.0, 10.0).with_friction(0.5),
            ObstacleReaction::default(),
            Transform::IDENTITY,
        ),
    );
    run_until(&mut app, 8000);
    let reaction = *app.world().get::<ObstacleReaction>(ball).unwrap();
    // At rest near the top, held by friction, the mass's weight goes to the ball.
    assert_eq!(reaction.contacts, 1);
    assert!(
        (reaction.force - Vec3::new(0.0, -m * G, 0.0)).length() < 1e-3 * m * G,
        "{}",
        reaction.force
    );
    assert!((reaction.impulse - reaction.force * reaction.seconds).length() < 1e-5);
    assert!(reaction.seconds > 0.0);
}

#[test]
fn a_too_stiff_obstacle_is_predicted_as_a_too_stiff_link() {
    for (ka, stable) in [(1.0_f32, true), (4.5, false)] {
        let mut app = headless_app::<Vec2>(1000.0, 1);
        let mut pmat = PMat::particle(1.0, Vec2::new(0.0, 1.0));
        pmat.radius = 0.1;
        spawn(&mut app, pmat);
        spawn(
            &mut app,
            (
                Obstacle::algorithmic(Shape::Sphere { radius: 0.5 }, ka, 0.0),
                Transform::IDENTITY,
            ),
        );
        run_until(&mut app, 1);
        let solver = app.world().resource::<MassSpringSolver<Vec2>>();
        let report = solver.stability().expect("the predictor ran");
        assert_eq!(report.stable, stable, "Ka = {ka}: {report:?}");
        assert!(
            (report.highest_mode_ka - ka).abs() < 1e-3 * ka,
            "{report:?}"
        );
    }
}

#[test]
fn a_bad_obstacle_is_reported_and_left_out() {
    let mut app = headless_app::<Vec3>(1000.0, 1);
    collect_messages::<ModelError>(&mut app);
    let ball = dropped(&mut app, 1.0, 0.1, Vec3::new(0.0, 0.5, 0.0));
    app.insert_resource(Drag::new(0.0));
    let bad = spawn(
        &mut app,
        (
            Obstacle::new(Shape::Sphere { radius: f32::NAN }, 1e4, 1.0),
            Transform::IDENTITY,
        ),
    );
    let mixed = spawn(
        &mut app,
        (
            Obstacle {
                damping: Param::Algorithmic(0.1),
                ..Obstacle::new(Shape::Sphere { radius: 0.3 }, 1e4, 1.0)
            },
            Transform::IDENTITY,
        ),
    );
    run_until(&mut app, 300);
    let errors = collected::<ModelError>(&app);
    assert_eq!(errors.len(), 2, "{errors:?}");
    assert!(
        errors
            .iter()
            .any(|e| e.entity == bad && e.to_string().contains("shape"))
    );
    assert!(
        errors
            .iter()
            .any(|e| e.entity == mixed && e.to_string().contains("both"))
    );
    // The mass falls freely through both: y = 0.5 - g t² / 2 (LeapFrog's half-step start
    // makes it exact at the steps).
    let fallen = 0.5 - position(&app, ball).y;
    let t = steps(&app) as f32 / 1000.0;
    assert!((fallen - 0.5 * G * t * t).abs() < 1e-4 * fallen, "{fallen}");
}

#[test]
fn in_2d_an_obstacle_drawn_on_another_layer_still_holds_the_masses() {
    // A board turned 0.3 rad at z = 5 (a sprite's layer), with friction to hold the mass.
    let (m, r, k) = (1.0_f32, 0.05_f32, 5000.0_f32);
    let mut app = headless_app::<Vec2>(1000.0, 1);
    app.insert_resource(Gravity::new(Vec2::new(0.0, -G)));
    let angle = 0.3_f32;
    let normal = Vec2::new(-angle.sin(), angle.cos());
    let mut pmat = PMat::particle(m, normal * (0.1 + r + 0.01));
    pmat.radius = r;
    let ball = spawn(&mut app, pmat);
    spawn(
        &mut app,
        (
            Obstacle::new(
                Shape::Box {
                    half_extents: Vec3::new(2.0, 0.1, 0.0),
                },
                k,
                30.0,
            )
            .with_friction(1.0),
            Transform::from_xyz(0.0, 0.0, 5.0).with_rotation(Quat::from_rotation_z(angle)),
        ),
    );
    run_until(&mut app, 5000);
    let p = app.world().get::<PMat<Vec2>>(ball).unwrap().position;
    let expected = 0.1 + r - m * G * angle.cos() / k;
    assert!(
        (p.dot(normal) - expected).abs() < 1e-4,
        "{} vs {expected}",
        p.dot(normal)
    );
}

#[test]
fn group_masks_choose_what_an_obstacle_touches() {
    let mut app = headless_app::<Vec3>(1000.0, 1);
    let held = dropped(&mut app, 1.0, 0.1, Vec3::new(-1.0, 0.1, 0.0));
    let mut ghost = PMat::particle(1.0, Vec3::new(1.0, 0.1, 0.0));
    ghost.radius = 0.1;
    let ghost = app.world_mut().spawn((ghost, MacroLinkGroups(0b10))).id();
    app.world_mut()
        .entity_mut(held)
        .insert(MacroLinkGroups(0b01));
    spawn(
        &mut app,
        (
            Obstacle::new(Shape::Plane { normal: Vec3::Y }, 1e4, 50.0).with_groups(0b01),
            Transform::IDENTITY,
        ),
    );
    run_until(&mut app, 1000);
    assert!(position(&app, held).y > 0.09);
    assert!(position(&app, ghost).y < -3.0);
}

/// A strip of cloth folded in an L: the first `n` columns lie on the floor, the other `n` stand
/// up from the fold, tipping over towards the lying half. Returns the masses by column.
fn folded_strip(app: &mut App, n: usize, rows: usize, s: f32) -> Vec<Vec<Entity>> {
    let r = 0.5 * s;
    let mut columns = Vec::new();
    for i in 0..2 * n {
        let column = (0..rows)
            .map(|j| {
                let z = j as f32 * s;
                let (p, v) = if i < n {
                    (Vec3::new(i as f32 * s, r, z), Vec3::ZERO)
                } else {
                    let height = (i - n + 1) as f32 * s;
                    // Tipping at 1 rad/s about the fold.
                    (
                        Vec3::new((n - 1) as f32 * s, r + height, z),
                        Vec3::new(-height, 0.0, 0.0),
                    )
                };
                let mut pmat = PMat::particle(0.01, p);
                pmat.velocity = v;
                pmat.radius = r;
                app.world_mut().spawn(pmat).id()
            })
            .collect::<Vec<_>>();
        columns.push(column);
    }
    let link = |app: &mut App, a: Entity, b: Entity| {
        app.world_mut()
            .spawn(Link::spring_damper(a, b).stiffness(300.0).damping(0.02));
    };
    for i in 0..2 * n {
        for j in 0..rows {
            if i + 1 < 2 * n {
                link(app, columns[i][j], columns[i + 1][j]);
            }
            if j + 1 < rows {
                link(app, columns[i][j], columns[i][j + 1]);
            }
            if i + 1 < 2 * n && j + 1 < rows {
                link(app, columns[i][j], columns[i + 1][j + 1]);
                link(app, columns[i + 1][j], columns[i][j + 1]);
            }
        }
    }
    columns
}

/// Drops the folded strip with contacts excluding pairs within `hops` links (`None`: no
/// contacts) and returns the lowest height, over the standing half's masses that came to rest
/// above the lying half, above the floor.
fn fold_over(contacts: Option<u32>) -> (f32, usize) {
    let (n, rows, s) = (10, 4, 0.05_f32);
    let mut app = headless_app::<Vec3>(2000.0, 1);
    app.insert_resource(Gravity::new(Vec3::NEG_Y * G))
        .insert_resource(Drag::new(0.01))
        .insert_resource(Ground::<Vec3>::floor(0.0, 2000.0, 2.0).with_friction(0.5));
    if let Some(hops) = contacts {
        app.insert_resource(Contacts::new(2000.0, 0.5).excluding_within_links(hops));
    }
    let columns = folded_strip(&mut app, n, rows, s);
    run_until(&mut app, 6000);
    let mut lowest = f32::MAX;
    let mut over = 0;
    for column in &columns[n + 1..] {
        for &e in column {
            let p = position(&app, e);
            // Above the lying half, away from the fold.
            if p.x < (n as f32 - 2.0) * s && p.x > 0.0 {
                lowest = lowest.min(p.y);
                over += 1;
            }
        }
    }
    (lowest, over)
}

#[test]
fn a_cloth_folded_onto_itself_lies_on_top_of_itself() {
    let s = 0.05;
    // With contacts (pairs within two links excluded), the falling half lands on the lying
    // half: every mass of it rests a layer up, one spacing above the floor (less the sag).
    let (lowest, over) = fold_over(Some(2));
    assert!(
        over >= 16,
        "the standing half fell over the lying half ({over} masses)"
    );
    assert!(
        lowest > 0.5 * s + 0.6 * s,
        "a mass went through the sheet: y = {lowest}"
    );
    // Without them it falls through the lying half onto the floor.
    let (lowest, over) = fold_over(None);
    assert!(over >= 16);
    assert!(lowest < 0.5 * s + 0.2 * s, "y = {lowest}");
}

#[test]
fn a_child_obstacle_is_placed_by_its_parents_at_once() {
    // A sphere at (0, 0.5, 0) under a parent at (2, 0, 0): its top at x = 2 holds the mass
    // from the first step (no frame of Bevy's transform propagation needed).
    let (m, r, k) = (0.5_f32, 0.05_f32, 1e4_f32);
    let mut app = headless_app::<Vec3>(1000.0, 1);
    let ball = dropped(&mut app, m, r, Vec3::new(2.0, 0.5 + 0.3 + r, 0.0));
    let parent = spawn(&mut app, Transform::from_xyz(2.0, 0.0, 0.0));
    app.world_mut().spawn((
        Obstacle::new(Shape::Sphere { radius: 0.3 }, k, 10.0),
        Transform::from_xyz(0.0, 0.5, 0.0),
        ChildOf(parent),
    ));
    run_until(&mut app, 3000);
    let y = position(&app, ball).y;
    let expected = 0.5 + 0.3 + r - m * G / k;
    assert!((y - expected).abs() < 1e-5, "{y} vs {expected}");
}
