//! Benchmark-only entry points, apart from the API a run uses: the timings of one
//! Newton iteration's parts (`benchmarks/bench_newton_iteration.py`) and of the two
//! linear-solver backends on one tangent (`benchmarks/bench_linear_kernels.py`).

use pyo3::prelude::*;
use serde::Serialize;

use pericem_core::error::PericemError;
use pericem_core::model;
use pericem_core::solvers::linalg::factor::Backend;

use crate::{convert, guarded, parse};

/// Most repetitions of a timing helper (`newton_iteration_timings`,
/// `linear_kernel_timings`).
const MAX_REPEATS: usize = 100_000;

/// Checks a timing helper's load factor (finite) and repetitions (at most
/// `MAX_REPEATS`).
fn check_timing_args(load_factor: f64, repeats: usize) -> Result<(), PericemError> {
    if !load_factor.is_finite() {
        return Err(PericemError::Input {
            field: "load_factor".into(),
            message: format!("must be finite, got {load_factor}"),
        });
    }
    if repeats > MAX_REPEATS {
        return Err(PericemError::Input {
            field: "repeats".into(),
            message: format!("must be in [0, {MAX_REPEATS}], got {repeats}"),
        });
    }
    Ok(())
}

/// newton_iteration_timings' result: seconds per repetition of each part, the assembled
/// tangent (upper CSC) and residual, the Newton step, and sizes.
#[derive(Serialize)]
struct NewtonTimings<'a> {
    assembly_s: Vec<f64>,
    factorization_s: Vec<f64>,
    solve_s: Vec<f64>,
    col_ptr: Vec<i64>,
    row_idx: Vec<i64>,
    values: &'a [f64],
    residual: &'a [f64],
    step: Vec<f64>,
    factor_nnz: usize,
    n_bonds: usize,
}

/// Times the parts of one Newton iteration (assembly, numeric factorization, solve),
/// `repeats` times each, at the initial state of the problem; returns the times and
/// the assembled matrix (upper CSC) and residual for a baseline on the same matrix.
#[pyfunction]
fn newton_iteration_timings<'py>(
    py: Python<'py>,
    problem_json: &str,
    load_factor: f64,
    repeats: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let spec: String = problem_json.to_string();
    let (m, ta, tf, ts, step) = guarded(py, move || {
        check_timing_args(load_factor, repeats)?;
        let s: model::ProblemSpec = parse(&spec)?;
        let mut m = model::Model::build(&s)?;
        let (mut ta, mut tf, mut ts) = (vec![], vec![], vec![]);
        let mut step = vec![];
        for _ in 0..repeats {
            let t = std::time::Instant::now();
            m.mechanics.assemble(&m.body, load_factor);
            ta.push(t.elapsed().as_secs_f64());
            let t = std::time::Instant::now();
            m.mechanics.factorize_tangent()?;
            tf.push(t.elapsed().as_secs_f64());
            let t = std::time::Instant::now();
            step = m.mechanics.solve_step().to_vec();
            ts.push(t.elapsed().as_secs_f64());
        }
        Ok((m, ta, tf, ts, step))
    })?;
    let (cp, ri, values, residual) = m.mechanics.tangent_csc();
    let out = NewtonTimings {
        assembly_s: ta,
        factorization_s: tf,
        solve_s: ts,
        col_ptr: cp.iter().map(|&x| x as i64).collect(),
        row_idx: ri.iter().map(|&x| x as i64).collect(),
        values,
        residual,
        step,
        factor_nnz: m.mechanics.factor_nnz(),
        n_bonds: m.body.bonds.len(),
    };
    convert(py, &out)
}

/// linear_kernel_timings' result: seconds per call of each backend's factorization and
/// solve, the largest difference of the two solutions relative to the largest entry,
/// the factors' sizes, and the backend a run picks.
#[derive(Serialize)]
struct KernelTimings {
    factorization_envelope_s: Vec<f64>,
    factorization_faer_s: Vec<f64>,
    solve_envelope_s: Vec<f64>,
    solve_faer_s: Vec<f64>,
    solution_difference: f64,
    envelope_nnz: usize,
    faer_nnz: usize,
    unknowns: usize,
    backend: &'static str,
}

/// Times the two linear-solver backends (`linalg/factor.rs`: the envelope
/// factorization on the best band ordering, and faer's supernodal one on the ordering
/// with the fewest entries) on the same assembled tangent, alternating call by call
/// (`repeats` each): seconds per numeric factorization and per solve, the factors'
/// sizes, the backend a run picks, and the largest difference of the two solutions
/// relative to the largest entry (rounding only).
#[pyfunction]
fn linear_kernel_timings<'py>(
    py: Python<'py>,
    problem_json: &str,
    load_factor: f64,
    repeats: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let spec: String = problem_json.to_string();
    let (times, diff, nnz, n, chosen) = guarded(py, move || {
        check_timing_args(load_factor, repeats)?;
        let s: model::ProblemSpec = parse(&spec)?;
        let mut m = model::Model::build(&s)?;
        m.mechanics.assemble(&m.body, load_factor);
        let values = m.mechanics.tangent_values().to_vec();
        let (_, _, _, g) = m.mechanics.tangent_csc();
        let rhs: Vec<f64> = g.iter().map(|v| -v).collect();
        let mut solvers = [
            m.mechanics.linear_solver_with(&m.body, Backend::Envelope)?,
            m.mechanics.linear_solver_with(&m.body, Backend::Faer)?,
        ];
        let mut times: [Vec<f64>; 4] = Default::default();
        let mut x = [rhs.clone(), rhs.clone()];
        for _ in 0..repeats {
            for (k, solver) in solvers.iter_mut().enumerate() {
                let t = std::time::Instant::now();
                solver.factorize(&values)?;
                times[k].push(t.elapsed().as_secs_f64());
                x[k].copy_from_slice(&rhs);
                let t = std::time::Instant::now();
                solver.solve_in_place(&mut x[k]);
                times[2 + k].push(t.elapsed().as_secs_f64());
            }
        }
        let scale = x[1].iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let diff = x[0]
            .iter()
            .zip(x[1].iter())
            .fold(0.0f64, |a, (p, q)| a.max((p - q).abs()))
            / scale;
        let nnz = [solvers[0].factor_nnz(), solvers[1].factor_nnz()];
        let chosen = match m.mechanics.linear_backend() {
            Backend::Envelope => "envelope",
            Backend::Faer => "faer",
        };
        Ok((times, diff, nnz, solvers[0].pattern().n(), chosen))
    })?;
    let [fe, ff, se, sf] = times;
    let out = KernelTimings {
        factorization_envelope_s: fe,
        factorization_faer_s: ff,
        solve_envelope_s: se,
        solve_faer_s: sf,
        solution_difference: diff,
        envelope_nnz: nnz[0],
        faer_nnz: nnz[1],
        unknowns: n,
        backend: chosen,
    };
    convert(py, &out)
}

/// Adds the timing entry points to the module `_core`.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(newton_iteration_timings, m)?)?;
    m.add_function(wrap_pyfunction!(linear_kernel_timings, m)?)?;
    Ok(())
}
