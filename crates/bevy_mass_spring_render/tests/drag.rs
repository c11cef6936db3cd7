//! Dragging with the mouse, headless: a window entity with a cursor and a camera whose projection
//! and viewport are set by hand (Bevy computes them in its renderer, absent here). A press on a
//! mass spawns the cursor's fixed PMat and its spring, the point follows the cursor in the plane
//! of the mass, the mass follows the point, and the release removes both.

use std::time::Duration;

use bevy::camera::RenderTargetInfo;
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy::window::{PrimaryWindow, WindowResolution};
use bevy_mass_spring_physics::prelude::*;
use bevy_mass_spring_render::prelude::*;

/// 800 × 600 px, 100 px per metre, the origin at the centre.
fn app() -> App {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        MassSpringPlugin2d::default(),
        MassSpringDragPlugin::<Vec2>::default(),
    ))
    .init_resource::<ButtonInput<MouseButton>>()
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_micros(
        15_625,
    )));
    app.world_mut().spawn((
        Window {
            resolution: WindowResolution::new(800, 600),
            ..default()
        },
        PrimaryWindow,
    ));
    let mut camera = Camera::default();
    camera.computed.clip_from_view = Mat4::orthographic_rh(-4.0, 4.0, -3.0, 3.0, -1000.0, 1000.0);
    camera.computed.target_info = Some(RenderTargetInfo {
        physical_size: UVec2::new(800, 600),
        scale_factor: 1.0,
    });
    app.world_mut()
        .spawn((camera, GlobalTransform::from_xyz(0.0, 0.0, 10.0)));
    app
}

fn cursor(app: &mut App, at: Option<Vec2>) {
    let world = app.world_mut();
    let mut window = world
        .query_filtered::<&mut Window, With<PrimaryWindow>>()
        .single_mut(world)
        .unwrap();
    window.set_cursor_position(at);
}

fn mouse(app: &mut App, press: bool) {
    let mut buttons = app.world_mut().resource_mut::<ButtonInput<MouseButton>>();
    if press {
        buttons.press(MouseButton::Left);
    } else {
        buttons.release(MouseButton::Left);
    }
    app.update();
    app.world_mut()
        .resource_mut::<ButtonInput<MouseButton>>()
        .clear();
}

fn handles(app: &mut App) -> Vec<Entity> {
    let world = app.world_mut();
    world
        .query_filtered::<Entity, With<DragHandle>>()
        .iter(world)
        .collect()
}

#[test]
fn press_drag_release() {
    let mut app = app();
    let anchor = app.world_mut().spawn(PMat::fixed(Vec2::ZERO)).id();
    let bob = app
        .world_mut()
        .spawn(PMat::particle(1.0, Vec2::new(1.0, 0.0)))
        .id();
    app.world_mut()
        .spawn(Link::spring_damper(anchor, bob).ka(0.001).za(0.001));
    app.update();

    // A press 50 px from every mass grabs nothing.
    cursor(&mut app, Some(Vec2::new(550.0, 300.0)));
    mouse(&mut app, true);
    assert!(handles(&mut app).is_empty());
    mouse(&mut app, false);

    // A press on bob (x = 1 m → 500 px; y = 0 → 300 px, y down): a fixed point under the cursor
    // and a spring from it to bob.
    cursor(&mut app, Some(Vec2::new(503.0, 302.0)));
    mouse(&mut app, true);
    let grabbed = handles(&mut app);
    assert_eq!(grabbed.len(), 2, "the cursor's PMat and its link");
    let link = grabbed
        .iter()
        .find_map(|&e| app.world().get::<Link>(e))
        .unwrap();
    assert_eq!(link.b, bob);
    let point = link.a;
    assert!(app.world().get::<PMat<Vec2>>(point).unwrap().is_fixed());

    // The cursor moves up by 100 px: the point goes to (1, 1) m, and bob is pulled up.
    cursor(&mut app, Some(Vec2::new(500.0, 200.0)));
    for _ in 0..20 {
        app.update();
    }
    let p = app.world().get::<PMat<Vec2>>(point).unwrap().position;
    assert!(p.distance(Vec2::new(1.0, 1.0)) < 1e-5, "{p}");
    let y = app.world().get::<PMat<Vec2>>(bob).unwrap().position.y;
    assert!(y > 0.2, "bob follows the cursor: y = {y}");

    // Release: both go, bob stays a plain mass on its link.
    mouse(&mut app, false);
    app.update();
    assert!(handles(&mut app).is_empty());
    assert!(app.world().get_entity(point).is_err());
    assert!(app.world().get::<PMat<Vec2>>(bob).is_some());
}

#[test]
fn a_fixed_point_is_moved_directly() {
    let mut app = app();
    let pin = app
        .world_mut()
        .spawn(PMat::fixed(Vec2::new(-1.0, 1.0)))
        .id();
    app.update();
    // (-1, 1) m → (300, 200) px.
    cursor(&mut app, Some(Vec2::new(300.0, 200.0)));
    mouse(&mut app, true);
    assert!(handles(&mut app).is_empty(), "no spring for a fixed point");
    cursor(&mut app, Some(Vec2::new(350.0, 250.0)));
    app.update();
    let p = app.world().get::<PMat<Vec2>>(pin).unwrap().position;
    assert!(p.distance(Vec2::new(-0.5, 0.5)) < 1e-5, "{p}");
}
