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
use crate::solvers::linalg::pattern::Pattern;
use crate::solvers::linalg::sparse_cholesky::{OrderingCandidates, SparseCholesky};

mod assembly;
mod breaks;
mod newton;

const NONE: u32 = u32::MAX;

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverOptions {
    /// Penalty factor beta: eps = beta k / h.
    pub penalty_beta: f64,
    /// Relative residual tolerance ||R|| <= rtol * force scale.
    pub rtol: f64,
    /// Displacement-increment tolerance, relative to the largest displacement (with a
    /// floor of 1e-9 h): a negligible increment with a residual below 100 rtol also
    /// counts as converged (the residual's round-off floor can exceed rtol when stiff
    /// penalties are present).
    pub utol: f64,
    pub max_iterations: usize,
    pub max_cutbacks: usize,
    /// The linear solver's backend (`linalg/factor.rs`); None chooses per pattern.
    pub linear_solver: Option<Backend>,
    pub stabilization: f64,
    pub detached_spring: f64,
    /// A point left by breakage with at most this many intact bonds (but at least one)
    /// is held by the detached fragments' spring (`detached_spring`) at its position
    /// then. Two points each hanging by two bonds form a linkage whose only stiffness
    /// is the bonds' initial stress: Newton's steps then swing it by a large fraction
    /// of the horizon for a residual below 1e-8, and the solve stalls in line-search
    /// cut-backs at a state that the tolerance does not determine (BENCHMARKS.md,
    /// "Solver settings"). 0 disables.
    pub weak_point_bonds: usize,
    /// Reuse the last factorization as a preconditioner (PCG) while it still works;
    /// refactorize when PCG needs more than `pcg_max_iterations` or meets a direction
    /// of non-positive curvature.
    pub reuse_factorization: bool,
    pub pcg_max_iterations: usize,
    /// PCG tolerance relative to the right-hand side (the Newton step's accuracy).
    pub pcg_rtol: f64,
    /// Drop the (negative) initial-stress term t/r (I - e e^T) of compressed bonds from
    /// the Newton matrix. The residual, hence the equilibrium, is unchanged; the matrix
    /// stays positive definite through local instabilities of isolated points held by
    /// compressed bonds in a shattered zone, at the price of not detecting a genuine
    /// geometric (buckling) instability by a pivot: use it under displacement control.
    pub drop_compressive_geometric_stiffness: bool,
    /// A loss of positive definiteness whose soft mode spreads over at most this many
    /// points (participation, `stability.rs`) is a local lattice mechanism, not a failure
    /// of the connected structure: the initial-stress term of the compressed bonds at
    /// those points is dropped from the Newton matrix and the solve goes on. 0 disables.
    /// Default (None): one point's family on the body's lattice, `Body::family_points`
    /// = N + 1 (21 at N = 20). That is the horizon disk, pi h^2 / dV + 1 points, so at a
    /// fixed horizon the limit is a fixed area whatever the spacing.
    pub local_mode_points: Option<f64>,
    /// Cap on such local stabilizations per equilibrium solve.
    pub max_local_modes: usize,
    /// Rank budget of the Woodbury correction of the reused factorization for bonds
    /// broken and points detached since it was computed (`low_rank.rs`; two columns per
    /// bond, two per point). 0 disables the correction.
    pub low_rank_max: usize,
    /// A linear prediction (`BreakageSchedule::linear_prediction`) whose largest
    /// displacement change exceeds this fraction of the horizon is rejected and a full
    /// Newton solve is made instead.
    pub prediction_step_cap: f64,
    /// Stagnation test: Newton stops (no convergence) when the residual norm has not
    /// fallen below `stagnation_ratio` times its value `stagnation_window` iterations
    /// earlier. Near a limit point of the force-controlled path (and at a lattice
    /// mechanism on an almost singular tangent) Newton's residual creeps down by a
    /// fraction of a per cent per iteration and `max_iterations` would be spent for
    /// nothing; a converging solve (quadratic, or a damped start followed by it) falls
    /// by far more than 2 over any 8 iterations. 0 disables (only `max_iterations`).
    /// At most 32.
    pub stagnation_window: usize,
    pub stagnation_ratio: f64,
    /// PCG gives up (and the step comes from a fresh factorization) as soon as its
    /// residual falls behind `pcg_pace_slack` times the geometric pace that would reach
    /// its tolerance within `pcg_max_iterations` (after i of m iterations: above
    /// slack * tol^(i/m) of the start). A stale preconditioner shows in the first
    /// iterations; without the test the budget is spent before the refactorization
    /// anyway. 0 disables.
    pub pcg_pace_slack: f64,
    /// The PCG tolerance may be loosened to this fraction of the Newton convergence
    /// target relative to the current residual (never tighter than `pcg_rtol`): the
    /// linear error then stays below a thousandth of what the convergence test accepts,
    /// so the step is the exact one for the test's purposes. 0 keeps `pcg_rtol`.
    pub pcg_target_fraction: f64,
    /// The line search's first trial state also assembles the tangent when the
    /// residual is above this multiple of the convergence target: a trial accepted
    /// without converging is then the next iteration's state, and its gradient and
    /// tangent are not evaluated a second time. The results are the same bits for any
    /// value (the same evaluation of the same state, made once instead of twice); only
    /// the work changes. A tangent costs about two gradients (the scatter into the
    /// matrix), so this pays only where the trial is unlikely to converge: 1e5 (the
    /// residual above 1e-3 of the force scale) measured best on the nominal column
    /// (BENCHMARKS.md, "Solver settings: time and QoIs"). 0 never assembles at the trial.
    pub speculative_tangent_ratio: f64,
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

/// Points searched at most when checking that a broken bond's ends stay connected.
const CONNECTIVITY_SEARCH_POINTS: usize = 64;

/// The bonds of each point, as CSR (pointers, bond ids).
fn point_bonds(body: &Body) -> Result<(Vec<u32>, Vec<u32>)> {
    let n = body.n_points();
    let what = "the point-to-bond lists";
    let mut count = memory::filled(what, n + 1, 0u32)?;
    for b in 0..body.bonds.len() {
        count[body.bonds.i[b] as usize + 1] += 1;
        count[body.bonds.j[b] as usize + 1] += 1;
    }
    for p in 0..n {
        count[p + 1] += count[p];
    }
    let mut next = memory::collect(what, count.iter().copied())?;
    let mut adj = memory::filled(what, count[n] as usize, 0u32)?;
    for b in 0..body.bonds.len() {
        for p in [body.bonds.i[b], body.bonds.j[b]] {
            adj[next[p as usize] as usize] = b as u32;
            next[p as usize] += 1;
        }
    }
    Ok((count, adj))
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

/// The mechanical system of one body: fixed pattern, state, and work arrays.
pub struct Mechanics<L: BondLaw> {
    pub law: L,
    pub options: SolverOptions,
    /// Point takes part in mechanics.
    pub mech: Vec<bool>,
    /// Bond is mechanical (both ends mechanical).
    pub mech_bond: Vec<bool>,
    /// Intact flag mu of each bond (false for non-mechanical bonds).
    pub intact: Vec<bool>,
    pub unbreakable: Vec<bool>,
    pub constraints: Vec<Constraint>,
    /// Displacement of every point (0 for non-mechanical points).
    pub u: Vec<P2>,
    /// Slider positions.
    pub sliders: Vec<f64>,
    /// Points held as detached fragments, with their hold positions.
    pub detached: Vec<bool>,
    /// Points whose compressed bonds carry no initial-stress term in the Newton matrix
    /// (members of a local mechanism, see `SolverOptions::local_mode_points`).
    pub stabilized: Vec<bool>,
    /// Points of a local mechanism that had no equilibrium: held by the detached
    /// fragments' spring (`stability::equilibrium`).
    pub held: Vec<bool>,
    /// Intact mechanical bonds of each point.
    intact_count: Vec<u32>,
    /// Points held because breakage left them weakly bonded (`weak_point_bonds`).
    pub n_weak_holds: usize,
    hold: Vec<P2>,
    dof: Vec<u32>,
    n_dof: usize,
    eps: f64,
    bond_weight: f64,
    point_scale: f64,
    /// Positions in `values` of each bond's tangent entries other than its first end's
    /// diagonal block (that one is `diag_pos[i]`): the second end's diagonal block,
    /// then the off-diagonal block (u32: half the memory traffic of usize).
    bond_pos: Vec<[u32; 7]>,
    /// The bonds of point p are `first_bond[p]..first_bond[p + 1]` (bonds are sorted by
    /// their first end).
    first_bond: Vec<u32>,
    /// Each bond's second end j and its first unknown (0 for a non-mechanical bond),
    /// checked in `new` (j < n points, unknown + 1 < n_dof): the bond loops index the
    /// points and the gradient with them unchecked.
    bond_end: Vec<[u32; 2]>,
    diag_pos: Vec<[usize; 3]>,
    slider_pos: Vec<Vec<[usize; 2]>>,
    slider_diag: Vec<usize>,
    /// Position of every unknown's diagonal entry in the pattern.
    diag_all: Vec<usize>,
    constrained: Vec<bool>,
    solver: SparseCholesky,
    values: Vec<f64>,
    /// The tangent of a speculative trial state (`SolverOptions::speculative_tangent_ratio`),
    /// moved into `values` only when that state becomes the next iteration's.
    values_trial: Vec<f64>,
    grad: Vec<f64>,
    step: Vec<f64>,
    u_trial: Vec<P2>,
    s_trial: Vec<f64>,
    pcg: [Vec<f64>; 4],
    low_rank: LowRankUpdate,
    /// Bonds broken and points detached since the last factorization, not yet in
    /// `low_rank`.
    pending_bonds: Vec<u32>,
    pending_points: Vec<u32>,
    pub n_solves: usize,
    pub n_pcg_iterations: usize,
    /// Bond-loop evaluations (energy, gradient, and with `hessian` the tangent) and the
    /// seconds spent in them.
    pub n_evaluations: usize,
    pub n_hessian_evaluations: usize,
    pub assembly_s: f64,
    /// Scratch: low-rank columns of the pending breaks (no allocation per flush).
    lr_cols: Vec<UpdateColumn>,
    /// Scratch of `update_detached` (union-find parents, anchored roots).
    uf_parent: Vec<u32>,
    uf_anchored: Vec<bool>,
    /// Bonds broken since the last connectivity update (`update_detached_after_breaks`).
    broken_since_check: Vec<u32>,
    /// Bonds of each point (CSR over bond ids) and the bounded search's scratch.
    adj_ptr: Vec<u32>,
    adj: Vec<u32>,
    seen: Vec<u32>,
    seen_stamp: u32,
    queue: Vec<u32>,
    /// Forces w t e of the intact bonds at the current state, from the last
    /// `overstrained_keeping_forces` scan, while `scan_forces_valid`: the next
    /// gradient-only evaluation reads them instead of recomputing them (the same
    /// expressions, so the same bits). Every evaluation clears the flag.
    scan_forces: Vec<[f64; 2]>,
    scan_forces_valid: bool,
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
        let n = body.n_points();
        let nb = body.bonds.len();
        let mut dof = memory::filled("the unknowns' numbering", n, NONE)?;
        let mut n_dof = 0usize;
        for p in 0..n {
            if mech[p] {
                dof[p] = n_dof as u32;
                n_dof += 2;
            }
        }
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
        let n_total = n_dof + n_slider;
        let mech_bond: Vec<bool> = memory::collect(
            "the mechanical-bond flags",
            (0..nb).map(|b| mech[body.bonds.i[b] as usize] && mech[body.bonds.j[b] as usize]),
        )?;
        let mut intact_count = memory::filled("the intact-bond counts", n, 0u32)?;
        for b in 0..nb {
            if mech_bond[b] {
                intact_count[body.bonds.i[b] as usize] += 1;
                intact_count[body.bonds.j[b] as usize] += 1;
            }
        }
        // pattern
        // exactly the entries pushed below: 3 per point, 4 per bond, 1 + 2 per slider point
        let n_entries = 3 * (n_dof / 2)
            + 4 * mech_bond.iter().filter(|&&m| m).count()
            + constraints
                .iter()
                .filter(|c| c.slider.is_some())
                .map(|c| 1 + 2 * c.points.len())
                .sum::<usize>();
        let mut entries: Vec<(usize, usize)> = memory::with_capacity("the tangent's pattern entries", n_entries)?;
        for &dp in dof.iter() {
            if dp != NONE {
                let d = dp as usize;
                entries.extend_from_slice(&[(d, d), (d, d + 1), (d + 1, d + 1)]);
            }
        }
        for b in 0..nb {
            if mech_bond[b] {
                let di = dof[body.bonds.i[b] as usize] as usize;
                let dj = dof[body.bonds.j[b] as usize] as usize;
                entries.extend_from_slice(&[(di, dj), (di, dj + 1), (di + 1, dj), (di + 1, dj + 1)]);
            }
        }
        for c in &constraints {
            if let Some(k) = c.slider {
                let sd = n_dof + k;
                entries.push((sd, sd));
                for &p in &c.points {
                    let d = dof[p as usize] as usize;
                    entries.extend_from_slice(&[(d, sd), (d + 1, sd)]);
                }
            }
        }
        let pattern = Pattern::try_from_entries(n_total, &mut entries)?;
        drop(entries);
        let diag_pos: Vec<[usize; 3]> = memory::collect(
            "the diagonal positions",
            (0..n).map(|p| {
                if dof[p] == NONE {
                    [0; 3]
                } else {
                    let d = dof[p] as usize;
                    [
                        pattern.position(d, d),
                        pattern.position(d, d + 1),
                        pattern.position(d + 1, d + 1),
                    ]
                }
            }),
        )?;
        if pattern.nnz() >= u32::MAX as usize {
            return crate::error::input_err(
                "body",
                format!("its tangent has {} entries; positions are u32, at most {} (use a coarser spacing or a smaller body)", pattern.nnz(), u32::MAX - 1),
            );
        }
        let bond_pos: Vec<[u32; 7]> = memory::collect(
            "the bonds' tangent positions",
            (0..nb).map(|b| {
                if !mech_bond[b] {
                    return [0; 7];
                }
                let i = body.bonds.i[b] as usize;
                let j = body.bonds.j[b] as usize;
                let di = dof[i] as usize;
                let dj = dof[j] as usize;
                let c = diag_pos[j];
                [
                    c[0],
                    c[1],
                    c[2],
                    pattern.position(di, dj),
                    pattern.position(di, dj + 1),
                    pattern.position(di + 1, dj),
                    pattern.position(di + 1, dj + 1),
                ]
                .map(|x| x as u32)
            }),
        )?;
        let mut slider_pos = Vec::new();
        let mut slider_diag = Vec::new();
        for c in &constraints {
            if let Some(k) = c.slider {
                let sd = n_dof + k;
                slider_diag.push(pattern.position(sd, sd));
                slider_pos.push(
                    c.points
                        .iter()
                        .map(|&p| {
                            let d = dof[p as usize] as usize;
                            [pattern.position(d, sd), pattern.position(d + 1, sd)]
                        })
                        .collect(),
                );
            }
        }
        let diag_all: Vec<usize> =
            memory::collect("the diagonal positions", (0..n_total).map(|d| pattern.position(d, d)))?;
        let mut constrained = memory::filled("the constrained flags", n, false)?;
        for c in &constraints {
            for &p in &c.points {
                constrained[p as usize] = true;
            }
        }
        let k = law.stiffness_scale();
        let h = body.horizon;
        let eps = options.penalty_beta * k / h;
        let solver = SparseCholesky::with_orderings(
            pattern.try_clone()?,
            &band_orderings(body, &dof, n_dof, n_total)?,
            options.linear_solver,
        )?;
        let nnz = pattern.nnz();
        let options_low_rank_max = options.low_rank_max;
        let (adj_ptr, adj) = point_bonds(body)?;
        let mut first_bond = memory::filled("the first-bond offsets", n + 1, 0u32)?;
        for b in 0..nb {
            let i = body.bonds.i[b] as usize;
            assert!(
                b == 0 || body.bonds.i[b - 1] as usize <= i,
                "bonds must be sorted by their first end"
            );
            first_bond[i + 1] += 1;
        }
        for p in 0..n {
            first_bond[p + 1] += first_bond[p];
        }
        let bond_end: Vec<[u32; 2]> = memory::collect(
            "the bonds' far ends",
            (0..nb).map(|b| {
                let j = body.bonds.j[b];
                [j, if mech_bond[b] { dof[j as usize] } else { 0 }]
            }),
        )?;
        // the bond loops' unchecked indices (with n_dof = 0 they skip every bond)
        assert!(
            bond_end
                .iter()
                .all(|e| (e[0] as usize) < n && (n_dof == 0 || e[1] as usize + 1 < n_dof)),
            "bond ends out of range"
        );
        assert!(
            nnz == 0 || bond_pos.iter().all(|p| p.iter().all(|&x| (x as usize) < nnz)),
            "tangent positions out of range"
        );
        let mut m = Mechanics {
            law,
            options,
            intact: memory::collect("the intact-bond flags", mech_bond.iter().copied())?,
            mech_bond,
            mech,
            unbreakable,
            constraints,
            u: memory::filled("the displacements", n, [0.0; 2])?,
            sliders: vec![0.0; n_slider],
            detached: memory::filled("the point flags", n, false)?,
            stabilized: memory::filled("the point flags", n, false)?,
            held: memory::filled("the point flags", n, false)?,
            intact_count,
            n_weak_holds: 0,
            hold: memory::filled("the hold positions", n, [0.0; 2])?,
            dof,
            n_dof,
            eps,
            bond_weight: body.dv * body.dv / body.vh,
            point_scale: body.dv * k / h,
            bond_pos,
            first_bond,
            bond_end,
            diag_pos,
            slider_pos,
            slider_diag,
            diag_all,
            constrained,
            solver,
            values: memory::filled("the tangent's values", nnz, 0.0)?,
            values_trial: memory::filled("the tangent's values", nnz, 0.0)?,
            grad: memory::filled("the Newton vectors", n_total, 0.0)?,
            step: memory::filled("the Newton vectors", n_total, 0.0)?,
            u_trial: memory::filled("the displacements", n, [0.0; 2])?,
            s_trial: vec![0.0; n_slider],
            pcg: [
                memory::filled("the PCG vectors", n_total, 0.0)?,
                memory::filled("the PCG vectors", n_total, 0.0)?,
                memory::filled("the PCG vectors", n_total, 0.0)?,
                memory::filled("the PCG vectors", n_total, 0.0)?,
            ],
            low_rank: LowRankUpdate::try_new(n_total, options_low_rank_max)?,
            pending_bonds: Vec::new(),
            pending_points: Vec::new(),
            n_solves: 0,
            n_pcg_iterations: 0,
            n_evaluations: 0,
            n_hessian_evaluations: 0,
            assembly_s: 0.0,
            lr_cols: Vec::new(),
            uf_parent: Vec::new(),
            uf_anchored: Vec::new(),
            broken_since_check: Vec::new(),
            adj_ptr,
            adj,
            seen: memory::filled("the connectivity marks", body.n_points(), 0)?,
            seen_stamp: 0,
            queue: Vec::with_capacity(CONNECTIVITY_SEARCH_POINTS),
            scan_forces: memory::filled("the scan's bond forces", nb, [0.0; 2])?,
            scan_forces_valid: false,
        };
        m.update_detached(body);
        Ok(m)
    }

    pub fn n_unknowns(&self) -> usize {
        self.grad.len()
    }

    pub fn penalty_eps(&self) -> f64 {
        self.eps
    }

    pub fn pattern_nnz(&self) -> usize {
        self.values.len()
    }

    pub fn factor_nnz(&self) -> usize {
        self.solver.factor_nnz()
    }

    /// (seconds in factorizations, triangular solve pairs, seconds in them, factor entries)
    pub fn solver_profile(&self) -> (f64, usize, f64, usize) {
        (
            self.solver.factor_seconds(),
            self.solver.n_solves(),
            self.solver.solve_seconds(),
            self.solver.factor_nnz(),
        )
    }

    /// Right-hand-side columns solved so far (every column of a multi-column pass).
    pub fn n_solve_columns(&self) -> usize {
        self.solver.n_solve_columns()
    }

    pub fn n_factorizations(&self) -> usize {
        self.solver.n_factorizations()
    }

    /// Reclassify fragments after bonds broke: union-find over intact mechanical bonds;
    /// components with no constrained point are held (see the module docs).
    pub fn update_detached(&mut self, body: &Body) {
        self.broken_since_check.clear();
        let n = body.n_points();
        // scratch kept between calls: no allocation per breakage round
        let mut parent = std::mem::take(&mut self.uf_parent);
        let mut anchored = std::mem::take(&mut self.uf_anchored);
        parent.clear();
        parent.extend(0..n as u32);
        anchored.clear();
        anchored.resize(n, false);
        fn find(parent: &mut [u32], mut x: u32) -> u32 {
            while parent[x as usize] != x {
                parent[x as usize] = parent[parent[x as usize] as usize];
                x = parent[x as usize];
            }
            x
        }
        for b in 0..body.bonds.len() {
            if self.intact[b] {
                let a = find(&mut parent, body.bonds.i[b]);
                let c = find(&mut parent, body.bonds.j[b]);
                if a != c {
                    parent[a.max(c) as usize] = a.min(c);
                }
            }
        }
        for p in 0..n {
            if self.mech[p] && self.constrained[p] {
                let r = find(&mut parent, p as u32) as usize;
                anchored[r] = true;
            }
        }
        for p in 0..n {
            if !self.mech[p] {
                continue;
            }
            let r = find(&mut parent, p as u32) as usize;
            let det = !anchored[r] || self.held[p];
            if det && !self.detached[p] {
                self.hold[p] = self.u[p];
                self.pending_points.push(p as u32);
            }
            self.detached[p] = det;
        }
        self.uf_parent = parent;
        self.uf_anchored = anchored;
    }

    /// Force applied to the body by each constraint, summed over its group, at the
    /// current state.
    pub fn constraint_forces(&self, body: &Body, lambda: f64) -> Vec<P2> {
        let wp = body.dv * self.eps;
        self.constraints
            .iter()
            .map(|c| {
                let sv = c.slider.map(|k| self.sliders[k]).unwrap_or(0.0);
                let mut f = [0.0; 2];
                for (k, &p) in c.points.iter().enumerate() {
                    let p = p as usize;
                    let t = c.point_term(k, body.points[p], self.u[p], lambda, sv, wp);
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
        self.grad.clone()
    }

    /// Dense copy of the tangent at the current state (tests only: O(n^2) memory).
    pub fn dense_tangent(&mut self, body: &Body, lambda: f64) -> Vec<Vec<f64>> {
        self.evaluate(body, false, lambda, true);
        let n = self.grad.len();
        let mut a = vec![vec![0.0; n]; n];
        let p = self.solver.pattern();
        for (c, col) in p.col_ptr.windows(2).enumerate() {
            for (&r, &v) in p.row_idx[col[0]..col[1]].iter().zip(&self.values[col[0]..col[1]]) {
                a[r][c] = v;
                a[c][r] = v;
            }
        }
        a
    }

    /// Sets unknown `k` (in solver order) to `v`; tests use it to perturb the state.
    pub fn set_unknown(&mut self, k: usize, v: f64) {
        if k >= self.n_dof {
            self.sliders[k - self.n_dof] = v;
            return;
        }
        let p = self.dof.iter().position(|&d| d as usize == k - k % 2).unwrap();
        self.u[p][k % 2] = v;
        self.scan_forces_valid = false;
    }

    pub fn get_unknown(&self, k: usize) -> f64 {
        if k >= self.n_dof {
            return self.sliders[k - self.n_dof];
        }
        let p = self.dof.iter().position(|&d| d as usize == k - k % 2).unwrap();
        self.u[p][k % 2]
    }
}

/// Banded orderings along each axis: unknowns sorted by the point's coordinate along
/// the axis (then across it), sliders last. For a slender body (the column) a band
/// along its length has less fill than AMD; the solver keeps whichever is smallest.
fn band_orderings(body: &Body, dof: &[u32], n_dof: usize, n_total: usize) -> Result<OrderingCandidates> {
    let what = "the band orderings";
    let mut pts: Vec<usize> = memory::with_capacity(what, n_dof / 2)?;
    pts.extend((0..dof.len()).filter(|&p| dof[p] != NONE));
    let mut custom = Vec::new();
    for axis in 0..2 {
        let mut order = memory::collect(what, pts.iter().copied())?;
        order.sort_by(|&a, &b| {
            let (xa, xb) = (body.points[a], body.points[b]);
            (xa[axis], xa[1 - axis]).partial_cmp(&(xb[axis], xb[1 - axis])).unwrap()
        });
        let mut fwd = memory::with_capacity(what, n_total)?;
        for p in order {
            fwd.push(dof[p] as usize);
            fwd.push(dof[p] as usize + 1);
        }
        fwd.extend(n_dof..n_total);
        custom.push(fwd);
    }
    Ok(OrderingCandidates { custom })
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

/// Timing hooks for the benchmark: the three parts of one Newton iteration.
impl<L: BondLaw> Mechanics<L> {
    /// Assembles residual and tangent at the current state.
    pub fn assemble(&mut self, body: &Body, lambda: f64) {
        self.evaluate(body, false, lambda, true);
    }
    /// Numeric factorization of the last assembled tangent.
    pub fn factorize_tangent(&mut self) -> Result<()> {
        self.low_rank.clear();
        self.pending_bonds.clear();
        self.pending_points.clear();
        self.solver.factorize(&self.values)
    }
    /// Solves tangent * step = -residual with the last factorization; returns the step.
    pub fn solve_step(&mut self) -> &[f64] {
        for (s, g) in self.step.iter_mut().zip(self.grad.iter()) {
            *s = -g;
        }
        self.solver.solve_in_place(&mut self.step);
        &self.step
    }
    /// The linear solver's backend.
    pub fn linear_backend(&self) -> Backend {
        self.solver.backend()
    }
    /// A new linear solver for this system's tangent with the given backend, on the
    /// same candidate orderings, for benchmarks that time the backends on one matrix.
    pub fn linear_solver_with(&self, body: &Body, backend: Backend) -> Result<SparseCholesky> {
        let p = self.solver.pattern();
        SparseCholesky::with_orderings(
            p.try_clone()?,
            &band_orderings(body, &self.dof, self.n_dof, p.n())?,
            Some(backend),
        )
    }
    /// The assembled tangent (upper CSC) and residual.
    pub fn tangent_csc(&self) -> (&[usize], &[usize], &[f64], &[f64]) {
        let p = self.solver.pattern();
        (&p.col_ptr, &p.row_idx, &self.values, &self.grad)
    }
}

/// Access for the stability analysis (`stability.rs`), which works on the assembled
/// tangent with the same pattern and factorization.
impl<L: BondLaw> Mechanics<L> {
    /// Point stiffness scale dV k / h [GPa cm of thickness... nodal stiffness units].
    pub fn point_stiffness_scale(&self) -> f64 {
        self.point_scale
    }
    /// Upper-triangle values of the last assembled tangent.
    pub fn tangent_values(&self) -> &[f64] {
        &self.values
    }
    pub fn diagonal_positions(&self) -> &[usize] {
        &self.diag_all
    }
    /// Factorizes a matrix with the tangent's pattern (replaces the preconditioner).
    pub fn factorize_values(&mut self, values: &[f64]) -> Result<()> {
        self.low_rank.clear();
        self.pending_bonds.clear();
        self.pending_points.clear();
        self.solver.factorize(values)
    }
    pub fn solve_values_in_place(&mut self, rhs: &mut [f64]) {
        self.solver.solve_in_place(rhs)
    }
    pub fn tangent_matvec(&self, values: &[f64], x: &[f64], y: &mut [f64]) {
        self.solver.pattern().sym_matvec(values, x, y)
    }
    /// Per-point displacement view of a vector of unknowns (0 off the mechanical system).
    /// Zeroes the unknowns of detached (or held) points in `v`.
    pub fn zero_detached(&self, v: &mut [f64]) {
        for (p, &d) in self.dof.iter().enumerate() {
            if d != NONE && self.detached[p] {
                v[d as usize] = 0.0;
                v[d as usize + 1] = 0.0;
            }
        }
    }

    pub fn unknowns_to_points(&self, v: &[f64]) -> Vec<P2> {
        self.dof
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
            body: BodySpec {
                shape: Shape::Rectangle {
                    min: [0.0, 0.0],
                    max: [2.0, 3.0],
                },
                spacing: 0.5,
                neighbours: 20,
                slits: vec![],
                anchor: None,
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
        assert!(mech.dof.contains(&super::NONE), "the test needs a non-mechanical point");
        for k in 0..mech.n_unknowns() {
            mech.set_unknown(k, 2e-2 * ((k as f64) * 1.3).sin());
        }
        for b in (3..mech.intact.len()).step_by(11) {
            mech.intact[b] = false;
        }
        for p in (0..mech.stabilized.len()).step_by(5) {
            mech.stabilized[p] = true;
        }
        mech.evaluate(&m.body, false, 1.0, true);
        let (grad, values) = (mech.grad.clone(), mech.values.clone());

        let mut g = vec![0.0; grad.len()];
        let mut v = vec![0.0; values.len()];
        let w = mech.bond_weight;
        let bonds = &m.body.bonds;
        for b in 0..bonds.len() {
            if !mech.intact[b] {
                continue;
            }
            let (i, j) = (bonds.i[b] as usize, bonds.j[b] as usize);
            let (r, e) = super::bond_length_direction(&bonds.xi0[b], &mech.u[i], &mech.u[j]);
            let (t, dt) = mech.law.force(&mech.law.bonds()[b], r);
            let f = [w * t * e[0], w * t * e[1]];
            let (di, dj) = (mech.dof[i] as usize, mech.dof[j] as usize);
            g[di] -= f[0];
            g[di + 1] -= f[1];
            g[dj] += f[0];
            g[dj + 1] += f[1];
            let a = w * dt;
            let c = if t < 0.0
                && (mech.options.drop_compressive_geometric_stiffness || mech.stabilized[i] || mech.stabilized[j])
            {
                0.0
            } else {
                w * t / r
            };
            let kxx = a * e[0] * e[0] + c * (1.0 - e[0] * e[0]);
            let kxy = (a - c) * e[0] * e[1];
            let kyy = a * e[1] * e[1] + c * (1.0 - e[1] * e[1]);
            let (pi, pj) = (mech.diag_pos[i], mech.diag_pos[j]);
            let pat = mech.solver.pattern();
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
