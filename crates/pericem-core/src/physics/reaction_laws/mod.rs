//! Reaction laws: the local rate `r(c, w) >= 0` [1/yr] of `dc/dt = -r c` and the law's
//! own trigger. A new law is a new file here implementing [`ReactionLaw`] and
//! [`FromMaterial`], plus its name in [`ReactionLawName`] and one arm in
//! [`ReactionLawName::with`]; the integrator ([`crate::physics::reaction::Reaction`]) and
//! the drivers take any law, so they need no change.

mod step_trigger;

pub use step_trigger::StepTrigger;

use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::physics::properties::Material;

/// A local reaction law: the first-order rate coefficient `r(c, w) >= 0` [1/yr] with
/// `dc/dt = -r(c, w) c`.
pub trait ReactionLaw {
    fn rate(&self, c: f64, w: f64) -> f64;

    /// Whether a point in state (c, w) reacts now: the coupled driver asks this to
    /// decide whether a half cycle changed the solid, and so whether the next
    /// equilibrium solve may be skipped. The default is a positive rate on solid that
    /// is left; a law with a trigger of its own says so here, so the driver never
    /// skips a solve the law needs.
    #[inline]
    fn reacting(&self, c: f64, w: f64) -> bool {
        c > 0.0 && self.rate(c, w) > 0.0
    }
}

impl<T: ReactionLaw + ?Sized> ReactionLaw for Box<T> {
    #[inline]
    fn rate(&self, c: f64, w: f64) -> f64 {
        (**self).rate(c, w)
    }

    #[inline]
    fn reacting(&self, c: f64, w: f64) -> bool {
        (**self).reacting(c, w)
    }
}

impl<T: ReactionLaw + ?Sized> ReactionLaw for &T {
    #[inline]
    fn rate(&self, c: f64, w: f64) -> f64 {
        (**self).rate(c, w)
    }

    #[inline]
    fn reacting(&self, c: f64, w: f64) -> bool {
        (**self).reacting(c, w)
    }
}

/// A reaction law a specification can name and build from its material.
pub trait FromMaterial: ReactionLaw + Sized + 'static {
    fn from_material(material: &Material) -> Result<Self>;
}

/// The reaction laws a specification can name (the transport's `"reaction_law"`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReactionLawName {
    /// The published law (P11): K(c) where w >= 1/2.
    #[default]
    StepTrigger,
}

/// Code generic over the reaction law, to be run with the law a specification names.
pub trait WithReactionLaw {
    type Output;
    fn call<R: FromMaterial>(self) -> Self::Output;
}

impl ReactionLawName {
    /// Runs `code` with the named law's type: the one place a name becomes a type.
    pub fn with<V: WithReactionLaw>(self, code: V) -> V::Output {
        match self {
            ReactionLawName::StepTrigger => code.call::<StepTrigger>(),
        }
    }
}
