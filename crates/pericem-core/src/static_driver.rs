//! Load-stepping driver for quasi-static problems: one equilibrium solve per load
//! factor, recording reactions, slider positions and solver statistics.

use serde::Serialize;

use crate::geometry::P2;
use crate::mechanics::NewtonReport;
use crate::model::Model;

#[derive(Clone, Debug, Serialize)]
pub struct StepRecord {
    pub load_factor: f64,
    /// Force applied to the body by each constraint (same order as the spec).
    pub reactions: Vec<P2>,
    pub sliders: Vec<f64>,
    pub newton: NewtonReport,
}

/// Solves equilibrium at each load factor in turn, each from the previous solution.
/// Stops at the first failed solve (the failure is in its record).
pub fn run_static(model: &mut Model, load_factors: &[f64]) -> Vec<StepRecord> {
    let mut out = Vec::with_capacity(load_factors.len());
    for &lf in load_factors {
        let newton = model.mechanics.solve(&model.body, lf);
        let failed = newton.failure.is_some();
        out.push(StepRecord {
            load_factor: lf,
            reactions: model.mechanics.constraint_forces(&model.body, lf),
            sliders: model.mechanics.sliders.clone(),
            newton,
        });
        if failed {
            break;
        }
    }
    out
}
