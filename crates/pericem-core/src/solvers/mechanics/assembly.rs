//! The bond loop: the gradient of the total potential and, on request, the consistent
//! tangent (P7) with the stabilization, detached-fragment and penalty terms, into the
//! fixed sparse pattern of `Mechanics`.

use super::*;

impl<L: BondLaw> Mechanics<L> {
    /// Gradient of the total potential into `self.newton.grad`, and (if `hessian`) the tangent
    /// into `self.newton.values`, at displacement `u`, sliders `s`, load factor `lambda`.
    /// Returns the force scale of the convergence test. (The energy itself is not
    /// formed: no decision uses it; the line search works on the residual norm.)
    pub(super) fn evaluate(&mut self, body: &Body, use_trial: bool, lambda: f64, hessian: bool) -> f64 {
        let t0 = std::time::Instant::now();
        let cached = self.newton.scan_forces_valid && !use_trial && !hessian;
        self.newton.scan_forces_valid = false;
        let r = match (hessian, cached) {
            (true, _) => self.evaluate_untimed::<true, false>(body, use_trial, lambda),
            (false, false) => self.evaluate_untimed::<false, false>(body, use_trial, lambda),
            (false, true) => self.evaluate_untimed::<false, true>(body, use_trial, lambda),
        };
        self.newton.assembly_s += t0.elapsed().as_secs_f64();
        self.newton.n_evaluations += 1;
        self.newton.n_hessian_evaluations += hessian as usize;
        r
    }

    /// The bond loop, specialised at compile time on whether the tangent is assembled
    /// and whether the bond forces come from the last scan (`scan_forces`).
    pub(super) fn evaluate_untimed<const HESSIAN: bool, const CACHED: bool>(
        &mut self,
        body: &Body,
        use_trial: bool,
        lambda: f64,
    ) -> f64 {
        let (u, s) = if use_trial {
            (&self.newton.u_trial, &self.newton.s_trial)
        } else {
            (&self.state.u, &self.state.sliders)
        };
        let grad = &mut self.newton.grad;
        let values = &mut self.newton.values;
        grad.iter_mut().for_each(|g| *g = 0.0);
        if HESSIAN {
            values.iter_mut().for_each(|v| *v = 0.0);
        }
        let mut scale2 = 0.0;
        let w = self.layout.bond_weight;
        let drop_geo = self.options.drop_compressive_geometric_stiffness;
        let bonds = &body.bonds;
        let params = self.law.bonds();
        // Bonds come sorted by their first end i (`i < j`), so the bonds of point i form
        // one run. Over its run, i's two gradient entries and its diagonal tangent block
        // stay in registers: no other bond touches them in between (a bond (j', i) with
        // j' < i sits in j''s earlier run), so every entry receives the same additions
        // in the same order as with a read-modify-write per bond: the same bits.
        for i in 0..u.len() {
            let (b0, b1) = (
                self.layout.first_bond[i] as usize,
                self.layout.first_bond[i + 1] as usize,
            );
            // a non-mechanical point has no intact bond
            if b0 == b1 || self.layout.dof[i] == NONE || self.layout.n_dof == 0 {
                continue;
            }
            let di = self.layout.dof[i] as usize;
            let ui = u[i];
            let stab_i = self.state.stabilized[i];
            let mut gi = [grad[di], grad[di + 1]];
            let dpi = self.layout.diag_pos[i];
            let mut kii = if HESSIAN {
                [values[dpi[0]], values[dpi[1]], values[dpi[2]]]
            } else {
                [0.0; 3]
            };
            let run = bonds.xi0[b0..b1]
                .iter()
                .zip(&self.layout.bond_end[b0..b1])
                .zip(&self.state.intact[b0..b1])
                .zip(&params[b0..b1])
                .zip(&self.layout.bond_pos[b0..b1])
                .zip(&self.newton.scan_forces[b0..b1]);
            for (((((xi0, end), &intact), prm), pos), kept) in run {
                if !intact {
                    continue;
                }
                let (j, dj) = (end[0] as usize, end[1] as usize);
                // SAFETY (here and below): `TangentLayout::new` checked j < n points and
                // dj + 1 < n_dof for every bond, and the positions in `bond_pos` against
                // the pattern; u, u_trial and `stabilized` hold n points, `grad` n_total
                // >= n_dof unknowns and `values` the pattern's entries, all private and
                // sized at construction.
                let (r, e, t, dt) = if CACHED {
                    (0.0, [0.0; 2], 0.0, 0.0)
                } else {
                    let (r, e) = bond_length_direction(xi0, &ui, unsafe { u.get_unchecked(j) });
                    let (t, dt) = self.law.force(prm, r);
                    (r, e, t, dt)
                };
                let f = if CACHED { *kept } else { [w * t * e[0], w * t * e[1]] };
                scale2 += f[0] * f[0] + f[1] * f[1];
                gi[0] -= f[0];
                gi[1] -= f[1];
                unsafe {
                    *grad.get_unchecked_mut(dj) += f[0];
                    *grad.get_unchecked_mut(dj + 1) += f[1];
                }
                // (CACHED is gradient-only: `evaluate` never combines it with HESSIAN)
                if HESSIAN && !CACHED {
                    let a = w * dt;
                    let c = if t < 0.0 && (drop_geo || stab_i || unsafe { *self.state.stabilized.get_unchecked(j) }) {
                        0.0
                    } else {
                        w * t / r
                    };
                    let kxx = a * e[0] * e[0] + c * (1.0 - e[0] * e[0]);
                    let kxy = (a - c) * e[0] * e[1];
                    let kyy = a * e[1] * e[1] + c * (1.0 - e[1] * e[1]);
                    kii[0] += kxx;
                    kii[1] += kxy;
                    kii[2] += kyy;
                    let p = pos.map(|x| x as usize);
                    unsafe {
                        *values.get_unchecked_mut(p[0]) += kxx;
                        *values.get_unchecked_mut(p[1]) += kxy;
                        *values.get_unchecked_mut(p[2]) += kyy;
                        *values.get_unchecked_mut(p[3]) -= kxx;
                        *values.get_unchecked_mut(p[4]) -= kxy;
                        *values.get_unchecked_mut(p[5]) -= kxy;
                        *values.get_unchecked_mut(p[6]) -= kyy;
                    }
                }
            }
            grad[di] = gi[0];
            grad[di + 1] = gi[1];
            if HESSIAN {
                values[dpi[0]] = kii[0];
                values[dpi[1]] = kii[1];
                values[dpi[2]] = kii[2];
            }
        }
        // stabilization and detached-fragment springs
        let stab = self.options.stabilization * self.layout.point_scale;
        let det = self.options.detached_spring * self.layout.point_scale;
        for p in 0..u.len() {
            if self.layout.dof[p] == NONE {
                continue;
            }
            let d = self.layout.dof[p] as usize;
            let mut kk = stab;
            if self.state.detached[p] {
                kk += det;
                let g = [u[p][0] - self.state.hold[p][0], u[p][1] - self.state.hold[p][1]];
                grad[d] += det * g[0];
                grad[d + 1] += det * g[1];
            }
            grad[d] += stab * u[p][0];
            grad[d + 1] += stab * u[p][1];
            if HESSIAN {
                values[self.layout.diag_pos[p][0]] += kk;
                values[self.layout.diag_pos[p][2]] += kk;
            }
        }
        // penalties
        let wp = body.dv * self.layout.eps;
        let mut pen2 = 0.0;
        for c in self.constraints.iter() {
            let sv = c.slider.map(|k| s[k]).unwrap_or(0.0);
            let dir = c.slider_direction();
            let mut gs = 0.0;
            let mut hss = 0.0;
            let mut fsum = [0.0; 2];
            for (k, &p) in c.points.iter().enumerate() {
                let p = p as usize;
                let t = c.point_term(k, body.points[p], u[p], lambda, sv, wp);
                let d = self.layout.dof[p] as usize;
                grad[d] += t.grad[0];
                grad[d + 1] += t.grad[1];
                fsum[0] += t.grad[0];
                fsum[1] += t.grad[1];
                if HESSIAN {
                    let q = self.layout.diag_pos[p];
                    values[q[0]] += t.hess[0][0];
                    values[q[1]] += t.hess[0][1];
                    values[q[2]] += t.hess[1][1];
                }
                if let Some(dv) = dir {
                    // centre = c0 + s d: d(grad_x)/ds = -H d, d(potential)/ds = -grad_x . d
                    gs -= t.grad[0] * dv[0] + t.grad[1] * dv[1];
                    let hd = [
                        t.hess[0][0] * dv[0] + t.hess[0][1] * dv[1],
                        t.hess[1][0] * dv[0] + t.hess[1][1] * dv[1],
                    ];
                    hss += dv[0] * hd[0] + dv[1] * hd[1];
                    if HESSIAN {
                        let sp = self.layout.slider_pos[c.slider.unwrap()][k];
                        values[sp[0]] -= hd[0];
                        values[sp[1]] -= hd[1];
                    }
                }
            }
            pen2 += fsum[0] * fsum[0] + fsum[1] * fsum[1];
            if let Some(k) = c.slider {
                let f = c.slider_force();
                gs -= f;
                pen2 += f * f;
                grad[self.layout.n_dof + k] += gs;
                if HESSIAN {
                    values[self.layout.slider_diag[k]] += hss;
                }
            }
        }
        scale2.sqrt() + pen2.sqrt()
    }
}
