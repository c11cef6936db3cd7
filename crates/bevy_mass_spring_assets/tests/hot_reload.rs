//! A scene loaded through the AssetServer spawns its model; modifying the file and reloading
//! respawns it at the next step; a broken edit is reported and keeps the running model.

use std::time::Duration;

use bevy::asset::AssetPlugin;
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_mass_spring_assets::{MassSpringScene, MassSpringScenePlugin, SceneLoadError};
use bevy_mass_spring_physics::prelude::*;

const ROPE: &str = r#"(dimension: 2, sample_rate: 500.0, integrator: "rk4",
    masses: [(name: "top", fixed: true, position: (0.0, 0.0)), (name: "bob", mass: 2.0, position: (0.0, -1.0))],
    links: [(a: "top", b: "bob", stiffness: 100.0, damping: 0.5)],
    gravity: (0.0, -9.81))"#;

fn app(dir: &std::path::Path) -> App {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin {
            file_path: dir.to_string_lossy().into(),
            ..default()
        },
        MassSpringPlugin2d::default(),
        MassSpringScenePlugin::<Vec2>::default(),
    ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_millis(
        16,
    )));
    app
}

fn settle(app: &mut App, frames: usize) {
    for _ in 0..frames {
        app.update();
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn bobs(app: &mut App) -> Vec<(String, PMat<Vec2>)> {
    let world = app.world_mut();
    let mut q = world.query::<(&Name, &PMat<Vec2>)>();
    let mut v: Vec<(String, PMat<Vec2>)> =
        q.iter(world).map(|(n, p)| (n.to_string(), *p)).collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

#[test]
fn a_scene_asset_spawns_and_reloads() {
    let dir = std::env::temp_dir().join(format!("mass-spring-assets-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("scenes")).unwrap();
    let file = dir.join("scenes/rope.ron");
    std::fs::write(&file, ROPE).unwrap();

    let mut app = app(&dir);
    let handle = app
        .world()
        .resource::<AssetServer>()
        .load("scenes/rope.ron");
    app.world_mut().spawn(MassSpringScene(handle));
    settle(&mut app, 60);

    let masses = bobs(&mut app);
    assert_eq!(masses.len(), 2, "{masses:?}");
    assert_eq!(masses[0].0, "bob");
    assert_eq!(masses[0].1.mass, 2.0);
    assert!(
        masses[0].1.position.y < -1.0,
        "it falls under the scene's gravity"
    );
    assert_eq!(app.world().resource::<MassSpringClock>().sample_rate, 500.0);
    assert_eq!(
        app.world()
            .resource::<MassSpringSolver<Vec2>>()
            .integrator(),
        Integrator::Rk4
    );
    let world = app.world_mut();
    assert_eq!(world.query::<&Link>().iter(world).count(), 1);

    // Edit the file: a third mass and no gravity. After the reload, the model is the new one.
    let edited = ROPE
        .replace(r#"(name: "bob", mass: 2.0, position: (0.0, -1.0))]"#,
            r#"(name: "bob", mass: 2.0, position: (0.0, -1.0)), (name: "tail", position: (0.0, -2.0))]"#)
        .replace("gravity: (0.0, -9.81))", ")");
    std::fs::write(&file, &edited).unwrap();
    app.world()
        .resource::<AssetServer>()
        .reload("scenes/rope.ron");
    settle(&mut app, 60);
    let masses = bobs(&mut app);
    assert_eq!(
        masses.iter().map(|m| m.0.as_str()).collect::<Vec<_>>(),
        ["bob", "tail", "top"]
    );
    assert!(
        !app.world().contains_resource::<Gravity<Vec2>>(),
        "gravity removed with the edit"
    );
    let bob = masses[0].1;
    assert_eq!(
        bob.position,
        Vec2::new(0.0, -1.0),
        "respawned from the file, at rest (no gravity)"
    );

    // A broken edit: reported, and the running model stays.
    std::fs::write(&file, edited.replace(r#"mass: 2.0"#, r#"mass: -2.0"#)).unwrap();
    app.world()
        .resource::<AssetServer>()
        .reload("scenes/rope.ron");
    let mut errors = Vec::new();
    for _ in 0..60 {
        app.update();
        std::thread::sleep(Duration::from_millis(2));
        let messages = app.world().resource::<Messages<SceneLoadError>>();
        errors.extend(
            messages
                .get_cursor()
                .read(messages)
                .map(|e| e.0.to_string()),
        );
    }
    assert!(errors.iter().any(|e| e.contains("mass -2")), "{errors:?}");
    assert_eq!(bobs(&mut app).len(), 3, "the previous model stays");
}
