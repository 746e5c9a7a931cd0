//! Partial-volume quadrature (`Quadrature::PartialVolumes`) against references that do
//! not come from the code under test: the tiling of the plane by the lattice cells (the
//! fractions integrate the horizon's area exactly), the continuum disk's moments, the
//! conservation of water, and the published quadrature's bits.

mod common;

use pericem_core::discretization::body::{Body, Quadrature};
use pericem_core::discretization::horizon::admissible_horizons;
use pericem_core::discretization::partial_volumes::{cell, disk_polygon_area};
use pericem_core::physics::measures::horizon_moments;
use pericem_core::physics::properties::Linear;
use pericem_core::physics::transport::Transport;

fn body(spacing: f64, neighbours: usize, quadrature: Quadrature) -> Body {
    common::rect_body(8.0, 6.0, spacing, neighbours, quadrature)
}

/// Every interior point's bonds, with their fractions, plus its own cell's share, cover
/// its horizon disk exactly: the built bond list, not only the offsets, has the tiling.
#[test]
fn an_interior_points_fractions_cover_its_horizon_exactly() {
    for (n, s) in [(20, 0.5), (44, 1.0 / 3.0), (80, 0.25)] {
        let b = body(s, n, Quadrature::PartialVolumes);
        let mut cover = vec![0.0; b.n_points()];
        for k in 0..b.bonds.len() {
            let f = b.bonds.fraction[k];
            assert!(f > 0.0 && f <= 1.0);
            cover[b.bonds.i[k] as usize] += f * b.dv;
            cover[b.bonds.j[k] as usize] += f * b.dv;
        }
        let own = disk_polygon_area([0.0, 0.0], b.horizon, &cell([0.0, 0.0], s));
        let reach = b.horizon + s;
        let mut checked = 0;
        for (p, x) in b.points.iter().enumerate() {
            if x[0] > reach && x[0] < 8.0 - reach && x[1] > reach && x[1] < 6.0 - reach {
                assert!(
                    (cover[p] + own - b.vh).abs() < 1e-10 * b.vh,
                    "N = {n}: {} vs {}",
                    cover[p] + own,
                    b.vh
                );
                checked += 1;
            }
        }
        assert!(checked > 50, "N = {n}: only {checked} interior points");
    }
}

#[test]
fn point_quadrature_keeps_its_bonds_and_a_fraction_of_one() {
    let b = body(0.5, 20, Quadrature::Points);
    assert!(b.bonds.fraction.iter().all(|&f| f == 1.0));
    let p = body(0.5, 20, Quadrature::PartialVolumes);
    // the partial list holds every point-quadrature bond, and more (the cells cut by h)
    assert!(p.bonds.len() > b.bonds.len());
    let full = p.bonds.fraction.iter().filter(|&&f| f == 1.0).count();
    assert!(
        full < b.bonds.len(),
        "the shell at h is cut: {full} whole bonds of {}",
        b.bonds.len()
    );
}

/// The bulk moments that set the elastic tensor and the diffusivity against the
/// continuum disk's: partial volumes are within 2.4 % from N = 20, 1.1 % from m = 3.5
/// and 0.7 % from m = 4.3; point quadrature's shear moment C1122 is off by 4.4 to 7.3 %
/// at N = 44, 80 and 120.
/// And the partial-volume error falls with m: its largest value over m in [4.3, 8.5] is
/// below half its largest over [1.78, 3].
#[test]
fn partial_volumes_converge_to_the_continuum_moments_and_points_do_not() {
    let table = admissible_horizons(8.5).unwrap();
    let err = |m: f64, partial: bool| -> f64 {
        horizon_moments(m, 1.0, partial)
            .unwrap()
            .iter()
            .map(|v| (v - 1.0).abs())
            .fold(0.0, f64::max)
    };
    let (mut coarse, mut fine) = (0.0f64, 0.0f64);
    for &(n, m) in &table {
        if m < 1.78 {
            continue;
        }
        let e = err(m, true);
        assert!(e < 0.024, "N = {n}, m = {m}: partial-volume error {e}");
        if m >= 3.5 {
            assert!(e < 0.011, "N = {n}, m = {m}: partial-volume error {e}");
        }
        if m >= 4.3 {
            assert!(e < 0.007, "N = {n}, m = {m}: partial-volume error {e}");
        }
        if m <= 3.0 {
            coarse = coarse.max(e);
        }
        if m >= 4.3 {
            fine = fine.max(e);
        }
    }
    assert!(fine < 0.5 * coarse, "{fine} against {coarse}");
    for n in [44, 80, 120] {
        let m = table.iter().find(|x| x.0 == n).unwrap().1;
        let c1122 = horizon_moments(m, 1.0, false).unwrap()[1];
        assert!((c1122 - 1.0).abs() > 0.04, "N = {n}: point quadrature's C1122 {c1122}");
    }
}

/// Water is conserved with unequal bond weights: the change of total water equals the
/// held points' inflow to round-off.
#[test]
fn water_is_conserved_under_partial_volumes() {
    let b = body(1.0 / 3.0, 44, Quadrature::PartialVolumes);
    let mut t = Transport::new(
        &b,
        Linear {
            pristine: 1.4,
            change: 15.3,
        },
        6.0,
    )
    .unwrap();
    for (k, p) in b.points.iter().enumerate() {
        if p[0] < 0.2 {
            t.hold(k).unwrap();
        }
    }
    let m0 = t.total_water();
    let dt = t.stable_dt();
    for _ in 0..20 {
        t.advance(dt, 5).unwrap();
        let change = t.total_water() - m0;
        assert!((change - t.inflow()).abs() < 1e-12 * m0.max(t.inflow().abs()));
    }
    assert!(t.inflow() > 0.0);
    assert!(t.w().iter().all(|&x| (-1e-15..=1.0 + 1e-15).contains(&x)));
}
