//! The equivalent crack length (`measures::equivalent_crack_length`) against cuts of a
//! known length: a straight cut through the bulk, every bond crossing it broken.

use pericem_core::discretization::body::{Body, BodySpec};
use pericem_core::discretization::geometry::Shape;
use pericem_core::physics::measures::equivalent_crack_length;

/// Whether segments p-q and a-b cross (strictly).
fn crosses(p: [f64; 2], q: [f64; 2], a: [f64; 2], b: [f64; 2]) -> bool {
    let orient = |o: [f64; 2], x: [f64; 2], y: [f64; 2]| (x[0] - o[0]) * (y[1] - o[1]) - (x[1] - o[1]) * (y[0] - o[0]);
    let (d1, d2) = (orient(a, b, p), orient(a, b, q));
    let (d3, d4) = (orient(p, q, a), orient(p, q, b));
    d1 * d2 < 0.0 && d3 * d4 < 0.0
}

fn body(spacing: f64, neighbours: usize) -> Body {
    Body::build(&BodySpec {
        shape: Shape::Rectangle {
            min: [0.0, 0.0],
            max: [16.0, 12.0],
        },
        spacing,
        neighbours,
        slits: vec![],
        anchor: None,
        quadrature: Default::default(),
        voids: vec![],
        fixed_horizon: None,
    })
    .unwrap()
}

/// L of the body with every bond across the segment a-b broken.
fn cut_length(body: &Body, a: [f64; 2], b: [f64; 2]) -> f64 {
    let mech = vec![true; body.bonds.len()];
    let intact: Vec<bool> = (0..body.bonds.len())
        .map(|k| {
            let p = body.points[body.bonds.i[k] as usize];
            let q = body.points[body.bonds.j[k] as usize];
            !crosses(p, q, a, b)
        })
        .collect();
    equivalent_crack_length(body, &mech, &intact)
}

#[test]
fn an_intact_body_has_no_crack() {
    let b = body(0.5, 20);
    let mech = vec![true; b.bonds.len()];
    assert_eq!(equivalent_crack_length(&b, &mech, &mech), 0.0);
}

/// The length added by lengthening a cut is the added length (the tips' share cancels
/// in the difference), to the discrete family's approximation of the horizon disk: the
/// error falls with m at the column's fixed horizon (N = 20, 44, 80): measured 5.7, 1.2
/// and 0.7 % along x, 6.5, 5.4 and 3.3 % at 37 degrees (the family's anisotropy). The
/// cuts sit off the lattice lines (y = 6 + s/3), so no bond lies along them.
#[test]
fn lengthening_a_cut_adds_its_length_converging_with_m() {
    for dir in [[1.0, 0.0], [0.8, 0.6]] {
        let errors: Vec<f64> = [(20, 0.5), (44, 1.0 / 3.0), (80, 0.25)]
            .iter()
            .map(|&(n, s)| {
                let b = body(s, n);
                let y = 6.0 + s / 3.0;
                let a = [4.0 + s / 7.0, y - 2.0 * dir[1]];
                let l = |len: f64| cut_length(&b, a, [a[0] + len * dir[0], a[1] + len * dir[1]]);
                ((l(8.0) - l(4.0)) / 4.0 - 1.0).abs()
            })
            .collect();
        assert!(
            errors[0] < 0.08 && errors[2] < 0.04,
            "direction {dir:?}: relative errors {errors:?}"
        );
        assert!(
            errors[0] > errors[1] && errors[1] > errors[2],
            "direction {dir:?}: {errors:?} not falling"
        );
    }
}

/// A cut of 6 cm: its measure converges with m at the fixed horizon, N = 44 and 80 within
/// 1 % of each other (N = 20 reads 5 % high), and lies between the cut's length and that
/// plus two horizons (the tips' share).
#[test]
fn the_same_cut_measures_the_same_at_every_lattice() {
    let ls: Vec<f64> = [(20, 0.5), (44, 1.0 / 3.0), (80, 0.25)]
        .iter()
        .map(|&(n, s)| {
            let b = body(s, n);
            let y = 6.0 + s / 3.0;
            let l = cut_length(&b, [5.0 + s / 7.0, y], [11.0 + s / 7.0, y]);
            assert!(l > 6.0 && l < 6.0 + 2.0 * b.horizon, "N = {n}: {l} not in (6, 6 + 2h)");
            l
        })
        .collect();
    assert!((ls[1] / ls[2] - 1.0).abs() < 0.01, "the cut measures {ls:?}");
    assert!(
        ls[0] > ls[1] && ls[1] > ls[2],
        "the cut measures {ls:?}: not converging"
    );
}
