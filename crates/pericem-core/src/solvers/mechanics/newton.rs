//! Newton's method on the assembled system: a step by PCG on the last factorization
//! (with the Woodbury correction of the bonds broken since) or by a fresh
//! factorization, then a line search with cut-back, and the convergence tests. The
//! iteration (`Mechanics::solve`) is the sequence of those named parts.

use super::*;

/// The linear solver of the tangent and the Newton iteration's work arrays.
pub(crate) struct NewtonSolver {
    pub(super) solver: SparseCholesky,
    /// Upper-triangle values of the assembled tangent (the pattern's order).
    pub(super) values: Vec<f64>,
    /// The tangent of a speculative trial state (`SolverOptions::speculative_tangent_ratio`),
    /// moved into `values` only when that state becomes the next iteration's.
    pub(super) values_trial: Vec<f64>,
    /// The energy gradient (the residual) of the last evaluated state, and the step.
    pub(super) grad: Vec<f64>,
    pub(super) step: Vec<f64>,
    /// The line search's trial state.
    pub(super) u_trial: Vec<P2>,
    pub(super) s_trial: Vec<f64>,
    /// PCG's residual, preconditioned residual, direction and product.
    pub(super) pcg: [Vec<f64>; 4],
    pub(super) low_rank: LowRankUpdate,
    /// Bonds broken and points detached since the last factorization, not yet in
    /// `low_rank`.
    pub(super) pending_bonds: Vec<u32>,
    pub(super) pending_points: Vec<u32>,
    /// Scratch: low-rank columns of the pending breaks (no allocation per flush).
    pub(super) lr_cols: Vec<UpdateColumn>,
    /// Forces w t e of the intact bonds at the current state, from the last
    /// `overstrained_keeping_forces` scan, while `scan_forces_valid`: the next
    /// gradient-only evaluation reads them instead of recomputing them (the same
    /// expressions, so the same bits). Every evaluation clears the flag.
    pub(super) scan_forces: Vec<[f64; 2]>,
    pub(super) scan_forces_valid: bool,
    pub(super) n_solves: usize,
    pub(super) n_pcg_iterations: usize,
    /// Bond-loop evaluations (gradient, and with `hessian` the tangent) and the seconds
    /// spent in them.
    pub(super) n_evaluations: usize,
    pub(super) n_hessian_evaluations: usize,
    pub(super) assembly_s: f64,
}

impl NewtonSolver {
    /// The work arrays of `solver`'s system on `body` with `n_slider` sliders, and room
    /// for `low_rank_max` Woodbury columns, allocated fallibly (`memory.rs`).
    pub(super) fn new(
        solver: SparseCholesky,
        body: &Body,
        n_slider: usize,
        low_rank_max: usize,
    ) -> Result<NewtonSolver> {
        let (n, nb) = (body.n_points(), body.bonds.len());
        let nnz = solver.pattern().nnz();
        let n_total = solver.pattern().n();
        Ok(NewtonSolver {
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
            low_rank: LowRankUpdate::try_new(n_total, low_rank_max)?,
            pending_bonds: Vec::new(),
            pending_points: Vec::new(),
            lr_cols: Vec::new(),
            scan_forces: memory::filled("the scan's bond forces", nb, [0.0; 2])?,
            scan_forces_valid: false,
            n_solves: 0,
            n_pcg_iterations: 0,
            n_evaluations: 0,
            n_hessian_evaluations: 0,
            assembly_s: 0.0,
        })
    }

    /// A copy of the solver with its factorization, Woodbury correction, queued breaks,
    /// kept scan forces and counters: Newton continued from the copy takes the same
    /// steps, to the bit, as from the original (`Mechanics::try_clone`). Between solves
    /// the tangent's values, the Newton and PCG vectors and the trial state are work
    /// space that every solve writes before it reads (the first evaluation assembles
    /// the tangent): the copy gets them zeroed, not copied (the resume test compares
    /// bits, so a read of one of them would show).
    pub(super) fn try_clone(&self) -> Result<NewtonSolver> {
        let what = "a copy of the Newton work space";
        let n = self.grad.len();
        let zeroed = |len: usize| memory::zeroed(what, len);
        Ok(NewtonSolver {
            solver: self.solver.try_clone()?,
            values: zeroed(self.values.len())?,
            values_trial: zeroed(self.values_trial.len())?,
            grad: zeroed(n)?,
            step: zeroed(n)?,
            u_trial: memory::filled(what, self.u_trial.len(), [0.0; 2])?,
            s_trial: self.s_trial.clone(),
            pcg: [zeroed(n)?, zeroed(n)?, zeroed(n)?, zeroed(n)?],
            low_rank: self.low_rank.try_clone()?,
            pending_bonds: self.pending_bonds.clone(),
            pending_points: self.pending_points.clone(),
            lr_cols: Vec::new(),
            scan_forces: if self.scan_forces_valid {
                memory::copy(what, &self.scan_forces)?
            } else {
                memory::filled(what, self.scan_forces.len(), [0.0; 2])?
            },
            scan_forces_valid: self.scan_forces_valid,
            n_solves: self.n_solves,
            n_pcg_iterations: self.n_pcg_iterations,
            n_evaluations: self.n_evaluations,
            n_hessian_evaluations: self.n_hessian_evaluations,
            assembly_s: self.assembly_s,
        })
    }

    /// Forgets the Woodbury correction and the queued breaks: a fresh factorization
    /// follows.
    pub(super) fn forget_corrections(&mut self) {
        self.low_rank.clear();
        self.pending_bonds.clear();
        self.pending_points.clear();
    }

    /// step = -K^-1 grad with a fresh factorization of the assembled tangent. False
    /// (no step) on a non-positive pivot.
    pub(super) fn factorized_step(&mut self) -> bool {
        self.forget_corrections();
        if self.solver.factorize(&self.values).is_err() {
            return false;
        }
        for (s, g) in self.step.iter_mut().zip(self.grad.iter()) {
            *s = -g;
        }
        self.solver.solve_in_place(&mut self.step);
        true
    }

    /// Newton step by conjugate gradients on the current tangent, preconditioned with
    /// the last factorization (of an earlier tangent). Returns false (step unusable)
    /// when it does not reach `rtol` within `max_it`, falls behind the pace `slack`
    /// (`SolverOptions::pcg_pace_slack`) or meets p^T K p <= 0. The step then comes
    /// from a fresh factorization, which also decides positive definiteness.
    pub(super) fn pcg_step(&mut self, max_it: usize, rtol: f64, slack: f64) -> bool {
        let [r, z, p, q] = &mut self.pcg;
        let x = &mut self.step;
        x.iter_mut().for_each(|v| *v = 0.0);
        for (ri, g) in r.iter_mut().zip(self.grad.iter()) {
            *ri = -g;
        }
        let bnorm = r.iter().map(|v| v * v).sum::<f64>().sqrt();
        if bnorm == 0.0 {
            return true;
        }
        // z = M^-1 r already (`flush_pending_solving`)
        p.copy_from_slice(z);
        let mut rz: f64 = r.iter().zip(z.iter()).map(|(a, b)| a * b).sum();
        for it in 0..max_it {
            self.solver.pattern().sym_matvec(&self.values, p, q);
            let pq: f64 = p.iter().zip(q.iter()).map(|(a, b)| a * b).sum();
            if !(pq > 0.0) {
                self.n_pcg_iterations += it + 1;
                return false;
            }
            let alpha = rz / pq;
            for ((xi, ri), (pi, qi)) in x.iter_mut().zip(r.iter_mut()).zip(p.iter().zip(q.iter())) {
                *xi += alpha * pi;
                *ri -= alpha * qi;
            }
            let rn = r.iter().map(|v| v * v).sum::<f64>().sqrt();
            if rn <= rtol * bnorm {
                self.n_pcg_iterations += it + 1;
                return true;
            }
            if slack > 0.0 && it + 1 < max_it && rn > slack * bnorm * rtol.powf((it + 1) as f64 / max_it as f64) {
                self.n_pcg_iterations += it + 1;
                return false;
            }
            z.copy_from_slice(r);
            if !self.low_rank.apply(&mut self.solver, z) {
                self.n_pcg_iterations += it + 1;
                return false;
            }
            let rz_new: f64 = r.iter().zip(z.iter()).map(|(a, b)| a * b).sum();
            let beta = rz_new / rz;
            rz = rz_new;
            for (pi, zi) in p.iter_mut().zip(z.iter()) {
                *pi = zi + beta * *pi;
            }
        }
        self.n_pcg_iterations += max_it;
        false
    }
}

/// The convergence test's target: `rtol` times the force scale, with an absolute floor
/// (not scaled by rtol: at zero load the scale vanishes and rtol * floor would sit below
/// round-off).
#[inline]
fn target(rtol: f64, scale: f64, floor: f64) -> f64 {
    (rtol * scale).max(floor)
}

/// The stagnation test (`SolverOptions::stagnation_window`): the residual norms of the
/// last `window` iterations in a ring buffer.
struct Stagnation {
    window: usize,
    ratio: f64,
    history: [f64; 32],
}

impl Stagnation {
    fn new(window: usize, ratio: f64) -> Stagnation {
        Stagnation {
            window: window.min(32),
            ratio,
            history: [0.0; 32],
        }
    }

    /// Whether iteration `it`'s residual `rn` has not fallen below `ratio` times its
    /// value `window` iterations earlier; records it otherwise.
    fn stalled(&mut self, it: usize, rn: f64) -> bool {
        if self.window == 0 {
            return false;
        }
        if it >= self.window && rn > self.ratio * self.history[it % self.window] {
            return true;
        }
        self.history[it % self.window] = rn;
        false
    }
}

/// A trial state the line search accepted.
struct Accepted {
    /// The step length taken.
    alpha: f64,
    /// The trial's residual norm and force scale.
    residual: f64,
    scale: f64,
    /// Its residual passes the convergence test.
    converged: bool,
    /// Its tangent was assembled with it (into `values_trial`).
    tangent: bool,
}

impl<L: BondLaw> Mechanics<L> {
    /// Newton-Raphson solve of the equilibrium at load factor `lambda`, from the current
    /// state. On failure the state is left at the last accepted iterate.
    pub fn solve(&mut self, body: &Body, lambda: f64) -> NewtonReport {
        self.newton.n_solves += 1;
        let mut rep = NewtonReport::default();
        let h = body.horizon;
        let opts = self.options.clone();
        let floor = 1e-13 * self.layout.point_scale * h;
        let mut stagnation = Stagnation::new(opts.stagnation_window, opts.stagnation_ratio);
        // Some(scale): `grad` and `values_trial` already hold the gradient and the
        // tangent of the current state (its accepted trial assembled them)
        let mut evaluated: Option<f64> = None;
        for it in 0..=opts.max_iterations {
            let scale = match evaluated.take() {
                Some(sc) => {
                    std::mem::swap(&mut self.newton.values, &mut self.newton.values_trial);
                    sc
                }
                None => self.evaluate(body, false, lambda, true),
            };
            let rn = norm(&self.newton.grad);
            rep.residual = rn;
            rep.force_scale = scale;
            rep.iterations = it;
            if !rn.is_finite() {
                rep.failure = Some(SolveFailure::NonFinite);
                return rep;
            }
            if rn <= target(opts.rtol, scale, floor) {
                return rep;
            }
            if it == opts.max_iterations {
                break;
            }
            if stagnation.stalled(it, rn) {
                // stalled within a thousand tolerances: the residual's round-off floor
                // (as for a line search that finds no descent, below)
                if !at_round_off_floor(rn, &opts, scale, floor) {
                    rep.failure = Some(SolveFailure::NoConvergence);
                }
                return rep;
            }
            if !self.direction(body, &opts, rn, target(opts.rtol, scale, floor)) {
                rep.failure = Some(SolveFailure::NotPositiveDefinite);
                return rep;
            }
            let du_max = self.newton.step.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            // the tangent at the first trial when the step is unlikely to converge
            let speculative = opts.speculative_tangent_ratio > 0.0
                && rn > opts.speculative_tangent_ratio * target(opts.rtol, scale, floor);
            let Some(trial) = self.line_search(body, lambda, &opts, rn, scale, floor, speculative, &mut rep) else {
                // no descent possible: at the residual's round-off floor this is
                // convergence, otherwise a genuine failure
                if !at_round_off_floor(rn, &opts, scale, floor) {
                    rep.failure = Some(SolveFailure::NoConvergence);
                }
                return rep;
            };
            self.accept_trial();
            if trial.converged {
                rep.iterations = it + 1;
                rep.residual = trial.residual;
                rep.force_scale = trial.scale;
                return rep;
            }
            if self.increment_negligible(trial.alpha * du_max, opts.utol, h) {
                // accept if the residual is also small (the accepted trial's gradient
                // and scale are those of the current state)
                let rn2 = norm(&self.newton.grad);
                if rn2 <= target(1e2 * opts.rtol, trial.scale, floor) {
                    rep.iterations = it + 1;
                    rep.residual = rn2;
                    return rep;
                }
            }
            if trial.tangent {
                evaluated = Some(trial.scale);
            }
        }
        rep.failure = Some(SolveFailure::NoConvergence);
        rep
    }

    /// The Newton direction into `step`: PCG preconditioned by the last factorization
    /// (with the queued breaks moved into its Woodbury correction) while that works,
    /// to a tolerance loosened towards `pcg_target_fraction` of the convergence
    /// `target` relative to the residual `rn`; else a fresh factorization. False on a
    /// non-positive pivot of that factorization.
    fn direction(&mut self, body: &Body, opts: &SolverOptions, rn: f64, target: f64) -> bool {
        let reused = opts.reuse_factorization
            && self.newton.solver.is_factorized()
            && {
                // PCG's first preconditioned residual, solved with the new columns
                let z = std::mem::take(&mut self.newton.pcg[1]);
                let (z, ok) = self.flush_pending_solving_minus_gradient(body, z);
                self.newton.pcg[1] = z;
                ok
            }
            && self.newton.pcg_step(
                opts.pcg_max_iterations,
                opts.pcg_rtol.max(opts.pcg_target_fraction * target / rn),
                opts.pcg_pace_slack,
            );
        reused || self.newton.factorized_step()
    }

    /// Backtracking on the residual norm along `step` from residual `rn` (force scale
    /// `scale`): halves the step up to `max_cutbacks` times (counted in `rep`) until a
    /// trial's residual is finite and below `rn` or the convergence target. With
    /// `speculative`, the first trial also assembles its tangent (into `values_trial`).
    /// A trial that converges records its residual and scale in `rep`. None: no trial
    /// accepted.
    #[allow(clippy::too_many_arguments)]
    fn line_search(
        &mut self,
        body: &Body,
        lambda: f64,
        opts: &SolverOptions,
        rn: f64,
        scale: f64,
        floor: f64,
        speculative: bool,
        rep: &mut NewtonReport,
    ) -> Option<Accepted> {
        let mut alpha = 1.0;
        for c in 0..=opts.max_cutbacks {
            self.set_trial(alpha);
            let tangent = speculative && c == 0;
            // a speculative tangent goes to `values_trial`: `values` keeps the current
            // state's until that trial becomes the current state
            if tangent {
                std::mem::swap(&mut self.newton.values, &mut self.newton.values_trial);
            }
            let st = self.evaluate(body, true, lambda, tangent);
            if tangent {
                std::mem::swap(&mut self.newton.values, &mut self.newton.values_trial);
            }
            let rt = norm(&self.newton.grad);
            if rt.is_finite() && (rt < rn || rt <= target(opts.rtol, scale, floor)) {
                // the next iteration's first test, made here: it would evaluate the
                // same state again (the scale is that of the trial state)
                let converged = rt <= target(opts.rtol, st, floor);
                if converged {
                    rep.residual = rt;
                    rep.force_scale = st;
                }
                return Some(Accepted {
                    alpha,
                    residual: rt,
                    scale: st,
                    converged,
                    tangent,
                });
            }
            alpha *= 0.5;
            rep.cutbacks += 1;
        }
        None
    }

    /// The trial state becomes the current state.
    pub(super) fn accept_trial(&mut self) {
        std::mem::swap(&mut self.state.u, &mut self.newton.u_trial);
        std::mem::swap(&mut self.state.sliders, &mut self.newton.s_trial);
    }

    /// Whether an increment of largest entry `du` is negligible: at most `utol` times
    /// the largest displacement, with a floor of 1e-9 of the horizon `h`.
    fn increment_negligible(&self, du: f64, utol: f64, h: f64) -> bool {
        let u_max = self
            .state
            .u
            .iter()
            .fold(0.0f64, |a, v| a.max(v[0].abs()).max(v[1].abs()));
        du <= utol * u_max.max(1e-9 * h)
    }

    pub(super) fn set_trial(&mut self, alpha: f64) {
        for p in 0..self.state.u.len() {
            if self.layout.dof[p] == NONE {
                self.newton.u_trial[p] = self.state.u[p];
                continue;
            }
            let d = self.layout.dof[p] as usize;
            self.newton.u_trial[p] = [
                self.state.u[p][0] + alpha * self.newton.step[d],
                self.state.u[p][1] + alpha * self.newton.step[d + 1],
            ];
        }
        for k in 0..self.state.sliders.len() {
            self.newton.s_trial[k] = self.state.sliders[k] + alpha * self.newton.step[self.layout.n_dof + k];
        }
    }
}

/// A residual `rn` within a thousand convergence tolerances: the residual's round-off
/// floor, where a stalled iteration or a line search without descent counts as
/// converged.
fn at_round_off_floor(rn: f64, opts: &SolverOptions, scale: f64, floor: f64) -> bool {
    rn <= target(1e3 * opts.rtol, scale, floor)
}
