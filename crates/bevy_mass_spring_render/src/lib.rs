//! # bevy_mass_spring_render
//!
//! Renderer systems for `bevy_mass_spring`. They run outside the physics schedule and only read
//! `PMat` state and `Link` topology: the physics never depends on them.
//!
//! For now: [`MassSpringGizmosPlugin`], which draws masses and links with gizmos.

mod gizmos;

pub use gizmos::{MassSpringGizmos, MassSpringGizmosPlugin};
pub use screenshot::{ScreenshotPlugin, ScreenshotRequest};

mod screenshot;

/// The renderer's public items.
pub mod prelude {
    pub use crate::{
        MassSpringGizmos, MassSpringGizmosPlugin, ScreenshotPlugin, ScreenshotRequest,
    };
}
