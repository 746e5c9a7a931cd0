//! Portlandite dissolution, (P11) of MODEL.md section 6, and fracture-driven infiltration.
//!
//! ```text
//! dc_I/dt = -K(c_I) * H(w_I - 1/2) * c_I                              (P11)
//! ```
//!
//! Decisions (documented):
//! - The trigger is a hard step with `H(0) = 1`: a point reacts when `w >= 1/2`
//!   (the reacting set `{w >= 1/2}` is closed). A point exactly on the diffusion front
//!   therefore reacts; this is what keeps the reaction front (`c = 1/2`) on the
//!   diffusion front (`w = 1/2`) rather than one lattice step behind it.
//! - Time integration: over a step `dt`, the rate `r = K(c) H(w - 1/2)` is frozen at its
//!   value at the step start and (P11) is integrated exactly for that frozen rate,
//!   `c <- c exp(-r dt)`. This keeps `c` in `(0, 1]` for every `dt` (no stability limit,
//!   no undershoot below 0) and is exact when `K` does not depend on `c` (`dK = 0`). With
//!   `K(c) = K1 + dK (1 - c)` the frozen rate lags the true one (K grows as c falls), a
//!   local error of `(dt^2/2) dK K c^2` per step, so the scheme is first order in `dt`:
//!   it overestimates `c` by `O(dt)` (integration test: error ratio near 2 on halving
//!   `dt`). The trigger is frozen too: `w` is whatever the transport step left.
//! - A reaction law is anything implementing [`ReactionLaw`]: the rate coefficient
//!   `r(c, w) >= 0` of `dc/dt = -r c`. The driver [`Reaction`] integrates any law with the
//!   frozen-rate exponential, so a new law needs no driver change.
//! - Points flagged non-reacting ([`Reaction::set_non_reacting`], the column's flaw: water,
//!   not paste) keep their `c`.

use crate::error::{input_err, Result};
use crate::physics::reaction_laws::{ReactionLaw, StepTrigger};

#[derive(Clone, Debug)]
pub struct Reaction<L: ReactionLaw = StepTrigger> {
    law: L,
    reacts: Vec<bool>,
}

impl<L: ReactionLaw> Reaction<L> {
    /// Every one of the `n_points` points reacts.
    pub fn new(law: L, n_points: usize) -> Reaction<L> {
        Reaction {
            law,
            reacts: vec![true; n_points],
        }
    }

    pub fn law(&self) -> &L {
        &self.law
    }

    pub fn n_points(&self) -> usize {
        self.reacts.len()
    }

    /// Point `p` never reacts (e.g. the column's flaw).
    pub fn set_non_reacting(&mut self, p: usize) -> Result<()> {
        if p >= self.reacts.len() {
            return input_err(
                "point",
                format!("{p} is not a point of the body ({} points)", self.reacts.len()),
            );
        }
        self.reacts[p] = false;
        Ok(())
    }

    pub fn reacts(&self, p: usize) -> bool {
        self.reacts[p]
    }

    /// Whether any reacting point reacts in the state (`w`, `c`), by the law's own
    /// trigger ([`ReactionLaw::reacting`]).
    pub fn any_reacting(&self, w: &[f64], c: &[f64]) -> bool {
        self.reacts
            .iter()
            .zip(w)
            .zip(c)
            .any(|((&on, &wi), &ci)| on && self.law.reacting(ci, wi))
    }

    /// Whether any reacting point with solid left has a wet share `chi > 0` (the cell
    /// trigger's counterpart of [`Reaction::any_reacting`]).
    pub fn any_reacting_fractions(&self, chi: &[f64], c: &[f64]) -> bool {
        self.reacts
            .iter()
            .zip(chi)
            .zip(c)
            .any(|((&on, &x), &ci)| on && x > 0.0 && ci > 0.0)
    }

    /// Advances (P11) with the cell trigger (`cell_trigger.rs`): at every reacting point
    /// `c <- c exp(-r(c, 1) chi dt)`, the law's rate on wet paste times the wet share
    /// `chi` of the point's cell, frozen at the step start. For the published law,
    /// r(c, 1) = K(c). Checks as [`Reaction::advance`].
    pub fn advance_fractions(&self, dt: f64, chi: &[f64], c: &mut [f64]) -> Result<()> {
        if !(dt.is_finite() && dt >= 0.0) {
            return input_err("dt", format!("must be a finite step >= 0 yr, got {dt}"));
        }
        let n = self.reacts.len();
        if chi.len() != n || c.len() != n {
            return input_err(
                "c",
                format!("chi has {} and c {} values for {} points", chi.len(), c.len(), n),
            );
        }
        let mut ok = true;
        for ((&ci, &x), &on) in c.iter().zip(chi).zip(&self.reacts) {
            if on {
                let r = self.law.rate(ci, 1.0) * x;
                ok &= r >= 0.0 && r.is_finite();
            }
        }
        if !ok {
            return input_err("reaction.rate", "the law returned a negative or non-finite rate");
        }
        for ((ci, &x), &on) in c.iter_mut().zip(chi).zip(&self.reacts) {
            if on && x > 0.0 {
                let r = self.law.rate(*ci, 1.0) * x;
                if r > 0.0 {
                    *ci *= (-r * dt).exp();
                }
            }
        }
        Ok(())
    }

    /// Advances (P11) by `dt` at every reacting point with the rate frozen at the step
    /// start: `c <- c exp(-r(c, w) dt)`. A negative or non-finite rate is an error
    /// naming `reaction.rate`, and `c` is left unchanged.
    pub fn advance(&self, dt: f64, w: &[f64], c: &mut [f64]) -> Result<()> {
        if !(dt.is_finite() && dt >= 0.0) {
            return input_err("dt", format!("must be a finite step >= 0 yr, got {dt}"));
        }
        let n = self.reacts.len();
        if w.len() != n || c.len() != n {
            return input_err(
                "c",
                format!("w has {} and c {} values for {} points", w.len(), c.len(), n),
            );
        }
        // validate first so that a bad rate leaves c untouched
        let mut ok = true;
        for ((&ci, &wi), &on) in c.iter().zip(w).zip(&self.reacts) {
            if on {
                let r = self.law.rate(ci, wi);
                ok &= r >= 0.0 && r.is_finite();
            }
        }
        if !ok {
            return input_err("reaction.rate", "the law returned a negative or non-finite rate");
        }
        for ((ci, &wi), &on) in c.iter_mut().zip(w).zip(&self.reacts) {
            if on {
                let r = self.law.rate(*ci, wi);
                if r > 0.0 {
                    *ci *= (-r * dt).exp();
                }
            }
        }
        Ok(())
    }
}

/// Fracture-driven infiltration (MODEL.md section 6): the points whose damage has reached
/// `damage`, i.e. that have lost at least that share of their initial bonds,
/// `intact <= (1 - damage) initial`, in increasing order. The published rule is
/// `damage = 1/2` (exactly `2 intact <= initial`: scaling by 1/2 is exact in f64).
/// The bonds are counted with their quadrature fractions (`Bonds::fraction`; under point
/// quadrature the sums are the bond counts, exact in f64). The caller holds them at
/// `w = 1`. Points with no initial bond (e.g. the column's flaw, which has no mechanical
/// bond) never qualify: they have lost nothing. Holding a point twice is harmless, so
/// the caller may pass every point.
///
/// Why the threshold is a parameter: next to a straight crack (every bond across a line
/// broken) the continuum damage at distance d is (theta - sin theta cos theta) / pi with
/// cos theta = d / h, which is 1/2 only on the line itself. The published threshold sits
/// on that maximum, so whether a clean crack exposes any point is decided by the
/// lattice; below 1/2 the exposed set is a band |d| < d*(damage) h around the crack,
/// a material width (`tests/infiltration_band.rs`).
pub fn exposed_points(intact: &[f64], initial: &[f64], damage: f64) -> Result<Vec<u32>> {
    if intact.len() != initial.len() {
        return input_err(
            "intact",
            format!("has {} values, initial has {}", intact.len(), initial.len()),
        );
    }
    if !(damage > 0.0 && damage <= 1.0) {
        return input_err(
            "transport.infiltration_damage",
            format!("must be in (0, 1], got {damage}"),
        );
    }
    // the sums add the same fractions in the same bond order, so intact <= initial
    // holds exactly wherever no bond is repaired (none is)
    if intact.iter().zip(initial).any(|(a, b)| a > b) {
        return input_err("intact", "exceeds the initial bond count at some point");
    }
    let keep = 1.0 - damage;
    Ok(intact
        .iter()
        .zip(initial)
        .enumerate()
        .filter(|(_, (&a, &b))| b > 0.0 && a <= keep * b)
        .map(|(p, _)| p as u32)
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::properties::Linear;

    /// A law with another trigger: reacts only from w = 0.8 on, at a constant rate.
    struct LateTrigger;

    impl ReactionLaw for LateTrigger {
        fn rate(&self, _c: f64, w: f64) -> f64 {
            if w >= 0.8 {
                3.0
            } else {
                0.0
            }
        }
    }

    #[test]
    fn the_driver_asks_the_law_whether_a_point_reacts() {
        // the step trigger of (P11): wet solid reacts, even where K(c) = 0
        let step = Reaction::new(
            StepTrigger::new(Linear {
                pristine: 0.0,
                change: 0.0,
            }),
            3,
        );
        assert!(step.any_reacting(&[0.0, 0.5, 0.0], &[1.0, 1.0, 1.0]));
        assert!(!step.any_reacting(&[0.0, 0.49, 1.0], &[1.0, 1.0, 0.0]));
        // another law's trigger: w = 0.6 does not react, w = 0.8 does (the default rule)
        let mut late = Reaction::new(LateTrigger, 2);
        assert!(!late.any_reacting(&[0.6, 0.6], &[1.0, 1.0]));
        assert!(late.any_reacting(&[0.6, 0.8], &[1.0, 1.0]));
        assert!(!late.any_reacting(&[0.6, 0.8], &[1.0, 0.0])); // no solid left
        late.set_non_reacting(1).unwrap();
        assert!(!late.any_reacting(&[0.6, 0.8], &[1.0, 1.0])); // a non-reacting point never does
    }

    #[test]
    fn step_trigger_reacts_from_one_half_on() {
        let law = StepTrigger::new(Linear {
            pristine: 22.0,
            change: 31.0,
        });
        assert_eq!(law.rate(1.0, 0.5), 22.0);
        assert_eq!(law.rate(1.0, 0.5 - 1e-12), 0.0);
        assert_eq!(law.rate(0.0, 1.0), 53.0);
        assert_eq!(law.rate(0.5, 0.0), 0.0);
    }

    #[test]
    fn constant_rate_is_integrated_exactly_whatever_the_step() {
        let r = Reaction::new(StepTrigger::new(Linear::constant(22.0)), 3);
        let w = [1.0, 0.2, 0.5];
        let mut c = [1.0, 1.0, 1.0];
        for _ in 0..10 {
            r.advance(0.01, &w, &mut c).unwrap();
        }
        let exact = (-22.0f64 * 0.1).exp();
        assert!((c[0] - exact).abs() < 1e-14);
        assert_eq!(c[1], 1.0); // dry: no reaction
        assert!((c[2] - exact).abs() < 1e-14); // w = 1/2 reacts
        let mut c1 = [1.0; 3];
        r.advance(0.1, &w, &mut c1).unwrap(); // one big step: the same answer
        assert!((c1[0] - exact).abs() < 1e-14);
    }

    #[test]
    fn non_reacting_points_keep_their_state_and_inputs_are_checked() {
        let mut r = Reaction::new(StepTrigger::new(Linear::constant(22.0)), 2);
        r.set_non_reacting(1).unwrap();
        let mut c = [1.0, 0.7];
        r.advance(0.05, &[1.0, 1.0], &mut c).unwrap();
        assert_eq!(c[1], 0.7);
        assert!((c[0] - (-22.0f64 * 0.05).exp()).abs() < 1e-15); // the reacting one: exact exponential
        assert!(r.set_non_reacting(2).is_err());
        assert!(r.advance(0.05, &[1.0], &mut c).is_err());
        assert!(r.advance(f64::NAN, &[1.0, 1.0], &mut c).is_err());
    }

    /// A new law plugs into the unchanged driver; a bad law is refused without damage.
    #[test]
    fn a_new_law_needs_no_driver_change() {
        struct Linear01; // r = w (smooth trigger), independent of c
        impl ReactionLaw for Linear01 {
            fn rate(&self, _c: f64, w: f64) -> f64 {
                w
            }
        }
        let r = Reaction::new(Linear01, 2);
        let mut c = [1.0, 1.0];
        r.advance(2.0, &[0.25, 0.75], &mut c).unwrap();
        assert!((c[0] - (-0.5f64).exp()).abs() < 1e-15);
        assert!((c[1] - (-1.5f64).exp()).abs() < 1e-15);
        let boxed: Reaction<Box<dyn ReactionLaw>> = Reaction::new(Box::new(Linear01), 2);
        let mut c2 = [1.0, 1.0];
        boxed.advance(2.0, &[0.25, 0.75], &mut c2).unwrap();
        assert_eq!(c, c2);
        struct Negative;
        impl ReactionLaw for Negative {
            fn rate(&self, _c: f64, _w: f64) -> f64 {
                -1.0
            }
        }
        let bad = Reaction::new(Negative, 2);
        let mut c3 = [0.5, 0.5];
        assert!(bad.advance(1.0, &[1.0, 1.0], &mut c3).is_err());
        assert_eq!(c3, [0.5, 0.5]);
    }

    #[test]
    fn exposure_at_half_the_initial_bonds() {
        let initial = [20.0, 20.0, 20.0, 13.0, 13.0, 0.0, 7.0];
        let intact = [20.0, 11.0, 10.0, 7.0, 6.0, 0.0, 3.0];
        // 11/20 kept: no; 10/20: exactly half lost: yes; 7/13 kept > half: no; 6/13: yes;
        // no initial bond: never; 3/7: yes
        assert_eq!(exposed_points(&intact, &initial, 0.5).unwrap(), vec![2, 4, 6]);
        assert!(exposed_points(&intact[..2], &initial, 0.5).is_err());
        assert!(exposed_points(&[21.0], &[20.0], 0.5).is_err());
        // fractions: 0.9 + 0.35 initial, 0.6 intact (> half) and 0.35 intact (<= half)
        assert_eq!(exposed_points(&[0.9, 0.35], &[1.25, 1.25], 0.5).unwrap(), vec![1]);
    }

    #[test]
    fn exposure_at_another_damage() {
        let initial = [20.0, 20.0, 20.0, 10.0];
        let intact = [20.0, 15.0, 14.0, 7.0];
        // damage 0.3: kept <= 0.7 initial: 14/20 and 7/10 (exactly 0.7: 0.7 * 20 = 14
        // and 0.7 * 10 = 7 in f64); 15/20 not
        assert_eq!(exposed_points(&intact, &initial, 0.3).unwrap(), vec![2, 3]);
        // damage 1: only points that lost every bond
        assert_eq!(exposed_points(&[0.0, 1.0], &[3.0, 3.0], 1.0).unwrap(), vec![0]);
        for bad in [0.0, -0.1, 1.5, f64::NAN] {
            assert!(exposed_points(&intact, &initial, bad).is_err(), "{bad}");
        }
    }
}
