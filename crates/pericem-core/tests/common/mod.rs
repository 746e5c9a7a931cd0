//! Problem builders shared by the integration tests.
#![allow(dead_code)]

use pericem_core::discretization::body::BodySpec;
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

pub fn rect(w: f64, h: f64) -> Shape {
    Shape::Rectangle {
        min: [0.0, 0.0],
        max: [w, h],
    }
}
