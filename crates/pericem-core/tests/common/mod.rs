//! Problem builders shared by the integration tests.
#![allow(dead_code)]

use pericem_core::discretization::body::{Body, BodySpec, Quadrature};
use pericem_core::discretization::geometry::Shape;
use pericem_core::model::ProblemSpec;
use pericem_core::physics::constraints::{ConstraintKind, ConstraintSpec};
use pericem_core::physics::properties::{Coefficients, Material};

/// Nominal material, continuum coefficients, 20 neighbours, no limits, no slits.
pub fn spec(shape: Shape, spacing: f64, constraints: Vec<ConstraintSpec>) -> ProblemSpec {
    ProblemSpec {
        bond_law: Default::default(),
        body: BodySpec {
            shape,
            spacing,
            neighbours: 20,
            slits: vec![],
            anchor: None,
            quadrature: Default::default(),
            voids: vec![],
            fixed_horizon: None,
        },
        material: Material::nominal(),
        coefficients: Coefficients::continuum(),
        constraints,
        state: vec![],
        non_mechanical: vec![],
        no_fail: vec![],
        tension_limit: false,
        compression_limit: false,
        solver: Default::default(),
        breakage: Default::default(),
    }
}

pub fn cs(name: &str, region: Shape, kind: ConstraintKind) -> ConstraintSpec {
    ConstraintSpec {
        name: name.into(),
        region,
        kind,
    }
}

/// The lattice body of the rectangle [0, w] x [0, h] (no slits, voids or anchor).
pub fn rect_body(w: f64, h: f64, spacing: f64, neighbours: usize, quadrature: Quadrature) -> Body {
    Body::build(&BodySpec {
        shape: rect(w, h),
        spacing,
        neighbours,
        slits: vec![],
        anchor: None,
        quadrature,
        voids: vec![],
        fixed_horizon: None,
    })
    .unwrap()
}

pub fn rect(w: f64, h: f64) -> Shape {
    Shape::Rectangle {
        min: [0.0, 0.0],
        max: [w, h],
    }
}

/// A strip of width `w` and height `hgt` in tension: rollers on the bottom and top layers
/// (`layer` thick; the top one displaced by `top` along y) and one pinning x at the
/// bottom centre.
pub fn tension_rollers(w: f64, hgt: f64, layer: f64, top: f64) -> Vec<ConstraintSpec> {
    let roller = |normal: [f64; 2], value: f64| ConstraintKind::Roller { normal, value };
    vec![
        cs(
            "bottom",
            Shape::Rectangle {
                min: [-1.0, -1.0],
                max: [w + 1.0, layer],
            },
            roller([0.0, 1.0], 0.0),
        ),
        cs(
            "top",
            Shape::Rectangle {
                min: [-1.0, hgt - layer],
                max: [w + 1.0, hgt + 1.0],
            },
            roller([0.0, 1.0], top),
        ),
        cs(
            "fix_x",
            Shape::Disk {
                centre: [w / 2.0, 0.0],
                radius: 0.3,
            },
            roller([1.0, 0.0], 0.0),
        ),
    ]
}
