//! Reaction laws: the local rate `r(c, w) >= 0` [1/yr] of `dc/dt = -r c` and the law's
//! own trigger. A new law is a new file here implementing [`ReactionLaw`]; the driver
//! ([`crate::physics::reaction::Reaction`]) integrates any law, so it needs no change.

mod step_trigger;

pub use step_trigger::StepTrigger;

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
