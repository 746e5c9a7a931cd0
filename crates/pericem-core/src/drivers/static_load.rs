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
    let mut run = RunState::default();
    run_steps(model, &mut run, load_factors, schedule, stop, &mut NoCheckpoints)
}

/// What a load-stepping run carries from step to step besides the model: the stop rule's
/// running peak and the load-step predictor's last states. A run resumed from a
/// checkpoint continues with the checkpoint's.
#[derive(Clone, Default)]
struct RunState {
    peak: f64,
    predictor: LoadStepPredictor,
}

/// Where a run may keep copies of its state (`run_static_checkpointed`).
trait Checkpoints<L: BondLaw> {
    /// Called before each step with the state the step starts from.
    fn before_step(&mut self, model: &Model<L>, run: &RunState) -> Result<()>;
    /// Called after a converged step; `new_peak`: the stop rule's reaction rose above
    /// every earlier step's.
    fn after_step(&mut self, new_peak: bool);
}

struct NoCheckpoints;

impl<L: BondLaw> Checkpoints<L> for NoCheckpoints {
    fn before_step(&mut self, _: &Model<L>, _: &RunState) -> Result<()> {
        Ok(())
    }
    fn after_step(&mut self, _: bool) {}
}

fn run_steps<L: BondLaw>(
    model: &mut Model<L>,
    run: &mut RunState,
    load_factors: &[f64],
    schedule: &BreakageSchedule,
    stop: Option<&StopRule>,
    checkpoints: &mut dyn Checkpoints<L>,
) -> Result<Vec<StepRecord>> {
    validate_load_factors(load_factors)?;
    if let Some(s) = stop {
        s.validate(model.mechanics.constraints().len())?;
    }
    let mut out = Vec::with_capacity(load_factors.len());
    let mut work = Vec::new();
    let fracture = model.fracture;
    let predict = model.mechanics.options().load_step_predictor;
    for &lf in load_factors {
        checkpoints.before_step(model, run)?;
        if predict {
            run.predictor.apply(&mut model.mechanics, lf);
        }
        let report = equilibrium(&mut model.mechanics, &model.body, lf, fracture, schedule, &mut work);
        let failed = report.failure.is_some();
        if !failed {
            model.accept_equilibrium();
            run.predictor.record(&model.mechanics, lf, report.broken == 0);
        }
        let reactions = model.mechanics.constraint_forces(&model.body, lf);
        let done = match stop {
            Some(s) => {
                let f = reactions[s.constraint][s.component].abs();
                let new_peak = f > run.peak;
                if !failed {
                    checkpoints.after_step(new_peak);
                }
                run.peak = run.peak.max(f);
                run.peak > 0.0 && f < s.fraction * run.peak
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

/// A load-stepping run's complete state between two steps: the model (with its
/// solver's factorization and Woodbury correction) and what the run carries
/// (`RunState`). [`resume_static`] from it takes the same steps, to the bit, as the run
/// it was taken from would have taken after that step.
pub struct StaticCheckpoint<L: BondLaw> {
    model: Model<L>,
    run: RunState,
    /// The load factor of the last step taken (None: before the first step) and the
    /// number of steps taken.
    pub load_factor: Option<f64>,
    pub steps: usize,
}

/// Keeps the state before the step that raised the stop rule's reaction to its running
/// peak: the start of the bracket around the peak (`run_static_checkpointed`).
struct BeforePeak<L: BondLaw> {
    previous: Option<StaticCheckpoint<L>>,
    best: Option<StaticCheckpoint<L>>,
    load_factor: Option<f64>,
    steps: usize,
}

impl<L: BondLaw + Clone> Checkpoints<L> for BeforePeak<L> {
    fn before_step(&mut self, model: &Model<L>, run: &RunState) -> Result<()> {
        self.previous = Some(StaticCheckpoint {
            model: model.try_clone()?,
            run: run.clone(),
            load_factor: self.load_factor,
            steps: self.steps,
        });
        Ok(())
    }
    fn after_step(&mut self, new_peak: bool) {
        if new_peak {
            self.best = self.previous.take();
        }
    }
}

/// `run_static` that also returns the checkpoint before the step at which the stop
/// rule's reaction reached its peak (the first such step on a tie), for a refinement
/// around the peak that resumes there instead of repeating the path up to it. Each step
/// copies the model once (the factor included). Without a stop rule there is no peak:
/// no checkpoint.
pub fn run_static_checkpointed<L: BondLaw + Clone>(
    model: &mut Model<L>,
    load_factors: &[f64],
    schedule: &BreakageSchedule,
    stop: Option<&StopRule>,
) -> Result<(Vec<StepRecord>, Option<StaticCheckpoint<L>>)> {
    let mut run = RunState::default();
    run_from(model, &mut run, None, 0, load_factors, schedule, stop)
}

/// What `resume_static` returns: the model after the new steps, their records, and the
/// new checkpoint before the peak if the peak moved to one of the new steps (else the
/// given checkpoint's state still is the start of the bracket: None).
pub struct Resumed<L: BondLaw> {
    pub model: Model<L>,
    pub records: Vec<StepRecord>,
    pub checkpoint: Option<StaticCheckpoint<L>>,
}

/// Continues a checkpointed run from `checkpoint` with `load_factors` (which should lie
/// beyond the checkpoint's load factor). The checkpoint itself is left as it was, so it
/// can serve several continuations.
pub fn resume_static<L: BondLaw + Clone>(
    checkpoint: &StaticCheckpoint<L>,
    load_factors: &[f64],
    schedule: &BreakageSchedule,
    stop: Option<&StopRule>,
) -> Result<Resumed<L>> {
    let mut model = checkpoint.model.try_clone()?;
    let mut run = checkpoint.run.clone();
    let (records, best) = run_from(
        &mut model,
        &mut run,
        checkpoint.load_factor,
        checkpoint.steps,
        load_factors,
        schedule,
        stop,
    )?;
    Ok(Resumed {
        model,
        records,
        checkpoint: best,
    })
}

fn run_from<L: BondLaw + Clone>(
    model: &mut Model<L>,
    run: &mut RunState,
    load_factor: Option<f64>,
    steps: usize,
    load_factors: &[f64],
    schedule: &BreakageSchedule,
    stop: Option<&StopRule>,
) -> Result<(Vec<StepRecord>, Option<StaticCheckpoint<L>>)> {
    if stop.is_none() {
        return Ok((
            run_steps(model, run, load_factors, schedule, stop, &mut NoCheckpoints)?,
            None,
        ));
    }
    let mut keep = StepCounter {
        inner: BeforePeak {
            previous: None,
            best: None,
            load_factor,
            steps,
        },
        load_factors,
        k: 0,
    };
    let records = run_steps(model, run, load_factors, schedule, stop, &mut keep)?;
    Ok((records, keep.inner.best))
}

/// `BeforePeak` with the load factor and step count of each state it copies.
struct StepCounter<'a, L: BondLaw> {
    inner: BeforePeak<L>,
    load_factors: &'a [f64],
    k: usize,
}

impl<L: BondLaw + Clone> Checkpoints<L> for StepCounter<'_, L> {
    fn before_step(&mut self, model: &Model<L>, run: &RunState) -> Result<()> {
        if self.k > 0 {
            self.inner.load_factor = Some(self.load_factors[self.k - 1]);
            self.inner.steps += 1;
        }
        self.k += 1;
        self.inner.before_step(model, run)
    }
    fn after_step(&mut self, new_peak: bool) {
        self.inner.after_step(new_peak);
    }
}

/// A static run's records and its final state.
/// Converged states the load-step predictor extrapolates through: 3, a quadratic.
const PREDICTOR_STATES: usize = 3;

/// The extrapolated start of the next load step (`SolverOptions::load_step_predictor`):
/// the polynomial through the last converged states (up to `PREDICTOR_STATES`, each with
/// its load factor), kept while no bond broke.
#[derive(Clone, Default)]
struct LoadStepPredictor {
    /// (load factor, displacements, sliders) of the last converged steps, newest last;
    /// emptied by a step that broke a bond.
    states: Vec<(f64, Vec<P2>, Vec<f64>)>,
}

impl LoadStepPredictor {
    /// Keeps the converged state of the step at `lf`; `smooth`: the step broke no bond.
    fn record<L: BondLaw>(&mut self, mech: &crate::solvers::mechanics::Mechanics<L>, lf: f64, smooth: bool) {
        if !smooth {
            self.states.clear();
        }
        if self.states.len() == PREDICTOR_STATES {
            let mut oldest = self.states.remove(0);
            oldest.0 = lf;
            oldest.1.copy_from_slice(mech.u());
            oldest.2.copy_from_slice(mech.sliders());
            self.states.push(oldest);
        } else {
            self.states.push((lf, mech.u().to_vec(), mech.sliders().to_vec()));
        }
    }

    /// Moves the state to the extrapolation at `lf` through the kept states (Lagrange
    /// weights), when at least two with distinct load factors are known and `lf` lies
    /// beyond the newest by at most twice the last spacing (a longer reach is not
    /// extrapolated: the path may curve).
    fn apply<L: BondLaw>(&self, mech: &mut crate::solvers::mechanics::Mechanics<L>, lf: f64) {
        let k = self.states.len();
        if k < 2 {
            return;
        }
        let nodes: Vec<f64> = self.states.iter().map(|s| s.0).collect();
        let span = nodes[k - 1] - nodes[k - 2];
        let reach = (lf - nodes[k - 1]) / span;
        if !(span.is_finite() && span != 0.0 && reach > 0.0 && reach <= 2.0) {
            return;
        }
        let mut w = [0.0; PREDICTOR_STATES];
        for i in 0..k {
            let mut wi = 1.0;
            for j in 0..k {
                if j != i {
                    let d = nodes[i] - nodes[j];
                    if d == 0.0 {
                        return;
                    }
                    wi *= (lf - nodes[j]) / d;
                }
            }
            w[i] = wi;
        }
        let states = &self.states;
        for (p, u) in mech.u_mut().iter_mut().enumerate() {
            let mut v = [0.0; 2];
            for (i, s) in states.iter().enumerate() {
                v[0] += w[i] * s.1[p][0];
                v[1] += w[i] * s.1[p][1];
            }
            *u = v;
        }
        for (q, x) in mech.sliders_mut().iter_mut().enumerate() {
            *x = states.iter().enumerate().map(|(i, s)| w[i] * s.2[q]).sum();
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

/// A checkpoint of a run whose law the specification named (`run_static_spec_resumable`):
/// a [`StaticCheckpoint`] of that law's type.
pub struct AnyStaticCheckpoint {
    inner: Box<dyn std::any::Any + Send>,
    law: crate::physics::bond_laws::BondLawName,
    /// The load factor of the last step before the checkpoint (None: before the first
    /// step) and the number of steps taken.
    pub load_factor: Option<f64>,
    pub steps: usize,
}

/// `run_static_spec` that also keeps the checkpoint before the stop rule's peak
/// (`keep`, [`run_static_checkpointed`]), or continues from an earlier checkpoint
/// (`from`, [`resume_static`]; the specification then gives only the breakage schedule
/// and must otherwise be the one the checkpoint's run was built from). A resumed run's
/// counts and times include the work before the checkpoint. The checkpoint returned is
/// the one before the peak of this run (None where the peak stayed before `from`'s
/// state, or without `keep` and `from`).
pub fn run_static_spec_resumable(
    spec: &ProblemSpec,
    load_factors: &[f64],
    stop: Option<&StopRule>,
    keep: bool,
    from: Option<&AnyStaticCheckpoint>,
) -> Result<(StaticOutcome, Option<AnyStaticCheckpoint>)> {
    if let Some(cp) = from {
        if cp.law != spec.bond_law {
            return input_err(
                "bond_law",
                format!("is {:?}, but the checkpoint's run used {:?}", spec.bond_law, cp.law),
            );
        }
    }
    spec.bond_law.with(ResumableRun {
        spec,
        load_factors,
        stop,
        keep,
        from,
    })
}

struct ResumableRun<'a> {
    spec: &'a ProblemSpec,
    load_factors: &'a [f64],
    stop: Option<&'a StopRule>,
    keep: bool,
    from: Option<&'a AnyStaticCheckpoint>,
}

impl WithBondLaw for ResumableRun<'_> {
    type Output = Result<(StaticOutcome, Option<AnyStaticCheckpoint>)>;
    fn call<L: FromInputs>(self) -> Self::Output {
        let t0 = std::time::Instant::now();
        let schedule = &self.spec.breakage;
        let (m, records, best) = match self.from {
            Some(any) => {
                let Some(cp) = any.inner.downcast_ref::<StaticCheckpoint<L>>() else {
                    return input_err("checkpoint", "belongs to a run of another bond law".to_string());
                };
                let r = resume_static(cp, self.load_factors, schedule, self.stop)?;
                (r.model, r.records, r.checkpoint)
            }
            None => {
                let mut m = Model::<L>::named(self.spec)?;
                let (records, best) = if self.keep {
                    run_static_checkpointed(&mut m, self.load_factors, schedule, self.stop)?
                } else {
                    (run_static(&mut m, self.load_factors, schedule, self.stop)?, None)
                };
                (m, records, best)
            }
        };
        let best = best.map(|cp| AnyStaticCheckpoint {
            load_factor: cp.load_factor,
            steps: cp.steps,
            law: self.spec.bond_law,
            inner: Box::new(cp),
        });
        Ok((outcome(&m, records, t0), best))
    }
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
        Ok(outcome(&m, records, t0))
    }
}

/// The outcome of a finished run: its records and the model's final state and counts.
fn outcome<L: BondLaw>(m: &Model<L>, records: Vec<StepRecord>, t0: std::time::Instant) -> StaticOutcome {
    let (body, mech) = (&m.body, &m.mechanics);
    StaticOutcome {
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
    }
}
