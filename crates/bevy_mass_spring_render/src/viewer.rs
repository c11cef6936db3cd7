//! Everything an example window needs for one world, in one plugin: meshes, mouse drag,
//! keyboard controls, HUD and `--screenshot`.

use core::marker::PhantomData;

use bevy::prelude::*;
use bevy_mass_spring_physics::PhysicsVector;

use crate::{
    MassSpringControlsPlugin, MassSpringDragPlugin, MassSpringHudPlugin, MassSpringRenderPlugin,
    ScreenshotPlugin,
};

/// [`MassSpringRenderPlugin`], [`MassSpringDragPlugin`], [`MassSpringControlsPlugin`] and
/// [`MassSpringHudPlugin`] for world `V`, plus the [`ScreenshotPlugin`] (once per App).
pub struct MassSpringViewerPlugin<V: PhysicsVector>(PhantomData<fn() -> V>);

impl<V: PhysicsVector> Default for MassSpringViewerPlugin<V> {
    fn default() -> Self {
        MassSpringViewerPlugin(PhantomData)
    }
}

impl<V: PhysicsVector> Plugin for MassSpringViewerPlugin<V> {
    fn build(&self, app: &mut App) {
        app.add_plugins((
            MassSpringRenderPlugin::<V>::default(),
            MassSpringDragPlugin::<V>::default(),
            MassSpringControlsPlugin::<V>::default(),
            MassSpringHudPlugin::<V>::default(),
        ));
        if !app.is_plugin_added::<ScreenshotPlugin>() {
            app.add_plugins(ScreenshotPlugin);
        }
    }
}
