//! Load-stepping driver for quasi-static problems: one equilibrium solve (with the
//! staged breakage schedule when fracture limits are active) per load factor,
//! recording reactions, slider positions, breakage and solver statistics.

use serde::{Deserialize, Serialize};

use crate::breakage::{BreakageSchedule, EquilibriumReport};
use crate::stability::equilibrium;
use crate::geometry::P2;
use crate::model::Model;

#[derive(Clone, Debug, Serialize)]
pub struct StepRecord {
    pub load_factor: f64,
    /// Force applied to the body by each constraint (same order as the spec).
    pub reactions: Vec<P2>,
    pub sliders: Vec<f64>,
    pub broken_total: usize,
    pub report: EquilibriumReport,
}

/// Optional early stop: after the peak of |component| of a constraint's reaction,
/// stop once it falls below `fraction` of that peak.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopRule {
    pub constraint: usize,
    pub component: usize,
    pub fraction: f64,
}

/// Solves equilibrium at each load factor in turn, each from the previous solution.
/// Stops at the first failed solve (the failure is in its record) or by the stop rule.
pub fn run_static(model: &mut Model, load_factors: &[f64], schedule: &BreakageSchedule, stop: Option<&StopRule>) -> Vec<StepRecord> {
    let mut out = Vec::with_capacity(load_factors.len());
    let mut work = Vec::new();
    let fracture = model.fracture;
    let mut peak = 0.0f64;
    for &lf in load_factors {
        let report = equilibrium(&mut model.mechanics, &model.body, lf, fracture, schedule, &mut work);
        let failed = report.failure.is_some();
        let reactions = model.mechanics.constraint_forces(&model.body, lf);
        let done = match stop {
            Some(s) => {
                let f = reactions[s.constraint][s.component].abs();
                peak = peak.max(f);
                peak > 0.0 && f < s.fraction * peak
            }
            None => false,
        };
        out.push(StepRecord {
            load_factor: lf,
            reactions,
            sliders: model.mechanics.sliders.clone(),
            broken_total: model.mechanics.broken_count(),
            report,
        });
        if failed || done {
            break;
        }
    }
    out
}
