//! The transport-and-reaction fractional step (MODEL.md section 7) that both drivers
//! take: the coupled column ([`crate::drivers::coupled`]) between its mechanical solves,
//! and the transport-only runs of A7 and A8 ([`crate::drivers::transport_only`]). One
//! step of length `h` is Lie splitting:
//!
//! 1. transport (P9) over `h` with the conductances of the current state (subcycled
//!    when the policy says so);
//! 2. the reaction (P11) over `h` with the rate frozen at the new `w` and the current
//!    `c` (`c <- c exp(-r(c, w) h)`, [`crate::physics::reaction`]); values of `c` below
//!    the smallest normal double (2.2e-308) are then set to 0: `c = exp(-K t)` underflows
//!    after about 32 yr of wetting at K = 22/yr, subnormal arithmetic is about two orders
//!    of magnitude slower (the nominal A8 run took 11 s instead of 2 s), and the change
//!    of `c` is below 2.2e-308;
//! 3. with [`Conductances::EveryStep`], the conductances from the new `c` (P10).
//!
//! When the conductances follow `c` is the one difference between the drivers, and it
//! is explicit: the column refreshes them at each mechanical solve, together with the
//! bond properties (MODEL.md section 7, step (2)), so [`Conductances::AtSolve`]; a
//! transport-only run has no solve, so a D that depends on c is refreshed every step.

use crate::discretization::body::Body;
use crate::error::Result;
use crate::physics::reaction::Reaction;
use crate::physics::reaction_laws::ReactionLaw;
use crate::physics::transport::Transport;

/// When the transport's conductances are recomputed from the solid state c.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Conductances {
    /// Only when the caller says so ([`ReactiveTransport::refresh_conductances`]): the
    /// coupled driver does at each mechanical solve.
    AtSolve,
    /// After every step's reaction (when D depends on c and no solve follows).
    EveryStep,
}

/// What one [`ReactiveTransport::step`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepReport {
    /// Whether any point reacted by the law's own trigger, on the state after transport.
    pub reacted: bool,
    /// Transport substeps taken in this step (1 unless subcycling).
    pub substeps: usize,
}

/// Transport with an optional reaction, advanced by the fractional step.
#[derive(Clone, Debug)]
pub struct ReactiveTransport<R: ReactionLaw> {
    pub transport: Transport,
    /// The reaction (None: water diffusion only).
    pub reaction: Option<Reaction<R>>,
    conductances: Conductances,
}

impl<R: ReactionLaw> ReactiveTransport<R> {
    pub fn new(transport: Transport, reaction: Option<Reaction<R>>, conductances: Conductances) -> Self {
        ReactiveTransport {
            transport,
            reaction,
            conductances,
        }
    }

    /// One fractional step of length `h` on the solid state `c` (module docs). An error
    /// of the transport (a step above the stable bound) leaves `c` unchanged.
    pub fn step(&mut self, body: &Body, h: f64, c: &mut [f64]) -> Result<StepReport> {
        let r = self.transport.advance(h, 1)?;
        let mut reacted = false;
        if let Some(re) = &self.reaction {
            reacted = re.any_reacting(self.transport.w(), c);
            re.advance(h, self.transport.w(), c)?;
            flush_subnormal(c);
            if self.conductances == Conductances::EveryStep {
                self.transport.update_properties(body, c)?;
            }
        }
        Ok(StepReport {
            reacted,
            substeps: r.substeps_per_step,
        })
    }

    /// Recomputes the conductances from `c` (P10).
    pub fn refresh_conductances(&mut self, body: &Body, c: &[f64]) -> Result<()> {
        self.transport.update_properties(body, c)
    }
}

/// Sets values below the smallest normal double to 0.
fn flush_subnormal(c: &mut [f64]) {
    for v in c.iter_mut() {
        if v.abs() < f64::MIN_POSITIVE {
            *v = 0.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subnormal_values_become_zero_and_normal_ones_stay() {
        let mut c = vec![1.0, f64::MIN_POSITIVE, f64::MIN_POSITIVE / 2.0, 5e-324, 0.0, 0.25];
        flush_subnormal(&mut c);
        assert_eq!(c, vec![1.0, f64::MIN_POSITIVE, 0.0, 0.0, 0.0, 0.25]);
    }
}
