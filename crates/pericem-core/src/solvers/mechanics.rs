//! Quasi-static bond-based mechanics: the total potential (bond energy + penalty energy
//! minus slider work), its gradient (the residual of (P1) in nodal units) and its Hessian
//! (the consistent tangent (P7) plus penalty terms), assembled into a fixed sparse
//! pattern, and Newton's method with step cut-back on it.
//!
//! Sign and unit conventions. Unknowns are the displacements of the mechanical points
//! (two per point, in point order) followed by one position per slider. The residual is
//! the energy gradient in nodal force units [GPa cm^2 per cm of thickness... i.e. force
//! density times dV]: bond weight w = dV^2 / V_h, penalty weight dV eps.
//!
//! Structure: `Mechanics` owns the bond law, the options and the constraints, and four
//! parts with private fields: the tangent's layout (`layout.rs`: numbering, pattern
//! positions, bond runs; built once), the state (`state.rs`), the connectivity tracker
//! of detached fragments (`connectivity.rs`) and the Newton solver's linear solver and
//! work arrays (`newton.rs`, which also holds the iteration). The bond loop is
//! `assembly.rs`; bond breaks, the overstrain scan and the linear prediction are
//! `breaks.rs`.
//!
//! Decisions:
//! - The sparsity pattern holds every mechanical bond, intact or broken, so breakage and
//!   degradation never change it and the symbolic factorization is computed once.
//! - Hinge modes of dangling points (a point left with one bond has no stiffness across
//!   it) are removed by a stabilizing spring of `stabilization` times the point
//!   stiffness scale dV k/h on every unknown (default 1e-10: far below the Newton
//!   tolerance; `tests` bound its effect).
//! - Points in a fragment that no constraint reaches (after fracture, or with no intact
//!   bond at all) are held by a spring of `detached_spring` times the point scale
//!   toward their position at detachment; they are flagged `detached` and carry no
//!   structural meaning.
//! - So are points that breakage leaves with at most `weak_point_bonds` (2) intact
//!   bonds, from the break on, though they stay connected. Two such points in a chain
//!   form a linkage stiff only through initial stress (the 1e-10 spring is far too weak
//!   for it). Newton then swings the linkage by a large fraction of the horizon, in
//!   line-search cut-backs, at residuals below 1e-8, and the state it stops at is not
//!   fixed by the tolerance (docs/DECISIONS.md).

use serde::{Deserialize, Serialize};

use crate::discretization::body::Body;
use crate::discretization::geometry::P2;
use crate::error::{PericemError, Result};
use crate::memory;
use crate::physics::bond_laws::BondLaw;
use crate::physics::constraints::Constraint;
use crate::solvers::linalg::factor::Backend;
use crate::solvers::linalg::low_rank::{LowRankUpdate, UpdateColumn};
use crate::solvers::linalg::sparse_cholesky::SparseCholesky;

mod assembly;
mod breaks;
mod connectivity;
mod layout;
mod newton;
mod state;

use connectivity::ConnectivityTracker;
use layout::{TangentLayout, NONE};
use newton::NewtonSolver;
use state::MechanicalState;

/// The options of the mechanical solve. Each says what it does and, where measured,
/// what it does to the nominal column's time and QoIs (BENCHMARKS.md, "Solver
/// settings"; docs/DECISIONS.md for the reasons).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverOptions {
    /// Penalty factor beta of the constraints: eps = beta k / h, beta times a bond's
    /// stiffness scale. Default 1e3; with it the residual's round-off floor can exceed
    /// rtol (see `utol`).
    pub penalty_beta: f64,
    /// Relative residual tolerance: converged when ||R|| <= rtol * force scale (the norm
    /// of the bond and penalty forces plus the slider loads), with an absolute floor of
    /// 1e-13 dV k/h * h. Default 1e-8; 1e-9 changes no t_f, and t_F in 1 of the first
    /// 60 S2 samples (by 0.3 %) and in 4 of 41 S3 inputs (by up to 21.7 %)
    /// (docs/STUDIES.md).
    pub rtol: f64,
    /// Displacement-increment tolerance, relative to the largest displacement (with a
    /// floor of 1e-9 h): a negligible increment with a residual below 100 rtol also
    /// counts as converged (the residual's round-off floor can exceed rtol when stiff
    /// penalties are present).
    pub utol: f64,
    /// Newton iterations per solve (the stagnation test usually stops a hopeless solve
    /// long before).
    pub max_iterations: usize,
    /// Step halvings per line search before the solve gives up (or, within 1e3
    /// tolerances, counts as converged at the round-off floor).
    pub max_cutbacks: usize,
    /// The linear solver's backend (`linalg/factor.rs`). None (the default) chooses per
    /// pattern: the envelope factorization when its envelope stores no more entries
    /// than faer's supernodal factor (the column: 2.8x faster factorizations, 2.6x
    /// faster solves than faer's), else faer's. The backends differ in rounding only.
    pub linear_solver: Option<Backend>,
    /// Stabilizing spring on every unknown, in units of the point stiffness dV k/h:
    /// removes the hinge modes of dangling points (a point left with one bond has no
    /// stiffness across it). Default 1e-10, far below the Newton tolerance (`tests`
    /// bound its effect on the equilibrium).
    pub stabilization: f64,
    /// Spring holding detached points (fragments no constraint reaches, held points)
    /// toward their position at detachment, in units of dV k/h. Default 1e-6.
    pub detached_spring: f64,
    /// A point left by breakage with at most this many intact bonds (but at least one)
    /// is held by the detached fragments' spring (`detached_spring`) at its position
    /// then. Two points each hanging by two bonds form a linkage whose only stiffness
    /// is the bonds' initial stress: Newton's steps then swing it by a large fraction
    /// of the horizon for a residual below 1e-8, and the solve stalls in line-search
    /// cut-backs at a state that the tolerance does not determine. Default 2: against
    /// 0 (off), the same nominal t_f, t_F and broken bonds in 88 instead of 97
    /// factorizations; 1.31x faster on the first 60 S2 samples, 2.1x on the slowest
    /// ones; 3 changes t_F in 13 of 41 S3 inputs (a physical change).
    pub weak_point_bonds: usize,
    /// Reuse the last factorization as a preconditioner (PCG, with the Woodbury
    /// correction of the bonds broken since) while it still works; refactorize when PCG
    /// needs more than `pcg_max_iterations`, falls behind its pace or meets a direction
    /// of non-positive curvature. The equilibrium meets the same residual test: the
    /// nominal column's t_f, t_F and criterion are identical without reuse (tested).
    pub reuse_factorization: bool,
    /// PCG iterations before a refactorization. Default 5; 8, 12 or 20 save 37 to 47 of
    /// the nominal run's 88 factorizations for 0.83-1.01 of its time, and 8 and 20 move
    /// t_F from 0.525 to 0.523 yr.
    pub pcg_max_iterations: usize,
    /// PCG tolerance relative to the right-hand side (the Newton step's accuracy), the
    /// tightest it is asked for (`pcg_target_fraction`). Default 1e-10.
    pub pcg_rtol: f64,
    /// Drop the (negative) initial-stress term t/r (I - e e^T) of compressed bonds from
    /// the Newton matrix. The residual, hence the equilibrium, is unchanged; the matrix
    /// stays positive definite through local instabilities of isolated points held by
    /// compressed bonds in a shattered zone, at the price of not detecting a genuine
    /// geometric (buckling) instability by a pivot: use it under displacement control.
    /// Default off.
    pub drop_compressive_geometric_stiffness: bool,
    /// A loss of positive definiteness whose soft mode spreads over at most this many
    /// points (participation, `stability.rs`) is a local lattice mechanism, not a failure
    /// of the connected structure: the initial-stress term of the compressed bonds at
    /// those points is dropped from the Newton matrix and the solve goes on. 0 disables.
    /// Default (None): one point's family on the body's lattice, `Body::family_points`
    /// = N + 1 (21 at N = 20). That is the horizon disk, pi h^2 / dV + 1 points, so at a
    /// fixed horizon the limit is a fixed area whatever the spacing. The column's
    /// structural modes have 180-370 points, its local ones 1-2.
    pub local_mode_points: Option<f64>,
    /// Cap on such local stabilizations per equilibrium solve (default 50; the nominal
    /// run uses 2).
    pub max_local_modes: usize,
    /// Rank budget of the Woodbury correction of the reused factorization for bonds
    /// broken and points detached since it was computed (`low_rank.rs`; two columns per
    /// bond, two per point); a push beyond it refactorizes. 0 disables the correction.
    /// Default 96; 48 or 64 take 0.98 and 0.96 of the time on 41 S3 inputs (noise) and
    /// change t_F in 1 of 41 by 0.5 %; 48, 160 or 256 give no measurable gain on the
    /// nominal run (75-85 factorizations against 88).
    pub low_rank_max: usize,
    /// A linear prediction (`BreakageSchedule::linear_prediction`) whose largest
    /// displacement change exceeds this fraction of the horizon is rejected and a full
    /// Newton solve is made instead. Default 0.05.
    pub prediction_step_cap: f64,
    /// Stagnation test: Newton stops (no convergence) when the residual norm has not
    /// fallen below `stagnation_ratio` times its value `stagnation_window` iterations
    /// earlier. Near a limit point of the force-controlled path (and at a lattice
    /// mechanism on an almost singular tangent) Newton's residual creeps down by a
    /// fraction of a per cent per iteration and `max_iterations` would be spent for
    /// nothing; a converging solve (quadratic, or a damped start followed by it) falls
    /// by far more than 2 over any 8 iterations. 0 disables (only `max_iterations`).
    /// At most 32. Default 8 with ratio 0.5: over 40 S3 inputs t_f and t_F are the
    /// same as without it; a window of 4 or 6 takes 0.95 of the time and changes t_F in
    /// 2 and 1 of 41 inputs, by up to 10 and 22 %.
    pub stagnation_window: usize,
    pub stagnation_ratio: f64,
    /// PCG gives up (and the step comes from a fresh factorization) as soon as its
    /// residual falls behind `pcg_pace_slack` times the geometric pace that would reach
    /// its tolerance within `pcg_max_iterations` (after i of m iterations: above
    /// slack * tol^(i/m) of the start). A stale preconditioner shows in the first
    /// iterations; without the test the budget is spent before the refactorization
    /// anyway. Default 1; 0 disables.
    pub pcg_pace_slack: f64,
    /// The PCG tolerance may be loosened to this fraction of the Newton convergence
    /// target relative to the current residual (never tighter than `pcg_rtol`): the
    /// linear error then stays below a thousandth of what the convergence test accepts,
    /// so the step is the exact one for the test's purposes. Default 1e-3; 0 keeps
    /// `pcg_rtol` (which asks the confirming solves after a break for 1e-10 of a 1e-4
    /// residual, six orders below what the test accepts).
    pub pcg_target_fraction: f64,
    /// The line search's first trial state also assembles the tangent when the
    /// residual is above this multiple of the convergence target: a trial accepted
    /// without converging is then the next iteration's state, and its gradient and
    /// tangent are not evaluated a second time. The results are the same bits for any
    /// value (tested); only the work changes. A tangent costs about two gradients (the
    /// scatter into the matrix), so this pays only where the trial is unlikely to
    /// converge. Default 1e5 (the residual above 1e-3 of the force scale): assembly /
    /// (factorization + solves) of the nominal column 0.763 against 0.800 off, 0.853
    /// at 1e3 and 0.788 at 1e6; 894 against 971 evaluations. 0 never assembles at the
    /// trial.
    pub speculative_tangent_ratio: f64,
    /// Load stepping (`drivers/static_load.rs`) only: each step's Newton solve starts
    /// from the polynomial extrapolation through the last converged steps (a quadratic
    /// through three, a line through two) instead of from the last one, while none of
    /// them broke a bond (an extrapolation across a crack advance would carry the jump
    /// on). On a nearly linear path the start is then within the step's third-order
    /// error of the equilibrium: on the elastic part of A4 at s = 0.25 Newton takes 1
    /// iteration per step instead of 4, and the reused factorization lasts (4 instead
    /// of 24 factorizations over 12 steps). The equilibrium meets the same residual
    /// test. The coupled (column) driver does not step a load and ignores it. Default
    /// on.
    pub load_step_predictor: bool,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            penalty_beta: 1e3,
            rtol: 1e-8,
            utol: 1e-9,
            max_iterations: 40,
            max_cutbacks: 12,
            linear_solver: None,
            stabilization: 1e-10,
            detached_spring: 1e-6,
            weak_point_bonds: 2,
            reuse_factorization: true,
            pcg_max_iterations: 5,
            pcg_rtol: 1e-10,
            drop_compressive_geometric_stiffness: false,
            local_mode_points: None,
            max_local_modes: 50,
            low_rank_max: 96,
            prediction_step_cap: 0.05,
            stagnation_window: 8,
            stagnation_ratio: 0.5,
            pcg_pace_slack: 1.0,
            pcg_target_fraction: 1e-3,
            speculative_tangent_ratio: 1e5,
            load_step_predictor: true,
        }
    }
}

/// Most Woodbury columns `low_rank_max` may ask for: V holds n x (r + 1) values and S
/// and its LU r x r each (1024: 8 MB each for S and its LU, 8 kB per unknown for V).
pub const MAX_LOW_RANK: usize = 1024;

impl SolverOptions {
    /// Checks every option's range (fields `solver.<name>`): finite tolerances and
    /// factors (NaN fails every range), iteration and cut-back budgets below limits that
    /// no converging solve approaches, and the Woodbury rank below [`MAX_LOW_RANK`].
    pub fn validate(&self) -> Result<()> {
        fn range(field: &str, v: f64, lo: f64, hi: f64, open_lo: bool, open_hi: bool) -> Result<()> {
            let ok =
                v.is_finite() && (if open_lo { v > lo } else { v >= lo }) && (if open_hi { v < hi } else { v <= hi });
            if !ok {
                let (l, r) = (if open_lo { "(" } else { "[" }, if open_hi { ")" } else { "]" });
                return crate::error::input_err(field, format!("must be in {l}{lo}, {hi}{r}, got {v}"));
            }
            Ok(())
        }
        fn count(field: &str, v: usize, hi: usize, note: &str) -> Result<()> {
            if v > hi {
                return crate::error::input_err(field, format!("must be in [0, {hi}]{note}, got {v}"));
            }
            Ok(())
        }
        if !(self.penalty_beta.is_finite() && self.penalty_beta > 0.0) {
            return crate::error::input_err(
                "solver.penalty_beta",
                format!("must be finite and > 0, got {}", self.penalty_beta),
            );
        }
        range("solver.rtol", self.rtol, 0.0, 1.0, true, false)?;
        range("solver.utol", self.utol, 0.0, 1.0, false, false)?;
        count("solver.max_iterations", self.max_iterations, 10_000, "")?;
        count("solver.max_cutbacks", self.max_cutbacks, 100, "")?;
        if !(self.stabilization.is_finite() && self.stabilization >= 0.0) {
            return crate::error::input_err(
                "solver.stabilization",
                format!("must be finite and >= 0, got {}", self.stabilization),
            );
        }
        if !(self.detached_spring.is_finite() && self.detached_spring >= 0.0) {
            return crate::error::input_err(
                "solver.detached_spring",
                format!("must be finite and >= 0, got {}", self.detached_spring),
            );
        }
        count("solver.pcg_max_iterations", self.pcg_max_iterations, 10_000, "")?;
        range("solver.pcg_rtol", self.pcg_rtol, 0.0, 1.0, false, true)?;
        if let Some(v) = self.local_mode_points {
            if !(v.is_finite() && v >= 0.0) {
                return crate::error::input_err(
                    "solver.local_mode_points",
                    format!("must be finite and >= 0 (0 disables), got {v}"),
                );
            }
        }
        count("solver.max_local_modes", self.max_local_modes, 1_000_000, "")?;
        count("solver.low_rank_max", self.low_rank_max, MAX_LOW_RANK, " (0 disables)")?;
        if !(self.prediction_step_cap > 0.0 && self.prediction_step_cap <= 1.0) {
            return crate::error::input_err(
                "solver.prediction_step_cap",
                format!("must be in (0, 1], got {}", self.prediction_step_cap),
            );
        }
        if self.weak_point_bonds > 8 {
            return crate::error::input_err(
                "solver.weak_point_bonds",
                format!("must be in [0, 8] (0 disables), got {}", self.weak_point_bonds),
            );
        }
        if self.stagnation_window > 32 {
            return crate::error::input_err(
                "solver.stagnation_window",
                format!("must be in [0, 32] (0 disables), got {}", self.stagnation_window),
            );
        }
        if !(self.pcg_pace_slack >= 0.0 && self.pcg_pace_slack.is_finite()) {
            return crate::error::input_err(
                "solver.pcg_pace_slack",
                format!("must be >= 0 (0 disables), got {}", self.pcg_pace_slack),
            );
        }
        if !(0.0..=0.1).contains(&self.pcg_target_fraction) {
            return crate::error::input_err(
                "solver.pcg_target_fraction",
                format!("must be in [0, 0.1] (0 disables), got {}", self.pcg_target_fraction),
            );
        }
        if !(self.speculative_tangent_ratio >= 0.0 && self.speculative_tangent_ratio.is_finite()) {
            return crate::error::input_err(
                "solver.speculative_tangent_ratio",
                format!(
                    "must be >= 0 and finite (0 disables), got {}",
                    self.speculative_tangent_ratio
                ),
            );
        }
        if !(self.stagnation_ratio > 0.0 && self.stagnation_ratio < 1.0) {
            return crate::error::input_err(
                "solver.stagnation_ratio",
                format!("must be in (0, 1), got {}", self.stagnation_ratio),
            );
        }
        Ok(())
    }
}

/// Why an equilibrium solve failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SolveFailure {
    /// Newton did not reach the tolerance within the iteration / cut-back budget.
    NoConvergence,
    /// The tangent of the constrained structure lost positive definiteness.
    NotPositiveDefinite,
    /// A NaN or infinity appeared in the residual.
    NonFinite,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct NewtonReport {
    pub iterations: usize,
    pub cutbacks: usize,
    pub residual: f64,
    pub force_scale: f64,
    pub failure: Option<SolveFailure>,
}

/// The mechanical system of one body: the bond law, the options and constraints, the
/// tangent's layout (built once), the state, the connectivity tracker of the detached
/// fragments, and the Newton solver's linear solver and work arrays.
pub struct Mechanics<L: BondLaw> {
    law: L,
    options: SolverOptions,
    constraints: Vec<Constraint>,
    /// Built once and never changed: a checkpoint shares it.
    layout: std::sync::Arc<TangentLayout>,
    state: MechanicalState,
    connectivity: ConnectivityTracker,
    newton: NewtonSolver,
}

impl<L: BondLaw + Clone> Mechanics<L> {
    /// A checkpoint: a copy of the whole mechanical system (law, state, connectivity and
    /// the Newton solver with its factorization and Woodbury correction). Solving on
    /// from the copy gives the same bits as solving on from the original, so a run
    /// resumed from it repeats the run it was taken from (`drivers/static_load.rs`).
    /// Err(OutOfMemory) where the copy does not fit.
    pub fn try_clone(&self) -> Result<Self> {
        Ok(Mechanics {
            law: self.law.clone(),
            options: self.options.clone(),
            constraints: self.constraints.clone(),
            layout: self.layout.clone(),
            state: self.state.clone(),
            connectivity: self.connectivity.clone(),
            newton: self.newton.try_clone()?,
        })
    }
}

impl<L: BondLaw> Mechanics<L> {
    /// The mechanical system on `body`. The arrays that grow with the body (per point,
    /// per bond, per pattern entry) and the factor are allocated fallibly
    /// (`memory.rs`): a system too large for the machine is `OutOfMemory`, not an abort.
    pub fn new(
        body: &Body,
        law: L,
        mut constraints: Vec<Constraint>,
        mech: Vec<bool>,
        unbreakable: Vec<bool>,
        options: SolverOptions,
    ) -> Result<Self> {
        options.validate()?;
        let mut n_slider = 0;
        for c in constraints.iter_mut() {
            c.points.retain(|&p| mech[p as usize]);
            if c.points.is_empty() {
                return Err(PericemError::Input {
                    field: format!("constraints.{}.region", c.name),
                    message: "selects no mechanical point".into(),
                });
            }
            if c.slider_direction().is_some() {
                c.slider = Some(n_slider);
                n_slider += 1;
            }
            let centre = c.centre(0.0, 0.0);
            c.ref_dist = c
                .points
                .iter()
                .map(|&p| match centre {
                    Some(cc) => {
                        let x = body.points[p as usize];
                        let d = ((x[0] - cc[0]).powi(2) + (x[1] - cc[1]).powi(2)).sqrt();
                        if d < 1e-9 * body.spacing {
                            0.0
                        } else {
                            d
                        }
                    }
                    None => 0.0,
                })
                .collect();
        }
        let k = law.stiffness_scale();
        let (layout, pattern) =
            TangentLayout::new(body, mech, unbreakable, &constraints, n_slider, k, options.penalty_beta)?;
        let n_total = layout.n_dof + n_slider;
        let orderings = layout.band_orderings(body, n_total)?;
        let solver = SparseCholesky::with_orderings(pattern, &orderings, options.linear_solver)?;
        let state = MechanicalState::new(body, &layout, n_slider)?;
        let connectivity = ConnectivityTracker::new(body)?;
        let newton = NewtonSolver::new(solver, body, n_slider, options.low_rank_max)?;
        let mut m = Mechanics {
            law,
            options,
            constraints,
            layout: std::sync::Arc::new(layout),
            state,
            connectivity,
            newton,
        };
        m.update_detached(body);
        Ok(m)
    }

    pub fn n_unknowns(&self) -> usize {
        self.newton.grad.len()
    }

    pub fn penalty_eps(&self) -> f64 {
        self.layout.eps
    }

    pub fn pattern_nnz(&self) -> usize {
        self.newton.values.len()
    }

    pub fn factor_nnz(&self) -> usize {
        self.newton.solver.factor_nnz()
    }

    /// (seconds in factorizations, triangular solve pairs, seconds in them, factor entries)
    pub fn solver_profile(&self) -> (f64, usize, f64, usize) {
        (
            self.newton.solver.factor_seconds(),
            self.newton.solver.n_solves(),
            self.newton.solver.solve_seconds(),
            self.newton.solver.factor_nnz(),
        )
    }

    /// Right-hand-side columns solved so far (every column of a multi-column pass).
    pub fn n_solve_columns(&self) -> usize {
        self.newton.solver.n_solve_columns()
    }

    pub fn n_factorizations(&self) -> usize {
        self.newton.solver.n_factorizations()
    }

    /// Reclassify fragments after bonds broke: union-find over intact mechanical bonds;
    /// components with no constrained point are held (see the module docs).
    pub fn update_detached(&mut self, body: &Body) {
        self.connectivity
            .update(body, &self.layout, &mut self.state, &mut self.newton.pending_points);
    }

    /// Force applied to the body by each constraint, summed over its group, at the
    /// current state.
    pub fn constraint_forces(&self, body: &Body, lambda: f64) -> Vec<P2> {
        let wp = body.dv * self.layout.eps;
        self.constraints
            .iter()
            .map(|c| {
                let sv = c.slider.map(|k| self.state.sliders[k]).unwrap_or(0.0);
                let mut f = [0.0; 2];
                for (k, &p) in c.points.iter().enumerate() {
                    let p = p as usize;
                    let t = c.point_term(k, body.points[p], self.state.u[p], lambda, sv, wp);
                    f[0] -= t.grad[0];
                    f[1] -= t.grad[1];
                }
                f
            })
            .collect()
    }

    /// Residual (energy gradient) at the current state, for tests and diagnostics.
    pub fn residual(&mut self, body: &Body, lambda: f64) -> Vec<f64> {
        self.evaluate(body, false, lambda, false);
        self.newton.grad.clone()
    }

    /// Dense copy of the tangent at the current state (tests only: O(n^2) memory).
    pub fn dense_tangent(&mut self, body: &Body, lambda: f64) -> Vec<Vec<f64>> {
        self.evaluate(body, false, lambda, true);
        let n = self.newton.grad.len();
        let mut a = vec![vec![0.0; n]; n];
        let p = self.newton.solver.pattern();
        for (c, col) in p.col_ptr.windows(2).enumerate() {
            for (&r, &v) in p.row_idx[col[0]..col[1]]
                .iter()
                .zip(&self.newton.values[col[0]..col[1]])
            {
                a[r][c] = v;
                a[c][r] = v;
            }
        }
        a
    }

    /// Sets unknown `k` (in solver order) to `v`; tests use it to perturb the state.
    pub fn set_unknown(&mut self, k: usize, v: f64) {
        if k >= self.layout.n_dof {
            self.state.sliders[k - self.layout.n_dof] = v;
            return;
        }
        let p = self.layout.dof.iter().position(|&d| d as usize == k - k % 2).unwrap();
        self.state.u[p][k % 2] = v;
        self.newton.scan_forces_valid = false;
    }

    pub fn get_unknown(&self, k: usize) -> f64 {
        if k >= self.layout.n_dof {
            return self.state.sliders[k - self.layout.n_dof];
        }
        let p = self.layout.dof.iter().position(|&d| d as usize == k - k % 2).unwrap();
        self.state.u[p][k % 2]
    }
}

/// A bond's current length r and direction e = xi / r, xi = Xi0 + u_j - u_i: the one
/// expression of every bond loop, so that forces kept by a scan and recomputed by an
/// evaluation are the same bits by construction.
#[inline(always)]
fn bond_length_direction(xi0: &P2, ui: &P2, uj: &P2) -> (f64, P2) {
    let xi = [xi0[0] + uj[0] - ui[0], xi0[1] + uj[1] - ui[1]];
    let r = (xi[0] * xi[0] + xi[1] * xi[1]).sqrt();
    (r, [xi[0] / r, xi[1] / r])
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Read access to the system. The fields are private: the state changes only through
/// the solver's operations (solve, predict, break_bond, update_detached, the stability
/// marks) and `u_mut`/`set_unknown`.
impl<L: BondLaw> Mechanics<L> {
    pub fn law(&self) -> &L {
        &self.law
    }
    /// The bond law, to update its bond properties between solves (the bonds stay the
    /// body's: the layout is fixed).
    pub fn law_mut(&mut self) -> &mut L {
        &mut self.law
    }
    pub fn options(&self) -> &SolverOptions {
        &self.options
    }
    /// The constraints, their groups restricted to mechanical points, sliders numbered.
    pub fn constraints(&self) -> &[Constraint] {
        &self.constraints
    }
    /// Point takes part in mechanics.
    pub fn mech(&self) -> &[bool] {
        &self.layout.mech
    }
    /// Bond is mechanical (both ends mechanical).
    pub fn mech_bond(&self) -> &[bool] {
        &self.layout.mech_bond
    }
    pub fn unbreakable(&self) -> &[bool] {
        &self.layout.unbreakable
    }
    /// Intact flag mu of each bond (false for non-mechanical bonds).
    pub fn intact(&self) -> &[bool] {
        &self.state.intact
    }
    /// Displacement of every point (0 for non-mechanical points).
    pub fn u(&self) -> &[P2] {
        &self.state.u
    }
    /// The displacements, to set a state (tests, restarts); forgets the forces kept by
    /// the last scan.
    pub fn u_mut(&mut self) -> &mut [P2] {
        self.newton.scan_forces_valid = false;
        &mut self.state.u
    }
    /// Slider positions.
    pub fn sliders(&self) -> &[f64] {
        &self.state.sliders
    }
    /// The slider positions, to set a state (as `u_mut`).
    pub fn sliders_mut(&mut self) -> &mut [f64] {
        self.newton.scan_forces_valid = false;
        &mut self.state.sliders
    }
    /// Points held as detached fragments (or held points).
    pub fn detached(&self) -> &[bool] {
        &self.state.detached
    }
    /// Points whose compressed bonds carry no initial-stress term in the Newton matrix.
    pub fn stabilized(&self) -> &[bool] {
        &self.state.stabilized
    }
    /// Points of a local mechanism held by the detached fragments' spring.
    pub fn held(&self) -> &[bool] {
        &self.state.held
    }
    /// Points held because breakage left them weakly bonded (`weak_point_bonds`).
    pub fn n_weak_holds(&self) -> usize {
        self.state.n_weak_holds
    }
    /// Newton solves, PCG iterations, bond-loop evaluations (all, and with the tangent)
    /// and the seconds in them.
    pub fn n_solves(&self) -> usize {
        self.newton.n_solves
    }
    pub fn n_pcg_iterations(&self) -> usize {
        self.newton.n_pcg_iterations
    }
    pub fn n_evaluations(&self) -> usize {
        self.newton.n_evaluations
    }
    pub fn n_hessian_evaluations(&self) -> usize {
        self.newton.n_hessian_evaluations
    }
    pub fn assembly_seconds(&self) -> f64 {
        self.newton.assembly_s
    }
    /// Marks point `p` stabilized (`stability::equilibrium`); whether it was not yet.
    pub fn stabilize_point(&mut self, p: usize) -> bool {
        !std::mem::replace(&mut self.state.stabilized[p], true)
    }
    /// Marks point `p` held and stabilized (`stability::equilibrium`); whether it was
    /// not yet held. The hold takes effect at the next `update_detached`.
    pub fn hold_point(&mut self, p: usize) -> bool {
        let newly = !std::mem::replace(&mut self.state.held[p], true);
        self.state.stabilized[p] = true;
        newly
    }
}

/// Timing hooks for the benchmark: the three parts of one Newton iteration.
impl<L: BondLaw> Mechanics<L> {
    /// Assembles residual and tangent at the current state.
    pub fn assemble(&mut self, body: &Body, lambda: f64) {
        self.evaluate(body, false, lambda, true);
    }
    /// Numeric factorization of the last assembled tangent.
    pub fn factorize_tangent(&mut self) -> Result<()> {
        self.newton.forget_corrections();
        self.newton.solver.factorize(&self.newton.values)
    }
    /// Solves tangent * step = -residual with the last factorization; returns the step.
    pub fn solve_step(&mut self) -> &[f64] {
        for (s, g) in self.newton.step.iter_mut().zip(self.newton.grad.iter()) {
            *s = -g;
        }
        self.newton.solver.solve_in_place(&mut self.newton.step);
        &self.newton.step
    }
    /// The linear solver's backend.
    pub fn linear_backend(&self) -> Backend {
        self.newton.solver.backend()
    }
    /// A new linear solver for this system's tangent with the given backend, on the
    /// same candidate orderings, for benchmarks that time the backends on one matrix.
    pub fn linear_solver_with(&self, body: &Body, backend: Backend) -> Result<SparseCholesky> {
        let p = self.newton.solver.pattern();
        SparseCholesky::with_orderings(p.try_clone()?, &self.layout.band_orderings(body, p.n())?, Some(backend))
    }
    /// The assembled tangent (upper CSC) and residual.
    pub fn tangent_csc(&self) -> (&[usize], &[usize], &[f64], &[f64]) {
        let p = self.newton.solver.pattern();
        (&p.col_ptr, &p.row_idx, &self.newton.values, &self.newton.grad)
    }
}

/// Access for the stability analysis (`stability.rs`), which works on the assembled
/// tangent with the same pattern and factorization.
impl<L: BondLaw> Mechanics<L> {
    /// Point stiffness scale dV k / h [GPa cm of thickness... nodal stiffness units].
    pub fn point_stiffness_scale(&self) -> f64 {
        self.layout.point_scale
    }
    /// Upper-triangle values of the last assembled tangent.
    pub fn tangent_values(&self) -> &[f64] {
        &self.newton.values
    }
    pub fn diagonal_positions(&self) -> &[usize] {
        &self.layout.diag_all
    }
    /// Factorizes a matrix with the tangent's pattern (replaces the preconditioner).
    pub fn factorize_values(&mut self, values: &[f64]) -> Result<()> {
        self.newton.forget_corrections();
        self.newton.solver.factorize(values)
    }
    pub fn solve_values_in_place(&mut self, rhs: &mut [f64]) {
        self.newton.solver.solve_in_place(rhs)
    }
    pub fn tangent_matvec(&self, values: &[f64], x: &[f64], y: &mut [f64]) {
        self.newton.solver.pattern().sym_matvec(values, x, y)
    }
    /// Per-point displacement view of a vector of unknowns (0 off the mechanical system).
    /// Zeroes the unknowns of detached (or held) points in `v`.
    pub fn zero_detached(&self, v: &mut [f64]) {
        for (p, &d) in self.layout.dof.iter().enumerate() {
            if d != NONE && self.state.detached[p] {
                v[d as usize] = 0.0;
                v[d as usize + 1] = 0.0;
            }
        }
    }

    pub fn unknowns_to_points(&self, v: &[f64]) -> Vec<P2> {
        self.layout
            .dof
            .iter()
            .map(|&d| {
                if d == NONE {
                    [0.0; 2]
                } else {
                    [v[d as usize], v[d as usize + 1]]
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use crate::discretization::body::BodySpec;
    use crate::discretization::geometry::Shape;
    use crate::model::{Model, ProblemSpec};
    use crate::physics::bond_laws::BondLaw;
    use crate::physics::properties::{Coefficients, Material};

    /// The bond loop keeps a point's gradient entries and diagonal block in registers
    /// over its run of bonds. It must give the bits of the plain loop, which adds every
    /// bond's terms into memory one bond at a time (written out here as the reference),
    /// with broken bonds, non-mechanical points and stabilized points present.
    #[test]
    fn run_accumulation_gives_the_bits_of_per_bond_accumulation() {
        let mut sp = ProblemSpec {
            bond_law: Default::default(),
            body: BodySpec {
                shape: Shape::Rectangle {
                    min: [0.0, 0.0],
                    max: [2.0, 3.0],
                },
                spacing: 0.5,
                neighbours: 20,
                slits: vec![],
                anchor: None,
                quadrature: Default::default(),
                voids: vec![],
                fixed_horizon: None,
            },
            material: Material::nominal(),
            coefficients: Coefficients::continuum(),
            constraints: vec![],
            state: vec![],
            non_mechanical: vec![Shape::Disk {
                centre: [2.0, 1.5],
                radius: 0.3,
            }],
            no_fail: vec![],
            tension_limit: false,
            compression_limit: false,
            solver: Default::default(),
            breakage: Default::default(),
        };
        // only the bond terms: no stabilization or detached-fragment springs
        sp.solver.stabilization = 0.0;
        sp.solver.detached_spring = 0.0;
        let mut m = Model::build(&sp).unwrap();
        let mech = &mut m.mechanics;
        assert!(
            mech.layout.dof.contains(&super::NONE),
            "the test needs a non-mechanical point"
        );
        for k in 0..mech.n_unknowns() {
            mech.set_unknown(k, 2e-2 * ((k as f64) * 1.3).sin());
        }
        for b in (3..mech.state.intact.len()).step_by(11) {
            mech.state.intact[b] = false;
        }
        for p in (0..mech.state.stabilized.len()).step_by(5) {
            mech.state.stabilized[p] = true;
        }
        mech.evaluate(&m.body, false, 1.0, true);
        let (grad, values) = (mech.newton.grad.clone(), mech.newton.values.clone());

        let mut g = vec![0.0; grad.len()];
        let mut v = vec![0.0; values.len()];
        let w = mech.layout.bond_weight;
        let bonds = &m.body.bonds;
        for b in 0..bonds.len() {
            if !mech.state.intact[b] {
                continue;
            }
            let (i, j) = (bonds.i[b] as usize, bonds.j[b] as usize);
            let (r, e) = super::bond_length_direction(&bonds.xi0[b], &mech.state.u[i], &mech.state.u[j]);
            let (t, dt) = mech.law.force(&mech.law.bonds()[b], r);
            let f = [w * t * e[0], w * t * e[1]];
            let (di, dj) = (mech.layout.dof[i] as usize, mech.layout.dof[j] as usize);
            g[di] -= f[0];
            g[di + 1] -= f[1];
            g[dj] += f[0];
            g[dj + 1] += f[1];
            let a = w * dt;
            let c = if t < 0.0
                && (mech.options.drop_compressive_geometric_stiffness
                    || mech.state.stabilized[i]
                    || mech.state.stabilized[j])
            {
                0.0
            } else {
                w * t / r
            };
            let kxx = a * e[0] * e[0] + c * (1.0 - e[0] * e[0]);
            let kxy = (a - c) * e[0] * e[1];
            let kyy = a * e[1] * e[1] + c * (1.0 - e[1] * e[1]);
            let (pi, pj) = (mech.layout.diag_pos[i], mech.layout.diag_pos[j]);
            let pat = mech.newton.solver.pattern();
            for (pos, val) in [
                (pi[0], kxx),
                (pi[1], kxy),
                (pi[2], kyy),
                (pj[0], kxx),
                (pj[1], kxy),
                (pj[2], kyy),
            ] {
                v[pos] += val;
            }
            for (pos, val) in [
                (pat.position(di, dj), kxx),
                (pat.position(di, dj + 1), kxy),
                (pat.position(di + 1, dj), kxy),
                (pat.position(di + 1, dj + 1), kyy),
            ] {
                v[pos] -= val;
            }
        }
        let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert!(g.iter().any(|&x| x != 0.0) && v.iter().any(|&x| x != 0.0));
        assert_eq!(bits(&grad), bits(&g));
        assert_eq!(bits(&values), bits(&v));
    }
}
