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

use crate::body::Body;
use crate::bond_law::BondLaw;
use crate::mechanics::{Mechanics, SolveFailure};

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
}

impl Default for BreakageSchedule {
    fn default() -> Self {
        BreakageSchedule { initial_inflation: 1.5, stages: 4, batch_ratio: 0.95, max_rounds: 20000 }
    }
}

impl BreakageSchedule {
    pub fn inflation(&self, k: usize) -> f64 {
        if self.stages <= 1 {
            return 1.0;
        }
        self.initial_inflation.powf((self.stages - 1 - k) as f64 / (self.stages - 1) as f64)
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
    pub failure: Option<SolveFailure>,
}

/// Equilibrium at load factor `lambda` with staged breakage. `work` is reusable scratch.
pub fn solve_with_breakage<L: BondLaw>(
    mech: &mut Mechanics<L>,
    body: &Body,
    lambda: f64,
    schedule: &BreakageSchedule,
    work: &mut Vec<(f64, u32)>,
) -> EquilibriumReport {
    let mut rep = EquilibriumReport { broken_per_stage: vec![0; schedule.stages.max(1)], ..Default::default() };
    let stages = schedule.stages.max(1);
    // the state is in equilibrium (and unchanged) after a converged solve with no
    // breakage since: a new stage then only needs the overstrain check, not a solve
    let mut equilibrated = false;
    for k in 0..stages {
        let g = schedule.inflation(k);
        loop {
            if !equilibrated {
                let nr = mech.solve(body, lambda);
                rep.solves += 1;
                rep.newton_iterations += nr.iterations;
                if let Some(f) = nr.failure {
                    rep.failure = Some(f);
                    return rep;
                }
                equilibrated = true;
            }
            mech.overstrained(body, g, work);
            if work.is_empty() {
                break;
            }
            rep.rounds += 1;
            if rep.rounds > schedule.max_rounds {
                rep.failure = Some(SolveFailure::NoConvergence);
                return rep;
            }
            let top = work.iter().fold(0.0f64, |a, w| a.max(w.0));
            let cut = (schedule.batch_ratio * top).max(g);
            let mut n = 0;
            for &(o, b) in work.iter() {
                if o >= cut {
                    mech.intact[b as usize] = false;
                    n += 1;
                }
            }
            rep.broken_per_stage[k] += n;
            equilibrated = false;
            rep.broken += n;
            mech.update_detached(body);
        }
    }
    rep
}
