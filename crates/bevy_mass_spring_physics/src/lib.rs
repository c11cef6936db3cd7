//! # bevy_mass_spring_physics
//!
//! Mass-interaction physics for Bevy 0.19, in the CORDIS-ANIMA tradition: two kinds of bricks,
//! [`PMat`] (a mobile particle with a mass, or a fixed point) and [`Link`] (a force law between two
//! PMats), both ECS components. [`MassSpringPlugin`] compiles them into the dense two-table model
//! of [`mass_spring_core`] and runs it at the sample rate `Fe` ([`MassSpringClock`]), in the
//! ordered stages of [`MassSpringSystems`] inside [`MassSpringSchedule`]. Macro-links such as
//! [`Gravity`] are resources: present, they act; absent, they cost nothing.
//!
//! This crate uses bevy with minimal features (no render, window, audio or gamepad): it builds
//! and tests headless.
//!
//! ```no_run
//! use bevy::prelude::*;
//! use bevy_mass_spring_physics::prelude::*;
//!
//! App::new()
//!     .add_plugins((MinimalPlugins, MassSpringPlugin::<Vec3>::default().sample_rate(1000.0)))
//!     .insert_resource(Gravity::new(Vec3::NEG_Y * 9.81))
//!     .add_systems(Startup, |mut commands: Commands| {
//!         let top = commands.spawn(PMat::fixed(Vec3::ZERO)).id();
//!         let bob = commands.spawn(PMat::particle(1.0, Vec3::new(0.0, -1.0, 0.0))).id();
//!         commands.spawn(Link::spring_damper(top, bob).ka(0.1).za(0.01));
//!     })
//!     .run();
//! ```

pub mod clock;
mod compile;
pub mod dimension;
pub mod divergence;
pub mod errors;
mod fusion;
pub mod gravity;
pub mod link;
pub mod macro_links;
pub mod obstacles;
pub mod plugin;
pub mod pmat;
pub mod report;
pub mod schedule;
pub mod sleep;
pub mod snapshot;
pub mod solver;
pub mod stage_times;
mod stages;
mod sync;
mod topology;
mod watch;
mod writeback;

pub use clock::{MassSpringClock, SimulationBehind, StepMode};
pub use dimension::PhysicsVector;
pub use divergence::{DivergenceCause, DivergencePolicy, SimulationDiverged, StabilityWarning};
pub use errors::{LinkBroken, ModelError, ModelErrorKind};
pub use gravity::Gravity;
pub use link::{Condition, Link, LinkIndex, OnBreak, Param, Response, Rupture};
pub use macro_links::{
    Contacts, Drag, ExternalForce, ForceFn, Ground, Gust, Plane, Wind, WindField, WindSurface,
};
pub use mass_spring_core;
pub use mass_spring_core::Integrator;
pub use obstacles::{
    MeshError, Obstacle, ObstacleReaction, ObstacleTrack, ObstacleVelocity, Shape, TriMesh,
};
pub use plugin::{MassSpringPlugin, MassSpringPlugin1d, MassSpringPlugin2d, MassSpringPlugin3d};
pub use pmat::{MacroLinkGroups, MassIndex, PMat};
pub use report::{Finding, FindingKind, ModelReport};
pub use schedule::{
    MassSpringSchedule, MassSpringSubstepSchedule, MassSpringSubstepSystems, MassSpringSystems,
    StepSimulation, compile, run_steps,
};
pub use sleep::{SleepSettings, Sleeping, SleepingDisabled, SleepingEnd, SleepingParts};
pub use snapshot::{MassSpringSnapshot, SnapshotError, restore_snapshot, save_snapshot};
pub use solver::{Energies, MassSpringSolver};
pub use stage_times::{Stage, StageTimes};

/// Everything a game needs to build and run a model.
pub mod prelude {
    pub use crate::{
        Condition, Contacts, DivergenceCause, DivergencePolicy, Drag, ExternalForce, Finding,
        FindingKind, ForceFn, Gravity, Ground, Gust, Integrator, Link, LinkBroken, LinkIndex,
        MacroLinkGroups, MassIndex, MassSpringClock, MassSpringPlugin, MassSpringPlugin1d,
        MassSpringPlugin2d, MassSpringPlugin3d, MassSpringSchedule, MassSpringSnapshot,
        MassSpringSolver, MassSpringSubstepSchedule, MassSpringSubstepSystems, MassSpringSystems,
        ModelError, ModelErrorKind, ModelReport, Obstacle, ObstacleReaction, ObstacleVelocity,
        OnBreak, PMat, Param, PhysicsVector, Plane, Response, Rupture, Shape, SimulationBehind,
        SimulationDiverged, SleepSettings, Sleeping, SleepingDisabled, StabilityWarning, Stage,
        StageTimes, StepMode, StepSimulation, TriMesh, Wind, WindField, WindSurface,
    };
    pub use mass_spring_core::{BreakCause, StabilityReport, Vector};
}
