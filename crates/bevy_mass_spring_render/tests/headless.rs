//! The renderer's systems in a headless App (no window, no GPU: meshes are filled, not drawn):
//! the meshes hold what the solver holds, interpolation blends the last two fixed-timestep runs
//! by the overstep fraction, and the keys pause, reset and tune the model.

use std::time::Duration;

use bevy::mesh::VertexAttributeValues;
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_mass_spring_physics::prelude::*;
use bevy_mass_spring_render::prelude::*;
use bevy_mass_spring_render::{DrawnPositions, Glyph, MassesMesh};

/// One fixed timestep at bevy's default 64 Hz.
const FIXED: Duration = Duration::from_micros(15_625);

fn app(frame: Duration) -> App {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin::default(),
        MassSpringPlugin2d::default().sample_rate(1000.0),
        MassSpringRenderPlugin::<Vec2>::default(),
        MassSpringControlsPlugin::<Vec2>::default(),
    ))
    .init_asset::<Mesh>()
    .init_asset::<ColorMaterial>()
    // Keys are pressed by hand below: no input plugin to clear them.
    .init_resource::<ButtonInput<KeyCode>>()
    .insert_resource(TimeUpdateStrategy::ManualDuration(frame));
    app
}

/// A mass on a spring-damper to a fixed point, displaced along x.
fn oscillator(app: &mut App) -> (Entity, Entity) {
    let anchor = app.world_mut().spawn(PMat::fixed(Vec2::ZERO)).id();
    let bob = app
        .world_mut()
        .spawn(PMat::particle(1.0, Vec2::new(1.2, 0.0)).with_radius(0.1))
        .id();
    let link = app
        .world_mut()
        .spawn(
            Link::spring_damper(anchor, bob)
                .ka(0.1)
                .za(0.001)
                .rest_length(1.0),
        )
        .id();
    (bob, link)
}

fn press(app: &mut App, key: KeyCode, shift: bool) {
    let mut input = app.world_mut().resource_mut::<ButtonInput<KeyCode>>();
    if shift {
        input.press(KeyCode::ShiftLeft);
    }
    input.press(key);
    app.update();
    let mut input = app.world_mut().resource_mut::<ButtonInput<KeyCode>>();
    input.release_all();
    input.clear();
}

/// A mesh's vertex positions.
fn positions_of(mesh: &Mesh) -> &[[f32; 3]] {
    mesh.attribute(Mesh::ATTRIBUTE_POSITION)
        .unwrap()
        .as_float3()
        .unwrap()
}

fn masses_mesh(app: &mut App) -> Mesh {
    let world = app.world_mut();
    let handle = world
        .query_filtered::<&Mesh2d, With<MassesMesh<Vec2>>>()
        .single(world)
        .unwrap()
        .0
        .clone();
    world
        .resource::<Assets<Mesh>>()
        .get(&handle)
        .unwrap()
        .clone()
}

#[test]
fn the_masses_mesh_holds_a_glyph_at_each_solver_position() {
    let mut app = app(FIXED);
    app.insert_resource(MassSpringStyle {
        interpolate: false,
        ..default()
    });
    let (bob, _) = oscillator(&mut app);
    for _ in 0..5 {
        app.update();
    }
    let state = *app.world().get::<PMat<Vec2>>(bob).unwrap();
    let mesh = masses_mesh(&mut app);
    let glyph = Glyph::disc(12);
    let positions = positions_of(&mesh);
    assert_eq!(positions.len(), 2 * glyph.len());
    // Bob is mass 1: its glyph's centre is its position, its rim at its radius.
    let centre = Vec3::from_array(positions[glyph.len()]);
    assert_eq!(centre, state.position.extend(0.0));
    let rim = Vec3::from_array(positions[glyph.len() + 1]);
    assert!((rim.distance(centre) - 0.1).abs() < 1e-6);
    // The anchor has no radius: it is drawn with the style's default.
    let anchor_rim = Vec3::from_array(positions[1]);
    assert!((anchor_rim.length() - MassSpringStyle::default().mass_radius).abs() < 1e-6);
}

#[test]
fn a_sleeping_part_is_drawn_where_it_sleeps_in_the_sleeping_color() {
    let mut app = app(FIXED);
    app.insert_resource(MassSpringStyle {
        interpolate: false,
        ..default()
    })
    .insert_resource(SleepSettings::default());
    // At rest at its rest length: calm from the first step, asleep 0.5 s later.
    let anchor = app.world_mut().spawn(PMat::fixed(Vec2::ZERO)).id();
    let bob = app
        .world_mut()
        .spawn(PMat::particle(1.0, Vec2::new(1.0, 0.0)))
        .id();
    app.world_mut()
        .spawn(Link::spring_damper(anchor, bob).ka(0.1).rest_length(1.0));
    for _ in 0..40 {
        app.update();
    }
    assert!(app.world().get::<Sleeping>(bob).is_some());
    let solver = app.world().resource::<MassSpringSolver<Vec2>>();
    assert_eq!(
        solver.model().masses.len(),
        1,
        "only the anchor is computed"
    );
    assert_eq!(solver.sleeping_counts(), (1, 1));
    let mesh = masses_mesh(&mut app);
    let glyph = Glyph::disc(12);
    // The anchor from the tables, then bob from the sleeping parts, at its position.
    let positions = positions_of(&mesh);
    assert_eq!(positions.len(), 2 * glyph.len());
    assert_eq!(positions[glyph.len()], [1.0, 0.0, 0.0]);
    let Some(VertexAttributeValues::Float32x4(colors)) = mesh.attribute(Mesh::ATTRIBUTE_COLOR)
    else {
        panic!("the masses mesh has vertex colours");
    };
    let style = MassSpringStyle::default();
    assert_eq!(colors[0], style.fixed_color.to_linear().to_f32_array());
    assert_eq!(
        colors[glyph.len()],
        style.sleeping_color.to_linear().to_f32_array()
    );
}

/// Bob's position after every fixed-timestep run.
#[derive(Resource, Default)]
struct Runs(Vec<Vec2>);

#[test]
fn interpolation_blends_the_last_two_runs_by_the_overstep() {
    // Frames of 1.5 fixed steps: one run then two, the overstep fraction 0.5 then 0.
    let mut app = app(FIXED.mul_f64(1.5));
    let (bob, _) = oscillator(&mut app);
    app.init_resource::<Runs>().add_systems(
        FixedPostUpdate,
        move |mut runs: ResMut<Runs>, pmats: Query<&PMat<Vec2>>| {
            runs.0.push(pmats.get(bob).unwrap().position);
        },
    );
    let mut checked = 0;
    for _ in 0..12 {
        app.update();
        let runs = &app.world().resource::<Runs>().0;
        let alpha = app.world().resource::<Time<Fixed>>().overstep_fraction();
        let drawn = &app.world().resource::<DrawnPositions<Vec2>>().positions;
        if runs.len() >= 2 && drawn.len() == 2 {
            let drawn = drawn[1];
            let (a, b) = (runs[runs.len() - 2], runs[runs.len() - 1]);
            assert_ne!(a, b);
            let expected = a.lerp(b, alpha).extend(0.0);
            assert!(
                drawn.distance(expected) < 1e-6,
                "{drawn} vs {expected} at {alpha}"
            );
            checked += 1;
        }
    }
    assert!(checked >= 10);
}

#[test]
fn keys_pause_step_tune_and_reset() {
    let mut app = app(FIXED);
    let (bob, link) = oscillator(&mut app);
    for _ in 0..10 {
        app.update();
    }
    // Space pauses; S runs exactly one step.
    press(&mut app, KeyCode::Space, false);
    let steps = app.world().resource::<MassSpringClock>().steps();
    app.update();
    assert_eq!(app.world().resource::<MassSpringClock>().steps(), steps);
    // Keys act in `Update`, after this frame's physics: the step runs in the next frame.
    press(&mut app, KeyCode::KeyS, false);
    app.update();
    assert_eq!(app.world().resource::<MassSpringClock>().steps(), steps + 1);

    // K scales every stiffness by 1.25 in the unit it was given, Shift+D divides the damping;
    // the predictor sees it at the next step.
    let before = app
        .world()
        .resource::<MassSpringSolver<Vec2>>()
        .stability()
        .unwrap()
        .highest_mode_ka;
    press(&mut app, KeyCode::KeyK, false);
    press(&mut app, KeyCode::KeyD, true);
    let l = app.world().get::<Link>(link).unwrap();
    assert_eq!(l.stiffness, Some(Param::Algorithmic(0.1 * 1.25)));
    assert_eq!(l.damping, Some(Param::Algorithmic(0.001 / 1.25)));
    press(&mut app, KeyCode::KeyS, false);
    app.update();
    let after = app
        .world()
        .resource::<MassSpringSolver<Vec2>>()
        .stability()
        .unwrap()
        .highest_mode_ka;
    assert!((after / before - 1.25).abs() < 1e-5, "{before} → {after}");
    // F raises Fe by the same factor.
    press(&mut app, KeyCode::KeyF, false);
    assert_eq!(
        app.world().resource::<MassSpringClock>().sample_rate,
        1000.0 * 1.25
    );

    // R: back to the spawn state (at rest at x = 1.2), and running again.
    press(&mut app, KeyCode::KeyR, false);
    assert!(!app.world().resource::<MassSpringClock>().paused);
    let p = app.world().get::<PMat<Vec2>>(bob).unwrap();
    assert_eq!((p.position, p.velocity), (Vec2::new(1.2, 0.0), Vec2::ZERO));
    let steps = app.world().resource::<MassSpringClock>().steps();
    app.update();
    assert!(app.world().resource::<MassSpringClock>().steps() > steps);
}

#[test]
fn reset_mends_broken_links() {
    let mut app = app(FIXED);
    let (bob, link) = oscillator(&mut app);
    app.world_mut()
        .get_mut::<Link>(link)
        .unwrap()
        .rupture
        .get_or_insert_default()
        .break_distance = Some(1.1);
    // Released at 1.2 > 1.1: the link breaks at once and bob drifts away at rest.
    for _ in 0..3 {
        app.update();
    }
    assert!(app.world().get::<Link>(link).unwrap().broken);
    press(&mut app, KeyCode::KeyR, false);
    assert!(!app.world().get::<Link>(link).unwrap().broken);
    assert_eq!(
        app.world().get::<PMat<Vec2>>(bob).unwrap().position,
        Vec2::new(1.2, 0.0)
    );
}

/// Every text the HUD shows, joined.
fn hud_text(app: &mut App) -> String {
    let world = app.world_mut();
    let texts: Vec<String> = world
        .query::<&Text>()
        .iter(world)
        .map(|t| t.0.clone())
        .collect();
    texts.join("\n")
}

#[test]
fn the_hud_says_what_the_simulation_does() {
    let mut app = app(FIXED);
    app.add_plugins(MassSpringHudPlugin::<Vec2>::default())
        .insert_resource(HudExtra("an oscillator".into()));
    oscillator(&mut app);
    for _ in 0..5 {
        app.update();
    }
    let text = hud_text(&mut app);
    for expected in [
        "an oscillator",
        "leapfrog at Fe 1000 Hz (h = 1.000 ms)",
        "2 masses (1 fixed), 1 links",
        // The main link family, in algorithmic units as given.
        "Ka 0.1 Za 0.001 (1 of 1 links)",
        "predictor (links): stable",
    ] {
        assert!(text.contains(expected), "'{expected}' not in:\n{text}");
    }
    // 1000 Hz in frames of 1/64 s: 15 or 16 steps a frame.
    assert!(
        text.contains("ms/step x 15 steps this frame")
            || text.contains("ms/step x 16 steps this frame"),
        "{text}"
    );
    assert!(!text.contains("DIVERGED"));

    // Past LeapFrog's limit: the predictor's advice, then the divergence, in the HUD.
    for mut link in app
        .world_mut()
        .query::<&mut Link>()
        .iter_mut(app.world_mut())
    {
        link.stiffness = Some(Param::Algorithmic(6.0));
    }
    for _ in 0..10 {
        app.update();
    }
    let text = hud_text(&mut app);
    assert!(text.contains("UNSTABLE"), "{text}");
    assert!(text.contains("lower the stiffness x0.666"), "{text}");
    assert!(text.contains("DIVERGED at step"), "{text}");
    assert!(text.contains("too-stiff"), "{text}");
    assert!(text.contains("PAUSED"), "{text}");
}

#[test]
fn a_surface_mesh_follows_its_pmats() {
    let mut app = app(FIXED);
    app.insert_resource(MassSpringStyle {
        interpolate: false,
        ..default()
    });
    let corners = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
    let [a, b, c, d] =
        corners.map(|(x, y)| app.world_mut().spawn(PMat::fixed(Vec2::new(x, y))).id());
    let surface = app
        .world_mut()
        .spawn(MassSpringSurface::<Vec2>::new(vec![[a, b, c], [a, c, d]]))
        .id();
    let mesh_of = |app: &mut App| {
        let handle = app.world().get::<Mesh2d>(surface).unwrap().0.clone();
        app.world()
            .resource::<Assets<Mesh>>()
            .get(&handle)
            .unwrap()
            .clone()
    };
    for _ in 0..3 {
        app.update();
    }
    let mesh = mesh_of(&mut app);
    let positions = positions_of(&mesh);
    assert_eq!(
        positions,
        &[
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0]
        ]
    );
    let Some(VertexAttributeValues::Float32x3(normals)) = mesh.attribute(Mesh::ATTRIBUTE_NORMAL)
    else {
        panic!("no normals");
    };
    // Counter-clockwise triangles face +z.
    assert!(normals.iter().all(|n| *n == [0.0, 0.0, 1.0]), "{normals:?}");

    // A PMat moved by the game: the mesh follows at the next frame.
    app.world_mut().get_mut::<PMat<Vec2>>(c).unwrap().position = Vec2::new(2.0, 3.0);
    app.update();
    app.update();
    let mesh = mesh_of(&mut app);
    let positions = positions_of(&mesh);
    assert_eq!(positions[2], [2.0, 3.0, 0.0]);
}

#[test]
fn the_hud_shows_the_contacts_in_algorithmic_units() {
    let mut app = app(FIXED);
    app.add_plugins(MassSpringHudPlugin::<Vec2>::default())
        .insert_resource(Contacts::new(1000.0, 0.3));
    for x in [0.0, 0.05] {
        app.world_mut()
            .spawn(PMat::particle(0.01, Vec2::new(x, 0.0)).with_radius(0.02));
    }
    for _ in 0..3 {
        app.update();
    }
    // Ka = h² k / m = 1e-6 · 1000 / 0.01, Za = h z / m = 1e-3 · 0.3 / 0.01.
    let text = hud_text(&mut app);
    assert!(
        text.contains("no links  |  contacts Ka 0.1 Za 0.03"),
        "{text}"
    );
}
