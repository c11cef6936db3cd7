//! Macro-links as resources — drag, wind, ground, contacts — and one-ended external forces, each
//! checked against the number the physics predicts.

use crate::common::*;
use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

#[test]
fn terminal_velocity_under_gravity_and_drag_is_m_g_over_c() {
    let (m, g, c) = (2.0_f32, 9.81_f32, 4.0_f32);
    let mut app = headless_app::<Vec2>(1000.0, 1);
    app.insert_resource(Gravity::new(Vec2::new(0.0, -g)))
        .insert_resource(Drag::new(c));
    let ball = spawn(&mut app, PMat::particle(m, Vec2::ZERO));
    run_until(&mut app, 10_000); // 20 time constants m / c
    let v = app.world().get::<PMat<Vec2>>(ball).unwrap().velocity;
    let terminal = m * g / c;
    assert!(
        ((-v.y) - terminal).abs() < 1e-3 * terminal,
        "{} vs m g / c = {terminal}",
        -v.y
    );
}

#[test]
fn wind_drags_masses_to_its_velocity_with_gusts_around_it() {
    let mut app = headless_app::<Vec3>(1000.0, 1);
    let w = Vec3::new(3.0, 0.0, -1.0);
    app.insert_resource(Wind::constant(w, 2.0));
    let leaf = spawn(&mut app, PMat::particle(0.5, Vec3::ZERO));
    run_until(&mut app, 5000); // 20 time constants m / c
    let v = app.world().get::<PMat<Vec3>>(leaf).unwrap().velocity;
    assert!((v - w).length() < 1e-3 * w.length(), "{v}");

    // A gusty wind: w (1 + 0.5 sin(2π t / T)); the mean speed stays w.
    let mut gusty = Wind::constant(w, 2.0);
    gusty.gust = Some(Gust {
        amplitude: 0.5,
        period: 1.0,
    });
    assert!((gusty.at(Vec3::ZERO, 0.25) - w * 1.5).length() < 1e-5);
    assert!((gusty.at(Vec3::ZERO, 0.75) - w * 0.5).length() < 1e-5);
}

#[test]
fn a_user_wind_field_of_position_and_time() {
    // A shear wind w = (y, 0): a leaf at height 2 is carried at 2 m/s, one at 0 stays.
    let mut app = headless_app::<Vec2>(1000.0, 1);
    let mut wind = Wind::constant(Vec2::ZERO, 4.0);
    wind.field = Some(std::sync::Arc::new(|x: Vec2, _t: f32| Vec2::new(x.y, 0.0)));
    app.insert_resource(wind);
    let high = spawn(&mut app, PMat::particle(0.1, Vec2::new(0.0, 2.0)));
    let low = spawn(&mut app, PMat::particle(0.1, Vec2::ZERO));
    run_until(&mut app, 1000); // 40 time constants m / c
    let v = |e| app.world().get::<PMat<Vec2>>(e).unwrap().velocity;
    assert!(
        (v(high) - Vec2::new(2.0, 0.0)).length() < 1e-4,
        "{}",
        v(high)
    );
    assert_eq!(v(low), Vec2::ZERO);
}

/// Sums of the solver forces on two triangles' corners, read after the macro-links, per step.
#[derive(Resource)]
struct Probe([Entity; 3], [Entity; 3], Vec<(Vec3, Vec3)>);

fn sum_forces(solver: Res<MassSpringSolver<Vec3>>, mut probe: ResMut<Probe>) {
    let sum = |t: [Entity; 3]| t.iter().filter_map(|&e| solver.force(e)).sum::<Vec3>();
    let sums = (sum(probe.0), sum(probe.1));
    probe.2.push(sums);
}

#[test]
fn surface_wind_pushes_along_the_normal_with_the_area() {
    let mut app = headless_app::<Vec3>(1000.0, 1);
    let mut wind = Wind::constant(Vec3::new(0.0, 0.0, 2.0), 0.5);
    wind.surfaces = true;
    app.insert_resource(wind).add_systems(
        MassSpringSubstepSchedule,
        sum_forces
            .after(MassSpringSubstepSystems::MacroLinks)
            .before(MassSpringSubstepSystems::Links),
    );
    // A right triangle of area 0.5 facing the wind (normal +z), and one edge-on (normal +x).
    let facing = [Vec3::ZERO, Vec3::X, Vec3::Y].map(|p| spawn(&mut app, PMat::particle(1.0, p)));
    let edge_on = [Vec3::ZERO, Vec3::Y, Vec3::Z]
        .map(|p| spawn(&mut app, PMat::particle(1.0, p + Vec3::X * 5.0)));
    spawn(
        &mut app,
        WindSurface {
            triangles: vec![facing, edge_on],
        },
    );
    app.insert_resource(Probe(facing, edge_on, Vec::new()));
    run_until(&mut app, 1);
    // At rest: F = c A (w · n) n = 0.5 × 0.5 × 2 = 0.5 N along +z, shared by the corners.
    let (total, edge) = app.world().resource::<Probe>().2[0];
    assert!(
        (total - Vec3::new(0.0, 0.0, 0.5)).length() < 1e-5,
        "{total}"
    );
    assert!(edge.length() < 1e-6, "no push edge-on ({edge})");
}

#[test]
fn a_dropped_particle_rests_at_the_static_penetration() {
    let (m, g, k, r) = (1.5_f32, 9.81_f32, 1e4_f32, 0.1_f32);
    let mut app = headless_app::<Vec2>(1000.0, 1);
    app.insert_resource(Gravity::new(Vec2::new(0.0, -g)))
        .insert_resource(Ground::<Vec2>::floor(0.0, k, 30.0));
    let ball = spawn(
        &mut app,
        PMat::particle(m, Vec2::new(0.3, 1.0)).with_radius(r),
    );
    run_until(&mut app, 8000);
    let p = app.world().get::<PMat<Vec2>>(ball).unwrap();
    let sink = r - p.position.y;
    let expected = m * g / k;
    assert!(p.velocity.length() < 1e-4, "at rest ({})", p.velocity);
    assert!(
        (sink - expected).abs() < 1e-3 * expected,
        "sinks {sink}, m g / k = {expected}"
    );
    assert!(
        (p.position.x - 0.3).abs() < 1e-6,
        "a vertical drop stays vertical"
    );
}

#[test]
fn ground_friction_stops_a_sliding_mass() {
    // Coulomb: a mass sliding at v0 stops after v0² / (2 μ g).
    let (g, mu, v0) = (9.81_f32, 0.5_f32, 2.0_f32);
    let mut app = headless_app::<Vec2>(1000.0, 1);
    app.insert_resource(Gravity::new(Vec2::new(0.0, -g)))
        .insert_resource(Ground::<Vec2>::floor(0.0, 1e5, 200.0).with_friction(mu));
    let r = 0.05;
    let rest = r - 1.0 * g / 1e5;
    let puck = spawn(
        &mut app,
        PMat::particle(1.0, Vec2::new(0.0, rest))
            .with_radius(r)
            .with_velocity(Vec2::X * v0),
    );
    run_until(&mut app, 2000);
    let p = app.world().get::<PMat<Vec2>>(puck).unwrap();
    let expected = v0 * v0 / (2.0 * mu * g);
    assert!(p.velocity.x.abs() < 2e-3, "stopped ({})", p.velocity.x);
    assert!(
        (p.position.x - expected).abs() < 0.02 * expected,
        "slid {} vs {expected}",
        p.position.x
    );
}

/// Restitution of a head-on collision of two equal particles with contact damping `z`.
fn restitution(z: f32) -> f32 {
    let mut app = headless_app::<Vec2>(10_000.0, 1);
    app.insert_resource(Contacts::new(1e4, z));
    let a = spawn(
        &mut app,
        PMat::particle(1.0, Vec2::new(-0.2, 0.0))
            .with_radius(0.1)
            .with_velocity(Vec2::X),
    );
    let b = spawn(
        &mut app,
        PMat::particle(1.0, Vec2::new(0.2, 0.0))
            .with_radius(0.1)
            .with_velocity(-Vec2::X),
    );
    run_until(&mut app, 2000);
    let (pa, pb) = (
        app.world().get::<PMat<Vec2>>(a).unwrap(),
        app.world().get::<PMat<Vec2>>(b).unwrap(),
    );
    assert!(pb.position.x - pa.position.x > 0.2, "they separated");
    (pb.velocity.x - pa.velocity.x) / 2.0
}

#[test]
fn head_on_particles_bounce_back_less_with_more_damping() {
    // Relative motion: reduced mass μ = m/2 on a spring k and a dashpot z, so the damping
    // ratio is ζ = z / (2 sqrt(k μ)) and the restitution e = exp(-ζ π / sqrt(1 - ζ²)).
    let (k, mu) = (1e4_f32, 0.5_f32);
    let mut last = f32::INFINITY;
    for z in [0.0_f32, 2.0, 5.0, 10.0, 20.0] {
        let e = restitution(z);
        let zeta = z / (2.0 * (k * mu).sqrt());
        let theory = (-zeta * core::f32::consts::PI / (1.0 - zeta * zeta).sqrt()).exp();
        assert!(
            (e - theory).abs() < 0.03,
            "z = {z}: e = {e}, theory {theory}"
        );
        assert!(e < last, "more damping, less bounce");
        last = e;
    }
}

#[test]
fn external_forces_constant_and_from_a_function() {
    let mut app = headless_app::<Vec2>(1000.0, 1);
    let f = Vec2::new(2.0, -1.0);
    let pushed = spawn(
        &mut app,
        (PMat::particle(2.0, Vec2::ZERO), ExternalForce(f)),
    );
    // F(t) = (t, 0) N: v(N) = h Σ n h / m.
    let ramped = spawn(
        &mut app,
        (
            PMat::particle(1.0, Vec2::ZERO),
            ForceFn::<Vec2>::new(|t, _| Vec2::new(t, 0.0)),
        ),
    );
    run_until(&mut app, 1000);
    let n = steps(&app) as f32;
    let h = 1e-3_f32;
    let v = app.world().get::<PMat<Vec2>>(pushed).unwrap().velocity;
    // LeapFrog: a half kick first, then full ones: v = (F/m) (n - 1/2) h.
    assert!((v - f / 2.0 * (n - 0.5) * h).length() < 1e-4, "{v}");
    let v = app.world().get::<PMat<Vec2>>(ramped).unwrap().velocity;
    let expected = h * h * n * (n - 1.0) / 2.0;
    assert!(
        (v.x - expected).abs() < 1e-3 * expected,
        "{} vs {expected}",
        v.x
    );
}

#[test]
fn dragging_a_mass_is_a_spring_damper_to_a_point_the_app_moves() {
    let mut app = headless_app::<Vec2>(1000.0, 1);
    let cursor = spawn(&mut app, PMat::fixed(Vec2::ZERO));
    let grabbed = spawn(&mut app, PMat::particle(1.0, Vec2::ZERO));
    spawn(
        &mut app,
        Link::spring_damper(cursor, grabbed)
            .ka(0.01)
            .za(0.01)
            .rest_length(0.0),
    );
    run_until(&mut app, 10);
    app.world_mut()
        .get_mut::<PMat<Vec2>>(cursor)
        .unwrap()
        .position = Vec2::new(1.0, 0.5);
    run_until(&mut app, 5000);
    let p = app.world().get::<PMat<Vec2>>(grabbed).unwrap().position;
    assert!(
        (p - Vec2::new(1.0, 0.5)).length() < 1e-3,
        "followed the cursor to {p}"
    );
}

#[test]
fn a_macro_link_acts_only_on_its_groups() {
    let mut app = headless_app::<Vec2>(1000.0, 1);
    app.insert_resource(Drag {
        coefficient: 1.0,
        groups: 0b01,
    });
    let braked = spawn(
        &mut app,
        (
            PMat::particle(1.0, Vec2::ZERO).with_velocity(Vec2::X),
            MacroLinkGroups(0b01),
        ),
    );
    let free = spawn(
        &mut app,
        (
            PMat::particle(1.0, Vec2::Y).with_velocity(Vec2::X),
            MacroLinkGroups(0b10),
        ),
    );
    run_until(&mut app, 1000);
    assert!(app.world().get::<PMat<Vec2>>(braked).unwrap().velocity.x < 0.4);
    assert_eq!(app.world().get::<PMat<Vec2>>(free).unwrap().velocity.x, 1.0);
}
