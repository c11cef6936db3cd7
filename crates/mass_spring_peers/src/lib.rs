//! # mass_spring_peers
//!
//! The engines a Bevy user would pick instead of bevy_mass_spring for a rope or a cloth, run on
//! the same model at the same step rate, so that `benches/peers.rs` can time them in one run
//! against this project's core and plugin (issue 10, item 6):
//!
//! - [`avian`]: avian3d 0.7, one dynamic body a mass and one [`DistanceJoint`] a link
//!   (compliance `1/k`, `SubstepCount(1)`), in a headless Bevy app;
//! - [`rapier`]: rapier3d 0.36, one soft body whose edges are the links (their softness from
//!   `k` and `z`), one solver pass;
//! - [`ours`]: `mass_spring_core::Model` stepped directly (the command's path) and the plugin
//!   through `App::update`;
//! - [`naive`]: the naive dense loop of `benches/step.rs`, the baseline every other ratio of
//!   `docs/perf/` is taken against.
//!
//! This crate is a workspace of its own, outside the root's: the root's `cargo test --workspace`
//! never builds avian or Rapier.
//!
//! [`DistanceJoint`]: avian3d::prelude::DistanceJoint

pub mod avian;
pub mod naive;
pub mod ours;
pub mod rapier;
pub mod scene;

pub use scene::{Params, Scene};

/// A model being stepped by one engine.
pub trait Engine {
    /// Advances the model by `n` steps of [`Params::h`].
    fn step(&mut self, n: u32);
    /// The mean height of the mobile masses (m): after a run, how far each engine's model fell.
    fn mean_height(&self) -> f32;
}
