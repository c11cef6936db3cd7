//! # mass_spring_core
//!
//! The dense mass-interaction solver behind `bevy_mass_spring`, with no Bevy dependency.
//!
//! A model is the course notes' two tables: masses ([`MassTable`]: mobile particles and fixed points)
//! and links ([`LinkTable`]: two mass indices and a [`LinkLaw`]). One step is
//! clear forces → macro-links ([`macro_links`]) → link forces and their per-mass gather →
//! integration ([`Integrator`]). Every stage is a loop over one table with independent
//! iterations, so it runs on any number of threads ([`Parallelism`]) with the same bits.
//!
//! The model is generic over its [`Vector`] type: `f32` (1D), `glam::Vec2`, `glam::Vec3`.

pub mod audio;
mod columns;
pub mod divergence;
pub mod energy;
mod fused;
pub mod integrator;
mod kernel;
pub mod lanes;
pub mod law;
pub mod macro_links;
pub mod model;
pub mod parallel;
mod shares;
pub mod spectrum;
pub mod stability;
pub mod stages;
mod sweep;
pub mod team;
pub mod units;
pub mod vector;
pub mod wav;
#[cfg(target_arch = "x86_64")]
mod wide;

pub use glam;
pub use integrator::Integrator;
pub use law::{Elastic, LinkLaw};
pub use model::{
    Activity, BreakCause, BreakThresholds, Incidence, LinkTable, MassTable, Model, State,
    TableError, validate_mass,
};
pub use parallel::Parallelism;
pub use stability::{ContactSpring, StabilityReport, predict, predict_with_contacts};
pub use vector::Vector;
