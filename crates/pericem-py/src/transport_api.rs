//! Binding of transport-only runs (A7, A8, conservation checks): the core's
//! [`pericem_core::drivers::transport_only`] driver, JSON in, flat NumPy arrays out (the
//! Python wrapper `pericem.transport` reshapes them).

use pyo3::prelude::*;
use serde::Serialize;

use pericem_core::drivers::transport_only::{run_transport as run, TransportOutcome, TransportSpec};

use crate::to_python::convert;
use crate::{guarded, parse};

/// Runs a transport-only simulation (TransportSpec JSON) without the GIL and returns
/// flat arrays: `points` (n x 2), `held` (n, 1 = held), `times`, `w` and `c`
/// (times x n), `total_water`, `inflow` (per time), `total_water0`, `stable_dt`,
/// `steps` and `substeps` (per interval), `dv`, `horizon`, `wall_s`.
#[pyfunction]
fn run_transport<'py>(py: Python<'py>, spec_json: &str) -> PyResult<Bound<'py, PyAny>> {
    let text: String = spec_json.to_string();
    let (out, times) = guarded(py, move || {
        let s: TransportSpec = parse(&text)?;
        let out = run(&s)?;
        Ok((out, s.times))
    })?;
    convert(
        py,
        &TransportOut {
            outcome: &out,
            times: &times,
        },
    )
}

/// run_transport's result: every field of `TransportOutcome` and the output times.
#[derive(Serialize)]
struct TransportOut<'a> {
    #[serde(flatten)]
    outcome: &'a TransportOutcome,
    times: &'a [f64],
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run_transport, m)?)?;
    Ok(())
}
