//! Bond breaks inside the mechanics: the overstrain scan (keeping its forces for the
//! next evaluation), breaking a bond and holding weakly bonded ends, the bounded
//! connectivity check after breaks, the Woodbury flush of queued breaks, and the
//! linear prediction of the state after a break.

use super::*;

/// A chord step along which the tangent's curvature falls below this fraction of the
/// reused factorization's hands the state to a full Newton solve
/// (`Mechanics::predict_to_equilibrium`).
const CHORD_MIN_CURVATURE: f64 = 0.5;

impl<L: BondLaw> Mechanics<L> {
    /// One linearized step from the current state, without line search or convergence
    /// test: u <- u - M^-1 R(u), with M the last factorization corrected (Woodbury) for
    /// the bonds broken and points detached since; when that is unusable, the tangent
    /// at the current state is factorized first. Used by the breakage schedule to
    /// predict the state after a break (`BreakageSchedule::linear_prediction`); the
    /// schedule always finishes with a full `solve`. Err (state unchanged) on a
    /// non-positive pivot, a non-finite residual, or a step larger than 5 % of the
    /// horizon anywhere: the linearization is not to be trusted that far, and the
    /// caller makes a full solve instead.
    pub fn predict(&mut self, body: &Body, lambda: f64) -> std::result::Result<(), SolveFailure> {
        self.evaluate(body, false, lambda, false);
        if !self.newton.grad.iter().all(|g| g.is_finite()) {
            return Err(SolveFailure::NonFinite);
        }
        let usable = self.newton.solver.is_factorized() && {
            let st = std::mem::take(&mut self.newton.step);
            let (st, ok) = self.flush_pending_solving_minus_gradient(body, st);
            self.newton.step = st;
            ok
        };
        if usable {
            return self.take_predicted_step(body);
        }
        self.evaluate(body, false, lambda, true);
        if !self.newton.factorized_step() {
            return Err(SolveFailure::NotPositiveDefinite);
        }
        self.take_predicted_step(body)
    }

    /// The linear prediction iterated to equilibrium: after `predict`, chord steps
    /// u <- u - M^-1 R(u) with the same corrected factorization M (no new tangent, no
    /// PCG), until the residual passes `solve`'s convergence test (or `tolerance` times
    /// its target). Break decisions made on the result are then made on an equilibrium,
    /// as on the exact path, at a fraction of a Newton solve's cost (M is the exact tangent of the last
    /// factorization less the broken bonds; only the state's drift since separates it
    /// from the current tangent). Ok(steps) when converged within `max_steps` chord
    /// steps (the prediction is step 1). Err when a step is refused, the residual stops
    /// falling by at least half per step, or `max_steps` are spent: the state is then
    /// the last iterate taken (or unchanged, if the first prediction was refused) and
    /// the caller makes a full solve from it.
    pub fn predict_to_equilibrium(
        &mut self,
        body: &Body,
        lambda: f64,
        max_steps: usize,
        tolerance: f64,
    ) -> std::result::Result<usize, SolveFailure> {
        self.predict(body, lambda)?;
        let floor = 1e-13 * self.layout.point_scale * body.horizon;
        let mut last = f64::INFINITY;
        // the residual before the step just taken (PCG's buffers are idle here)
        self.newton.pcg[0].copy_from_slice(&self.newton.grad);
        for k in 1..=max_steps {
            let scale = self.evaluate(body, false, lambda, false);
            let rn = norm(&self.newton.grad);
            if !rn.is_finite() {
                return Err(SolveFailure::NonFinite);
            }
            if rn <= (tolerance * self.options.rtol * scale).max(floor) {
                return Ok(k);
            }
            // the secant curvature along the step d = -M^-1 R0 against M's:
            // d.(R1 - R0) / d.(-R0) = d.K d / d.M d. Newton's PCG starts along the same
            // d and gives up on non-positive curvature; a tangent much softer than M
            // along d is where a local mechanism or a structural limit may be near, and
            // a full Newton solve (with its definiteness checks) decides there
            let (mut dk, mut dm) = (0.0, 0.0);
            for ((d, r1), r0) in self
                .newton
                .step
                .iter()
                .zip(self.newton.grad.iter())
                .zip(self.newton.pcg[0].iter())
            {
                dk += d * (r1 - r0);
                dm -= d * r0;
            }
            if !(dm > 0.0 && dk > CHORD_MIN_CURVATURE * dm) {
                break;
            }
            // (`predict` succeeded, so a factorization exists, and nothing below drops it)
            if k == max_steps || rn > 0.5 * last {
                break;
            }
            last = rn;
            self.newton.pcg[0].copy_from_slice(&self.newton.grad);
            let st = std::mem::take(&mut self.newton.step);
            let (st, ok) = self.flush_pending_solving_minus_gradient(body, st);
            self.newton.step = st;
            if !ok {
                break;
            }
            self.take_predicted_step(body)?;
        }
        Err(SolveFailure::NoConvergence)
    }

    pub(super) fn take_predicted_step(&mut self, body: &Body) -> std::result::Result<(), SolveFailure> {
        let big = self.newton.step.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if !big.is_finite() {
            return Err(SolveFailure::NonFinite);
        }
        if big > self.options.prediction_step_cap * body.horizon {
            return Err(SolveFailure::NoConvergence);
        }
        self.set_trial(1.0);
        self.accept_trial();
        Ok(())
    }

    /// Breaks bond `b` (permanently), queues it for the low-rank correction, and holds
    /// an end it leaves weakly bonded (`SolverOptions::weak_point_bonds`).
    pub fn break_bond(&mut self, body: &Body, b: usize) {
        if self.state.intact[b] {
            self.state.intact[b] = false;
            self.newton.pending_bonds.push(b as u32);
            self.connectivity.note_break(b as u32);
            let weak = self.options.weak_point_bonds as u32;
            for p in [body.bonds.i[b] as usize, body.bonds.j[b] as usize] {
                self.state.intact_count[p] -= 1;
                let c = self.state.intact_count[p];
                if weak > 0 && c > 0 && c <= weak && !self.state.held[p] && self.layout.dof[p] != NONE {
                    self.state.held[p] = true;
                    self.state.n_weak_holds += 1;
                    if !self.state.detached[p] {
                        self.state.detached[p] = true;
                        self.state.hold[p] = self.state.u[p];
                        self.newton.pending_points.push(p as u32);
                    }
                }
            }
        }
    }

    /// `update_detached` after bonds broke, skipped when it provably changes nothing
    /// (`ConnectivityTracker::update_after_breaks`).
    pub fn update_detached_after_breaks(&mut self, body: &Body) {
        self.connectivity
            .update_after_breaks(body, &self.layout, &mut self.state, &mut self.newton.pending_points);
    }

    /// `flush_pending_solving` with the right-hand side -grad, in the buffer `out`
    /// (taken from and handed back to the caller's field); the flag as there.
    pub(super) fn flush_pending_solving_minus_gradient(&mut self, body: &Body, mut out: Vec<f64>) -> (Vec<f64>, bool) {
        for (o, g) in out.iter_mut().zip(self.newton.grad.iter()) {
            *o = -g;
        }
        let ok = self.flush_pending_solving(body, &mut out);
        (out, ok)
    }

    /// Moves the queued bond breaks and detachments into the Woodbury correction of the
    /// current factorization: a broken bond removes its tangent at the current state
    /// (material term along e, initial-stress term across it), a detached point adds its
    /// hold spring. Returns false when the correction cannot be used (disabled or over
    /// budget, or a singular correction): the caller refactorizes. It also sets `rhs`
    /// to M^-1 rhs, M the corrected factorization, with its forward pass shared with
    /// the new columns'.
    pub(super) fn flush_pending_solving(&mut self, body: &Body, rhs: &mut [f64]) -> bool {
        if self.newton.pending_bonds.is_empty() && self.newton.pending_points.is_empty() {
            if self.newton.low_rank.is_exhausted() {
                return false;
            }
            return self.newton.low_rank.apply(&mut self.newton.solver, rhs);
        }
        if self.options.low_rank_max == 0 {
            return false;
        }
        let w = self.layout.bond_weight;
        let drop_geo = self.options.drop_compressive_geometric_stiffness;
        let bonds = &body.bonds;
        let cols = &mut self.newton.lr_cols;
        cols.clear();
        for k in 0..self.newton.pending_bonds.len() {
            let b = self.newton.pending_bonds[k] as usize;
            let (i, j) = (bonds.i[b] as usize, bonds.j[b] as usize);
            let (r, e) = bond_length_direction(&bonds.xi0[b], &self.state.u[i], &self.state.u[j]);
            let (t, dt) = self.law.force(&self.law.bonds()[b], r);
            let a = w * dt;
            let c = if t < 0.0 && (drop_geo || self.state.stabilized[i] || self.state.stabilized[j]) {
                0.0
            } else {
                w * t / r
            };
            let (di, dj) = (self.layout.dof[i] as usize, self.layout.dof[j] as usize);
            let n = [-e[1], e[0]];
            cols.push(([(di, -e[0]), (di + 1, -e[1]), (dj, e[0]), (dj + 1, e[1])], 4, -a));
            cols.push(([(di, -n[0]), (di + 1, -n[1]), (dj, n[0]), (dj + 1, n[1])], 4, -c));
        }
        let det = self.options.detached_spring * self.layout.point_scale;
        for k in 0..self.newton.pending_points.len() {
            let d = self.layout.dof[self.newton.pending_points[k] as usize] as usize;
            cols.push(([(d, 1.0), (0, 0.0), (0, 0.0), (0, 0.0)], 1, det));
            cols.push(([(d + 1, 1.0), (0, 0.0), (0, 0.0), (0, 0.0)], 1, det));
        }
        if !self
            .newton
            .low_rank
            .push_many_solving(&mut self.newton.solver, cols, Some(rhs))
        {
            return false;
        }
        self.newton.pending_bonds.clear();
        self.newton.pending_points.clear();
        true
    }

    /// Intact, breakable bonds whose overstrain exceeds `inflation`, as (overstrain, bond).
    pub fn overstrained(&self, body: &Body, inflation: f64, out: &mut Vec<(f64, u32)>) {
        self.scan::<false>(body, inflation, out, &mut []);
    }

    /// `overstrained`, keeping the forces of all intact bonds at this state for the next
    /// gradient evaluation (`scan_forces`): a linear prediction after breaks evaluates
    /// the residual of the same state, less the broken bonds. Each force is computed by
    /// the evaluation's own expressions, so the evaluation's sums are the same bits.
    pub(crate) fn overstrained_keeping_forces(&mut self, body: &Body, inflation: f64, out: &mut Vec<(f64, u32)>) {
        let mut kept = std::mem::take(&mut self.newton.scan_forces);
        self.scan::<true>(body, inflation, out, &mut kept);
        self.newton.scan_forces = kept;
        self.newton.scan_forces_valid = true;
    }

    /// The overstrain scan, by runs of bonds with the same first end (as the bond loop of
    /// `evaluate_untimed`), keeping the bond forces in `kept` if `KEEP`.
    pub(super) fn scan<const KEEP: bool>(
        &self,
        body: &Body,
        inflation: f64,
        out: &mut Vec<(f64, u32)>,
        kept: &mut [[f64; 2]],
    ) {
        out.clear();
        let bonds = &body.bonds;
        let params = self.law.bonds();
        let w = self.layout.bond_weight;
        let u = &self.state.u;
        let nb = bonds.len();
        let mut none: [[f64; 2]; 0] = [];
        let kept: &mut [[f64; 2]] = if KEEP { &mut kept[..nb] } else { &mut none };
        for i in 0..u.len() {
            let (b0, b1) = (
                self.layout.first_bond[i] as usize,
                self.layout.first_bond[i + 1] as usize,
            );
            if b0 == b1 {
                continue;
            }
            let ui = u[i];
            let run = bonds.xi0[b0..b1]
                .iter()
                .zip(&self.layout.bond_end[b0..b1])
                .zip(&self.state.intact[b0..b1])
                .zip(&self.layout.unbreakable[b0..b1])
                .zip(&params[b0..b1]);
            for (k, ((((xi0, end), &intact), &unbreakable), prm)) in run.enumerate() {
                if !intact || (!KEEP && unbreakable) {
                    continue;
                }
                let b = b0 + k;
                // SAFETY: j < n points, checked in `TangentLayout::new`; u holds n points
                let (r, e) = bond_length_direction(xi0, &ui, unsafe { u.get_unchecked(end[0] as usize) });
                if KEEP {
                    let (t, _) = self.law.force(prm, r);
                    kept[b] = [w * t * e[0], w * t * e[1]];
                    if unbreakable {
                        continue;
                    }
                }
                let o = self.law.overstrain(prm, r);
                if o > inflation {
                    out.push((o, b as u32));
                }
            }
        }
    }

    /// Forgets the forces kept by `overstrained_keeping_forces`.
    pub(crate) fn drop_scan_forces(&mut self) {
        self.newton.scan_forces_valid = false;
    }

    pub fn broken_count(&self) -> usize {
        self.layout
            .mech_bond
            .iter()
            .zip(self.state.intact.iter())
            .filter(|(m, i)| **m && !**i)
            .count()
    }
}
