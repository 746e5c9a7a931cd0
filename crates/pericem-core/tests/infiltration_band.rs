//! The infiltration rule's exposed set next to a straight crack, against the continuum.
//!
//! Every bond across the line y = y0 is broken (a clean crack). In the continuum the
//! damage at distance d from the line is the share of the horizon disk beyond it,
//! phi(d) = (theta - sin theta cos theta) / pi with cos theta = d / h: 1/2 on the line
//! and below it everywhere else. So the published rule (exposed at phi >= 1/2) exposes
//! no point of a clean crack, or some, as the lattice decides, while a threshold below
//! 1/2 exposes the band |d| < d*(phi) h, whose width is a material length.

mod common;

use pericem_core::discretization::body::{Body, Quadrature};
use pericem_core::physics::reaction::exposed_points;

fn body(spacing: f64, neighbours: usize, quadrature: Quadrature) -> Body {
    common::rect_body(8.0, 6.0, spacing, neighbours, quadrature)
}

/// The continuum damage at distance d from a straight crack, horizon h.
fn continuum_damage(d: f64, h: f64) -> f64 {
    if d.abs() >= h {
        return 0.0;
    }
    let t = (d.abs() / h).acos();
    (t - t.sin() * t.cos()) / std::f64::consts::PI
}

/// The distance d* at which the continuum damage falls to `phi` (bisection: phi(d) falls).
fn band_half_width(phi: f64, h: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, h);
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if continuum_damage(mid, h) > phi {
            lo = mid
        } else {
            hi = mid
        }
    }
    0.5 * (lo + hi)
}

/// Per point: (initial, intact) bond sums by fraction, with every bond across y = y0 broken.
fn cut(b: &Body, y0: f64) -> (Vec<f64>, Vec<f64>) {
    let (mut initial, mut intact) = (vec![0.0; b.n_points()], vec![0.0; b.n_points()]);
    for k in 0..b.bonds.len() {
        let (i, j) = (b.bonds.i[k] as usize, b.bonds.j[k] as usize);
        let f = b.bonds.fraction[k];
        initial[i] += f;
        initial[j] += f;
        let (yi, yj) = (b.points[i][1], b.points[j][1]);
        if (yi - y0) * (yj - y0) > 0.0 {
            intact[i] += f;
            intact[j] += f;
        }
    }
    (initial, intact)
}

/// Interior points: farther than h + s from every edge, so the horizon is whole.
fn interior(b: &Body, p: usize) -> bool {
    let [x, y] = b.points[p];
    let r = b.horizon + b.spacing;
    x > r && x < 8.0 - r && y > r && y < 6.0 - r
}

/// The column's fixed-horizon lattices, both quadratures; cuts at three offsets from the
/// point rows (the rows are s/2 apart, so no point lies on a cut).
fn cases() -> Vec<(Quadrature, usize, f64, f64)> {
    let mut v = vec![];
    for q in [Quadrature::Points, Quadrature::PartialVolumes] {
        for (n, s) in [(20, 0.5), (44, 1.0 / 3.0), (80, 0.25), (120, 0.2)] {
            for off in [0.1, 0.3, 0.45] {
                v.push((q, n, s, off));
            }
        }
    }
    v
}

/// Next to a clean crack the damage stays below 1/2 at every interior point and follows
/// the continuum's phi(d), the gap falling with m (measured max |phi - phi(d)| 0.09,
/// 0.06, 0.04, 0.04 with points and 0.10, 0.06, 0.04, 0.03 with partial volumes at
/// N = 20, 44, 80, 120, over the offsets), so the published threshold exposes nothing.
#[test]
fn a_clean_crack_exposes_no_point_under_the_published_rule() {
    let mut worst = std::collections::BTreeMap::new();
    for (q, n, s, off) in cases() {
        let b = body(s, n, q);
        let y0 = 3.0 + off * s;
        let (initial, intact) = cut(&b, y0);
        let mut max_phi: f64 = 0.0;
        let mut err: f64 = 0.0;
        for p in (0..b.n_points()).filter(|&p| interior(&b, p)) {
            let phi = 1.0 - intact[p] / initial[p];
            max_phi = max_phi.max(phi);
            err = err.max((phi - continuum_damage(b.points[p][1] - y0, b.horizon)).abs());
        }
        assert!(max_phi > 0.4 && max_phi < 0.5, "{q:?} N {n}: max damage {max_phi}");
        let ex = exposed_points(&intact, &initial, 0.5).unwrap();
        assert!(
            ex.iter().all(|&p| !interior(&b, p as usize)),
            "{q:?} N {n}: exposed {ex:?}"
        );
        let e = worst.entry((format!("{q:?}"), n)).or_insert(0.0_f64);
        *e = e.max(err);
    }
    for q in ["Points", "PartialVolumes"] {
        let e: Vec<f64> = [20, 44, 80, 120].iter().map(|&n| worst[&(q.to_string(), n)]).collect();
        assert!(e[0] < 0.11 && e[3] < 0.04, "{q}: {e:?}");
        assert!(e[0] > e[1] && e[1] > e[2], "{q}: {e:?} not falling");
    }
}

/// Below 1/2 the exposed set is the band |d| < d*(phi) h: its farthest exposed row lies
/// within half a spacing (one row) of the continuum edge d* on every lattice, so the
/// band's width is a material length that the lattice resolves to first order in s.
#[test]
fn below_one_half_the_exposed_band_has_the_continuum_width() {
    for (q, n, s, off) in cases() {
        let b = body(s, n, q);
        let y0 = 3.0 + off * s;
        let (initial, intact) = cut(&b, y0);
        for phi in [0.4, 0.3, 0.25] {
            let edge = band_half_width(phi, b.horizon);
            let ex: Vec<usize> = exposed_points(&intact, &initial, phi)
                .unwrap()
                .into_iter()
                .map(|p| p as usize)
                .filter(|&p| interior(&b, p))
                .collect();
            assert!(!ex.is_empty(), "{q:?} N {n} phi {phi}: nothing exposed");
            let farthest = ex.iter().map(|&p| (b.points[p][1] - y0).abs()).fold(0.0, f64::max);
            assert!(
                (farthest - edge).abs() <= 0.5 * s,
                "{q:?} N {n} phi {phi}: farthest exposed row at {farthest}, edge {edge}"
            );
            // and every interior point nearer than the edge less a row is exposed
            for p in (0..b.n_points()).filter(|&p| interior(&b, p)) {
                if (b.points[p][1] - y0).abs() < edge - 0.5 * s {
                    assert!(ex.contains(&p), "{q:?} N {n} phi {phi}: point {p} inside the band");
                }
            }
        }
    }
}

/// The continuum profile itself: 1/2 on the line, 0 at the horizon, and the band edges
/// used above (phi = 0.4, 0.3, 0.25 at d / h = 0.157, 0.320, 0.404 by hand).
#[test]
fn the_continuum_profile() {
    assert!((continuum_damage(0.0, 1.0) - 0.5).abs() < 1e-15);
    assert_eq!(continuum_damage(1.0, 1.0), 0.0);
    for (phi, d) in [(0.4, 0.157), (0.3, 0.3197), (0.25, 0.404)] {
        assert!(
            (band_half_width(phi, 1.0) - d).abs() < 2e-3,
            "{phi}: {}",
            band_half_width(phi, 1.0)
        );
    }
}
