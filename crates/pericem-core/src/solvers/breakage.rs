//! Staged active-set breakage inside one equilibrium solve (MODEL.md section 4).
//!
//! The limits are inflated by g_1 > 1 and reduced geometrically, stage by stage, to 1:
//! g_k = g_1^((n-1-k)/(n-1)). Within a stage: find equilibrium, break the intact,
//! breakable bonds beyond the inflated limit, most strained first (those whose
//! overstrain is within `batch_ratio` of the largest one, so that symmetric ties break
//! together), find equilibrium again, and repeat until no bond exceeds the stage's
//! limit. The solve ends when no intact bond exceeds its true limit (g = 1). Broken
//! bonds never carry force again (mu = 0 is permanent).

use serde::{Deserialize, Serialize};

use crate::discretization::body::Body;
use crate::error::{input_err, Result};
use crate::physics::bond_laws::BondLaw;
use crate::solvers::mechanics::{Mechanics, SolveFailure};
use crate::solvers::soft_mode::SoftMode;

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BreakageSchedule {
    /// Initial inflation g_1 >= 1 of the limits.
    pub initial_inflation: f64,
    /// Number of stages n >= 1 (the last one is g = 1).
    pub stages: usize,
    /// Bonds with overstrain >= batch_ratio * (largest overstrain) break together.
    pub batch_ratio: f64,
    /// Safety cap on break-and-resolve rounds per solve.
    pub max_rounds: usize,
    /// Between breaks, predict the new state by one linearized step (the reused
    /// factorization with an exact low-rank correction for the broken bonds) instead of
    /// a full Newton solve; a full solve is made whenever the prediction shows no bond
    /// beyond the stage's limit, so every stage still ends in a converged equilibrium
    /// with no overstrained bond. Only the order of breakage inside a cascade can differ
    /// (decisions are made on predicted strains).
    pub linear_prediction: bool,
    /// Bonds whose overstrain is within this relative distance of the round's largest are
    /// tied with it and break together, whatever `batch_ratio` says. Newton converges to
    /// a tolerance, not exactly, so mirror-image bonds of a symmetric specimen differ by
    /// about the solver tolerance (and by the elimination order's rounding): without the
    /// tie, `batch_ratio = 1` would break one of them first and make the crack asymmetric.
    pub tie_tolerance: f64,
    /// With `linear_prediction`: iterate each prediction by chord steps on the same
    /// factorization until Newton's convergence test passes
    /// (`Mechanics::predict_to_equilibrium`), so that every break decision is made on an
    /// equilibrium, as on the exact path (`linear_prediction = false`), instead of on a
    /// one-step linearization. A full Newton solve finishes a prediction that does not
    /// converge within `max_prediction_steps`, whose residual falls by less than half in
    /// a step, whose step is refused, or along whose step the tangent is much softer
    /// than the reused factorization (the list is on `predict_to_equilibrium`).
    pub converged_prediction: bool,
    /// Chord steps allowed to a converged prediction (>= 1).
    pub max_prediction_steps: usize,
    /// A converged prediction stops at this fraction of Newton's convergence target
    /// (`rtol` times the force scale), in (0, 1].
    pub prediction_tolerance: f64,
}

impl Default for BreakageSchedule {
    fn default() -> Self {
        BreakageSchedule {
            initial_inflation: 1.5,
            stages: 4,
            batch_ratio: 0.95,
            max_rounds: 20000,
            linear_prediction: true,
            tie_tolerance: 1e-6,
            converged_prediction: false,
            max_prediction_steps: 8,
            prediction_tolerance: 1.0,
        }
    }
}

/// Most break-and-resolve rounds one solve may be allowed (`max_rounds`).
pub const MAX_ROUNDS: usize = 10_000_000;

impl BreakageSchedule {
    /// Checks every field's range (fields `breakage.<name>`); NaN fails every range.
    pub fn validate(&self) -> Result<()> {
        if !(self.initial_inflation >= 1.0 && self.initial_inflation <= 100.0) {
            return input_err(
                "breakage.initial_inflation",
                format!("must be in [1, 100], got {}", self.initial_inflation),
            );
        }
        if !(1..=50).contains(&self.stages) {
            return input_err("breakage.stages", format!("must be in [1, 50], got {}", self.stages));
        }
        if !(self.batch_ratio > 0.0 && self.batch_ratio <= 1.0) {
            return input_err(
                "breakage.batch_ratio",
                format!("must be in (0, 1], got {}", self.batch_ratio),
            );
        }
        if self.max_rounds > MAX_ROUNDS {
            return input_err(
                "breakage.max_rounds",
                format!("must be in [0, {MAX_ROUNDS}], got {}", self.max_rounds),
            );
        }
        if !(self.tie_tolerance >= 0.0 && self.tie_tolerance <= 1e-3) {
            return input_err(
                "breakage.tie_tolerance",
                format!("must be in [0, 1e-3], got {}", self.tie_tolerance),
            );
        }
        if !(1..=100).contains(&self.max_prediction_steps) {
            return input_err(
                "breakage.max_prediction_steps",
                format!("must be in [1, 100], got {}", self.max_prediction_steps),
            );
        }
        if !(self.prediction_tolerance > 0.0 && self.prediction_tolerance <= 1.0) {
            return input_err(
                "breakage.prediction_tolerance",
                format!("must be in (0, 1], got {}", self.prediction_tolerance),
            );
        }
        Ok(())
    }

    pub fn inflation(&self, k: usize) -> f64 {
        if self.stages <= 1 {
            return 1.0;
        }
        self.initial_inflation
            .powf((self.stages - 1 - k) as f64 / (self.stages - 1) as f64)
    }
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct EquilibriumReport {
    pub newton_iterations: usize,
    pub solves: usize,
    pub rounds: usize,
    /// Bonds broken in each stage of this solve.
    pub broken_per_stage: Vec<usize>,
    pub broken: usize,
    /// Linear predictions made in place of full solves (`linear_prediction`).
    pub predictions: usize,
    pub failure: Option<SolveFailure>,
    /// Local mechanisms stabilized during this solve, and the points they involved
    /// (`stability::equilibrium`).
    pub local_modes: usize,
    pub stabilized_points: usize,
    /// The soft mode of a loss of positive definiteness that was judged structural.
    pub soft_mode: Option<SoftMode>,
}

impl EquilibriumReport {
    /// Adds the counts of a resumed solve to this one.
    pub fn absorb(&mut self, o: &EquilibriumReport) {
        self.newton_iterations += o.newton_iterations;
        self.solves += o.solves;
        self.rounds += o.rounds;
        self.broken += o.broken;
        self.predictions += o.predictions;
        if self.broken_per_stage.len() < o.broken_per_stage.len() {
            self.broken_per_stage.resize(o.broken_per_stage.len(), 0);
        }
        for (a, b) in self.broken_per_stage.iter_mut().zip(o.broken_per_stage.iter()) {
            *a += b;
        }
    }
}

/// Equilibrium at load factor `lambda` with staged breakage. `work` is reusable scratch.
pub fn solve_with_breakage<L: BondLaw>(
    mech: &mut Mechanics<L>,
    body: &Body,
    lambda: f64,
    schedule: &BreakageSchedule,
    work: &mut Vec<(f64, u32)>,
) -> EquilibriumReport {
    let mut rep = EquilibriumReport {
        broken_per_stage: vec![0; schedule.stages.max(1)],
        ..Default::default()
    };
    let stages = schedule.stages.max(1);
    // the state is in equilibrium (and unchanged) after a converged solve with no
    // breakage since: a new stage then only needs the overstrain check, not a solve
    let mut equilibrated = false;
    // the state is a linear prediction (not yet an equilibrium)
    let mut predicted = false;
    let mut confirm = false;
    // `work` holds the scan of the current state (cleared by any change of it)
    let mut scanned = false;
    let g_min = schedule.inflation(0).min(schedule.inflation(stages - 1));
    for k in 0..stages {
        let g = schedule.inflation(k);
        loop {
            if !equilibrated && !predicted {
                scanned = false;
                if schedule.linear_prediction && rep.rounds > 0 && !confirm && predict(mech, body, lambda, schedule) {
                    predicted = true;
                    rep.predictions += 1;
                } else {
                    let nr = mech.solve(body, lambda);
                    rep.solves += 1;
                    rep.newton_iterations += nr.iterations;
                    if let Some(f) = nr.failure {
                        rep.failure = Some(f);
                        return rep;
                    }
                    equilibrated = true;
                    confirm = false;
                }
            }
            // one scan per state: it lists every bond beyond the final stage's (smallest)
            // limit, so a later stage on the same, unchanged state reads its bonds
            // (those beyond its own limit) from the same list instead of a new scan
            if !scanned {
                if predicted {
                    // in a cascade a predicted state usually breaks bonds, and the next
                    // prediction needs the residual of the same state
                    mech.overstrained_keeping_forces(body, g_min, work);
                } else {
                    mech.overstrained(body, g_min, work);
                }
                scanned = true;
            }
            if !work.iter().any(|w| w.0 > g) {
                if predicted {
                    // confirm on the converged state before leaving the stage
                    predicted = false;
                    confirm = true;
                    continue;
                }
                break;
            }
            rep.rounds += 1;
            if rep.rounds > schedule.max_rounds {
                // the kept forces must not outlive this solve (the caller may change the
                // state before its next evaluation)
                mech.drop_scan_forces();
                rep.failure = Some(SolveFailure::NoConvergence);
                return rep;
            }
            let top = work.iter().fold(0.0f64, |a, w| a.max(w.0));
            let cut = (schedule.batch_ratio.min(1.0 - schedule.tie_tolerance) * top).max(g);
            let mut n = 0;
            for &(o, b) in work.iter() {
                if o >= cut && o > g {
                    mech.break_bond(body, b as usize);
                    n += 1;
                }
            }
            rep.broken_per_stage[k] += n;
            scanned = false;
            equilibrated = false;
            predicted = false;
            rep.broken += n;
            mech.update_detached_after_breaks(body);
        }
    }
    rep
}

/// One prediction of the schedule (`linear_prediction`, `converged_prediction`): true
/// when the state is now a prediction; false when the caller must make a full solve.
fn predict<L: BondLaw>(mech: &mut Mechanics<L>, body: &Body, lambda: f64, schedule: &BreakageSchedule) -> bool {
    if schedule.converged_prediction {
        mech.predict_to_equilibrium(
            body,
            lambda,
            schedule.max_prediction_steps,
            schedule.prediction_tolerance,
        )
        .is_ok()
    } else {
        mech.predict(body, lambda).is_ok()
    }
}
