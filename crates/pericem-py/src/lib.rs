//! Thin PyO3 binding of pericem-core. Specifications arrive as JSON text (built and
//! validated by the Python package, and again by the core's `validate` of each spec
//! type); results leave through serde (`to_python`): structs as dicts, numeric vectors as
//! flat NumPy arrays (the Python side reshapes them), records as dicts of columns.
//! Every entry point releases the GIL while the core works. A core error becomes a
//! `ValueError` (bad input, with the field named), a `MemoryError` (an array that grows
//! with the problem could not be allocated: the core allocates those fallibly, see
//! `pericem_core::memory`) or a `RuntimeError`; a Rust panic is caught and re-raised as
//! `RuntimeError` with its message, never an abort.

use std::panic::{catch_unwind, AssertUnwindSafe};

use pyo3::exceptions::{PyMemoryError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use serde::Serialize;

use pericem_core::discretization::geometry::P2;
use pericem_core::discretization::{body, horizon};
use pericem_core::drivers::{coupled as coupling, static_load as static_driver};
use pericem_core::error::PericemError;
use pericem_core::physics::measures;
use pericem_core::{memory, model};

mod timings;
mod to_python;
mod transport_api;

use to_python::convert;

pub(crate) fn to_py(e: PericemError) -> PyErr {
    match e {
        PericemError::Input { .. } | PericemError::Spec(_) => PyValueError::new_err(e.to_string()),
        PericemError::OutOfMemory { .. } => PyMemoryError::new_err(e.to_string()),
        other => PyRuntimeError::new_err(other.to_string()),
    }
}

/// Runs `f` without the GIL, turning a panic into a RuntimeError.
pub(crate) fn guarded<T: Send, F: FnOnce() -> Result<T, PericemError> + Send>(py: Python<'_>, f: F) -> PyResult<T> {
    let r = py.detach(|| catch_unwind(AssertUnwindSafe(f)));
    match r {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(to_py(e)),
        Err(p) => {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown panic".into());
            Err(PyRuntimeError::new_err(format!("pericem core panicked: {msg}")))
        }
    }
}

pub(crate) fn parse<T: serde::de::DeserializeOwned>(json: &str) -> Result<T, PericemError> {
    serde_json::from_str(json).map_err(|e| PericemError::Spec(e.to_string()))
}

/// Admissible (N, h/s) pairs up to h/s = max_h_over_s, which must be finite and in
/// [0, 64] (`horizon::MAX_H_OVER_S`; a `ValueError` otherwise). Runs without the GIL.
#[pyfunction]
fn horizon_table(py: Python<'_>, max_h_over_s: f64) -> PyResult<Vec<(usize, f64)>> {
    guarded(py, move || horizon::admissible_horizons(max_h_over_s))
}

/// Relative zeroth-order quadrature error at each h/s, each finite and in (0, 64] (a
/// `ValueError` naming the first bad one otherwise). Runs without the GIL.
#[pyfunction]
fn quadrature_error(py: Python<'_>, h_over_s: Vec<f64>) -> PyResult<Vec<f64>> {
    guarded(py, move || {
        h_over_s.into_iter().map(horizon::quadrature_error).collect()
    })
}

/// [C1111, C1122, C2222, C1112, C1222] per unit bond stiffness k; `spacing` finite and
/// > 0, `neighbours` admissible (a `ValueError` otherwise). Runs without the GIL.
#[pyfunction]
fn lattice_stiffness(py: Python<'_>, neighbours: usize, spacing: f64) -> PyResult<Vec<f64>> {
    guarded(py, move || {
        measures::lattice_stiffness(neighbours, spacing).map(|c| c.to_vec())
    })
}

/// [C1111 / (h/8), C1122 / (h/24), g / (1/6)]: the horizon's bulk moments at h = m s
/// relative to the continuum's, with point (`partial = False`) or partial-volume
/// quadrature (`measures::horizon_moments`). Runs without the GIL.
#[pyfunction]
fn horizon_moments(py: Python<'_>, m: f64, spacing: f64, partial: bool) -> PyResult<Vec<f64>> {
    guarded(py, move || {
        measures::horizon_moments(m, spacing, partial).map(|c| c.to_vec())
    })
}

/// build_body's result: the points, the bonds as pairs of point indices, and the
/// lattice constants.
#[derive(Serialize)]
struct BodyOut<'a> {
    points: &'a [P2],
    bonds: Vec<[u32; 2]>,
    /// Each bond's quadrature fraction (all 1 under point quadrature).
    fraction: &'a [f64],
    dv: f64,
    horizon: f64,
    vh: f64,
}

/// Builds a body from a BodySpec JSON: points, bonds and lattice constants.
#[pyfunction]
fn build_body<'py>(py: Python<'py>, spec_json: &str) -> PyResult<Bound<'py, PyAny>> {
    let spec: String = spec_json.to_string();
    let (b, bonds) = guarded(py, move || {
        let s: body::BodySpec = parse(&spec)?;
        let b = body::Body::build(&s)?;
        let pairs = b.bonds.i.iter().zip(b.bonds.j.iter()).map(|(i, j)| [*i, *j]);
        let bonds = memory::collect("the output bond pairs", pairs)?;
        Ok((b, bonds))
    })?;
    let out = BodyOut {
        points: &b.points,
        bonds,
        fraction: &b.bonds.fraction,
        dv: b.dv,
        horizon: b.horizon,
        vh: b.vh,
    };
    convert(py, &out)
}

/// The state of a load-stepping run before the step at which its stop rule's reaction
/// peaked (`solve_static(..., keep_checkpoint=True)`): `solve_static(..., resume=it)`
/// continues from it exactly, to the bit, as the run it came from would have.
/// `load_factor` (None: before the first step) and `steps` say where it stands.
#[pyclass(module = "pericem._core")]
struct StaticCheckpoint {
    inner: std::sync::Mutex<static_driver::AnyStaticCheckpoint>,
    #[pyo3(get)]
    load_factor: Option<f64>,
    #[pyo3(get)]
    steps: usize,
}

/// Solves a quasi-static problem (ProblemSpec JSON) at each load factor. With
/// `keep_checkpoint`, the result's "checkpoint" is a `StaticCheckpoint` before the stop
/// rule's peak (None without a rule). With `resume`, the run continues from that
/// checkpoint (the problem then gives the breakage schedule and must otherwise be the
/// checkpoint's); its "checkpoint" is the new one where the peak moved to one of the
/// new steps, else None.
#[pyfunction]
#[pyo3(signature = (problem_json, load_factors, stop_rule_json=None, keep_checkpoint=false, resume=None))]
fn solve_static<'py>(
    py: Python<'py>,
    problem_json: &str,
    load_factors: Vec<f64>,
    stop_rule_json: Option<&str>,
    keep_checkpoint: bool,
    resume: Option<PyRef<'py, StaticCheckpoint>>,
) -> PyResult<Bound<'py, PyAny>> {
    let spec: String = problem_json.to_string();
    let stop: Option<String> = stop_rule_json.map(|s| s.to_string());
    let from = resume.as_ref().map(|r| &r.inner);
    let (out, best) = guarded(py, move || {
        let s: model::ProblemSpec = parse(&spec)?;
        let stop: Option<static_driver::StopRule> = match stop {
            Some(j) => Some(parse(&j)?),
            None => None,
        };
        match from {
            Some(m) => {
                let cp = m
                    .lock()
                    .map_err(|_| PericemError::LinearAlgebra("a checkpoint poisoned by a panic".into()))?;
                static_driver::run_static_spec_resumable(&s, &load_factors, stop.as_ref(), true, Some(&cp))
            }
            None if keep_checkpoint => {
                static_driver::run_static_spec_resumable(&s, &load_factors, stop.as_ref(), true, None)
            }
            None => Ok((static_driver::run_static_spec(&s, &load_factors, stop.as_ref())?, None)),
        }
    })?;
    let d = convert(py, &out)?;
    if keep_checkpoint || resume.is_some() {
        let cp = match best {
            Some(b) => Py::new(
                py,
                StaticCheckpoint {
                    load_factor: b.load_factor,
                    steps: b.steps,
                    inner: std::sync::Mutex::new(b),
                },
            )?
            .into_any(),
            None => py.None(),
        };
        d.set_item("checkpoint", cp)?;
    }
    Ok(d)
}

/// run_coupled's result: every field of `CoupledOutcome`, and with snapshots the points
/// and the failure mode's shape (which `SoftMode` does not serialize).
#[derive(Serialize)]
struct CoupledOut<'a> {
    #[serde(flatten)]
    outcome: &'a coupling::CoupledOutcome,
    points: Option<Vec<P2>>,
    mode_shape: Option<&'a [P2]>,
}

/// Runs a coupled chemo-mechanical simulation (CoupledSpec JSON): QoIs, solver
/// statistics, optional per-cycle records and field snapshots.
#[pyfunction]
fn run_coupled<'py>(py: Python<'py>, spec_json: &str) -> PyResult<Bound<'py, PyAny>> {
    let spec: String = spec_json.to_string();
    let (out, points) = guarded(py, move || {
        let s: coupling::CoupledSpec = parse(&spec)?;
        let out = coupling::run_coupled(&s)?;
        // points are needed only with snapshots: rebuild the body cheaply then
        let points = if out.snapshots.is_empty() {
            None
        } else {
            Some(body::Body::build(&s.problem.body)?.points)
        };
        Ok((out, points))
    })?;
    let mode_shape = match (&out.failure_mode, &points) {
        (Some(m), Some(_)) => Some(m.shape.as_slice()),
        _ => None,
    };
    let res = CoupledOut {
        outcome: &out,
        points,
        mode_shape,
    };
    convert(py, &res)
}

/// Triggers a panic inside the core: lets the tests check that panics arrive as
/// Python exceptions.
#[pyfunction]
fn _panic_for_test(py: Python<'_>) -> PyResult<()> {
    guarded(py, || -> Result<(), PericemError> { panic!("deliberate test panic") })
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(horizon_table, m)?)?;
    m.add_function(wrap_pyfunction!(quadrature_error, m)?)?;
    m.add_function(wrap_pyfunction!(lattice_stiffness, m)?)?;
    m.add_function(wrap_pyfunction!(horizon_moments, m)?)?;
    m.add_function(wrap_pyfunction!(build_body, m)?)?;
    m.add_function(wrap_pyfunction!(solve_static, m)?)?;
    m.add_class::<StaticCheckpoint>()?;
    m.add_function(wrap_pyfunction!(_panic_for_test, m)?)?;
    m.add_function(wrap_pyfunction!(run_coupled, m)?)?;
    transport_api::register(m)?;
    timings::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
