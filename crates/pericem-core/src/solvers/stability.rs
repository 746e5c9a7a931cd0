//! The lowest eigenmode of the tangent, to classify a loss of positive definiteness.
//!
//! When the Cholesky factorization of the tangent meets a non-positive pivot, the
//! structure may have lost stability as a whole (buckling of the column, unstable crack
//! growth), or a handful of points may form a local lattice mechanism (a point held only
//! by collinear compressed bonds buckles sideways on its own). SCENARIOS.md C counts only
//! the first as failure ("on the connected structure"). This module finds the mode that
//! went soft, and how many points take part in it.
//!
//! Method: shifted inverse iteration. The shift sigma starts at a negligible fraction of
//! the point stiffness and grows by 4 until K + sigma I factorizes, so that
//! lambda_min + sigma lies in (0, 3 |lambda_min|] while the rest of the spectrum sits far
//! above; inverse iteration with (K + sigma I)^-1 then converges to the lowest mode.
//! After 20 and 120 steps the shift is moved towards minus the Rayleigh quotient, as far
//! as a factorization confirms that K + sigma I stays positive definite, which makes the
//! iteration converge in a few more steps (for a negative or a small positive lowest
//! eigenvalue alike). Deterministic start vector, so the
//! result is bit-reproducible.
//!
//! Participation: with a_p = |v_p|^2 the mode's share at point p, the effective number
//! of points in the mode is (sum a_p)^2 / sum a_p^2 (1 for a single point, n for a mode
//! spread evenly over n points).

use crate::discretization::body::Body;
use crate::physics::bond_laws::BondLaw;
use crate::solvers::breakage::{solve_with_breakage, BreakageSchedule, EquilibriumReport};
use crate::solvers::mechanics::{Mechanics, SolveFailure};
pub use crate::solvers::soft_mode::SoftMode;

/// Equilibrium at load factor `lambda` (with the staged breakage schedule when
/// `fracture`), telling a local lattice mechanism from a loss of equilibrium of the
/// connected structure.
///
/// When Newton fails (a non-positive pivot, or no convergence) the lowest mode of the
/// last Newton matrix is computed. If it spreads over at most
/// `options.local_mode_points` points (default: one family, `Body::family_points`), those
/// points (amplitude share >= 1 % of the largest) form a local mechanism: a few points
/// next to a crack held only by collinear or compressed bonds. The remedy, in order:
/// 1. a non-positive pivot: mark the points `stabilized`, which drops the initial-stress
///    term of their compressed bonds from the Newton matrix (the residual, hence the
///    equilibrium, is unchanged);
/// 2. still no equilibrium (the mechanism is real: the points have lost their
///    structural connection, like a fragment): mark them `held` (and stabilized), so that they get the
///    hold spring of detached fragments (`detached_spring`, 1e-6 of the point stiffness,
///    at their current position).
///
/// The solve then resumes from the current state with the bonds broken so far. A wider
/// mode, a mode whose points were already held, or more than `options.max_local_modes`
/// events, and the failure stands, with its mode.
pub fn equilibrium<L: BondLaw>(
    mech: &mut Mechanics<L>,
    body: &Body,
    lambda: f64,
    fracture: bool,
    schedule: &BreakageSchedule,
    work: &mut Vec<(f64, u32)>,
) -> EquilibriumReport {
    let mut total = EquilibriumReport::default();
    let local_limit = mech.options().local_mode_points.unwrap_or_else(|| body.family_points());
    loop {
        let rep = if fracture {
            solve_with_breakage(mech, body, lambda, schedule, work)
        } else {
            let nr = mech.solve(body, lambda);
            EquilibriumReport {
                newton_iterations: nr.iterations,
                solves: 1,
                failure: nr.failure,
                ..Default::default()
            }
        };
        total.absorb(&rep);
        let failure = match rep.failure {
            Some(f @ (SolveFailure::NotPositiveDefinite | SolveFailure::NoConvergence)) => f,
            other => {
                total.failure = other;
                return total;
            }
        };
        // a non-positive pivot: the negative mode, wherever it is; no convergence (the
        // matrix is positive definite): detached fragments and held points sit on their
        // hold springs, whose modes (eigenvalue = the spring) say nothing about the
        // structure, so the iteration is kept off them
        let mode = lowest_mode(mech, body, failure == SolveFailure::NoConvergence);
        let local = match &mode {
            Some(m) => m.participation <= local_limit && total.local_modes < mech.options().max_local_modes,
            None => false,
        };
        let mut newly = 0;
        if local {
            let m = mode.as_ref().unwrap();
            let amax = m.shape.iter().map(|d| d[0] * d[0] + d[1] * d[1]).fold(0.0f64, f64::max);
            let in_mode = |p: usize| m.shape[p][0] * m.shape[p][0] + m.shape[p][1] * m.shape[p][1] >= 1e-2 * amax;
            if failure == SolveFailure::NotPositiveDefinite {
                for p in 0..m.shape.len() {
                    if in_mode(p) && mech.stabilize_point(p) {
                        newly += 1;
                    }
                }
            }
            if newly == 0 {
                for p in 0..m.shape.len() {
                    if in_mode(p) && mech.hold_point(p) {
                        newly += 1;
                    }
                }
                if newly > 0 {
                    mech.update_detached(body);
                }
            }
        }
        if newly == 0 {
            total.failure = Some(failure);
            total.soft_mode = mode;
            return total;
        }
        total.local_modes += 1;
        total.stabilized_points += newly;
    }
}

/// Lowest mode of the tangent currently assembled in `mech` (assembled at its current
/// state by the last solve); with `skip_detached`, restricted to the points that are
/// neither detached nor held. Overwrites the factorization (the next solve refactorizes).
/// None when no shift up to 1e3 point stiffnesses makes the matrix factorizable.
pub fn lowest_mode<L: BondLaw>(mech: &mut Mechanics<L>, body: &Body, skip_detached: bool) -> Option<SoftMode> {
    let scale = mech.point_stiffness_scale();
    let k_values = mech.tangent_values().to_vec();
    let n = mech.n_unknowns();
    let mut shifted = k_values.clone();
    let mut sigma = 1e-9 * scale;
    let mut ok = false;
    while sigma <= 1e3 * scale {
        apply_shift(mech, &k_values, sigma, &mut shifted);
        if mech.factorize_values(&shifted).is_ok() {
            ok = true;
            break;
        }
        sigma *= 4.0;
    }
    if !ok {
        return None;
    }
    // deterministic, non-symmetric start vector (a symmetric one could miss an
    // antisymmetric mode)
    let mut v: Vec<f64> = (0..n)
        .map(|i| 1.0 + 0.5 * ((i as f64) * 0.754_877_666).fract())
        .collect();
    if skip_detached {
        mech.zero_detached(&mut v);
    }
    normalize(&mut v);
    let mut kv = vec![0.0; n];
    let mut lambda = 0.0;
    let mut iterations = 0;
    let mut converged = false;
    // residual |K v - lambda v| relative to |lambda| (an absolute floor far below any
    // eigenvalue that matters): a residual scaled by the point stiffness alone would
    // accept an unconverged mix when the lowest eigenvalue is small (a slender column)
    let floor = 1e-14 * scale;
    for it in 0..400 {
        iterations = it + 1;
        let res_ok = if skip_detached {
            // inverse iteration restricted to the retained unknowns: P (K + sigma I)^-1 P
            // is the inverse of the Schur complement on them (the held points relax),
            // so the eigenvalue and the residual are taken in that inverse space
            kv.copy_from_slice(&v);
            mech.solve_values_in_place(&mut kv);
            mech.zero_detached(&mut kv);
            let mu = dot(&v, &kv);
            let res = kv
                .iter()
                .zip(v.iter())
                .map(|(a, b)| (a - mu * b).powi(2))
                .sum::<f64>()
                .sqrt();
            lambda = 1.0 / mu - sigma;
            v.copy_from_slice(&kv);
            normalize(&mut v);
            res <= 1e-6 * mu.abs()
        } else {
            mech.solve_values_in_place(&mut v);
            normalize(&mut v);
            mech.tangent_matvec(&k_values, &v, &mut kv);
            lambda = dot(&v, &kv);
            let res = kv
                .iter()
                .zip(v.iter())
                .map(|(a, b)| (a - lambda * b).powi(2))
                .sum::<f64>()
                .sqrt();
            res <= floor.max(1e-6 * lambda.abs())
        };
        if res_ok {
            converged = true;
            break;
        }
        if it == 20 || it == 120 {
            // move the shift towards -lambda (the Rayleigh quotient lies above the lowest
            // eigenvalue): K + s2 I stays positive definite only if the lowest eigenvalue
            // is above -s2, which a factorization decides; the closer, the faster
            for f in [0.05, 0.5] {
                let s2 = -lambda + f * lambda.abs().max(1e-12 * scale);
                if s2 >= sigma {
                    continue;
                }
                apply_shift(mech, &k_values, s2, &mut shifted);
                if mech.factorize_values(&shifted).is_ok() {
                    sigma = s2;
                    break;
                }
                apply_shift(mech, &k_values, sigma, &mut shifted);
                mech.factorize_values(&shifted).ok()?;
            }
        }
    }
    let shape = mech.unknowns_to_points(&v);
    let mut sum = 0.0;
    let mut sum2 = 0.0;
    let mut centre = [0.0; 2];
    let mut peak = (0.0, 0u32);
    for (p, d) in shape.iter().enumerate() {
        let a = d[0] * d[0] + d[1] * d[1];
        sum += a;
        sum2 += a * a;
        centre[0] += a * body.points[p][0];
        centre[1] += a * body.points[p][1];
        if a > peak.0 {
            peak = (a, p as u32);
        }
    }
    let slider_share = 1.0 - sum.min(1.0);
    Some(SoftMode {
        eigenvalue: lambda / scale,
        participation: if sum2 > 0.0 { sum * sum / sum2 } else { 0.0 },
        centre: if sum > 0.0 {
            [centre[0] / sum, centre[1] / sum]
        } else {
            [f64::NAN; 2]
        },
        peak_point: peak.1,
        slider_share,
        iterations,
        converged,
        shape,
    })
}

fn apply_shift<L: BondLaw>(mech: &Mechanics<L>, k: &[f64], sigma: f64, out: &mut [f64]) {
    out.copy_from_slice(k);
    for &q in mech.diagonal_positions() {
        out[q] += sigma;
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b.iter()).map(|(x, y)| x * y).sum()
}

fn normalize(v: &mut [f64]) {
    let n = dot(v, v).sqrt();
    if n > 0.0 {
        v.iter_mut().for_each(|x| *x /= n);
    }
}
