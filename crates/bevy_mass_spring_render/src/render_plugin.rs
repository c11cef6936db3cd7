//! `MassSpringRenderPlugin`: schedules the drawing systems of one world — positions to draw
//! (interpolated or copied), then the model's meshes and its surfaces.

use core::marker::PhantomData;

use bevy::prelude::*;
use bevy_mass_spring_physics::PhysicsVector;

use crate::model_mesh::{
    DrawnPositions, interpolate, snapshot, spawn_model_meshes, update_model_meshes,
};
use crate::obstacle_mesh::draw_obstacles;
use crate::style::MassSpringStyle;
use crate::surface::update_surfaces;

/// Draws the masses and links of the world of dimension `V` as two dynamic meshes, and the
/// obstacles that have no mesh of their own.
pub struct MassSpringRenderPlugin<V: PhysicsVector>(PhantomData<fn() -> V>);

impl<V: PhysicsVector> Default for MassSpringRenderPlugin<V> {
    fn default() -> Self {
        MassSpringRenderPlugin(PhantomData)
    }
}

impl<V: PhysicsVector> Plugin for MassSpringRenderPlugin<V> {
    fn build(&self, app: &mut App) {
        app.init_resource::<MassSpringStyle>()
            .init_resource::<DrawnPositions<V>>()
            .add_systems(Startup, spawn_model_meshes::<V>)
            // Right after each fixed-timestep run of the physics, for interpolation.
            .add_systems(FixedPostUpdate, snapshot::<V>)
            .configure_sets(
                PostUpdate,
                (MassSpringDraw::Positions, MassSpringDraw::Meshes).chain(),
            )
            .add_systems(
                PostUpdate,
                (
                    interpolate::<V>.in_set(MassSpringDraw::Positions),
                    (
                        update_model_meshes::<V>,
                        update_surfaces::<V>,
                        draw_obstacles::<V>,
                    )
                        .in_set(MassSpringDraw::Meshes),
                ),
            );
    }
}

/// The renderers' systems in `PostUpdate`, in this order.
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MassSpringDraw {
    /// [`DrawnPositions`] are computed (interpolated or copied).
    Positions,
    /// Meshes are refilled from them.
    Meshes,
}
