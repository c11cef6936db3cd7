//! Macro-links: one link acting on many masses at once (the seed's recommended way to apply
//! gravity, rather than wiring it into the integrator: an isolated particle feels nothing unless a
//! macro-link acts on it).

mod gravity;

pub use gravity::apply_gravity;
