//! The plugin tested headless, as a game runs it: an `App` with `MinimalPlugins`, the plugin,
//! a manual clock, and the numbers the physics predicts. One test binary, one module per topic
//! (one link of the bevy stack instead of one per file).

mod common;

mod bad_input;
mod chain;
mod clock;
mod conditional;
mod determinism;
mod divergence;
mod empty_and_free;
mod fusion;
mod gravity;
mod integrators;
mod long_run;
mod macro_links;
mod momentum;
mod obstacles;
mod oscillator;
mod parameters;
mod properties;
mod report;
mod rupture;
mod sleeping;
mod slow_divergence;
mod snapshot;
mod stage_times;
mod stages;
mod topology;
mod two_worlds;
