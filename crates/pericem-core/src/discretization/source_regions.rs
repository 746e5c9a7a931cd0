//! Water sources as physical regions (issue "converged predictions": a source whose area
//! and edge do not move with the lattice).
//!
//! Under (P9) a held point J gives a free point I the flux (dV / V_h) kappa (1 - w_I) /
//! |xi_IJ|, so a source made of held lattice points is as large, and its edge lies where,
//! the lattice puts its points. A source region A (the column's flaw: a disk clipped by
//! the body) instead gives every free point the flux of the continuum integral over the
//! part of A inside its horizon,
//!
//! ```text
//! (kappa / V_h) (1 - w_I) G_I,   G_I = int_{A cap H_I} dA / |y - x_I|,
//! ```
//!
//! the limit of the held points' bond sum as the spacing goes to zero. In polar
//! coordinates about x_I the 1/r cancels the area element r dr dtheta:
//!
//! ```text
//! G_I = int_0^{2 pi} L_I(theta) dtheta,
//! ```
//!
//! with L_I(theta) the length of the ray from x_I in direction theta, up to r = h, that
//! lies in A. [`inverse_distance_integral`] measures L by marching each ray at `samples`
//! steps and locating every change of the indicator by bisection (to ~1e-15 h), and
//! integrates over theta by the midpoint rule on `rays` angles. Only a stretch of A that
//! a ray enters and leaves within one step is missed (a ray grazing a convex edge, a
//! stretch shorter than h / samples); the rest of the error is the midpoint rule's at the
//! kinks of L(theta) where rays graze A's edge, falling as rays^-2 (below 3e-5 of G at
//! [`RAYS`], [`SAMPLES`] against the closed forms in the tests below).

use crate::discretization::body::Body;
use crate::discretization::geometry::{Shape, P2};

/// Rays and steps per ray of [`region_source_integrals`] (the tests measure the error at
/// these: below 3e-5 of G against the closed forms; the error is the midpoint rule's at the
/// kink of L(theta) where a ray grazes an edge, falling as rays^-2).
pub const RAYS: usize = 4096;
pub const SAMPLES: usize = 256;

/// int over {y in A, |y - x| < h} of dA / |y - x|, A given by its indicator `inside`
/// (x itself outside A or on its edge), by `rays` rays of `samples` steps (module docs).
pub fn inverse_distance_integral(x: P2, h: f64, inside: &dyn Fn(P2) -> bool, rays: usize, samples: usize) -> f64 {
    let dr = h / samples as f64;
    let dtheta = 2.0 * std::f64::consts::PI / rays as f64;
    let mut total = 0.0;
    for k in 0..rays {
        let theta = (k as f64 + 0.5) * dtheta;
        let (sn, cs) = theta.sin_cos();
        let at = |r: f64| inside([x[0] + r * cs, x[1] + r * sn]);
        // the crossing between r0 (indicator a) and r1 (the other value), by bisection
        let crossing = |mut r0: f64, mut r1: f64, a: bool| {
            for _ in 0..52 {
                let mid = 0.5 * (r0 + r1);
                if at(mid) == a {
                    r0 = mid
                } else {
                    r1 = mid
                }
            }
            0.5 * (r0 + r1)
        };
        let mut length = 0.0;
        let mut prev = at(0.0);
        let mut entered = 0.0;
        for j in 1..=samples {
            let r = j as f64 * dr;
            let now = at(r);
            if now != prev {
                let c = crossing(r - dr, r, prev);
                if now {
                    entered = c;
                } else {
                    length += c - entered;
                }
                prev = now;
            }
        }
        if prev {
            length += h - entered;
        }
        total += length;
    }
    total * dtheta
}

/// The points of `body` inside the source region `region`, and for every other point
/// within the horizon of it, G_I = int over (region cap body_shape cap H_I) of dA / r
/// [cm], as (point, G_I) pairs in increasing point order (points with G_I = 0 left out).
/// The region is clipped by the body's shape: water enters through the paste, not from
/// outside the body. The points inside are the ones [`Body::select`] picks.
pub fn region_source_integrals(body: &Body, region: &Shape, body_shape: &Shape) -> (Vec<u32>, Vec<(u32, f64)>) {
    let inside_points = body.select(region);
    let h = body.horizon;
    let (lo, hi) = region.bbox();
    let near = |p: P2| p[0] > lo[0] - h && p[0] < hi[0] + h && p[1] > lo[1] - h && p[1] < hi[1] + h;
    let inside = |y: P2| region.contains(y, 0.0) && body_shape.contains(y, 0.0);
    let mut integrals = Vec::new();
    let mut held = inside_points.iter().peekable();
    for (p, &x) in body.points.iter().enumerate() {
        if held.peek() == Some(&&(p as u32)) {
            held.next();
            continue;
        }
        if !near(x) {
            continue;
        }
        let g = inverse_distance_integral(x, h, &inside, RAYS, SAMPLES);
        if g > 0.0 {
            integrals.push((p as u32, g));
        }
    }
    (inside_points, integrals)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// The half-plane y > d at distance d from x: 2 (h alpha - d ln(sec alpha + tan
    /// alpha)), alpha = acos(d / h) (L = h - d / sin theta on the rays that reach it).
    fn half_plane(d: f64, h: f64) -> f64 {
        let a = (d / h).acos();
        2.0 * (h * a - d * (1.0 / a.cos() + a.tan()).ln())
    }

    #[test]
    fn a_region_covering_the_horizon_gives_two_pi_h() {
        // x on the edge of a large disk that covers the horizon but x itself: the whole
        // disk of radius h, G = 2 pi h
        let g = inverse_distance_integral([0.0, 0.0], 0.9, &|y: P2| y[0] != 0.0 || y[1] != 0.0, RAYS, SAMPLES);
        assert!((g / (2.0 * PI * 0.9) - 1.0).abs() < 1e-12, "{g}");
    }

    #[test]
    fn half_planes_against_the_closed_form() {
        let h = 0.89;
        for d in [0.0, 0.01, 0.1, 0.3, 0.6, 0.85] {
            let g = inverse_distance_integral([0.0, 0.0], h, &|y: P2| y[1] > d, RAYS, SAMPLES);
            let exact = half_plane(d, h);
            assert!((g - exact).abs() < 3e-5 * exact, "d {d}: {g} against {exact}");
        }
        // d = 0: the half disk, G = pi h
        assert!((half_plane(0.0, h) - PI * h).abs() < 1e-12);
    }

    /// A disk of radius a at distance c > a from x, entirely inside the horizon: on each
    /// ray through it the chord 2 sqrt(a^2 - c^2 sin^2 theta), integrated: the closed
    /// form 2 int_{-beta}^{beta} sqrt(a^2 - c^2 sin^2) d theta (beta = asin(a / c)) by a
    /// fine independent quadrature (Simpson in the substitution sin theta = (a/c) sin u,
    /// smooth).
    #[test]
    fn a_small_disk_against_its_chords() {
        let (a, c, h) = (0.2, 0.5, 0.89);
        let g = inverse_distance_integral(
            [0.0, 0.0],
            h,
            &|y: P2| ((y[0] - c).powi(2) + y[1].powi(2)).sqrt() < a,
            RAYS,
            SAMPLES,
        );
        // theta = asin((a/c) sin u), d theta = (a/c) cos u du / sqrt(1 - (a/c)^2 sin^2 u),
        // chord 2 a cos u
        let n = 20000;
        let k = a / c;
        let f = |u: f64| 2.0 * a * u.cos() * k * u.cos() / (1.0 - (k * u.sin()).powi(2)).sqrt();
        let (lo, hi) = (-PI / 2.0, PI / 2.0);
        let du = (hi - lo) / n as f64;
        let mut s = f(lo) + f(hi);
        for i in 1..n {
            s += f(lo + i as f64 * du) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        let exact = s * du / 3.0;
        assert!((g / exact - 1.0).abs() < 3e-5, "{g} against {exact}");
    }
}
