//! Load-stepping driver for quasi-static problems: one equilibrium solve (with the
//! staged breakage schedule when fracture limits are active) per load factor,
//! recording reactions, slider positions, breakage and solver statistics.

use serde::{Deserialize, Serialize};

use crate::discretization::geometry::P2;
use crate::error::{input_err, Result};
use crate::model::{Model, ProblemSpec};
use crate::physics::bond_laws::{BondLaw, FromInputs, WithBondLaw};
use crate::physics::measures;
use crate::solvers::breakage::{BreakageSchedule, EquilibriumReport};
use crate::solvers::stability::equilibrium;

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

impl StopRule {
    /// Checks the rule against a problem with `n_constraints` constraints: an existing
    /// constraint, a component 0 or 1, a finite fraction in [0, 1] (fields
    /// `stop_rule.<name>`; an out-of-range index would otherwise panic mid-run).
    pub fn validate(&self, n_constraints: usize) -> Result<()> {
        if self.constraint >= n_constraints {
            return input_err(
                "stop_rule.constraint",
                format!(
                    "must be a constraint index in [0, {n_constraints}), got {}",
                    self.constraint
                ),
            );
        }
        if self.component > 1 {
            return input_err(
                "stop_rule.component",
                format!("must be 0 (x) or 1 (y), got {}", self.component),
            );
        }
        if !(self.fraction >= 0.0 && self.fraction <= 1.0) {
            return input_err(
                "stop_rule.fraction",
                format!("must be in [0, 1], got {}", self.fraction),
            );
        }
        Ok(())
    }
}

/// Checks that every load factor is finite (`load_factors[k]`).
pub fn validate_load_factors(load_factors: &[f64]) -> Result<()> {
    match load_factors.iter().position(|v| !v.is_finite()) {
        Some(k) => input_err(
            &format!("load_factors[{k}]"),
            format!("must be finite, got {}", load_factors[k]),
        ),
        None => Ok(()),
    }
}

/// Solves equilibrium at each load factor in turn, each from the previous solution.
/// Stops at the first failed solve (the failure is in its record) or by the stop rule.
/// The load factors and the rule are checked first ([`validate_load_factors`],
/// [`StopRule::validate`]); the schedule was checked with the model's specification.
pub fn run_static<L: BondLaw>(
    model: &mut Model<L>,
    load_factors: &[f64],
    schedule: &BreakageSchedule,
    stop: Option<&StopRule>,
) -> Result<Vec<StepRecord>> {
    validate_load_factors(load_factors)?;
    if let Some(s) = stop {
        s.validate(model.mechanics.constraints().len())?;
    }
    let mut out = Vec::with_capacity(load_factors.len());
    let mut work = Vec::new();
    let fracture = model.fracture;
    let mut peak = 0.0f64;
    let mut predictor = SecantPredictor::default();
    let predict = model.mechanics.options().load_step_predictor;
    for &lf in load_factors {
        if predict {
            predictor.apply(&mut model.mechanics, lf);
        }
        let report = equilibrium(&mut model.mechanics, &model.body, lf, fracture, schedule, &mut work);
        let failed = report.failure.is_some();
        if !failed {
            model.accept_equilibrium();
            predictor.record(&model.mechanics, lf, report.broken == 0);
        }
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
            sliders: model.mechanics.sliders().to_vec(),
            broken_total: model.mechanics.broken_count(),
            report,
        });
        if failed || done {
            break;
        }
    }
    Ok(out)
}

/// A static run's records and its final state.
/// The secant start of the next load step (`SolverOptions::load_step_predictor`): the
/// last two converged states, each with its load factor, kept while no bond broke.
#[derive(Default)]
struct SecantPredictor {
    /// (load factor, displacements, sliders) of the last converged steps, newest last;
    /// emptied by a step that broke a bond.
    states: Vec<(f64, Vec<P2>, Vec<f64>)>,
}

impl SecantPredictor {
    /// Keeps the converged state of the step at `lf`; `smooth`: the step broke no bond.
    fn record<L: BondLaw>(&mut self, mech: &crate::solvers::mechanics::Mechanics<L>, lf: f64, smooth: bool) {
        if !smooth {
            self.states.clear();
        }
        if self.states.len() == 2 {
            let mut oldest = self.states.remove(0);
            oldest.0 = lf;
            oldest.1.copy_from_slice(mech.u());
            oldest.2.copy_from_slice(mech.sliders());
            self.states.push(oldest);
        } else {
            self.states.push((lf, mech.u().to_vec(), mech.sliders().to_vec()));
        }
    }

    /// Moves the state to the extrapolation at `lf`, when two smooth steps with distinct
    /// load factors are known and `lf` lies beyond the newest by at most twice their
    /// spacing (a longer reach is not extrapolated: the path may curve).
    fn apply<L: BondLaw>(&self, mech: &mut crate::solvers::mechanics::Mechanics<L>, lf: f64) {
        let [(l0, u0, s0), (l1, u1, s1)] = match self.states.as_slice() {
            [a, b] => [a, b],
            _ => return,
        };
        let span = l1 - l0;
        if span == 0.0 || !span.is_finite() {
            return;
        }
        let rho = (lf - l1) / span;
        if !(rho > 0.0 && rho <= 2.0) {
            return;
        }
        // the current state is the newest converged one (u1, s1)
        for (u, (a, b)) in mech.u_mut().iter_mut().zip(u0.iter().zip(u1.iter())) {
            u[0] = b[0] + rho * (b[0] - a[0]);
            u[1] = b[1] + rho * (b[1] - a[1]);
        }
        for (s, (a, b)) in mech.sliders_mut().iter_mut().zip(s0.iter().zip(s1.iter())) {
            *s = b + rho * (b - a);
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct StaticOutcome {
    /// One record per load factor solved.
    #[serde(rename = "steps")]
    pub records: Vec<StepRecord>,
    pub points: Vec<P2>,
    /// Final displacements, deformation gradients (row-major 2 x 2) and damage.
    pub u: Vec<P2>,
    #[serde(rename = "F")]
    pub deformation_gradient: Vec<[[f64; 2]; 2]>,
    pub damage: Vec<f64>,
    pub intact: Vec<bool>,
    pub c: Vec<f64>,
    /// Whether each point takes part in mechanics, and whether it is detached.
    pub mechanical: Vec<bool>,
    pub detached: Vec<bool>,
    pub constraint_names: Vec<String>,
    pub n_unknowns: usize,
    pub pattern_nnz: usize,
    pub factor_nnz: usize,
    pub n_factorizations: usize,
    /// Work counts of the whole run, for cost models (`benchmarks/bench_fine_lattices.py`):
    /// triangular solve passes (forward and backward pairs), bond-loop evaluations
    /// (gradient only, and with the tangent), intact and broken bonds, and the seconds
    /// in factorizations, solves and bond loops.
    pub triangular_solves: usize,
    pub evaluations: usize,
    pub hessian_evaluations: usize,
    pub bonds: usize,
    pub factorization_s: f64,
    pub solve_s: f64,
    pub assembly_s: f64,
    pub penalty_eps: f64,
    pub horizon: f64,
    pub dv: f64,
    pub wall_s: f64,
}

/// Builds the model of `spec` with the bond law it names, runs [`run_static`] on it with
/// the specification's breakage schedule, and returns the records and the final state.
pub fn run_static_spec(spec: &ProblemSpec, load_factors: &[f64], stop: Option<&StopRule>) -> Result<StaticOutcome> {
    spec.bond_law.with(StaticRun {
        spec,
        load_factors,
        stop,
    })
}

struct StaticRun<'a> {
    spec: &'a ProblemSpec,
    load_factors: &'a [f64],
    stop: Option<&'a StopRule>,
}

impl WithBondLaw for StaticRun<'_> {
    type Output = Result<StaticOutcome>;
    fn call<L: FromInputs>(self) -> Self::Output {
        let t0 = std::time::Instant::now();
        let mut m = Model::<L>::named(self.spec)?;
        let records = run_static(&mut m, self.load_factors, &self.spec.breakage, self.stop)?;
        let (body, mech) = (&m.body, &m.mechanics);
        Ok(StaticOutcome {
            records,
            points: body.points.clone(),
            u: mech.u().to_vec(),
            deformation_gradient: measures::deformation_gradient(body, mech.u()),
            damage: measures::damage(body, mech.mech_bond(), mech.intact()),
            intact: mech.intact().to_vec(),
            c: m.c.clone(),
            mechanical: mech.mech().to_vec(),
            detached: mech.detached().to_vec(),
            constraint_names: mech.constraints().iter().map(|c| c.name.clone()).collect(),
            n_unknowns: mech.n_unknowns(),
            pattern_nnz: mech.pattern_nnz(),
            factor_nnz: mech.factor_nnz(),
            n_factorizations: mech.n_factorizations(),
            triangular_solves: mech.solver_profile().1,
            evaluations: mech.n_evaluations(),
            hessian_evaluations: mech.n_hessian_evaluations(),
            bonds: body.bonds.len(),
            factorization_s: mech.solver_profile().0,
            solve_s: mech.solver_profile().2,
            assembly_s: mech.assembly_seconds(),
            penalty_eps: mech.penalty_eps(),
            horizon: body.horizon,
            dv: body.dv,
            wall_s: t0.elapsed().as_secs_f64(),
        })
    }
}
