//! # mass_spring_scene
//!
//! Mass-spring models as RON files (`docs/scene-format.md`): [`SceneFile`] is the file as
//! written, [`SceneFile::validate`] checks it for one dimension, [`SceneFile::spawn`] makes its
//! PMat and Link entities in a Bevy world and [`WorldSettings::apply`] its macro-link resources
//! — the one conversion games and the command share — and [`HeadlessScene`] runs it through the
//! plugin in an `App` of its own. Errors name the file and the line and column (syntax), or the
//! mass or link (values): see [`SceneError`].
//!
//! ```
//! let text = r#"(
//!     dimension: 2,
//!     sample_rate: 1000.0,
//!     masses: [
//!         (name: "left", fixed: true, position: (0.0, 0.0)),
//!         (name: "bob", mass: 1.0, position: (1.0, 0.0), velocity: (0.0, 0.5)),
//!     ],
//!     links: [(a: "left", b: "bob", stiffness: 400.0, damping: 0.2)],
//!     gravity: (0.0, -9.81),
//! )"#;
//! let file = mass_spring_scene::parse(text, "rope.ron").unwrap();
//! let mut scene = mass_spring_scene::HeadlessScene::<glam::Vec2>::new(&file, "rope.ron", 1).unwrap();
//! scene.run(1000); // one second at 1 kHz, through the plugin
//! assert_eq!(scene.solver().model().masses.len(), 2);
//! ```

mod builders;
mod coords;
mod error;
mod format;
mod headless;
mod retime;
mod spawn;
mod validate;

pub use coords::Coords;
pub use error::SceneError;
pub use format::{
    AttractorEntry, Builder, ContactsEntry, GroundEntry, GustEntry, LawEntry, LinkEntry, MassEntry,
    ObstacleEntry, PiecewiseEntry, Pin, PlaneEntry, SceneFile, ShapeEntry, WindEntry,
};
pub use headless::HeadlessScene;
pub use retime::{retimed_ka, retimed_za};
pub use spawn::SpawnedScene;
pub use validate::{MAX_LINKS, MAX_MASSES, WorldSettings};

/// RON as scene files use it: optional fields are written bare (`mass: 1.0`, not `Some(1.0)`).
fn options() -> ron::Options {
    ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
}

/// Parses a scene from RON text; `file` names it in errors.
pub fn parse(text: &str, file: &str) -> Result<SceneFile, SceneError> {
    options()
        .from_str::<SceneFile>(text)
        .map_err(|e| SceneError {
            file: file.into(),
            position: Some((e.span.start.line, e.span.start.col)),
            message: e.code.to_string(),
        })
}

/// Writes a scene as pretty RON.
pub fn to_ron(scene: &SceneFile) -> String {
    options()
        .to_string_pretty(scene, ron::ser::PrettyConfig::default())
        .expect("a scene file always serialises")
}
