//! # bevy_mass_spring_assets
//!
//! Scene files (`docs/scene-format.md`) as Bevy assets. Load one and put its handle on an entity:
//!
//! ```no_run
//! # use bevy::prelude::*;
//! # use bevy_mass_spring_assets::MassSpringScene;
//! fn setup(mut commands: Commands, assets: Res<AssetServer>) {
//!     commands.spawn(MassSpringScene(assets.load("scenes/rope.ron")));
//! }
//! ```
//!
//! When the asset loads — and again each time it is modified (hot reload with bevy's
//! `file_watcher` feature, or `AssetServer::reload`) — its PMats and Links are spawned as
//! children of that entity (the previous ones despawned), named after the file's masses, and its
//! sample rate, integrator and macro-links (gravity, drag, contacts, ground) are applied to the
//! world of its dimension. A scene that does not validate is reported (a log line and a
//! [`SceneLoadError`] message) and the previous model stays.

use bevy::asset::io::Reader;
use bevy::asset::{AssetLoader, LoadContext};
use bevy::ecs::system::SystemParam;
use bevy::prelude::*;
use bevy_mass_spring_physics::{MassSpringClock, MassSpringSolver, PhysicsVector};
use mass_spring_scene::{SceneError, SceneFile};

/// A scene file, parsed (validation against a world happens when it is spawned).
#[derive(Asset, TypePath, Clone, Debug)]
pub struct SceneAsset {
    /// The file as written.
    pub file: SceneFile,
    /// Its asset path, for messages.
    pub path: String,
}

/// Loads `.ron` scene files.
#[derive(Default, TypePath)]
pub struct SceneLoader;

impl AssetLoader for SceneLoader {
    type Asset = SceneAsset;
    type Settings = ();
    type Error = SceneError;

    async fn load(
        &self,
        reader: &mut dyn Reader,
        _settings: &(),
        load_context: &mut LoadContext<'_>,
    ) -> Result<SceneAsset, SceneError> {
        let path = load_context.path().to_string();
        let mut bytes = Vec::new();
        reader
            .read_to_end(&mut bytes)
            .await
            .map_err(|e| SceneError {
                file: path.clone(),
                position: None,
                message: format!("cannot read: {e}"),
            })?;
        let text = String::from_utf8(bytes).map_err(|e| SceneError {
            file: path.clone(),
            position: None,
            message: format!("not UTF-8: {e}"),
        })?;
        let file = mass_spring_scene::parse(&text, &path)?;
        Ok(SceneAsset { file, path })
    }

    fn extensions(&self) -> &[&str] {
        &["ron"]
    }
}

/// Put on an entity: the scene whose model it holds (as its children, placed by its
/// `Transform`: the scene's obstacles move with it).
#[derive(Component, Clone, Debug)]
#[require(Transform)]
pub struct MassSpringScene(pub Handle<SceneAsset>);

/// Marks the entities a scene spawned.
#[derive(Component, Clone, Copy, Debug)]
pub struct SpawnedByScene;

/// A scene that could not be spawned: the message names the file and the mass or link.
#[derive(Message, Clone, Debug)]
pub struct SceneLoadError(pub SceneError);

/// Registers the asset and the spawning for the world of dimension `V`.
pub struct MassSpringScenePlugin<V: PhysicsVector>(core::marker::PhantomData<fn() -> V>);

impl<V: PhysicsVector> Default for MassSpringScenePlugin<V> {
    fn default() -> Self {
        MassSpringScenePlugin(core::marker::PhantomData)
    }
}

impl<V: PhysicsVector> Plugin for MassSpringScenePlugin<V> {
    fn build(&self, app: &mut App) {
        if !app.world().contains_resource::<Assets<SceneAsset>>() {
            app.init_asset::<SceneAsset>()
                .register_asset_loader(SceneLoader)
                .add_message::<SceneLoadError>();
        }
        app.add_systems(PreUpdate, spawn_scenes::<V>);
    }
}

/// The world a scene configures: its clock and the solver of its dimension.
#[derive(SystemParam)]
struct SceneWorld<'w, V: PhysicsVector> {
    clock: ResMut<'w, MassSpringClock>,
    solver: ResMut<'w, MassSpringSolver<V>>,
}

/// Spawns (or respawns) the model of every scene that loaded or changed.
fn spawn_scenes<V: PhysicsVector>(
    mut commands: Commands,
    mut events: MessageReader<AssetEvent<SceneAsset>>,
    assets: Res<Assets<SceneAsset>>,
    roots: Query<(Entity, &MassSpringScene, Option<&Children>)>,
    spawned: Query<(), With<SpawnedByScene>>,
    mut world: SceneWorld<V>,
    mut errors: MessageWriter<SceneLoadError>,
) {
    // A reload may report both `Modified` and `LoadedWithDependencies`: spawn once.
    let mut changed: Vec<AssetId<SceneAsset>> = Vec::new();
    for event in events.read() {
        if let AssetEvent::LoadedWithDependencies { id } | AssetEvent::Modified { id } = *event
            && !changed.contains(&id)
        {
            changed.push(id);
        }
    }
    for id in changed {
        let Some(scene) = assets.get(id) else {
            continue;
        };
        if scene.file.dimension as usize != V::DIM {
            continue; // another dimension's world
        }
        // Validate first: a bad edit keeps the running model.
        let settings = match scene.file.validate::<V>(&scene.path) {
            Ok(settings) => settings,
            Err(e) => {
                error!("mass-spring: {e}");
                errors.write(SceneLoadError(e));
                continue;
            }
        };
        for (root, handle, children) in &roots {
            if handle.0.id() != id {
                continue;
            }
            for child in children.into_iter().flatten() {
                if spawned.contains(*child) {
                    commands.entity(*child).despawn();
                }
            }
            // Validated above: this cannot fail.
            let marks = (SpawnedByScene, ChildOf(root));
            if let Err(e) = scene.file.spawn::<V>(&mut commands, &scene.path, marks) {
                errors.write(SceneLoadError(e));
            }
        }
        settings.apply(&mut commands, &mut world.clock, &mut world.solver);
    }
}
