//! `BodySpec::voids`: no bond between two points outside a void crosses it, against an
//! independent test (points sampled along every bond), and nothing else changes.

use pericem_core::discretization::body::{Body, BodySpec};
use pericem_core::discretization::geometry::Shape;

fn body(voids: Vec<Shape>) -> Body {
    Body::build(&BodySpec {
        shape: Shape::Rectangle {
            min: [0.0, 0.0],
            max: [4.0, 8.0],
        },
        spacing: 0.2,
        neighbours: 120,
        slits: vec![],
        anchor: None,
        quadrature: Default::default(),
        voids,
        fixed_horizon: None,
    })
    .unwrap()
}

#[test]
fn no_bond_between_outside_points_crosses_a_void_and_the_others_stay() {
    let (c, r) = ([4.0, 4.0], 0.5);
    let plain = body(vec![]);
    let cut = body(vec![Shape::Disk { centre: c, radius: r }]);
    let dist = |x: [f64; 2]| (x[0] - c[0]).hypot(x[1] - c[1]);
    let key = |b: &Body, k: usize| (b.bonds.i[k], b.bonds.j[k]);
    let kept: std::collections::HashSet<(u32, u32)> = (0..cut.bonds.len()).map(|k| key(&cut, k)).collect();
    let mut removed = 0;
    for k in 0..plain.bonds.len() {
        let (p, q) = (
            plain.points[plain.bonds.i[k] as usize],
            plain.points[plain.bonds.j[k] as usize],
        );
        let outside = dist(p) > r + 1e-9 && dist(q) > r + 1e-9;
        // 200 points along the segment: does it enter the open disk (by more than 1e-6)?
        let enters = (1..200).any(|t| {
            let t = t as f64 / 200.0;
            dist([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]) < r - 1e-6
        });
        let is_kept = kept.contains(&key(&plain, k));
        assert_eq!(is_kept, !(outside && enters), "bond {p:?}-{q:?}");
        removed += (!is_kept) as usize;
    }
    assert!(
        removed > 10,
        "only {removed} bonds cross the void: the test would not see a fault"
    );
    assert_eq!(plain.bonds.len(), cut.bonds.len() + removed);
}

#[test]
fn a_void_must_be_a_disk() {
    let e = Body::build(&BodySpec {
        shape: Shape::Rectangle {
            min: [0.0, 0.0],
            max: [4.0, 8.0],
        },
        spacing: 0.5,
        neighbours: 20,
        slits: vec![],
        anchor: None,
        quadrature: Default::default(),
        voids: vec![Shape::Rectangle {
            min: [1.0, 1.0],
            max: [2.0, 2.0],
        }],
        fixed_horizon: None,
    });
    assert!(format!("{:?}", e.err().unwrap()).contains("body.voids[0]"));
}
