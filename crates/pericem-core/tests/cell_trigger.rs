//! The cell trigger (`physics/cell_trigger.rs`) against geometry that does not come from
//! it: the lattice's cells, clipped to a rectangular body, tile the body, so behind a
//! straight front w = 1/2 + G (x_f - x) the wet shares must add up to the exact wet area
//! H x_f wherever the front is, while the published point trigger's wet set is a
//! staircase that lags or leads by up to a column of points (area s H / 2).

mod common;

use pericem_core::discretization::body::Body;
use pericem_core::discretization::geometry::Shape;
use pericem_core::physics::cell_trigger::{CellTrigger, THRESHOLD};

const W: f64 = 6.0;
const H: f64 = 2.0;

fn body(s: f64) -> (Body, Shape) {
    (common::rect_body(W, H, s, 20, Default::default()), common::rect(W, H))
}

#[test]
fn the_clipped_cells_tile_the_body() {
    for s in [0.5, 0.25, 0.2] {
        let (b, shape) = body(s);
        let t = CellTrigger::new(&b, &shape, &[], &vec![false; b.n_points()]).unwrap();
        let total: f64 = (0..b.n_points()).map(|p| t.cell_area(p)).sum();
        assert!((total / (W * H) - 1.0).abs() < 1e-12, "s {s}: {total}");
    }
}

/// Fronts at 200 positions across the body, in two directions (along x, and at 30
/// degrees, where no row is parallel to it): the cell trigger's wet area equals the
/// exact area behind the front to round-off; the point trigger's errs by up to about a
/// column of points.
#[test]
fn the_wet_shares_add_up_to_the_exact_wet_area() {
    for s in [0.5, 0.25] {
        let (b, shape) = body(s);
        let t = CellTrigger::new(&b, &shape, &[], &vec![false; b.n_points()]).unwrap();
        let mut chi = vec![0.0; b.n_points()];
        for (dir, g) in [([1.0, 0.0], 3.0), ([0.866_025_403_784_438_6, 0.5], 2.0)] {
            let mut worst_point: f64 = 0.0;
            for k in 0..200 {
                // the front n . x = f, wet behind it (n . x < f)
                let f = 0.5 + 4.0 * k as f64 / 199.0;
                let w: Vec<f64> = b
                    .points
                    .iter()
                    .map(|x| THRESHOLD + g * (f - dir[0] * x[0] - dir[1] * x[1]))
                    .collect();
                t.wet_fractions(&w, &mut chi);
                let cell: f64 = (0..b.n_points()).map(|p| chi[p] * t.cell_area(p)).sum();
                let exact = wet_area(dir, f);
                assert!(
                    (cell - exact).abs() < 1e-9,
                    "s {s} {dir:?} f {f}: {cell} against {exact}"
                );
                let point: f64 = w.iter().filter(|&&x| x >= THRESHOLD).count() as f64 * b.dv;
                worst_point = worst_point.max((point - exact).abs());
            }
            assert!(
                worst_point > 0.2 * s * H / 2.0,
                "s {s}: the point trigger's staircase {worst_point}"
            );
        }
    }
}

/// The area of {x in [0, W] x [0, H] : n . x < f} (n = (cos a, sin a), 0 <= a < 90 deg),
/// by clipping the rectangle (an independent little polygon clip).
fn wet_area(n: [f64; 2], f: f64) -> f64 {
    let rect = [[0.0, 0.0], [W, 0.0], [W, H], [0.0, H]];
    let mut out: Vec<[f64; 2]> = vec![];
    let val = |p: [f64; 2]| f - n[0] * p[0] - n[1] * p[1];
    for k in 0..4 {
        let (p, q) = (rect[k], rect[(k + 1) % 4]);
        let (a, b) = (val(p), val(q));
        if a >= 0.0 {
            out.push(p);
        }
        if (a >= 0.0) != (b >= 0.0) {
            let t = a / (a - b);
            out.push([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
        }
    }
    let mut area = 0.0;
    for k in 0..out.len() {
        let (p, q) = (out[k], out[(k + 1) % out.len()]);
        area += p[0] * q[1] - q[0] * p[1];
    }
    0.5 * area
}
