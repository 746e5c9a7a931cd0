//! Binding of transport-only runs (A7, A8, conservation checks): the core's
//! [`pericem_core::drivers::transport_only`] driver, JSON in, flat NumPy arrays out (the
//! Python wrapper `pericem.transport` reshapes them).

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use pericem_core::drivers::transport_only::{run_transport as run, TransportSpec};

use crate::{flat2, guarded, parse};

/// Runs a transport-only simulation (TransportSpec JSON) without the GIL and returns
/// flat arrays: `points` (n x 2), `held` (n, 1 = held), `times`, `w` and `c`
/// (times x n), `total_water`, `inflow` (per time), `total_water0`, `stable_dt`,
/// `steps` and `substeps` (per interval), `dv`, `horizon`, `wall_s`.
#[pyfunction]
fn run_transport<'py>(py: Python<'py>, spec_json: &str) -> PyResult<Bound<'py, PyDict>> {
    let text: String = spec_json.to_string();
    let (out, times) = guarded(py, move || {
        let s: TransportSpec = parse(&text)?;
        let out = run(&s)?;
        Ok((out, s.times))
    })?;
    let d = PyDict::new(py);
    d.set_item("points", PyArray1::from_vec(py, flat2(&out.points)?))?;
    d.set_item("held", PyArray1::from_vec(py, out.held))?;
    d.set_item("times", PyArray1::from_vec(py, times))?;
    d.set_item("w", PyArray1::from_vec(py, out.w))?;
    d.set_item("c", PyArray1::from_vec(py, out.c))?;
    d.set_item("total_water", PyArray1::from_vec(py, out.total_water))?;
    d.set_item("inflow", PyArray1::from_vec(py, out.inflow))?;
    d.set_item("total_water0", out.total_water0)?;
    d.set_item("stable_dt", out.stable_dt)?;
    d.set_item("steps", PyArray1::from_vec(py, out.steps))?;
    d.set_item("substeps", PyArray1::from_vec(py, out.substeps))?;
    d.set_item("dv", out.dv)?;
    d.set_item("horizon", out.horizon)?;
    d.set_item("wall_s", out.wall_s)?;
    Ok(d)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run_transport, m)?)?;
    Ok(())
}
