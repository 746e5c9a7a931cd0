//! Benchmark-only entry points, apart from the API a run uses: the timings of one
//! Newton iteration's parts (`benchmarks/bench_newton_iteration.py`) and of the linear
//! kernels against faer's on one tangent (`benchmarks/bench_linear_kernels.py`).

use pyo3::prelude::*;
use serde::Serialize;

use pericem_core::error::PericemError;
use pericem_core::model;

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

/// linear_kernel_timings' result: seconds per call of each kernel (envelope, own
/// supernodal, faer), the solutions' largest differences from faer's, and sizes.
#[derive(Serialize)]
struct KernelTimings {
    factorization_profile_s: Vec<f64>,
    factorization_own_s: Vec<f64>,
    factorization_faer_s: Vec<f64>,
    solve_profile_s: Vec<f64>,
    solve_own_s: Vec<f64>,
    solve_faer_s: Vec<f64>,
    solution_difference_profile: f64,
    solution_difference: f64,
    profile_nnz: usize,
    factor_nnz: usize,
    unknowns: usize,
    supernodes: usize,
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
) -> PyResult<Bound<'py, PyAny>> {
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
    let [fp, fo, ff, sp, so, sf] = times;
    let out = KernelTimings {
        factorization_profile_s: fp,
        factorization_own_s: fo,
        factorization_faer_s: ff,
        solve_profile_s: sp,
        solve_own_s: so,
        solve_faer_s: sf,
        solution_difference_profile: diffs[0],
        solution_difference: diffs[1],
        profile_nnz: nnz[0],
        factor_nnz: nnz[2],
        unknowns: n,
        supernodes: ns,
    };
    convert(py, &out)
}

/// Adds the timing entry points to the module `_core`.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(newton_iteration_timings, m)?)?;
    m.add_function(wrap_pyfunction!(linear_kernel_timings, m)?)?;
    Ok(())
}
