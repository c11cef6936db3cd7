//! # bevy_mass_spring_render
//!
//! Renderer systems for `bevy_mass_spring`. They run outside the physics schedule and only read
//! the solver's state and topology (and `PMat`/`Link` components): the physics never depends on
//! them, and builds and tests without them.
//!
//! - [`MassSpringRenderPlugin`]: masses and links as two dynamic meshes per world, surfaces
//!   ([`MassSpringSurface`]) as lit meshes, obstacles without a mesh of their own, optional
//!   interpolation — for models of any size;
//! - [`MassSpringGizmosPlugin`]: the same with gizmos, for debugging small models;
//! - [`MassSpringDragPlugin`]: click a mass and drag it with a spring to the cursor;
//! - [`MassSpringControlsPlugin`]: pause, single step, reset, live tuning of `Ka`, `Za`, `Fe`
//!   and the integrator;
//! - [`MassSpringHudPlugin`]: what the simulation is doing, with the stability verdict;
//! - [`ScreenshotPlugin`]: `--screenshot PATH [--frames N]` for scripts;
//! - [`SpectrumView`]: a sound's spectrum and a model's predicted modes, with gizmos;
//! - [`MassSpringViewerPlugin`]: all of the above, as the examples use them.

mod buffers;
mod controls;
mod drag;
mod gizmos;
mod hud;
mod model_mesh;
mod obstacle_mesh;
mod render_plugin;
mod screenshot;
mod spectrum;
mod style;
mod surface;
mod viewer;

pub use buffers::{Glyph, fill_lines, fill_lines_into, vertex_normals};
pub use controls::{MassSpringControlsPlugin, ResetSimulation, Tuning, scale_links};
pub use drag::{DragHandle, DragSettings, MassSpringDragPlugin};
pub use gizmos::MassSpringGizmosPlugin;
pub use hud::{
    HudExtra, LinkFamily, MassSpringHudPlugin, link_families, link_family_key, main_link_family,
};
pub use model_mesh::{DrawnPositions, LinksMesh, MassesMesh};
pub use obstacle_mesh::{ObstacleMesh, shape_mesh_2d, shape_mesh_3d};
pub use render_plugin::{MassSpringDraw, MassSpringRenderPlugin};
pub use screenshot::{
    ImageStats, ScreenshotFocus, ScreenshotPlugin, ScreenshotRequest, image_stats,
};
pub use spectrum::SpectrumView;
pub use style::{LinkColoring, LinkState, MassColoring, MassSpringStyle, Palette};
pub use surface::{MassSpringSurface, box_skin, grid_triangles};
pub use viewer::MassSpringViewerPlugin;

/// The renderer's public items.
pub mod prelude {
    pub use crate::{
        DragHandle, DragSettings, HudExtra, LinkColoring, MassColoring, MassSpringControlsPlugin,
        MassSpringDragPlugin, MassSpringGizmosPlugin, MassSpringHudPlugin, MassSpringRenderPlugin,
        MassSpringStyle, MassSpringSurface, MassSpringViewerPlugin, ResetSimulation,
        ScreenshotFocus, ScreenshotPlugin, ScreenshotRequest, SpectrumView,
    };
}
