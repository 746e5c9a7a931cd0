//! The law of (P11) of MODEL.md section 6: a hard step trigger at `w >= 1/2`
//! (`H(0) = 1`, so a point exactly on the diffusion front reacts and the reaction front
//! `c = 1/2` stays on the diffusion front `w = 1/2`).

use super::{FromMaterial, ReactionLaw};
use crate::physics::properties::{Linear, Material};

/// The law of (P11): `r = K(c)` where `w >= threshold` (default 1/2), else 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepTrigger {
    /// K(c) = pristine + change (1 - c) [1/yr].
    pub rate: Linear,
    /// Trigger level of w; reacts when `w >= threshold`.
    pub threshold: f64,
}

impl StepTrigger {
    pub fn new(rate: Linear) -> StepTrigger {
        StepTrigger { rate, threshold: 0.5 }
    }

    pub fn from_material(material: &Material) -> StepTrigger {
        StepTrigger::new(material.reaction_rate)
    }
}

impl ReactionLaw for StepTrigger {
    #[inline]
    fn rate(&self, c: f64, w: f64) -> f64 {
        if w >= self.threshold {
            self.rate.at(c)
        } else {
            0.0
        }
    }

    /// Wet (w at or above the trigger) solid that is left reacts, whatever K(c): the
    /// trigger of (P11) decides, so a zero rate still counts as reacting (the driver
    /// then solves, as it must where K(c) becomes positive later in a study's range).
    #[inline]
    fn reacting(&self, c: f64, w: f64) -> bool {
        w >= self.threshold && c > 0.0
    }
}

impl FromMaterial for StepTrigger {
    fn from_material(material: &Material) -> crate::error::Result<Self> {
        Ok(StepTrigger::from_material(material))
    }
}
