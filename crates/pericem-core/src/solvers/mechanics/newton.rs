//! Newton's method on the assembled system: a step by PCG on the last factorization
//! (with the Woodbury correction of the bonds broken since) or by a fresh
//! factorization, then a line search with cut-back, and the convergence tests.

use super::*;

impl<L: BondLaw> Mechanics<L> {
    /// Newton-Raphson solve of the equilibrium at load factor `lambda`, from the current
    /// state. On failure the state is left at the last accepted iterate.
    pub fn solve(&mut self, body: &Body, lambda: f64) -> NewtonReport {
        self.n_solves += 1;
        let mut rep = NewtonReport::default();
        let h = body.horizon;
        let opts = self.options.clone();
        let floor = 1e-13 * self.point_scale * h;
        // residual norms of the last `stagnation_window` iterations (ring buffer)
        let window = opts.stagnation_window.min(32);
        let mut history = [0.0f64; 32];
        // Some(scale): `grad` and `values` already hold the gradient and the tangent of
        // the current state (its accepted trial assembled them)
        let mut evaluated: Option<f64> = None;
        for it in 0..=opts.max_iterations {
            let scale = match evaluated.take() {
                Some(sc) => {
                    std::mem::swap(&mut self.values, &mut self.values_trial);
                    sc
                }
                None => self.evaluate(body, false, lambda, true),
            };
            let rn = norm(&self.grad);
            rep.residual = rn;
            rep.force_scale = scale;
            rep.iterations = it;
            if !rn.is_finite() {
                rep.failure = Some(SolveFailure::NonFinite);
                return rep;
            }
            // relative test, with an absolute floor (not scaled by rtol: at zero load the
            // scale vanishes and rtol * floor would sit below round-off)
            if rn <= (opts.rtol * scale).max(floor) {
                return rep;
            }
            if it == opts.max_iterations {
                break;
            }
            if window > 0 {
                if it >= window && rn > opts.stagnation_ratio * history[it % window] {
                    // stalled within a thousand tolerances: the residual's round-off
                    // floor (as for a line search that finds no descent, below)
                    if rn <= (1e3 * opts.rtol * scale).max(floor) {
                        return rep;
                    }
                    rep.failure = Some(SolveFailure::NoConvergence);
                    return rep;
                }
                history[it % window] = rn;
            }
            let reused = opts.reuse_factorization
                && self.solver.is_factorized()
                && {
                    // PCG's first preconditioned residual, solved with the new columns
                    let z = std::mem::take(&mut self.pcg[1]);
                    let (z, ok) = self.flush_pending_solving_minus_gradient(body, z);
                    self.pcg[1] = z;
                    ok
                }
                && self.pcg_step(
                    opts.pcg_max_iterations,
                    opts.pcg_rtol
                        .max(opts.pcg_target_fraction * (opts.rtol * scale).max(floor) / rn),
                );
            if !reused {
                self.low_rank.clear();
                self.pending_bonds.clear();
                self.pending_points.clear();
                if self.solver.factorize(&self.values).is_err() {
                    rep.failure = Some(SolveFailure::NotPositiveDefinite);
                    return rep;
                }
                for (s, g) in self.step.iter_mut().zip(self.grad.iter()) {
                    *s = -g;
                }
                self.solver.solve_in_place(&mut self.step);
            }
            let du_max = self.step.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            // backtracking on the residual norm
            let mut alpha = 1.0;
            let mut accepted = false;
            let mut converged = false;
            // the tangent at the first trial when the step is unlikely to converge
            let spec = opts.speculative_tangent_ratio > 0.0
                && rn > opts.speculative_tangent_ratio * (opts.rtol * scale).max(floor);
            let mut trial_tangent = false;
            let mut trial_scale = 0.0;
            for c in 0..=opts.max_cutbacks {
                self.set_trial(alpha);
                trial_tangent = spec && c == 0;
                // a speculative tangent goes to `values_trial`: `values` keeps the
                // current state's until that trial becomes the current state
                if trial_tangent {
                    std::mem::swap(&mut self.values, &mut self.values_trial);
                }
                let st = self.evaluate(body, true, lambda, trial_tangent);
                if trial_tangent {
                    std::mem::swap(&mut self.values, &mut self.values_trial);
                }
                trial_scale = st;
                let rt = norm(&self.grad);
                if rt.is_finite() && (rt < rn || rt <= (opts.rtol * scale).max(floor)) {
                    accepted = true;
                    // the next iteration's first test, made here: it would evaluate the
                    // same state again (the scale is that of the trial state)
                    if rt <= (opts.rtol * st).max(floor) {
                        converged = true;
                        rep.residual = rt;
                        rep.force_scale = st;
                    }
                    break;
                }
                alpha *= 0.5;
                rep.cutbacks += 1;
            }
            if !accepted {
                // no descent possible: at the residual's round-off floor this is
                // convergence, otherwise a genuine failure
                if rn <= (1e3 * opts.rtol * scale).max(floor) {
                    return rep;
                }
                rep.failure = Some(SolveFailure::NoConvergence);
                return rep;
            }
            std::mem::swap(&mut self.u, &mut self.u_trial);
            std::mem::swap(&mut self.sliders, &mut self.s_trial);
            if converged {
                rep.iterations = it + 1;
                return rep;
            }
            let u_max = self.u.iter().fold(0.0f64, |a, v| a.max(v[0].abs()).max(v[1].abs()));
            if alpha * du_max <= opts.utol * u_max.max(1e-9 * h) {
                // increment negligible: accept if the residual is also small (the
                // accepted trial's gradient and scale are those of the current state)
                let rn2 = norm(&self.grad);
                if rn2 <= (1e2 * opts.rtol * trial_scale).max(floor) {
                    rep.iterations = it + 1;
                    rep.residual = rn2;
                    return rep;
                }
            }
            if trial_tangent {
                evaluated = Some(trial_scale);
            }
        }
        rep.failure = Some(SolveFailure::NoConvergence);
        rep
    }

    /// Newton step by conjugate gradients on the current tangent, preconditioned with
    /// the last factorization (of an earlier tangent). Returns false (step unusable)
    /// when it does not reach `rtol` within `max_it` or meets p^T K p <= 0. The step
    /// then comes from a fresh factorization, which also decides positive definiteness.
    pub(super) fn pcg_step(&mut self, max_it: usize, rtol: f64) -> bool {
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
            let slack = self.options.pcg_pace_slack;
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

    pub(super) fn set_trial(&mut self, alpha: f64) {
        for p in 0..self.u.len() {
            if self.dof[p] == NONE {
                self.u_trial[p] = self.u[p];
                continue;
            }
            let d = self.dof[p] as usize;
            self.u_trial[p] = [
                self.u[p][0] + alpha * self.step[d],
                self.u[p][1] + alpha * self.step[d + 1],
            ];
        }
        for k in 0..self.sliders.len() {
            self.s_trial[k] = self.sliders[k] + alpha * self.step[self.n_dof + k];
        }
    }
}
