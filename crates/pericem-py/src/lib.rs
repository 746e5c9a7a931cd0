//! Thin PyO3 binding of pericem-core. Specifications arrive as JSON text (built and
//! validated by the Python package, and again by the core's `validate` of each spec
//! type), results leave as flat NumPy arrays in a dict (the Python side reshapes them).
//! Every entry point releases the GIL while the core works. A core error becomes a
//! `ValueError` (bad input, with the field named), a `MemoryError` (an array that grows
//! with the problem could not be allocated: the core allocates those fallibly, see
//! `pericem_core::memory`) or a `RuntimeError`; a Rust panic is caught and re-raised as
//! `RuntimeError` with its message, never an abort.

use std::panic::{catch_unwind, AssertUnwindSafe};

use numpy::PyArray1;
use pyo3::exceptions::{PyMemoryError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use pericem_core::discretization::{body, horizon};
use pericem_core::drivers::{coupled as coupling, static_load as static_driver};
use pericem_core::error::PericemError;
use pericem_core::physics::measures;
use pericem_core::{memory, model};

mod timings;
mod transport_api;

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

/// A point array as flat x, y pairs, allocated fallibly (a `MemoryError`, not an abort).
pub(crate) fn flat2(v: &[[f64; 2]]) -> PyResult<Vec<f64>> {
    let what = "an output array";
    let mut out = memory::with_capacity(what, memory::checked_len(what, v.len(), 2).map_err(to_py)?).map_err(to_py)?;
    out.extend(v.iter().flat_map(|p| p.iter().copied()));
    Ok(out)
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

/// Builds a body from a BodySpec JSON: points, bonds and lattice constants.
#[pyfunction]
fn build_body<'py>(py: Python<'py>, spec_json: &str) -> PyResult<Bound<'py, PyDict>> {
    let spec: String = spec_json.to_string();
    let b = guarded(py, move || {
        let s: body::BodySpec = parse(&spec)?;
        body::Body::build(&s)
    })?;
    let d = PyDict::new(py);
    d.set_item("points", PyArray1::from_vec(py, flat2(&b.points)?))?;
    let what = "the output bond pairs";
    let mut pairs: Vec<u32> =
        memory::with_capacity(what, memory::checked_len(what, b.bonds.len(), 2).map_err(to_py)?).map_err(to_py)?;
    pairs.extend(b.bonds.i.iter().zip(b.bonds.j.iter()).flat_map(|(i, j)| [*i, *j]));
    d.set_item("bonds", PyArray1::from_vec(py, pairs))?;
    d.set_item("dv", b.dv)?;
    d.set_item("horizon", b.horizon)?;
    d.set_item("vh", b.vh)?;
    Ok(d)
}

/// Solves a quasi-static problem (ProblemSpec JSON) at each load factor.
#[pyfunction]
#[pyo3(signature = (problem_json, load_factors, stop_rule_json=None))]
fn solve_static<'py>(
    py: Python<'py>,
    problem_json: &str,
    load_factors: Vec<f64>,
    stop_rule_json: Option<&str>,
) -> PyResult<Bound<'py, PyDict>> {
    let spec: String = problem_json.to_string();
    let stop: Option<String> = stop_rule_json.map(|s| s.to_string());
    let (m, recs, wall) = guarded(py, move || {
        let s: model::ProblemSpec = parse(&spec)?;
        let stop: Option<static_driver::StopRule> = match stop {
            Some(j) => Some(parse(&j)?),
            None => None,
        };
        let t0 = std::time::Instant::now();
        let mut m = model::Model::build(&s)?;
        let recs = static_driver::run_static(&mut m, &load_factors, &s.breakage, stop.as_ref())?;
        Ok((m, recs, t0.elapsed().as_secs_f64()))
    })?;
    let d = PyDict::new(py);
    let body = &m.body;
    let mech = &m.mechanics;
    d.set_item("points", PyArray1::from_vec(py, flat2(&body.points)?))?;
    d.set_item("u", PyArray1::from_vec(py, flat2(mech.u())?))?;
    let f = measures::deformation_gradient(body, mech.u());
    d.set_item(
        "F",
        PyArray1::from_vec(
            py,
            f.iter()
                .flat_map(|x| [x[0][0], x[0][1], x[1][0], x[1][1]])
                .collect::<Vec<f64>>(),
        ),
    )?;
    d.set_item(
        "damage",
        PyArray1::from_vec(py, measures::damage(body, mech.mech_bond(), mech.intact())),
    )?;
    d.set_item(
        "intact",
        PyArray1::from_vec(py, mech.intact().iter().map(|&b| b as u8).collect::<Vec<u8>>()),
    )?;
    d.set_item("c", PyArray1::from_vec(py, m.c.clone()))?;
    d.set_item(
        "mechanical",
        PyArray1::from_vec(py, mech.mech().iter().map(|&b| b as u8).collect::<Vec<u8>>()),
    )?;
    d.set_item(
        "detached",
        PyArray1::from_vec(py, mech.detached().iter().map(|&b| b as u8).collect::<Vec<u8>>()),
    )?;
    d.set_item(
        "load_factor",
        PyArray1::from_vec(py, recs.iter().map(|r| r.load_factor).collect::<Vec<f64>>()),
    )?;
    d.set_item(
        "reactions",
        PyArray1::from_vec(
            py,
            recs.iter()
                .flat_map(|r| r.reactions.iter().flat_map(|p| p.iter().copied()))
                .collect::<Vec<f64>>(),
        ),
    )?;
    d.set_item(
        "sliders",
        PyArray1::from_vec(py, recs.iter().flat_map(|r| r.sliders.clone()).collect::<Vec<f64>>()),
    )?;
    d.set_item(
        "iterations",
        PyArray1::from_vec(
            py,
            recs.iter()
                .map(|r| r.report.newton_iterations as u32)
                .collect::<Vec<u32>>(),
        ),
    )?;
    d.set_item(
        "solves",
        PyArray1::from_vec(py, recs.iter().map(|r| r.report.solves as u32).collect::<Vec<u32>>()),
    )?;
    d.set_item(
        "broken",
        PyArray1::from_vec(py, recs.iter().map(|r| r.broken_total as u32).collect::<Vec<u32>>()),
    )?;
    d.set_item(
        "local_modes",
        PyArray1::from_vec(
            py,
            recs.iter().map(|r| r.report.local_modes as u32).collect::<Vec<u32>>(),
        ),
    )?;
    d.set_item(
        "stages_broken",
        recs.iter()
            .map(|r| r.report.broken_per_stage.clone())
            .collect::<Vec<Vec<usize>>>(),
    )?;
    let failures: Vec<Option<String>> = recs
        .iter()
        .map(|r| {
            r.report
                .failure
                .map(|f| serde_json::to_value(f).unwrap().as_str().unwrap().to_string())
        })
        .collect();
    d.set_item("failures", failures)?;
    d.set_item(
        "constraint_names",
        mech.constraints()
            .iter()
            .map(|c| c.name.clone())
            .collect::<Vec<String>>(),
    )?;
    d.set_item("n_unknowns", mech.n_unknowns())?;
    d.set_item("pattern_nnz", mech.pattern_nnz())?;
    d.set_item("factor_nnz", mech.factor_nnz())?;
    d.set_item("n_factorizations", mech.n_factorizations())?;
    d.set_item("penalty_eps", mech.penalty_eps())?;
    d.set_item("horizon", body.horizon)?;
    d.set_item("dv", body.dv)?;
    d.set_item("wall_s", wall)?;
    Ok(d)
}

/// Runs a coupled chemo-mechanical simulation (CoupledSpec JSON): QoIs, solver
/// statistics, optional per-cycle records and field snapshots.
#[pyfunction]
fn run_coupled<'py>(py: Python<'py>, spec_json: &str) -> PyResult<Bound<'py, PyDict>> {
    let spec: String = spec_json.to_string();
    let (out, points) = guarded(py, move || {
        let s: coupling::CoupledSpec = parse(&spec)?;
        let out = coupling::run_coupled(&s)?;
        // points are needed only with snapshots: rebuild the body cheaply then
        let points = if out.snapshots.is_empty() {
            vec![]
        } else {
            body::Body::build(&s.problem.body)?.points
        };
        Ok((out, points))
    })?;
    let d = PyDict::new(py);
    d.set_item("t_f", out.t_f)?;
    d.set_item("t_F", out.t_failure)?;
    d.set_item(
        "criterion",
        out.criterion
            .map(|c| serde_json::to_value(c).unwrap().as_str().unwrap().to_string()),
    )?;
    d.set_item("censored", out.censored)?;
    d.set_item("preload_broken", out.preload_broken)?;
    let st = &out.stats;
    d.set_item("cycles", st.cycles)?;
    d.set_item("solves", st.solves)?;
    d.set_item("skipped_solves", st.skipped_solves)?;
    d.set_item("newton_iterations", st.newton_iterations)?;
    d.set_item("breakage_rounds", st.breakage_rounds)?;
    d.set_item("bonds_broken", st.bonds_broken)?;
    d.set_item("factorizations", st.factorizations)?;
    d.set_item("pcg_iterations", st.pcg_iterations)?;
    d.set_item("weak_holds", st.weak_holds)?;
    d.set_item("local_modes", st.local_modes)?;
    d.set_item("stabilized_points", st.stabilized_points)?;
    d.set_item("transport_s", st.transport_s)?;
    d.set_item("mechanics_s", st.mechanics_s)?;
    d.set_item("evaluations", st.evaluations)?;
    d.set_item("hessian_evaluations", st.hessian_evaluations)?;
    d.set_item("assembly_s", st.assembly_s)?;
    d.set_item("factorization_s", st.factorization_s)?;
    d.set_item("triangular_solves", st.triangular_solves)?;
    d.set_item("solve_columns", st.solve_columns)?;
    d.set_item("solve_s", st.solve_s)?;
    d.set_item("factor_nnz", st.factor_nnz)?;
    d.set_item("unknowns", st.unknowns)?;
    d.set_item("bonds", st.bonds)?;
    d.set_item("wall_s", st.wall_s)?;
    if let Some(m) = &out.failure_mode {
        let e = PyDict::new(py);
        e.set_item("eigenvalue", m.eigenvalue)?;
        e.set_item("participation", m.participation)?;
        e.set_item("centre", (m.centre[0], m.centre[1]))?;
        e.set_item("peak_point", m.peak_point)?;
        e.set_item("slider_share", m.slider_share)?;
        e.set_item("iterations", m.iterations)?;
        e.set_item("converged", m.converged)?;
        if !out.snapshots.is_empty() {
            e.set_item("shape", PyArray1::from_vec(py, flat2(&m.shape)?))?;
        }
        d.set_item("failure_mode", e)?;
    }
    if !out.cycles.is_empty() {
        d.set_item(
            "cycle_time",
            PyArray1::from_vec(py, out.cycles.iter().map(|c| c.time).collect::<Vec<f64>>()),
        )?;
        d.set_item(
            "cycle_load",
            PyArray1::from_vec(py, out.cycles.iter().map(|c| c.load_factor).collect::<Vec<f64>>()),
        )?;
        d.set_item(
            "cycle_reactions",
            PyArray1::from_vec(
                py,
                out.cycles
                    .iter()
                    .flat_map(|c| c.reactions.iter().flat_map(|p| p.iter().copied()))
                    .collect::<Vec<f64>>(),
            ),
        )?;
        d.set_item(
            "cycle_sliders",
            PyArray1::from_vec(
                py,
                out.cycles.iter().flat_map(|c| c.sliders.clone()).collect::<Vec<f64>>(),
            ),
        )?;
        d.set_item(
            "cycle_broken",
            PyArray1::from_vec(py, out.cycles.iter().map(|c| c.broken as u32).collect::<Vec<u32>>()),
        )?;
        d.set_item(
            "cycle_rounds",
            PyArray1::from_vec(py, out.cycles.iter().map(|c| c.rounds as u32).collect::<Vec<u32>>()),
        )?;
        d.set_item(
            "cycle_predictions",
            PyArray1::from_vec(
                py,
                out.cycles.iter().map(|c| c.predictions as u32).collect::<Vec<u32>>(),
            ),
        )?;
        d.set_item(
            "cycle_solves",
            PyArray1::from_vec(py, out.cycles.iter().map(|c| c.solves as u32).collect::<Vec<u32>>()),
        )?;
        d.set_item(
            "cycle_newton_iterations",
            PyArray1::from_vec(
                py,
                out.cycles
                    .iter()
                    .map(|c| c.newton_iterations as u32)
                    .collect::<Vec<u32>>(),
            ),
        )?;
    }
    if !out.snapshots.is_empty() {
        d.set_item("points", PyArray1::from_vec(py, flat2(&points)?))?;
        let snaps = pyo3::types::PyList::empty(py);
        for s in &out.snapshots {
            let e = PyDict::new(py);
            e.set_item("label", s.label.clone())?;
            e.set_item("time", s.time)?;
            e.set_item("u", PyArray1::from_vec(py, flat2(&s.u)?))?;
            e.set_item("w", PyArray1::from_vec(py, s.w.clone()))?;
            e.set_item("c", PyArray1::from_vec(py, s.c.clone()))?;
            e.set_item(
                "intact",
                PyArray1::from_vec(py, s.intact.iter().map(|&b| b as u8).collect::<Vec<u8>>()),
            )?;
            snaps.append(e)?;
        }
        d.set_item("snapshots", snaps)?;
    }
    Ok(d)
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
    m.add_function(wrap_pyfunction!(build_body, m)?)?;
    m.add_function(wrap_pyfunction!(solve_static, m)?)?;
    m.add_function(wrap_pyfunction!(_panic_for_test, m)?)?;
    m.add_function(wrap_pyfunction!(run_coupled, m)?)?;
    transport_api::register(m)?;
    timings::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
