//! Benchmark-only entry points, apart from the API a run uses: the timings of one
//! Newton iteration's parts (`benchmarks/bench_newton_iteration.py`) and of the linear
//! kernels against faer's on one tangent (`benchmarks/bench_linear_kernels.py`).

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use pericem_core::error::PericemError;
use pericem_core::model;

use crate::{guarded, parse};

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

/// Times the parts of one Newton iteration (assembly, numeric factorization, solve),
/// `repeats` times each, at the initial state of the problem; returns the times and
/// the assembled matrix (upper CSC) and residual for a baseline on the same matrix.
#[pyfunction]
fn newton_iteration_timings<'py>(
    py: Python<'py>,
    problem_json: &str,
    load_factor: f64,
    repeats: usize,
) -> PyResult<Bound<'py, PyDict>> {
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
    let (cp, ri, v, g) = m.mechanics.tangent_csc();
    let d = PyDict::new(py);
    d.set_item("assembly_s", ta)?;
    d.set_item("factorization_s", tf)?;
    d.set_item("solve_s", ts)?;
    d.set_item(
        "col_ptr",
        PyArray1::from_vec(py, cp.iter().map(|&x| x as i64).collect::<Vec<i64>>()),
    )?;
    d.set_item(
        "row_idx",
        PyArray1::from_vec(py, ri.iter().map(|&x| x as i64).collect::<Vec<i64>>()),
    )?;
    d.set_item("values", PyArray1::from_vec(py, v.to_vec()))?;
    d.set_item("residual", PyArray1::from_vec(py, g.to_vec()))?;
    d.set_item("step", PyArray1::from_vec(py, step))?;
    d.set_item("factor_nnz", m.mechanics.factor_nnz())?;
    d.set_item("n_bonds", m.body.bonds.len())?;
    Ok(d)
}

/// Times pericem's numeric factorization and triangular solves against faer's on the
/// same assembled tangent, the same ordering and the same factor layout, alternating
/// kernel by kernel (`repeats` each): seconds per call, and the largest difference of
/// the two solutions relative to the largest entry (rounding only).
#[pyfunction]
fn linear_kernel_timings<'py>(
    py: Python<'py>,
    problem_json: &str,
    load_factor: f64,
    repeats: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let spec: String = problem_json.to_string();
    // kernels: 0 the envelope factorization (profile_cholesky.rs), 1 the own
    // supernodal one (supernodal_factor.rs, supernodal_solve.rs), 2 faer's (reference)
    let (times, diffs, nnz, n, ns) = guarded(py, move || {
        check_timing_args(load_factor, repeats)?;
        let s: model::ProblemSpec = parse(&spec)?;
        let mut m = model::Model::build(&s)?;
        m.mechanics.assemble(&m.body, load_factor);
        let values = m.mechanics.tangent_values().to_vec();
        let (_, _, _, g) = m.mechanics.tangent_csc();
        let rhs: Vec<f64> = g.iter().map(|v| -v).collect();
        let solver = m.mechanics.linear_solver_mut();
        let mut times: [Vec<f64>; 6] = Default::default();
        let mut x = [rhs.clone(), rhs.clone(), rhs.clone()];
        let mut nnz = [0usize; 3];
        for _ in 0..repeats {
            for k in 0..3 {
                solver.use_profile(k == 0);
                solver.use_faer_factorization(k == 2);
                solver.use_faer_solves(k == 2);
                if k == 0 && !solver.profile_active() {
                    continue;
                }
                let t = std::time::Instant::now();
                solver.factorize(&values)?;
                times[k].push(t.elapsed().as_secs_f64());
                x[k].copy_from_slice(&rhs);
                let t = std::time::Instant::now();
                solver.solve_in_place(&mut x[k]);
                times[3 + k].push(t.elapsed().as_secs_f64());
                nnz[k] = solver.factor_nnz();
            }
        }
        solver.use_profile(true);
        solver.use_faer_factorization(false);
        solver.use_faer_solves(false);
        let scale = x[2].iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let diff = |k: usize| {
            x[k].iter()
                .zip(x[2].iter())
                .fold(0.0f64, |a, (p, q)| a.max((p - q).abs()))
                / scale
        };
        let diffs = [diff(0), diff(1)];
        let ns = solver.own_solve_structure().map(|st| st.n_supernodes()).unwrap_or(0);
        Ok((times, diffs, nnz, solver.pattern().n(), ns))
    })?;
    let d = PyDict::new(py);
    let [fp, fo, ff, sp, so, sf] = times;
    d.set_item("factorization_profile_s", fp)?;
    d.set_item("factorization_own_s", fo)?;
    d.set_item("factorization_faer_s", ff)?;
    d.set_item("solve_profile_s", sp)?;
    d.set_item("solve_own_s", so)?;
    d.set_item("solve_faer_s", sf)?;
    d.set_item("solution_difference_profile", diffs[0])?;
    d.set_item("solution_difference", diffs[1])?;
    d.set_item("profile_nnz", nnz[0])?;
    d.set_item("factor_nnz", nnz[2])?;
    d.set_item("unknowns", n)?;
    d.set_item("supernodes", ns)?;
    Ok(d)
}

/// Adds the timing entry points to the module `_core`.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(newton_iteration_timings, m)?)?;
    m.add_function(wrap_pyfunction!(linear_kernel_timings, m)?)?;
    Ok(())
}
