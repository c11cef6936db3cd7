//! `Gravity`, the first macro-link: a resource whose presence makes every mobile PMat of its
//! groups feel its weight `m g`.

use bevy::prelude::*;
use mass_spring_core::model::ALL_GROUPS;

use crate::dimension::PhysicsVector;

#[cfg(doc)]
use crate::pmat::MacroLinkGroups;

/// Uniform gravity as a macro-link: the force `m g` on each mobile PMat whose
/// [`MacroLinkGroups`] meet `groups` (all of them by default). Insert the resource to switch it
/// on, remove it to switch it off: while absent, an isolated particle feels nothing. Its weight
/// is put in the force accumulators by the `ClearForces` stage, in the same pass that clears
/// them (with [`Drag`](crate::Drag) and the [`Ground`](crate::Ground)).
///
/// ```
/// # use bevy::prelude::*;
/// # use bevy_mass_spring_physics::prelude::*;
/// let everywhere = Gravity::new(Vec3::NEG_Y * 9.81);
/// // Only on the PMats of group 1 (MacroLinkGroups(0b1)): the others float.
/// let some = Gravity::new(Vec3::NEG_Y * 9.81).with_groups(0b1);
/// ```
#[derive(Resource, Reflect, Clone, Copy, Debug, PartialEq)]
#[reflect(Resource, Debug)]
pub struct Gravity<V: PhysicsVector> {
    /// `g`, m/s².
    pub acceleration: V,
    /// Groups it acts on.
    pub groups: u32,
}

impl<V: PhysicsVector> Gravity<V> {
    /// Gravity `g` on every mobile PMat.
    pub fn new(acceleration: V) -> Self {
        Gravity {
            acceleration,
            groups: ALL_GROUPS,
        }
    }

    /// The same gravity on the PMats of `groups` only.
    pub fn with_groups(mut self, groups: u32) -> Self {
        self.groups = groups;
        self
    }
}
