//! Laws defined outside the core's source files run the coupled column through the
//! public API alone (`Coupled::with_laws`, `run_built`), with no change to a solver,
//! driver or binding file. The references are exact: a copy of the published law written
//! here gives the built-in run bit for bit; an unbreakable law breaks no bond; a law
//! that never reacts never changes the solid, so every solve after the preload is
//! skipped; a later trigger delays the first break.
//!
//! The column is the nominal one (`tests/data/nominal_column.json`, written from
//! `pericem.scenarios.column.spec()`), pinned by tests/test_nominal_column_pin.py.

use pericem_core::discretization::body::Bonds;
use pericem_core::drivers::coupled::{run_built, run_coupled, Coupled, CoupledOutcome, CoupledSpec, FailureCriterion};
use pericem_core::error::Result;
use pericem_core::physics::bond_laws::{BondLaw, BondLawInputs};
use pericem_core::physics::fields::PointFields;
use pericem_core::physics::properties::{Coefficients, Linear, Material};
use pericem_core::physics::reaction_laws::{ReactionLaw, StepTrigger};

fn nominal() -> CoupledSpec {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/nominal_column.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// The published linear brittle law, (P2)-(P6) of MODEL.md, written out again here from
/// the formulas, with a switch that removes both fracture limits.
struct OutsideLinear {
    material: Material,
    coefficients: Coefficients,
    breakable: bool,
    params: Vec<Bond>,
    scale: f64,
}

#[derive(Clone, Copy)]
struct Bond {
    k: f64,
    rest: f64,
    k_over_rest: f64,
    lam_max: f64,
    lam_min: f64,
}

impl OutsideLinear {
    fn build(inputs: &BondLawInputs, breakable: bool) -> Result<OutsideLinear> {
        let mut law = OutsideLinear {
            material: *inputs.material,
            coefficients: *inputs.coefficients,
            breakable,
            params: Vec::new(),
            scale: inputs.coefficients.c_k * inputs.material.youngs_modulus.pristine / inputs.horizon,
        };
        law.update(inputs.bonds, inputs.horizon, &inputs.fields);
        Ok(law)
    }
}

impl BondLaw for OutsideLinear {
    type Bond = Bond;

    fn update(&mut self, bonds: &Bonds, horizon: f64, fields: &PointFields) {
        let (m, cf) = (&self.material, &self.coefficients);
        self.params = (0..bonds.len())
            .map(|b| {
                let cb = 0.5 * (fields.c[bonds.i[b] as usize] + fields.c[bonds.j[b] as usize]);
                let e = m.youngs_modulus.at(cb);
                let k = cf.c_k * e / horizon;
                let rest = (1.0 + m.alpha(cb)) * bonds.len0[b];
                let (lam_max, lam_min) = if self.breakable {
                    (
                        cf.c_t * m.toughness.at(cb) / (e * horizon.sqrt()),
                        -cf.c_c * m.compressive_strength.at(cb) / e,
                    )
                } else {
                    (f64::INFINITY, f64::NEG_INFINITY)
                };
                Bond {
                    k,
                    rest,
                    k_over_rest: k / rest,
                    lam_max,
                    lam_min,
                }
            })
            .collect();
    }

    fn bonds(&self) -> &[Bond] {
        &self.params
    }

    fn force(&self, p: &Bond, r: f64) -> (f64, f64) {
        (p.k * (r / p.rest - 1.0), p.k_over_rest)
    }

    fn stretch(&self, p: &Bond, r: f64) -> f64 {
        r / p.rest - 1.0
    }

    fn overstrain(&self, p: &Bond, r: f64) -> f64 {
        let s = self.stretch(p, r);
        if s >= 0.0 {
            s / p.lam_max
        } else {
            s / p.lam_min
        }
    }

    fn stiffness_scale(&self) -> f64 {
        self.scale
    }
}

/// A reaction law with its own trigger: K(c) of the material where w >= `threshold`.
struct Threshold {
    rate: Linear,
    threshold: f64,
}

impl ReactionLaw for Threshold {
    fn rate(&self, c: f64, w: f64) -> f64 {
        if w >= self.threshold {
            self.rate.at(c)
        } else {
            0.0
        }
    }
}

/// A law under which nothing reacts.
struct Inert;

impl ReactionLaw for Inert {
    fn rate(&self, _c: f64, _w: f64) -> f64 {
        0.0
    }
}

/// Cycles of a run that reaches t_max: a cycle is `half_steps` transport steps of `dt`
/// (0.5 yr in cycles of 0.002 yr: 250).
fn cycles_to_t_max(spec: &CoupledSpec) -> usize {
    (spec.run.t_max / (spec.transport.half_steps as f64 * spec.transport.dt)).round() as usize
}

fn run<R: ReactionLaw>(spec: &CoupledSpec, breakable: bool, reaction: R) -> CoupledOutcome {
    let sim = Coupled::with_laws(spec, |i| OutsideLinear::build(i, breakable), reaction).unwrap();
    run_built(sim, spec).unwrap()
}

#[test]
fn the_named_laws_give_the_pinned_nominal_column() {
    let out = run_coupled(&nominal()).unwrap();
    assert_eq!(out.t_f, Some(0.4190000000000003));
    assert_eq!(out.t_failure, Some(0.5249999999999976));
    assert_eq!(out.criterion, Some(FailureCriterion::NoConvergence));
    assert_eq!(out.stats.bonds_broken, 717);
    assert_eq!(out.stats.factorizations, 88);
}

#[test]
fn a_copy_of_the_published_law_written_outside_gives_the_built_in_run_bit_for_bit() {
    let spec = nominal();
    let built_in = run_coupled(&spec).unwrap();
    let outside = run(&spec, true, StepTrigger::from_material(&spec.problem.material));
    assert_eq!(outside.t_f, built_in.t_f);
    assert_eq!(outside.t_failure, built_in.t_failure);
    assert_eq!(outside.criterion, built_in.criterion);
    assert_eq!(outside.stats.bonds_broken, built_in.stats.bonds_broken);
    assert_eq!(outside.stats.newton_iterations, built_in.stats.newton_iterations);
    assert_eq!(outside.stats.solves, built_in.stats.solves);
}

#[test]
fn an_unbreakable_law_breaks_no_bond() {
    let mut spec = nominal();
    spec.run.t_max = 1.0;
    let out = run(&spec, false, StepTrigger::from_material(&spec.problem.material));
    assert_eq!(out.stats.bonds_broken, 0);
    assert_eq!(out.t_f, None);
    // not by stopping early: the run reaches t_max with no failure, far past the
    // breakable law's first break (0.419 yr)
    assert!(out.censored && out.t_failure.is_none());
    assert_eq!(out.stats.cycles, cycles_to_t_max(&spec));
}

#[test]
fn a_law_that_never_reacts_skips_every_solve_after_the_preload() {
    let mut spec = nominal();
    spec.run.t_max = 0.5;
    let out = run(&spec, true, Inert);
    assert!(out.censored);
    assert_eq!(out.t_f, None);
    assert_eq!(out.stats.bonds_broken, 0);
    assert_eq!(out.stats.cycles, cycles_to_t_max(&spec));
    // the constant load and an unchanged solid leave nothing to solve after the preload
    assert_eq!(out.stats.skipped_solves, out.stats.cycles);
}

#[test]
fn a_later_trigger_delays_the_first_break() {
    let spec = nominal();
    let rate = spec.problem.material.reaction_rate;
    let nominal = run(&spec, true, Threshold { rate, threshold: 0.5 });
    let late = run(&spec, true, Threshold { rate, threshold: 0.7 });
    let (t0, t1) = (nominal.t_f.unwrap(), late.t_f.unwrap());
    // the threshold-0.5 copy is the published trigger, so its t_f is the pinned one
    assert_eq!(t0, 0.4190000000000003);
    assert!(t1 > t0, "t_f with the trigger at w = 0.7: {t1} yr, at 0.5: {t0} yr");
}

#[test]
fn the_spec_names_its_laws_and_refuses_an_unknown_name() {
    let mut json: serde_json::Value = serde_json::to_value(nominal()).unwrap();
    // the defaults are written out by name
    assert_eq!(json["problem"]["bond_law"], "linear_brittle");
    assert_eq!(json["transport"]["reaction_law"], "step_trigger");
    json["problem"]["bond_law"] = "softening".into();
    let e = serde_json::from_value::<CoupledSpec>(json.clone())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("unknown variant `softening`") && e.contains("linear_brittle"),
        "{e}"
    );
    json["problem"]["bond_law"] = "linear_brittle".into();
    json["transport"]["reaction_law"] = "none".into();
    let e = serde_json::from_value::<CoupledSpec>(json).unwrap_err().to_string();
    assert!(
        e.contains("unknown variant `none`") && e.contains("step_trigger"),
        "{e}"
    );
}
