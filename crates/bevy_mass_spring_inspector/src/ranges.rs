//! How far each slider may go while the world stays stable: the highest mode's `Ka`
//! (`h² λ_max(M⁻¹K)`, by Lanczos iteration — the predictor's report may hold only its
//! Gershgorin bound) against the `Ka` at which the scheme loses it at its `Za` (`limit`).
//!
//! On models past [`LANCZOS_LINKS`] the highest mode is the predictor's report's, which may be
//! only its bound: the ranges are then safe but may be low.
//!
//! - A family's `Ka` scaled by `s ≥ 1` scales `λ_max` by at most `s` (the other families'
//!   stiffness stays, and is positive): `Ka ≤ ka · limit / Ka_max` is stable for sure — exact
//!   when that family makes the highest mode alone.
//! - `Fe` and the substeps scale every `Ka` by `1/(Fe · substeps)²`: stable for
//!   `Fe · substeps ≥ (Fe · substeps)_now · sqrt(Ka_max / limit)` — approximate, since `Za`
//!   (`∝ h`) moves the limit a little.

use bevy::prelude::*;
use bevy_mass_spring_physics::{MassSpringClock, MassSpringSolver, PhysicsVector};
use bevy_mass_spring_render::{LinkFamily, link_families};
use mass_spring_core::Integrator;
use mass_spring_core::stability::{highest_modes, ka_limit};

/// Links past which the ranges come from the predictor's report (its Gershgorin bound when
/// that was stable) rather than from a Lanczos estimate of their own: 20,000 links take about
/// 30 ms to estimate.
pub const LANCZOS_LINKS: usize = 20_000;

/// The sliders' stable ranges.
#[derive(Clone, Debug, PartialEq)]
pub struct StableRanges {
    /// The lowest stable `Fe` at the present substeps (≈).
    pub fe_min: f32,
    /// The fewest stable substeps at the present `Fe` (≈).
    pub substeps_min: u32,
    /// Per family, the largest `Ka` proven stable with the others unchanged.
    pub ka_max: Vec<f32>,
}

/// The ranges for a world whose highest mode is at `highest_ka` and lost at `limit`, at `fe`
/// with `substeps`, and its `families`.
pub fn stable_ranges(
    highest_ka: f32,
    limit: f32,
    fe: f32,
    substeps: u32,
    families: &[LinkFamily],
) -> StableRanges {
    // Nothing stiff (or no limit): any step is stable.
    if !(highest_ka > 0.0 && limit > 0.0 && limit.is_finite()) {
        return StableRanges {
            fe_min: 0.0,
            substeps_min: 1,
            ka_max: families.iter().map(|_| f32::INFINITY).collect(),
        };
    }
    let ratio = (highest_ka / limit).sqrt();
    StableRanges {
        fe_min: fe * ratio,
        substeps_min: ((substeps as f32 * ratio).ceil() as u32).max(1),
        ka_max: families.iter().map(|f| f.ka * limit / highest_ka).collect(),
    }
}

/// The world's highest mode and its families, refreshed when the model, `h` or the scheme
/// change (a resource the panel reads).
#[derive(Resource)]
pub struct HighestMode<V: PhysicsVector> {
    /// `(rebuilds, revision, h, integrator)` it was computed for.
    key: Option<(u64, u64, u32, Integrator)>,
    /// `h² λ_max(M⁻¹K)`.
    pub ka: f32,
    /// `h λ_max(M⁻¹D)`.
    pub za: f32,
    /// The `Ka` at which the scheme loses the mode, at `za`.
    pub limit: f32,
    /// The families, the largest first.
    pub families: Vec<LinkFamily>,
    /// The sliders' stable ranges.
    pub ranges: StableRanges,
    marker: core::marker::PhantomData<fn() -> V>,
}

impl<V: PhysicsVector> Default for HighestMode<V> {
    fn default() -> Self {
        HighestMode {
            key: None,
            ka: 0.0,
            za: 0.0,
            limit: f32::INFINITY,
            families: Vec::new(),
            ranges: StableRanges {
                fe_min: 0.0,
                substeps_min: 1,
                ka_max: Vec::new(),
            },
            marker: core::marker::PhantomData,
        }
    }
}

pub(crate) fn refresh_highest_mode<V: PhysicsVector>(
    solver: Res<MassSpringSolver<V>>,
    clock: Res<MassSpringClock>,
    mut mode: ResMut<HighestMode<V>>,
) {
    let key = (
        solver.rebuilds(),
        solver.revision(),
        solver.h().to_bits(),
        solver.integrator(),
    );
    if mode.key == Some(key) {
        return;
    }
    // Lanczos costs ≈ 280 steps of the model (`benches/step.rs`): on big models the panel
    // takes the predictor's own bound instead (safe, perhaps low) rather than stall a frame.
    let (ka, za) = match solver.stability() {
        Some(r) if solver.model().links.len() > LANCZOS_LINKS => {
            (r.highest_mode_ka, r.highest_mode_za)
        }
        _ => highest_modes(solver.model(), solver.h(), solver.contact_springs()),
    };
    let limit = ka_limit(solver.integrator(), za);
    let families = link_families(solver.model(), solver.h());
    let ranges = stable_ranges(ka, limit, clock.sample_rate, solver.substeps(), &families);
    *mode = HighestMode {
        key: Some(key),
        ka,
        za,
        limit,
        families,
        ranges,
        marker: core::marker::PhantomData,
    };
}
