//! A mechanical problem assembled from its specification: body, point states, bond law,
//! constraints, no-fail zones and non-mechanical points.

use serde::{Deserialize, Serialize};

use crate::discretization::body::{Body, BodySpec};
use crate::discretization::geometry::Shape;
use crate::error::{input_err, Result};
use crate::memory;
use crate::physics::bond_laws::LinearBrittle;
use crate::physics::bond_laws::{BondLaw, BondLawInputs, BondLawName, FromInputs};
use crate::physics::constraints::{Constraint, ConstraintSpec};
use crate::physics::fields::PointFields;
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
    /// The bond law by name (default: the published linear brittle law).
    #[serde(default)]
    pub bond_law: BondLawName,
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

/// A mechanical problem with bond law `L` (by default the published linear brittle law).
pub struct Model<L: BondLaw = LinearBrittle> {
    /// Whether any fracture limit is active (the breakage schedule runs).
    pub fracture: bool,
    pub spec_breakage: crate::solvers::breakage::BreakageSchedule,
    pub body: Body,
    pub c: Vec<f64>,
    pub mechanics: Mechanics<L>,
}

impl<L: BondLaw + Clone> Model<L> {
    /// A copy of the whole model (`Mechanics::try_clone`): solving on from it gives the
    /// same bits as solving on from the original.
    pub fn try_clone(&self) -> Result<Model<L>> {
        Ok(Model {
            fracture: self.fracture,
            spec_breakage: self.spec_breakage.clone(),
            body: self.body.clone(),
            c: memory::copy("a copy of the solid state c", &self.c)?,
            mechanics: self.mechanics.try_clone()?,
        })
    }
}

impl Model<LinearBrittle> {
    /// The model of a specification with the published law ([`ProblemSpec::validate`]
    /// first). A specification that names another law is refused here: build it with
    /// [`Model::named`] for that law's type, or run it through a driver, which
    /// dispatches on the name.
    pub fn build(spec: &ProblemSpec) -> Result<Model<LinearBrittle>> {
        if spec.bond_law != BondLawName::LinearBrittle {
            return input_err(
                "bond_law",
                format!("names {:?}; Model::build builds the linear brittle law", spec.bond_law),
            );
        }
        Self::named(spec)
    }
}

impl<L: FromInputs> Model<L> {
    /// The model of a specification with law `L` built from the specification.
    pub fn named(spec: &ProblemSpec) -> Result<Model<L>> {
        Self::with_law(spec, L::from_inputs)
    }
}

impl<L: BondLaw> Model<L> {
    /// The model of a specification with a law that `make_law` builds from the
    /// specification's inputs (how code outside the crate runs a law of its own;
    /// [`ProblemSpec::validate`] first).
    pub fn with_law(spec: &ProblemSpec, make_law: impl FnOnce(&BondLawInputs) -> Result<L>) -> Result<Model<L>> {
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
        let law = make_law(&BondLawInputs {
            material: &spec.material,
            coefficients: &spec.coefficients,
            tension_limit: spec.tension_limit,
            compression_limit: spec.compression_limit,
            bonds: &body.bonds,
            horizon: body.horizon,
            fields: PointFields::solid(&c),
        })?;
        let mechanics = Mechanics::new(&body, law, constraints, mech, unbreakable, spec.solver.clone())?;
        Ok(Model {
            fracture: spec.tension_limit || spec.compression_limit,
            spec_breakage: spec.breakage.clone(),
            body,
            c,
            mechanics,
        })
    }

    /// Recomputes the bond parameters from the point fields (`species` empty where no
    /// transport runs).
    pub fn update_bond_law(&mut self, species: &[&[f64]]) {
        let fields = PointFields::new(&self.c, species);
        self.mechanics
            .law_mut()
            .update(&self.body.bonds, self.body.horizon, &fields);
    }

    /// Advances the bond law's history to the current (accepted) equilibrium; nothing
    /// for a law without history ([`BondLaw::HAS_HISTORY`]).
    pub fn accept_equilibrium(&mut self) {
        if !L::HAS_HISTORY {
            return;
        }
        let b = &self.body.bonds;
        let u = self.mechanics.u();
        let lengths: Vec<f64> = (0..b.len())
            .map(|k| {
                let (i, j) = (b.i[k] as usize, b.j[k] as usize);
                let d = [b.xi0[k][0] + u[j][0] - u[i][0], b.xi0[k][1] + u[j][1] - u[i][1]];
                d[0].hypot(d[1])
            })
            .collect();
        let intact = self.mechanics.intact().to_vec();
        self.mechanics.law_mut().accept(&lengths, &intact);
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
