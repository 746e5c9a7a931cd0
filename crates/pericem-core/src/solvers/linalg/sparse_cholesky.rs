//! The sparse symmetric positive-definite solver (LL^T) of the mechanical tangent: the
//! ordering and the backend (`factor.rs`), chosen once per sparsity pattern, and the
//! factorization, solves and triangular passes with their counters.
//!
//! Ordering: faer's symbolic analysis of AMD and of each caller-supplied ordering (the
//! band orderings of a slender body); the one with the fewest factor entries wins.
//! Backend: the envelope factorization (`envelope.rs`) on the best band ordering when
//! its envelope stores at most `ENVELOPE_ENTRY_RATIO` (1.4) times the entries of faer's
//! supernodal factor of the winning ordering, else faer's (`faer_llt.rs`). The
//! envelope's kernels are contiguous dots and axpys, faer's gathers and scatters per
//! supernode: per entry the envelope is the faster. On the column's tangent it stores
//! 87,252 entries against faer's 110,517 and factorizes 2.8x and solves 2.6x faster; on
//! plates of 10 and 20 cm (1.06 and 1.36 times faer's entries) it factorizes 2.0x and
//! 1.0x and solves 1.7x and 2.9x faster, and the A4 curve at s = 0.25 (1.09 times) runs
//! 1.15x faster with it (BENCHMARKS.md, "Linear kernels: the two backends"). Beyond 1.4
//! (a 20 cm plate at s = 0.25 stores 1.83 times, a 40 cm one 2.6 times) nothing was
//! measured and faer's factor, whose fill grows more slowly, is used. A
//! non-positive pivot is reported as `NotPositiveDefinite`, which the mechanics
//! classifies as a loss of stability.

use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, SymbolicCholesky, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::Side;

use crate::error::{PericemError, Result};
use crate::memory;
use crate::solvers::linalg::envelope::{envelope_size, ProfileCholesky};
use crate::solvers::linalg::factor::{Backend, Factor, MAX_RHS};
use crate::solvers::linalg::faer_llt::FaerLlt;
use crate::solvers::linalg::pattern::Pattern;

/// faer's symbolic analysis error: `OutOfMemory` when its own (fallible) allocations
/// failed, else a linear-algebra failure.
fn symbolic_error(e: faer::sparse::FaerError) -> PericemError {
    match e {
        faer::sparse::FaerError::OutOfMemory => PericemError::OutOfMemory {
            what: "the symbolic analysis (ordering and factor structure)".into(),
            bytes: 0,
        },
        other => PericemError::LinearAlgebra(format!("symbolic analysis: {other:?}")),
    }
}

/// The envelope backend is chosen where it stores at most this many times the entries of
/// faer's factor (module docs).
pub const ENVELOPE_ENTRY_RATIO: f64 = 1.4;

/// Candidate fill-reducing orderings: AMD, plus any caller-supplied permutations (for
/// example banded orderings along each axis of a slender body). `with_orderings` keeps
/// the one with the fewest factor entries.
#[derive(Clone, Debug, Default)]
pub struct OrderingCandidates {
    /// Permutations as new position -> old index (`fwd[k]` is the unknown eliminated k-th).
    pub custom: Vec<Vec<usize>>,
}

pub struct SparseCholesky {
    pattern: Pattern,
    backend: Backend,
    factor: Box<dyn Factor + Send>,
    factorized: bool,
    n_factorizations: usize,
    factor_s: f64,
    n_solves: usize,
    n_solve_columns: usize,
    solve_s: f64,
}

impl SparseCholesky {
    /// A copy with the same factor (`Factor::clone_box`) and counters: the copy's solves
    /// give the same bits as the original's. Err(OutOfMemory) where the copy does not fit.
    pub fn try_clone(&self) -> Result<SparseCholesky> {
        Ok(SparseCholesky {
            pattern: self.pattern.clone(),
            backend: self.backend,
            factor: self.factor.clone_box()?,
            factorized: self.factorized,
            n_factorizations: self.n_factorizations,
            factor_s: self.factor_s,
            n_solves: self.n_solves,
            n_solve_columns: self.n_solve_columns,
            solve_s: self.solve_s,
        })
    }

    /// faer's factorization on the AMD ordering.
    pub fn new(pattern: Pattern) -> Result<SparseCholesky> {
        Self::with_orderings(pattern, &OrderingCandidates::default(), Some(Backend::Faer))
    }

    /// The solver on the best of AMD and the custom orderings, with `backend` or (None)
    /// the backend chosen as in the module docs. Each ordering tried is one symbolic
    /// analysis, done once per pattern. The envelope backend needs a custom ordering.
    pub fn with_orderings(
        pattern: Pattern,
        candidates: &OrderingCandidates,
        backend: Option<Backend>,
    ) -> Result<SparseCholesky> {
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
            ..Default::default()
        };
        let mut symbolic: SymbolicCholesky<usize> =
            factorize_symbolic_cholesky(pattern.faer_symbolic(), Side::Upper, SymmetricOrdering::Amd, params)
                .map_err(symbolic_error)?;
        for fwd in &candidates.custom {
            let n = pattern.n;
            if fwd.len() != n {
                return Err(PericemError::LinearAlgebra(format!(
                    "ordering of length {} for {} unknowns",
                    fwd.len(),
                    n
                )));
            }
            let mut inv = memory::filled("the ordering's inverse", n, usize::MAX)?;
            for (k, &i) in fwd.iter().enumerate() {
                if i >= n || inv[i] != usize::MAX {
                    return Err(PericemError::LinearAlgebra(
                        "custom ordering is not a permutation".into(),
                    ));
                }
                inv[i] = k;
            }
            let perm = faer::perm::PermRef::new_checked(fwd, &inv, n);
            let s = factorize_symbolic_cholesky(
                pattern.faer_symbolic(),
                Side::Upper,
                SymmetricOrdering::Custom(perm),
                params,
            )
            .map_err(symbolic_error)?;
            if s.len_val() < symbolic.len_val() {
                symbolic = s;
            }
        }
        // the envelope of the best custom (band) ordering
        let mut best: Option<(usize, &Vec<usize>)> = None;
        for fwd in &candidates.custom {
            let e = envelope_size(&pattern, fwd);
            if best.is_none_or(|(b, _)| e < b) {
                best = Some((e, fwd));
            }
        }
        let backend = match (backend, best) {
            (Some(b), _) => b,
            (None, Some((e, _))) if e as f64 <= ENVELOPE_ENTRY_RATIO * symbolic.len_val() as f64 => Backend::Envelope,
            (None, _) => Backend::Faer,
        };
        let factor: Box<dyn Factor + Send> = match (backend, best) {
            (Backend::Envelope, Some((_, fwd))) => Box::new(ProfileCholesky::try_new(&pattern, fwd, MAX_RHS)?),
            (Backend::Envelope, None) => {
                return Err(PericemError::LinearAlgebra(
                    "the envelope factorization needs a band ordering".into(),
                ))
            }
            (Backend::Faer, _) => Box::new(FaerLlt::try_new(symbolic)?),
        };
        Ok(SparseCholesky {
            pattern,
            backend,
            factor,
            factorized: false,
            n_factorizations: 0,
            factor_s: 0.0,
            n_solves: 0,
            n_solve_columns: 0,
            solve_s: 0.0,
        })
    }

    /// The backend in use.
    pub fn backend(&self) -> Backend {
        self.backend
    }

    pub fn pattern(&self) -> &Pattern {
        &self.pattern
    }

    pub fn is_factorized(&self) -> bool {
        self.factorized
    }

    /// Number of stored entries of the factor L.
    pub fn factor_nnz(&self) -> usize {
        self.factor.nnz()
    }

    /// Numeric factorizations done.
    pub fn n_factorizations(&self) -> usize {
        self.n_factorizations
    }

    /// Seconds in numeric factorizations (failed ones included).
    pub fn factor_seconds(&self) -> f64 {
        self.factor_s
    }

    /// Triangular solve pairs (a whole solve of up to `MAX_RHS` columns, or a forward
    /// pass of a Woodbury push) and the seconds in them.
    pub fn n_solves(&self) -> usize {
        self.n_solves
    }

    pub fn solve_seconds(&self) -> f64 {
        self.solve_s
    }

    /// Right-hand-side columns solved (a multi-column pass counts each column).
    pub fn n_solve_columns(&self) -> usize {
        self.n_solve_columns
    }

    /// Position of original unknown `i` in the factor's order.
    pub fn permuted(&self, i: usize) -> usize {
        self.factor.permuted(i)
    }

    /// Where a forward pass of a column zero before permuted row `p` may start.
    pub fn pass_start(&self, p: usize) -> usize {
        self.factor.pass_start(p)
    }

    /// xp = P b (the factor's order).
    pub fn to_permuted(&self, b: &[f64], xp: &mut [f64]) {
        self.factor.permute(b, xp)
    }

    /// b = P^T xp.
    pub fn from_permuted(&self, xp: &[f64], b: &mut [f64]) {
        self.factor.unpermute(xp, b)
    }

    /// X <- L^-1 X for `k` columns in the factor's order; with `start`, column c is
    /// zero before row start[c] (a `pass_start`).
    pub fn forward_permuted(&mut self, x: &mut [f64], k: usize, start: Option<&[usize]>) {
        assert!(self.factorized, "solve before a successful factorization");
        let t0 = std::time::Instant::now();
        self.factor.forward(x, k, start);
        self.n_solves += 1;
        self.n_solve_columns += k;
        self.solve_s += t0.elapsed().as_secs_f64();
    }

    /// X <- L^-T X for `k` columns in the factor's order.
    pub fn backward_permuted(&mut self, x: &mut [f64], k: usize) {
        assert!(self.factorized, "solve before a successful factorization");
        let t0 = std::time::Instant::now();
        self.factor.backward(x, k);
        self.solve_s += t0.elapsed().as_secs_f64();
    }

    /// Numeric factorization of the matrix with the given upper-triangle values.
    pub fn factorize(&mut self, values: &[f64]) -> Result<()> {
        let t0 = std::time::Instant::now();
        self.factorized = false;
        let r = self.factor.factorize(&self.pattern, values);
        self.factor_s += t0.elapsed().as_secs_f64();
        let n = self.pattern.n;
        r.map_err(|c| PericemError::NotPositiveDefinite(format!("pivot {c} of {n} is not positive")))?;
        self.factorized = true;
        self.n_factorizations += 1;
        Ok(())
    }

    /// Solves A x = b in place with the last factorization.
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) {
        assert!(self.factorized, "solve before a successful factorization");
        assert_eq!(rhs.len(), self.pattern.n);
        let t0 = std::time::Instant::now();
        self.factor.solve(rhs, 1);
        self.n_solves += 1;
        self.n_solve_columns += 1;
        self.solve_s += t0.elapsed().as_secs_f64();
    }

    /// Solves A X = B in place for `ncols` right-hand sides stored column-major in `rhs`
    /// (length n * ncols), up to `MAX_RHS` per pass over the factor.
    pub fn solve_columns_in_place(&mut self, rhs: &mut [f64], ncols: usize) {
        assert!(self.factorized, "solve before a successful factorization");
        let n = self.pattern.n;
        assert_eq!(rhs.len(), n * ncols);
        let t0 = std::time::Instant::now();
        for chunk in rhs.chunks_mut(n * MAX_RHS) {
            let k = chunk.len() / n;
            self.factor.solve(chunk, k);
            self.n_solves += 1;
            self.n_solve_columns += k;
        }
        self.solve_s += t0.elapsed().as_secs_f64();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_tridiagonal_spd_system_and_reuses_the_symbolic_analysis() {
        let n = 50;
        let p = Pattern::chain(n);
        let mut solver = SparseCholesky::new(p.clone()).unwrap();
        for shift in [2.0, 3.0] {
            let mut v = vec![0.0; p.nnz()];
            for i in 0..n {
                v[p.position(i, i)] = shift;
                if i + 1 < n {
                    v[p.position(i, i + 1)] = -1.0;
                }
            }
            solver.factorize(&v).unwrap();
            let x: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
            let mut b = vec![0.0; n];
            p.sym_matvec(&v, &x, &mut b);
            solver.solve_in_place(&mut b);
            for i in 0..n {
                assert!((b[i] - x[i]).abs() < 1e-12);
            }
        }
        assert_eq!(solver.n_factorizations(), 2);
        // indefinite: reported, not a panic
        let mut v = vec![0.0; p.nnz()];
        for i in 0..n {
            v[p.position(i, i)] = if i == 7 { -1.0 } else { 2.0 };
        }
        assert!(solver.factorize(&v).is_err());
    }

    /// The automatic choice: the envelope where its band ordering's envelope stores at
    /// most `ENVELOPE_ENTRY_RATIO` times the entries of faer's factor (a slender grid in
    /// its natural, banded order), faer's where it stores more (a square grid) or where
    /// no band ordering is offered; the two backends solve the same system to rounding.
    #[test]
    fn the_envelope_is_chosen_only_where_it_stores_at_most_the_ratio_times_faers_factor() {
        use crate::solvers::linalg::test_systems::grid_system;
        let band = |p: &Pattern| OrderingCandidates {
            custom: vec![(0..p.n).collect()],
        };
        let (p, v) = grid_system(9, 40, 2, 5);
        let mut env = SparseCholesky::with_orderings(p.clone(), &band(&p), None).unwrap();
        let mut faer = SparseCholesky::with_orderings(p.clone(), &band(&p), Some(Backend::Faer)).unwrap();
        assert_eq!((env.backend(), faer.backend()), (Backend::Envelope, Backend::Faer));
        assert!(env.factor_nnz() <= faer.factor_nnz());
        env.factorize(&v).unwrap();
        faer.factorize(&v).unwrap();
        let b: Vec<f64> = (0..p.n).map(|i| (0.3 * i as f64).sin()).collect();
        let (mut x, mut y) = (b.clone(), b.clone());
        env.solve_in_place(&mut x);
        faer.solve_in_place(&mut y);
        let scale = y.iter().fold(0.0f64, |m, t| m.max(t.abs()));
        assert!(x.iter().zip(&y).all(|(a, c)| (a - c).abs() <= 1e-12 * scale));
        let (q, _) = grid_system(90, 90, 2, 6);
        let square = SparseCholesky::with_orderings(q.clone(), &band(&q), None).unwrap();
        assert_eq!(square.backend(), Backend::Faer);
        let forced = SparseCholesky::with_orderings(q.clone(), &band(&q), Some(Backend::Envelope)).unwrap();
        assert!(forced.factor_nnz() as f64 > ENVELOPE_ENTRY_RATIO * square.factor_nnz() as f64);
        let none = SparseCholesky::with_orderings(p.clone(), &OrderingCandidates::default(), None).unwrap();
        assert_eq!(none.backend(), Backend::Faer);
        assert!(SparseCholesky::with_orderings(p, &OrderingCandidates::default(), Some(Backend::Envelope)).is_err());
    }
}
