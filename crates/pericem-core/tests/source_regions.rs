//! Water sources as regions (`discretization/source_regions.rs`,
//! `Transport::set_region_source`) against references outside the code under test: the
//! held lattice points' bond sums, whose limit the region integral is, and the
//! conservation of water.

mod common;

use pericem_core::discretization::body::{Body, Quadrature};
use pericem_core::discretization::geometry::Shape;
use pericem_core::discretization::source_regions::region_source_integrals;
use pericem_core::physics::properties::Linear;
use pericem_core::physics::transport::Transport;

const BODY: Shape = Shape::Rectangle {
    min: [0.0, 0.0],
    max: [8.0, 6.0],
};

fn body(spacing: f64, neighbours: usize) -> Body {
    common::rect_body(8.0, 6.0, spacing, neighbours, Quadrature::PartialVolumes)
}

/// Held points x <= 3 (a lattice column) stand for the half plane up to the mean edge of
/// their cells, x = 3 + s/4 (the cells are diamonds of half-diagonal s/2, alternating
/// columns). For the free points with a whole horizon, compare the region integral G_I
/// of that half plane with the held points' bond sum sum_J f_IJ dV / |xi_IJ|: the
/// region's total, sum_I G_I dV, against the sums' total, within 2 / 1.1 / 0.8 % at
/// N = 44, 80, 120 (measured 1.64, 0.95, 0.65 %, about first order in s), falling: the
/// held points' flux tends to the region's as the lattice refines.
#[test]
fn a_region_integral_is_the_limit_of_the_held_points_bond_sums() {
    let mut gaps = vec![];
    for (n, s) in [(44, 1.0 / 3.0), (80, 0.25), (120, 0.2)] {
        let b = body(s, n);
        let h = b.horizon;
        let edge = 3.0 + s / 4.0;
        let region = Shape::Rectangle {
            min: [-1.0, -1.0],
            max: [edge, 7.0],
        };
        let (inside, integrals) = region_source_integrals(&b, &region, &BODY);
        assert!(inside.iter().all(|&p| b.points[p as usize][0] <= 3.0 + 1e-9));
        let held = |p: usize| b.points[p][0] <= 3.0 + 1e-9;
        let mut sums = vec![0.0; b.n_points()];
        for k in 0..b.bonds.len() {
            let (i, j) = (b.bonds.i[k] as usize, b.bonds.j[k] as usize);
            let w = b.bonds.fraction[k] * b.dv / b.bonds.len0[k];
            if held(j) && !held(i) {
                sums[i] += w;
            }
            if held(i) && !held(j) {
                sums[j] += w;
            }
        }
        let whole = |p: usize| {
            let y = b.points[p][1];
            y > h + s && y < 6.0 - h - s
        };
        let (mut region_total, mut sum_total) = (0.0, 0.0);
        for &(p, g) in &integrals {
            let p = p as usize;
            if whole(p) {
                region_total += g * b.dv;
                sum_total += sums[p] * b.dv;
            }
        }
        // every free point within h of the region has an integral (the partial-volume
        // bonds reach h + s/2, the integral h)
        for p in (0..b.n_points()).filter(|&p| whole(p) && !held(p) && b.points[p][0] < edge + h - 1e-9) {
            assert!(
                integrals.iter().any(|&(q, _)| q as usize == p),
                "N {n}: point {p} has no integral"
            );
        }
        gaps.push((region_total / sum_total - 1.0).abs());
    }
    assert!(gaps[0] < 0.02 && gaps[1] < 0.011 && gaps[2] < 0.008, "{gaps:?}");
    assert!(gaps[0] > gaps[1] && gaps[1] > gaps[2], "{gaps:?} not falling");
}

/// With a source region (and a held sink) the change of the body's water is the inflow
/// the transport books, to round-off, and w stays in [0, 1] at the stable step.
#[test]
fn a_region_source_conserves_water() {
    let b = body(1.0 / 3.0, 44);
    let mut t = Transport::new(
        &b,
        Linear {
            pristine: 1.4,
            change: 15.3,
        },
        6.0,
    )
    .unwrap();
    let region = Shape::Disk {
        centre: [8.0, 3.0],
        radius: 0.5,
    };
    let (inside, integrals) = region_source_integrals(&b, &region, &BODY);
    assert!(!inside.is_empty() && !integrals.is_empty());
    for &p in &inside {
        t.hold(p as usize).unwrap();
    }
    t.set_region_source(&inside, integrals).unwrap();
    // a degraded patch: the region's kappa follows c
    let c: Vec<f64> = b.points.iter().map(|p| 0.6 + 0.05 * p[0]).collect();
    t.update_properties(&b, &c).unwrap();
    for (k, p) in b.points.iter().enumerate() {
        if p[0] < 0.2 {
            t.hold_value(k, 0.0).unwrap();
        }
    }
    let m0 = t.total_water();
    let dt = t.stable_dt();
    for _ in 0..40 {
        t.advance(dt, 5).unwrap();
        let change = t.total_water() - m0;
        assert!(
            (change - t.inflow()).abs() < 1e-12 * t.inflow().abs().max(1e-30),
            "{change} vs {}",
            t.inflow()
        );
    }
    assert!(t.inflow() > 0.0);
    assert!(t.w().iter().all(|&x| (-1e-15..=1.0 + 1e-15).contains(&x)));
    // the points inside are isolated: held at 1, and they give nothing through bonds
    for &p in &inside {
        assert_eq!(t.w()[p as usize], 1.0);
    }
}

/// Bad integrals are refused by name, and nothing changes.
#[test]
fn bad_region_inputs_are_refused() {
    let b = body(0.5, 20);
    let mut t = Transport::new(&b, Linear::constant(1.0), 6.0).unwrap();
    let before = t.row_sums().to_vec();
    for (inside, integrals) in [
        (vec![0u32], vec![(1u32, f64::NAN)]),
        (vec![0], vec![(1, -1.0)]),
        (vec![0], vec![(0, 1.0)]),
        (vec![u32::MAX], vec![]),
    ] {
        let e = t.set_region_source(&inside, integrals).unwrap_err().to_string();
        assert!(e.contains("transport.sources"), "{e}");
    }
    assert_eq!(t.row_sums(), &before[..]);
}
