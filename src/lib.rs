//! # bevy_mass_spring
//!
//! Mass-interaction physics for Bevy 0.19 — masses and springs, particles, ropes, cloth — in the
//! CORDIS-ANIMA tradition. This is the facade crate a game depends on: it re-exports the physics
//! plugin ([`bevy_mass_spring_physics`]), the Bevy-free solver ([`mass_spring_core`]) and, with the
//! `render` feature (on by default), the renderer systems ([`render`]).
//!
//! ```no_run
//! use bevy::prelude::*;
//! use bevy_mass_spring::prelude::*;
//!
//! App::new()
//!     .add_plugins((MinimalPlugins, MassSpringPlugin3d::default().sample_rate(1000.0)))
//!     .insert_resource(Gravity::new(Vec3::NEG_Y * 9.81)) // a macro-link: present = active
//!     .add_systems(Startup, |mut commands: Commands| {
//!         let top = commands.spawn(PMat::fixed(Vec3::ZERO)).id();
//!         let bob = commands.spawn(PMat::particle(1.0, Vec3::new(0.0, -1.0, 0.0))).id();
//!         commands.spawn(Link::spring_damper(top, bob).ka(0.1).za(0.01));
//!     })
//!     .run();
//! ```

// Whole crates, not hand-kept lists: nothing the physics exports can go missing here.
pub use bevy_mass_spring_physics::*;

/// Scene files as assets: `MassSpringScene(asset_server.load("scenes/x.ron"))`.
#[cfg(feature = "scene")]
pub use bevy_mass_spring_assets as assets;

/// The scene format, its builders (`scene::Builder::spawn` makes a rope, cloth or lattice from
/// code) and headless runs of a file.
#[cfg(feature = "scene")]
pub use mass_spring_scene as scene;

/// Two-way coupling with avian3d rigid bodies (feature `avian`).
#[cfg(feature = "avian")]
pub use bevy_mass_spring_avian as avian;

/// Audio-rate worlds played through Bevy's audio (feature `audio`; ALSA on Linux).
#[cfg(feature = "audio")]
pub use bevy_mass_spring_audio as audio;

/// The egui panel that tunes a world live (feature `inspector`).
#[cfg(feature = "inspector")]
pub use bevy_mass_spring_inspector as inspector;

/// Renderer systems: they read PMat state and link topology, never write physics.
#[cfg(feature = "render")]
pub use bevy_mass_spring_render as render;

/// Everything a game needs to build, run and draw a model.
pub mod prelude {
    #[cfg(feature = "scene")]
    pub use bevy_mass_spring_assets::{MassSpringScene, MassSpringScenePlugin, SceneLoadError};
    #[cfg(feature = "audio")]
    pub use bevy_mass_spring_audio::{MassSpringAudioPlugin, MassSpringSound};
    #[cfg(feature = "inspector")]
    pub use bevy_mass_spring_inspector::{InspectorPanel, ListenedMass, MassSpringInspectorPlugin};
    pub use bevy_mass_spring_physics::prelude::*;
    #[cfg(feature = "render")]
    pub use bevy_mass_spring_render::prelude::*;
}
