//! What the panel changes, as messages: the panel writes an [`InspectorEdit`] when a slider
//! moves, and [`apply_edits`] carries it out — the same system whether the edit came from the
//! panel or from a test. Link families are edited through their `Link` components (each
//! parameter scaled in the unit it was given in), so the solver re-compiles them and re-runs
//! the stability predictor at the next step, as for any game edit.

use core::marker::PhantomData;

use bevy::prelude::*;
use bevy_mass_spring_physics::{
    Contacts, Drag, Gravity, Ground, Integrator, Link, MassSpringClock, MassSpringSolver,
    PhysicsVector, Wind,
};
use bevy_mass_spring_render::{DragHandle, LinkFamily, link_family_key};
use mass_spring_core::Vector;

/// One scalar of a macro-link resource.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MacroParam {
    /// `|g|`, m/s² (its direction kept).
    GravityMagnitude,
    /// `Drag::coefficient`, N·s/m.
    DragCoefficient,
    /// `Ground::stiffness`, N/m.
    GroundStiffness,
    /// `Ground::damping`, N·s/m.
    GroundDamping,
    /// `Ground::friction`, μ.
    GroundFriction,
    /// `Contacts::stiffness`, N/m.
    ContactsStiffness,
    /// `Contacts::damping`, N·s/m.
    ContactsDamping,
    /// `|Wind::velocity|`, m/s (its direction kept).
    WindSpeed,
    /// `Wind::coefficient`.
    WindCoefficient,
}

impl MacroParam {
    /// Every parameter, in the panel's order.
    pub const ALL: [MacroParam; 9] = [
        MacroParam::GravityMagnitude,
        MacroParam::DragCoefficient,
        MacroParam::GroundStiffness,
        MacroParam::GroundDamping,
        MacroParam::GroundFriction,
        MacroParam::ContactsStiffness,
        MacroParam::ContactsDamping,
        MacroParam::WindSpeed,
        MacroParam::WindCoefficient,
    ];

    /// The slider's label, with its unit.
    pub fn label(self) -> &'static str {
        match self {
            MacroParam::GravityMagnitude => "gravity |g| (m/s²)",
            MacroParam::DragCoefficient => "drag c (N·s/m)",
            MacroParam::GroundStiffness => "ground k (N/m)",
            MacroParam::GroundDamping => "ground z (N·s/m)",
            MacroParam::GroundFriction => "ground friction μ",
            MacroParam::ContactsStiffness => "contacts k (N/m)",
            MacroParam::ContactsDamping => "contacts z (N·s/m)",
            MacroParam::WindSpeed => "wind |v| (m/s)",
            MacroParam::WindCoefficient => "wind coefficient",
        }
    }
}

/// A change the panel (or a test) asks of a world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Change {
    /// The clock's `Fe`, Hz (and its per-frame budget, a tenth of a second).
    SampleRate(f32),
    /// The integration scheme.
    Integrator(Integrator),
    /// Steps of the world per clock step.
    Substeps(u32),
    /// Sets `Ka` of every link of a family (as it was when the panel read it).
    FamilyKa {
        /// The family, as read.
        family: LinkFamily,
        /// Its new `Ka`.
        ka: f32,
    },
    /// Sets `Za` of every link of a family.
    FamilyZa {
        /// The family, as read.
        family: LinkFamily,
        /// Its new `Za`.
        za: f32,
    },
    /// Sets one scalar of a macro-link resource (nothing if the resource is absent).
    Macro(MacroParam, f32),
}

/// A [`Change`] for the world of dimension `V` (a message).
#[derive(Message, Clone, Copy, Debug, PartialEq)]
pub struct InspectorEdit<V: PhysicsVector> {
    /// What changes.
    pub change: Change,
    marker: PhantomData<fn() -> V>,
}

impl<V: PhysicsVector> InspectorEdit<V> {
    /// Asks `change` of the world of dimension `V`.
    pub fn new(change: Change) -> Self {
        InspectorEdit {
            change,
            marker: PhantomData,
        }
    }
}

/// A macro-link parameter's value now, `None` if its resource is absent.
pub fn macro_value<V: PhysicsVector>(world: &MacroLinks<V>, param: MacroParam) -> Option<f32> {
    match param {
        MacroParam::GravityMagnitude => world.gravity.map(|g| g.acceleration.length()),
        MacroParam::DragCoefficient => world.drag.map(|d| d.coefficient),
        MacroParam::GroundStiffness => world.ground.map(|g| g.stiffness),
        MacroParam::GroundDamping => world.ground.map(|g| g.damping),
        MacroParam::GroundFriction => world.ground.map(|g| g.friction),
        MacroParam::ContactsStiffness => world.contacts.map(|c| c.stiffness),
        MacroParam::ContactsDamping => world.contacts.map(|c| c.damping),
        MacroParam::WindSpeed => world.wind.map(|w| w.velocity.length()),
        MacroParam::WindCoefficient => world.wind.map(|w| w.coefficient),
    }
}

/// The macro-link resources the panel reads.
pub struct MacroLinks<'a, V: PhysicsVector> {
    /// Gravity, if present.
    pub gravity: Option<&'a Gravity<V>>,
    /// Drag, if present.
    pub drag: Option<&'a Drag>,
    /// Ground, if present.
    pub ground: Option<&'a Ground<V>>,
    /// Contacts, if present.
    pub contacts: Option<&'a Contacts>,
    /// Wind, if present.
    pub wind: Option<&'a Wind<V>>,
}

/// `v` rescaled to length `length` (unchanged if it is zero: no direction to keep).
fn with_length<V: Vector>(v: V, length: f32) -> V {
    let l = v.length();
    if l > 0.0 { v * (length / l) } else { v }
}

/// Carries out the edits of this frame.
pub fn apply_edits<V: PhysicsVector>(
    mut edits: MessageReader<InspectorEdit<V>>,
    mut clock: ResMut<MassSpringClock>,
    mut solver: ResMut<MassSpringSolver<V>>,
    mut links: Query<&mut Link, Without<DragHandle>>,
    mut macros: MacroLinksMut<V>,
) {
    for edit in edits.read() {
        // A finite, positive value or nothing: a slider never passes NaN on.
        let ok = |v: f32| v.is_finite() && v >= 0.0;
        match edit.change {
            Change::SampleRate(fe) if ok(fe) && fe > 0.0 => {
                clock.sample_rate = fe;
                clock.max_steps_per_frame = (fe / 10.0).ceil().max(1.0) as u32;
            }
            Change::Integrator(i) => solver.set_integrator(i),
            Change::Substeps(n) => solver.set_substeps(n.clamp(1, 64)),
            Change::FamilyKa { family, ka } if ok(ka) && family.ka > 0.0 => {
                scale_family(&solver, &mut links, family, ka / family.ka, 1.0);
            }
            Change::FamilyZa { family, za } if ok(za) && family.za > 0.0 => {
                scale_family(&solver, &mut links, family, 1.0, za / family.za);
            }
            Change::Macro(param, v) if ok(v) => set_macro(&mut macros, param, v),
            // Out of range: ignored.
            _ => {}
        }
    }
}

/// The macro-link resources `apply_edits` may change.
type MacroLinksMut<'w, V> = (
    Option<ResMut<'w, Gravity<V>>>,
    Option<ResMut<'w, Drag>>,
    Option<ResMut<'w, Ground<V>>>,
    Option<ResMut<'w, Contacts>>,
    Option<ResMut<'w, Wind<V>>>,
);

/// Sets `param` to `v` in its resource, if that resource is present.
fn set_macro<V: PhysicsVector>(macros: &mut MacroLinksMut<V>, param: MacroParam, v: f32) {
    let (gravity, drag, ground, contacts, wind) = macros;
    // The vectors keep their direction; the scalars are set.
    let scalar = match param {
        MacroParam::GravityMagnitude => {
            if let Some(g) = gravity {
                g.acceleration = with_length(g.acceleration, v);
            }
            return;
        }
        MacroParam::WindSpeed => {
            if let Some(w) = wind {
                w.velocity = with_length(w.velocity, v);
            }
            return;
        }
        MacroParam::DragCoefficient => drag.as_mut().map(|d| &mut d.coefficient),
        MacroParam::GroundStiffness => ground.as_mut().map(|g| &mut g.stiffness),
        MacroParam::GroundDamping => ground.as_mut().map(|g| &mut g.damping),
        MacroParam::GroundFriction => ground.as_mut().map(|g| &mut g.friction),
        MacroParam::ContactsStiffness => contacts.as_mut().map(|c| &mut c.stiffness),
        MacroParam::ContactsDamping => contacts.as_mut().map(|c| &mut c.damping),
        MacroParam::WindCoefficient => wind.as_mut().map(|w| &mut w.coefficient),
    };
    if let Some(slot) = scalar {
        *slot = v;
    }
}

/// Scales the stiffness and damping of every link of `family` (its links as the solver has
/// compiled them).
fn scale_family<V: PhysicsVector>(
    solver: &MassSpringSolver<V>,
    links: &mut Query<&mut Link, Without<DragHandle>>,
    family: LinkFamily,
    stiffness: f32,
    damping: f32,
) {
    let model = solver.model();
    let h = solver.h();
    for l in 0..model.links.len() {
        if link_family_key(model, h, l) != Some((family.ka, family.za)) {
            continue;
        }
        let Some(mut link) = solver.link_entity(l).and_then(|e| links.get_mut(e).ok()) else {
            continue;
        };
        link.stiffness = link.stiffness.map(|k| k.scaled(stiffness));
        link.damping = link.damping.map(|z| z.scaled(damping));
    }
}
