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
//! The shift is then refined to just above -lambda_min (one more factorization), which
//! makes the iteration converge in a few steps. Deterministic start vector, so the
//! result is bit-reproducible.
//!
//! Participation: with a_p = |v_p|^2 the mode's share at point p, the effective number
//! of points in the mode is (sum a_p)^2 / sum a_p^2 (1 for a single point, n for a mode
//! spread evenly over n points).

use serde::{Deserialize, Serialize};

use crate::body::Body;
use crate::bond_law::BondLaw;
use crate::breakage::{solve_with_breakage, BreakageSchedule, EquilibriumReport};
use crate::geometry::P2;
use crate::mechanics::{Mechanics, SolveFailure};

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct SoftMode {
    /// Lowest eigenvalue of the tangent, relative to the point stiffness scale dV k / h.
    pub eigenvalue: f64,
    /// Effective number of points taking part in the mode.
    pub participation: f64,
    /// Amplitude-weighted centre of the mode [cm].
    pub centre: P2,
    /// The point with the largest amplitude.
    pub peak_point: u32,
    /// Share of the mode's norm on the sliders (load points).
    pub slider_share: f64,
    /// Inverse iterations used, and whether the eigen-residual met the tolerance.
    pub iterations: usize,
    pub converged: bool,
    /// The mode itself: displacement per point (0 off the mechanical system), normalised.
    #[serde(skip)]
    pub shape: Vec<P2>,
}

/// Equilibrium at load factor `lambda` (with the staged breakage schedule when
/// `fracture`), telling a local lattice mechanism from a loss of stability of the
/// connected structure.
///
/// On a non-positive pivot the lowest mode is computed. If it spreads over at most
/// `options.local_mode_points` points, those points (amplitude share >= 1 % of the
/// largest) are marked `stabilized`, which drops the initial-stress term of their
/// compressed bonds from the Newton matrix; the residual, hence the equilibrium, is
/// unchanged, and the solve resumes from the current state with the bonds broken so far.
/// Otherwise, or when the mode's points were already stabilized, or after
/// `options.max_local_modes` such events, the failure stands, with its mode.
pub fn equilibrium<L: BondLaw>(
    mech: &mut Mechanics<L>,
    body: &Body,
    lambda: f64,
    fracture: bool,
    schedule: &BreakageSchedule,
    work: &mut Vec<(f64, u32)>,
) -> EquilibriumReport {
    let mut total = EquilibriumReport::default();
    loop {
        let rep = if fracture {
            solve_with_breakage(mech, body, lambda, schedule, work)
        } else {
            let nr = mech.solve(body, lambda);
            EquilibriumReport { newton_iterations: nr.iterations, solves: 1, failure: nr.failure, ..Default::default() }
        };
        total.absorb(&rep);
        if rep.failure != Some(SolveFailure::NotPositiveDefinite) {
            total.failure = rep.failure;
            return total;
        }
        let mode = lowest_mode(mech, body);
        let limit = mech.options.local_mode_points;
        let local = match &mode {
            Some(m) => m.participation <= limit && total.local_modes < mech.options.max_local_modes,
            None => false,
        };
        let mut newly = 0;
        if local {
            let m = mode.as_ref().unwrap();
            let amax = m.shape.iter().map(|d| d[0] * d[0] + d[1] * d[1]).fold(0.0f64, f64::max);
            for (p, d) in m.shape.iter().enumerate() {
                if d[0] * d[0] + d[1] * d[1] >= 1e-2 * amax && !mech.stabilized[p] {
                    mech.stabilized[p] = true;
                    newly += 1;
                }
            }
        }
        if newly == 0 {
            total.failure = Some(SolveFailure::NotPositiveDefinite);
            total.soft_mode = mode;
            return total;
        }
        total.local_modes += 1;
        total.stabilized_points += newly;
    }
}

/// Lowest mode of the tangent currently assembled in `mech` (assembled at its current
/// state by the last solve). Overwrites the factorization (the next solve refactorizes).
/// None when no shift up to 1e3 point stiffnesses makes the matrix factorizable.
pub fn lowest_mode<L: BondLaw>(mech: &mut Mechanics<L>, body: &Body) -> Option<SoftMode> {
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
    let mut v: Vec<f64> = (0..n).map(|i| 1.0 + 0.5 * ((i as f64) * 0.754_877_666).fract()).collect();
    normalize(&mut v);
    let mut kv = vec![0.0; n];
    let mut lambda = 0.0;
    let mut iterations = 0;
    let mut converged = false;
    let mut refined = false;
    // residual |K v - lambda v| relative to |lambda| (an absolute floor far below any
    // eigenvalue that matters): a residual scaled by the point stiffness alone would
    // accept an unconverged mix when the lowest eigenvalue is small (a slender column)
    let floor = 1e-14 * scale;
    for it in 0..400 {
        iterations = it + 1;
        mech.solve_values_in_place(&mut v);
        normalize(&mut v);
        mech.tangent_matvec(&k_values, &v, &mut kv);
        lambda = dot(&v, &kv);
        let res = kv.iter().zip(v.iter()).map(|(a, b)| (a - lambda * b).powi(2)).sum::<f64>().sqrt();
        if res <= floor.max(1e-6 * lambda.abs()) {
            converged = true;
            break;
        }
        if !refined && it >= 20 && lambda < 0.0 {
            // move the shift just above -lambda: fast convergence from here
            let s2 = -lambda + 0.05 * lambda.abs().max(1e-12 * scale);
            if s2 < sigma {
                apply_shift(mech, &k_values, s2, &mut shifted);
                if mech.factorize_values(&shifted).is_ok() {
                    sigma = s2;
                } else {
                    apply_shift(mech, &k_values, sigma, &mut shifted);
                    mech.factorize_values(&shifted).ok()?;
                }
            }
            refined = true;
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
        centre: if sum > 0.0 { [centre[0] / sum, centre[1] / sum] } else { [f64::NAN; 2] },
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
