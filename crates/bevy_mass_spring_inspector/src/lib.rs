//! Tune a world live: an egui panel (feature `inspector` of the facade; bevy_egui 0.42, the
//! release for bevy 0.19) with sliders for `Fe`, the integrator, the substeps, `Ka` and `Za`
//! of each link family and each macro-link resource; the stability predictor's verdict as the
//! sliders move, with each slider's stable range; plots of the energy (total, kinetic,
//! potential) over the last seconds, of a listened mass's spectrum, and a histogram of the
//! links' strains.
//!
//! The panel only writes [`InspectorEdit`] messages; [`apply_edits`] carries them out, and the
//! recorders fill [`EnergyHistory`] and [`ListenedMass`] — all of it in
//! [`MassSpringInspectorCorePlugin`], which needs no window, so tests drive it headless.

mod edit;
mod history;
mod panel;
mod ranges;
mod strain;

use core::marker::PhantomData;

use bevy::prelude::*;
use bevy_egui::{EguiPlugin, EguiPrimaryContextPass};
use bevy_mass_spring_physics::{MassSpringSchedule, MassSpringSystems, PhysicsVector};

pub use edit::{Change, InspectorEdit, MacroLinks, MacroParam, apply_edits, macro_value};
pub use history::{EnergyHistory, EnergySample, LISTENED_SAMPLES, ListenedMass};
pub use panel::InspectorPanel;
pub use ranges::{HighestMode, LANCZOS_LINKS, StableRanges, stable_ranges};
pub use strain::StrainHistogram;

/// The inspector's edits and recorders for the world of dimension `V`, without the panel.
pub struct MassSpringInspectorCorePlugin<V: PhysicsVector>(PhantomData<fn() -> V>);

impl<V: PhysicsVector> Default for MassSpringInspectorCorePlugin<V> {
    fn default() -> Self {
        MassSpringInspectorCorePlugin(PhantomData)
    }
}

impl<V: PhysicsVector> Plugin for MassSpringInspectorCorePlugin<V> {
    fn build(&self, app: &mut App) {
        app.add_message::<InspectorEdit<V>>()
            .init_resource::<EnergyHistory<V>>()
            .init_resource::<ListenedMass<V>>()
            .init_resource::<HighestMode<V>>()
            .add_systems(
                MassSpringSchedule,
                history::record_listened::<V>
                    .after(MassSpringSystems::Substeps)
                    .before(MassSpringSystems::Writeback),
            )
            .add_systems(
                Update,
                (
                    apply_edits::<V>,
                    history::record_energy::<V>,
                    ranges::refresh_highest_mode::<V>,
                )
                    .chain(),
            );
    }
}

/// The panel (in an egui window at the top right; `F2` hides it) and the core plugin, for the
/// world of dimension `V`.
pub struct MassSpringInspectorPlugin<V: PhysicsVector>(PhantomData<fn() -> V>);

impl<V: PhysicsVector> Default for MassSpringInspectorPlugin<V> {
    fn default() -> Self {
        MassSpringInspectorPlugin(PhantomData)
    }
}

impl<V: PhysicsVector> Plugin for MassSpringInspectorPlugin<V> {
    fn build(&self, app: &mut App) {
        if !app.is_plugin_added::<EguiPlugin>() {
            app.add_plugins(EguiPlugin::default());
        }
        app.add_plugins(MassSpringInspectorCorePlugin::<V>::default())
            .init_resource::<InspectorPanel>()
            .add_systems(Update, panel::toggle)
            .add_systems(EguiPrimaryContextPass, panel::panel::<V>);
    }
}
