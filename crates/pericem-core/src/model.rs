//! A mechanical problem assembled from its specification: body, point states, bond law,
//! constraints, no-fail zones and non-mechanical points.

use serde::{Deserialize, Serialize};

use crate::body::{Body, BodySpec};
use crate::bond_law::LinearBrittle;
use crate::constraints::{Constraint, ConstraintSpec};
use crate::error::{input_err, Result};
use crate::geometry::Shape;
use crate::mechanics::{Mechanics, SolverOptions};
use crate::properties::{Coefficients, Material};

/// Sets the solid state c on the points of a region (later entries win).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateRegion {
    pub region: Shape,
    pub c: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProblemSpec {
    pub body: BodySpec,
    pub material: Material,
    pub coefficients: Coefficients,
    #[serde(default)]
    pub constraints: Vec<ConstraintSpec>,
    /// Initial solid state (default c = 1 everywhere).
    #[serde(default)]
    pub state: Vec<StateRegion>,
    /// Points that take no part in mechanics (e.g. the column's permeable flaw).
    #[serde(default)]
    pub non_mechanical: Vec<Shape>,
    /// Bonds with an end in any of these regions never break.
    #[serde(default)]
    pub no_fail: Vec<Shape>,
    #[serde(default = "yes")]
    pub tension_limit: bool,
    #[serde(default = "yes")]
    pub compression_limit: bool,
    #[serde(default)]
    pub solver: SolverOptions,
    #[serde(default)]
    pub breakage: crate::breakage::BreakageSchedule,
}

fn yes() -> bool {
    true
}

pub struct Model {
    /// Whether any fracture limit is active (the breakage schedule runs).
    pub fracture: bool,
    pub spec_breakage: crate::breakage::BreakageSchedule,
    pub body: Body,
    pub c: Vec<f64>,
    pub mechanics: Mechanics<LinearBrittle>,
}

impl Model {
    pub fn build(spec: &ProblemSpec) -> Result<Model> {
        validate(spec)?;
        let body = Body::build(&spec.body)?;
        let n = body.n_points();
        let mut c = vec![1.0; n];
        for (k, s) in spec.state.iter().enumerate() {
            if !(0.0..=1.0).contains(&s.c) {
                return input_err(&format!("state[{k}].c"), format!("must be in [0, 1], got {}", s.c));
            }
            for p in body.select(&s.region) {
                c[p as usize] = s.c;
            }
        }
        let mut mech = vec![true; n];
        for r in &spec.non_mechanical {
            for p in body.select(r) {
                mech[p as usize] = false;
            }
        }
        let mut in_nofail = vec![false; n];
        for r in &spec.no_fail {
            for p in body.select(r) {
                in_nofail[p as usize] = true;
            }
        }
        let unbreakable: Vec<bool> = (0..body.bonds.len())
            .map(|b| in_nofail[body.bonds.i[b] as usize] || in_nofail[body.bonds.j[b] as usize])
            .collect();
        let constraints: Vec<Constraint> = spec
            .constraints
            .iter()
            .map(|cs| Constraint {
                name: cs.name.clone(),
                kind: cs.kind.clone(),
                points: body.select(&cs.region),
                ref_dist: vec![],
                slider: None,
            })
            .collect();
        let law = LinearBrittle::with_limits(
            spec.material,
            spec.coefficients,
            &body.bonds,
            body.horizon,
            &c,
            spec.tension_limit,
            spec.compression_limit,
        );
        let mechanics = Mechanics::new(&body, law, constraints, mech, unbreakable, spec.solver.clone())?;
        Ok(Model { fracture: spec.tension_limit || spec.compression_limit, spec_breakage: spec.breakage.clone(), body, c, mechanics })
    }
}

fn validate(spec: &ProblemSpec) -> Result<()> {
    let m = &spec.material;
    for (name, p) in [
        ("material.youngs_modulus", m.youngs_modulus),
        ("material.toughness", m.toughness),
        ("material.compressive_strength", m.compressive_strength),
    ] {
        if !(p.pristine > 0.0 && p.at(0.0) > 0.0) {
            return input_err(name, format!("must stay > 0 for c in [0, 1]; got pristine {} and degraded {}", p.pristine, p.at(0.0)));
        }
    }
    if !(m.shrinkage > -0.5 && m.shrinkage < 0.5) {
        return input_err("material.shrinkage", format!("must be in (-0.5, 0.5), got {}", m.shrinkage));
    }
    let cf = &spec.coefficients;
    for (name, v) in [("coefficients.c_k", cf.c_k), ("coefficients.c_t", cf.c_t), ("coefficients.c_c", cf.c_c), ("coefficients.c_d", cf.c_d)] {
        if !(v.is_finite() && v > 0.0) {
            return input_err(name, format!("must be > 0, got {v}"));
        }
    }
    let b = &spec.breakage;
    if !(b.initial_inflation >= 1.0 && b.initial_inflation <= 100.0) {
        return input_err("breakage.initial_inflation", format!("must be in [1, 100], got {}", b.initial_inflation));
    }
    if !(1..=50).contains(&b.stages) {
        return input_err("breakage.stages", format!("must be in [1, 50], got {}", b.stages));
    }
    if !(b.batch_ratio > 0.0 && b.batch_ratio <= 1.0) {
        return input_err("breakage.batch_ratio", format!("must be in (0, 1], got {}", b.batch_ratio));
    }
    if !(b.tie_tolerance >= 0.0 && b.tie_tolerance <= 1e-3) {
        return input_err("breakage.tie_tolerance", format!("must be in [0, 1e-3], got {}", b.tie_tolerance));
    }
    if !(1..=100).contains(&b.max_prediction_steps) {
        return input_err("breakage.max_prediction_steps", format!("must be in [1, 100], got {}", b.max_prediction_steps));
    }
    if !(b.prediction_tolerance > 0.0 && b.prediction_tolerance <= 1.0) {
        return input_err("breakage.prediction_tolerance", format!("must be in (0, 1], got {}", b.prediction_tolerance));
    }
    let o = &spec.solver;
    if !(o.penalty_beta > 0.0) {
        return input_err("solver.penalty_beta", format!("must be > 0, got {}", o.penalty_beta));
    }
    if !(o.prediction_step_cap > 0.0 && o.prediction_step_cap <= 1.0) {
        return input_err("solver.prediction_step_cap", format!("must be in (0, 1], got {}", o.prediction_step_cap));
    }
    if o.weak_point_bonds > 8 {
        return input_err("solver.weak_point_bonds", format!("must be in [0, 8] (0 disables), got {}", o.weak_point_bonds));
    }
    if o.stagnation_window > 32 {
        return input_err("solver.stagnation_window", format!("must be in [0, 32] (0 disables), got {}", o.stagnation_window));
    }
    if !(o.pcg_pace_slack >= 0.0 && o.pcg_pace_slack.is_finite()) {
        return input_err("solver.pcg_pace_slack", format!("must be >= 0 (0 disables), got {}", o.pcg_pace_slack));
    }
    if !(0.0..=0.1).contains(&o.pcg_target_fraction) {
        return input_err("solver.pcg_target_fraction", format!("must be in [0, 0.1] (0 disables), got {}", o.pcg_target_fraction));
    }
    if !(o.speculative_tangent_ratio >= 0.0 && o.speculative_tangent_ratio.is_finite()) {
        return input_err("solver.speculative_tangent_ratio", format!("must be >= 0 and finite (0 disables), got {}", o.speculative_tangent_ratio));
    }
    if !(o.stagnation_ratio > 0.0 && o.stagnation_ratio < 1.0) {
        return input_err("solver.stagnation_ratio", format!("must be in (0, 1), got {}", o.stagnation_ratio));
    }
    Ok(())
}

