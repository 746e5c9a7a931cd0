//! A mechanical problem assembled from its specification: body, point states, bond law,
//! constraints, no-fail zones and non-mechanical points.

use serde::{Deserialize, Serialize};

use crate::discretization::body::{Body, BodySpec};
use crate::discretization::geometry::Shape;
use crate::error::{input_err, Result};
use crate::memory;
use crate::physics::bond_laws::LinearBrittle;
use crate::physics::constraints::{Constraint, ConstraintSpec};
use crate::physics::properties::{Coefficients, Material};
use crate::solvers::mechanics::{Mechanics, SolverOptions};

/// Sets the solid state c on the points of a region (later entries win).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateRegion {
    pub region: Shape,
    pub c: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProblemSpec {
    pub body: BodySpec,
    pub material: Material,
    pub coefficients: Coefficients,
    #[serde(default)]
    pub constraints: Vec<ConstraintSpec>,
    /// Initial solid state (default c = 1 everywhere).
    #[serde(default)]
    pub state: Vec<StateRegion>,
    /// Points that take no part in mechanics (e.g. the column's permeable flaw).
    #[serde(default)]
    pub non_mechanical: Vec<Shape>,
    /// Bonds with an end in any of these regions never break.
    #[serde(default)]
    pub no_fail: Vec<Shape>,
    #[serde(default = "yes")]
    pub tension_limit: bool,
    #[serde(default = "yes")]
    pub compression_limit: bool,
    #[serde(default)]
    pub solver: SolverOptions,
    #[serde(default)]
    pub breakage: crate::solvers::breakage::BreakageSchedule,
}

fn yes() -> bool {
    true
}

pub struct Model {
    /// Whether any fracture limit is active (the breakage schedule runs).
    pub fracture: bool,
    pub spec_breakage: crate::solvers::breakage::BreakageSchedule,
    pub body: Body,
    pub c: Vec<f64>,
    pub mechanics: Mechanics<LinearBrittle>,
}

impl Model {
    /// The model of a specification ([`ProblemSpec::validate`] first).
    pub fn build(spec: &ProblemSpec) -> Result<Model> {
        spec.validate()?;
        let body = Body::build(&spec.body)?;
        let n = body.n_points();
        let mut c = memory::filled("the solid state c", n, 1.0)?;
        for s in &spec.state {
            for p in body.select(&s.region) {
                c[p as usize] = s.c;
            }
        }
        let mut mech = memory::filled("the mechanical flags", n, true)?;
        for r in &spec.non_mechanical {
            for p in body.select(r) {
                mech[p as usize] = false;
            }
        }
        let mut in_nofail = memory::filled("the no-fail flags", n, false)?;
        for r in &spec.no_fail {
            for p in body.select(r) {
                in_nofail[p as usize] = true;
            }
        }
        let unbreakable: Vec<bool> = memory::collect(
            "the unbreakable-bond flags",
            (0..body.bonds.len()).map(|b| in_nofail[body.bonds.i[b] as usize] || in_nofail[body.bonds.j[b] as usize]),
        )?;
        let constraints: Vec<Constraint> = spec
            .constraints
            .iter()
            .map(|cs| Constraint {
                name: cs.name.clone(),
                kind: cs.kind.clone(),
                points: body.select(&cs.region),
                ref_dist: vec![],
                slider: None,
            })
            .collect();
        let law = LinearBrittle::try_with_limits(
            spec.material,
            spec.coefficients,
            &body.bonds,
            body.horizon,
            &c,
            spec.tension_limit,
            spec.compression_limit,
        )?;
        let mechanics = Mechanics::new(&body, law, constraints, mech, unbreakable, spec.solver.clone())?;
        Ok(Model {
            fracture: spec.tension_limit || spec.compression_limit,
            spec_breakage: spec.breakage.clone(),
            body,
            c,
            mechanics,
        })
    }
}

impl ProblemSpec {
    /// Checks the whole specification before anything is built, one part at a time:
    /// the body ([`BodySpec::validate`]), material, coefficients, every constraint, the
    /// state regions (c in [0, 1]), the non-mechanical and no-fail regions, the solver
    /// options and the breakage schedule. Each error names its field and range.
    pub fn validate(&self) -> Result<()> {
        self.body.validate()?;
        self.material.validate()?;
        self.coefficients.validate()?;
        for c in &self.constraints {
            c.validate()?;
        }
        for (k, s) in self.state.iter().enumerate() {
            if !(0.0..=1.0).contains(&s.c) {
                return input_err(&format!("state[{k}].c"), format!("must be in [0, 1], got {}", s.c));
            }
            s.region.validate(&format!("state[{k}].region"))?;
        }
        for (k, r) in self.non_mechanical.iter().enumerate() {
            r.validate(&format!("non_mechanical[{k}]"))?;
        }
        for (k, r) in self.no_fail.iter().enumerate() {
            r.validate(&format!("no_fail[{k}]"))?;
        }
        self.solver.validate()?;
        self.breakage.validate()
    }
}
