//! The core refuses bad inputs at its entry points, before any work, with an error that
//! names the field and its allowed range (issue 28): NaN, infinities, non-positive
//! spacings and steps, absurd counts and run lengths. Each spec type has one `validate`;
//! these tests call the public entry points (`Model::build`, `run_coupled`,
//! `run_static`) the way a Rust user would.

mod common;

use common::{cs, rect, spec};
use pericem_core::discretization::geometry::Shape;
use pericem_core::drivers::coupled::{run_coupled, CoupledSpec};
use pericem_core::drivers::static_load::{run_static, StopRule};
use pericem_core::error::PericemError;
use pericem_core::model::{Model, ProblemSpec, StateRegion};
use pericem_core::physics::constraints::ConstraintKind;
use pericem_core::solvers::linalg::low_rank::LowRankUpdate;

/// A small fixed bar (8 x 2 cm, s = 0.5 cm).
fn bar() -> ProblemSpec {
    spec(
        rect(8.0, 2.0),
        0.5,
        vec![cs("left", rect(0.5, 2.0), ConstraintKind::Fixed { value: [0.0, 0.0] })],
    )
}

/// "field: message" of an input error (panics on any other outcome).
fn refusal<T>(r: Result<T, PericemError>) -> String {
    match r {
        Err(PericemError::Input { field, message }) => format!("{field}: {message}"),
        Err(other) => panic!("not an input error: {other}"),
        Ok(_) => panic!("accepted"),
    }
}

fn build(f: impl FnOnce(&mut ProblemSpec)) -> String {
    let mut s = bar();
    f(&mut s);
    refusal(Model::build(&s))
}

#[test]
fn the_test_problem_itself_is_valid() {
    assert!(Model::build(&bar()).is_ok());
}

#[test]
fn body_spacing_nan_zero_negative_and_absurd_neighbours_are_refused() {
    for v in [f64::NAN, 0.0, -0.5] {
        let m = build(|s| s.body.spacing = v);
        assert!(m.starts_with("body.spacing: must be a finite length > 0 cm"), "{m}");
    }
    let m = build(|s| s.body.neighbours = 1_000_000_000);
    assert!(m.starts_with("body.neighbours: 1000000000 admits no horizon"), "{m}");
    let m = build(|s| s.body.spacing = 1e-5);
    assert!(
        m.starts_with("body.spacing: s = 0.00001 cm gives about 3.200e11 lattice points"),
        "{m}"
    );
    assert!(m.contains("the limit is 5e7"), "{m}");
}

#[test]
fn material_and_coefficient_numbers_are_refused_by_name() {
    let m = build(|s| s.material.youngs_modulus.pristine = f64::INFINITY);
    assert!(
        m.starts_with("material.youngs_modulus: must be finite and stay > 0"),
        "{m}"
    );
    let m = build(|s| s.material.diffusivity.pristine = f64::NAN);
    assert!(m.starts_with("material.diffusivity: must be finite"), "{m}");
    let m = build(|s| s.coefficients.c_k = 0.0);
    assert!(m.starts_with("coefficients.c_k: must be finite and > 0"), "{m}");
}

#[test]
fn constraint_values_must_be_finite_and_directions_non_zero() {
    let m = build(|s| s.constraints[0].kind = ConstraintKind::Fixed { value: [f64::NAN, 0.0] });
    assert!(m.starts_with("constraints.left.value: must be a finite point"), "{m}");
    let m = build(|s| {
        s.constraints[0].kind = ConstraintKind::Roller {
            normal: [0.0, 0.0],
            value: 0.0,
        }
    });
    assert!(
        m.starts_with("constraints.left.normal: must be a finite vector of non-zero length"),
        "{m}"
    );
    let m = build(|s| {
        s.constraints[0].kind = ConstraintKind::SliderPin {
            centre: [0.0, 1.0],
            direction: [1.0, 0.0],
            force: f64::INFINITY,
        }
    });
    assert!(m.starts_with("constraints.left.force: must be finite"), "{m}");
    let m = build(|s| {
        s.constraints[0].region = Shape::Disk {
            centre: [0.0, 1.0],
            radius: f64::NAN,
        }
    });
    assert!(
        m.starts_with("constraints.left.region.radius: must be a finite length >= 0 cm"),
        "{m}"
    );
}

#[test]
fn state_and_region_numbers_are_refused_by_name() {
    let m = build(|s| {
        s.state = vec![StateRegion {
            region: rect(1.0, 1.0),
            c: f64::NAN,
        }]
    });
    assert!(m.starts_with("state[0].c: must be in [0, 1]"), "{m}");
    let m = build(|s| {
        s.no_fail = vec![Shape::Rectangle {
            min: [0.0, 0.0],
            max: [f64::NAN, 1.0],
        }]
    });
    assert!(m.starts_with("no_fail[0].max: must be a finite point"), "{m}");
    let m = build(|s| {
        s.non_mechanical = vec![Shape::Annulus {
            centre: [0.0, 0.0],
            inner: -1.0,
            outer: 1.0,
        }]
    });
    assert!(
        m.starts_with("non_mechanical[0].inner: must be a finite length >= 0 cm"),
        "{m}"
    );
}

/// A change to a valid spec that should make it invalid.
type SpecEdit = Box<dyn Fn(&mut ProblemSpec)>;

#[test]
fn solver_options_out_of_range_are_refused_by_name() {
    let cases: Vec<(SpecEdit, &str)> = vec![
        (
            Box::new(|s| s.solver.penalty_beta = f64::INFINITY),
            "solver.penalty_beta: must be finite and > 0",
        ),
        (Box::new(|s| s.solver.rtol = f64::NAN), "solver.rtol: must be in (0, 1]"),
        (Box::new(|s| s.solver.rtol = 0.0), "solver.rtol: must be in (0, 1]"),
        (Box::new(|s| s.solver.utol = -1.0), "solver.utol: must be in [0, 1]"),
        (
            Box::new(|s| s.solver.max_iterations = 1_000_000_000),
            "solver.max_iterations: must be in [0, 10000]",
        ),
        (
            Box::new(|s| s.solver.max_cutbacks = 1000),
            "solver.max_cutbacks: must be in [0, 100]",
        ),
        (
            Box::new(|s| s.solver.stabilization = f64::NAN),
            "solver.stabilization: must be finite and >= 0",
        ),
        (
            Box::new(|s| s.solver.detached_spring = -1.0),
            "solver.detached_spring: must be finite and >= 0",
        ),
        (
            Box::new(|s| s.solver.pcg_rtol = 1.0),
            "solver.pcg_rtol: must be in [0, 1)",
        ),
        (
            Box::new(|s| s.solver.local_mode_points = Some(f64::NAN)),
            "solver.local_mode_points: must be finite and >= 0",
        ),
        (
            Box::new(|s| s.solver.low_rank_max = 1_000_000_000),
            "solver.low_rank_max: must be in [0, 1024] (0 disables)",
        ),
        (
            Box::new(|s| s.solver.max_local_modes = usize::MAX),
            "solver.max_local_modes: must be in [0, 1000000]",
        ),
        (
            Box::new(|s| s.solver.stagnation_ratio = f64::NAN),
            "solver.stagnation_ratio: must be in (0, 1)",
        ),
        (
            Box::new(|s| s.breakage.max_rounds = usize::MAX),
            "breakage.max_rounds: must be in [0, 10000000]",
        ),
        (
            Box::new(|s| s.breakage.batch_ratio = f64::NAN),
            "breakage.batch_ratio: must be in (0, 1]",
        ),
    ];
    for (f, want) in cases {
        let m = build(f);
        assert!(m.starts_with(want), "{m} (wanted {want})");
    }
}

#[test]
fn static_load_factors_and_the_stop_rule_are_checked_before_any_solve() {
    let mut m = Model::build(&bar()).unwrap();
    let e = refusal(run_static(&mut m, &[0.5, f64::NAN], &Default::default(), None));
    assert!(e.starts_with("load_factors[1]: must be finite"), "{e}");
    let bad = StopRule {
        constraint: 3,
        component: 0,
        fraction: 0.5,
    };
    let e = refusal(run_static(&mut m, &[1.0], &Default::default(), Some(&bad)));
    assert!(
        e.starts_with("stop_rule.constraint: must be a constraint index in [0, 1)"),
        "{e}"
    );
    let bad = StopRule {
        constraint: 0,
        component: 2,
        fraction: 0.5,
    };
    assert!(refusal(run_static(&mut m, &[1.0], &Default::default(), Some(&bad))).starts_with("stop_rule.component"));
    let bad = StopRule {
        constraint: 0,
        component: 0,
        fraction: f64::NAN,
    };
    assert!(refusal(run_static(&mut m, &[1.0], &Default::default(), Some(&bad)))
        .starts_with("stop_rule.fraction: must be in [0, 1]"));
    // nothing was solved: the displacements are still zero
    assert!(m.mechanics.u().iter().all(|u| u[0] == 0.0 && u[1] == 0.0));
}

/// A coupled spec on the bar from JSON (the binding's path), with `transport` and
/// `run` given as JSON text.
fn coupled(transport: &str, run: &str) -> CoupledSpec {
    let problem = serde_json::to_string(&bar()).unwrap();
    serde_json::from_str(&format!(
        "{{\"problem\": {problem}, \"transport\": {transport}, \"run\": {run}}}"
    ))
    .unwrap()
}

#[test]
fn coupled_steps_times_and_run_lengths_are_refused_before_any_work() {
    let ok_t = r#"{"dt": 0.001, "half_steps": 2}"#;
    let cases = [
        (
            r#"{"dt": 0.0, "half_steps": 2}"#,
            r#"{"t_max": 1.0}"#,
            "transport.dt: must be > 0 yr",
        ),
        (
            r#"{"dt": -1e-3, "half_steps": 2}"#,
            r#"{"t_max": 1.0}"#,
            "transport.dt: must be > 0 yr",
        ),
        (
            r#"{"dt": 0.001, "half_steps": 10000000000}"#,
            r#"{"t_max": 1.0}"#,
            "transport.half_steps: must be in [0, 1e9]",
        ),
        (ok_t, r#"{"t_max": -1.0}"#, "run.t_max: must be >= 0 yr"),
        // 1e9 yr at dt = 1e-3 yr: 5e11 cycles
        (
            ok_t,
            r#"{"t_max": 1e9}"#,
            "run.t_max: 1000000000 yr in cycles of 0.002 yr",
        ),
        // 1e7 yr in cycles of 1e3 yr: 1e4 cycles, but 2e10 half steps
        (
            r#"{"dt": 1e-3, "half_steps": 1000000}"#,
            r#"{"t_max": 1e7}"#,
            "transport.dt: 0.001 yr to t_max = 10000000 yr",
        ),
        (
            r#"{"dt": 0.001, "half_steps": 0}"#,
            r#"{"t_max": 1.0}"#,
            "run.max_cycles: required when transport.half_steps = 0",
        ),
        (
            ok_t,
            r#"{"t_max": 1.0, "slider_bound": 0.0}"#,
            "run.slider_bound: must be finite and > 0 cm",
        ),
        (
            ok_t,
            r#"{"t_max": 1.0, "snapshot_times": [0.5, -1.0]}"#,
            "run.snapshot_times[1]: must be finite and >= 0 yr",
        ),
    ];
    for (t, r, want) in cases {
        let s = coupled(t, r);
        let m = refusal(run_coupled(&s));
        assert!(m.starts_with(want), "{m} (wanted {want})");
    }
    // JSON has no infinity: a Rust caller can still pass one
    let mut s = coupled(ok_t, r#"{"t_max": 1.0}"#);
    s.run.load_increment = f64::INFINITY;
    assert!(refusal(run_coupled(&s)).starts_with("run.load_increment: must be finite"));
    // a long t_max is fine when max_cycles ends the run first (the beam demonstration)
    let s = coupled(r#"{"dt": 0.01, "half_steps": 1}"#, r#"{"t_max": 1e9, "max_cycles": 2}"#);
    assert!(s.validate().is_ok());
}

#[test]
fn an_impossible_woodbury_size_is_out_of_memory_not_an_abort() {
    match LowRankUpdate::try_new(usize::MAX / 4, 96) {
        Err(PericemError::OutOfMemory { what, bytes }) => {
            assert_eq!(what, "the Woodbury columns V");
            assert_eq!(bytes, usize::MAX);
        }
        Err(other) => panic!("{other}"),
        Ok(_) => panic!("allocated"),
    }
}
