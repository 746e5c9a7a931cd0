//! Sparse symmetric positive-definite solver (LL^T) on faer's symbolic analysis.
//!
//! The symbolic analysis (fill-reducing ordering, elimination tree, supernodes) is
//! faer's, computed once per sparsity pattern in `new`; every `factorize` reuses it and
//! only recomputes the numeric factor, in preallocated storage. Decision: the
//! supernodal structure is forced (faer would pick the simplicial one for these small,
//! very sparse systems; the benchmark measures both). The numeric factorization and
//! the triangular passes on that structure are pericem's own
//! (`supernodal_factor.rs`, `supernodal_solve.rs`; faer's fixed cost per call
//! dominated at the column's size, `benchmarks/bench_linear_kernels.py`); faer's
//! routines stay as the reference (`use_faer_factorization`, `use_faer_solves`) and
//! for a simplicial structure. When a custom ordering (the band orderings of a
//! slender body) has an envelope smaller than the supernodal factor, the envelope
//! factorization of `profile_cholesky.rs` is used instead (the column's
//! factorizations 2.1x and its solves 1.7x faster than the supernodal kernels, run
//! for run); `use_profile(false)` returns to the supernodal path. A non-positive pivot is reported as
//! `NotPositiveDefinite`, which the mechanics classifies as a loss of stability.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

use crate::error::{PericemError, Result};
use crate::memory;
use crate::solvers::linalg::envelope::{envelope_size, ProfileCholesky};
use crate::solvers::linalg::supernodal_factor::SupernodalFactor;
use crate::solvers::linalg::supernodal_solve::SupernodalSolve;

/// Upper-triangular CSC pattern of a symmetric matrix.
#[derive(Clone, Debug)]
///
/// Built only by `from_entries`, which guarantees the invariant that `sym_matvec`'s
/// unchecked indexing relies on (every row index r <= c < n, rows sorted within a
/// column); the fields are therefore not writable outside the crate.
pub struct Pattern {
    pub(crate) n: usize,
    pub(crate) col_ptr: Vec<usize>,
    pub(crate) row_idx: Vec<usize>,
    /// `paired[c]`: columns c and c + 1 are the two unknowns of one point (`twin_columns`),
    /// and `sym_matvec` walks them together.
    paired: Vec<bool>,
}

impl Pattern {
    /// Builds the pattern from (row, col) pairs with row <= col (duplicates merged).
    /// Panics where [`Pattern::try_from_entries`] returns `OutOfMemory` (tests and
    /// small systems).
    pub fn from_entries(n: usize, entries: &mut Vec<(usize, usize)>) -> Pattern {
        Self::try_from_entries(n, entries).expect("pattern allocation")
    }

    /// [`Pattern::from_entries`] with its arrays allocated fallibly (`memory.rs`).
    pub fn try_from_entries(n: usize, entries: &mut Vec<(usize, usize)>) -> Result<Pattern> {
        entries.sort_unstable_by_key(|&(r, c)| (c, r));
        entries.dedup();
        let what = "the tangent's pattern";
        let mut col_ptr = memory::filled(what, n + 1, 0usize)?;
        let mut row_idx = memory::with_capacity(what, entries.len())?;
        for &(r, c) in entries.iter() {
            debug_assert!(r <= c);
            col_ptr[c + 1] += 1;
            row_idx.push(r);
        }
        for c in 0..n {
            col_ptr[c + 1] += col_ptr[c];
        }
        let mut p = Pattern {
            n,
            col_ptr,
            row_idx,
            paired: memory::filled(what, n, false)?,
        };
        let mut c = 0;
        while c + 1 < n {
            if p.twin_columns(c) {
                p.paired[c] = true;
                c += 2;
            } else {
                c += 1;
            }
        }
        Ok(p)
    }

    /// A copy, allocated fallibly.
    pub fn try_clone(&self) -> Result<Pattern> {
        let what = "the tangent's pattern";
        Ok(Pattern {
            n: self.n,
            col_ptr: memory::collect(what, self.col_ptr.iter().copied())?,
            row_idx: memory::collect(what, self.row_idx.iter().copied())?,
            paired: memory::collect(what, self.paired.iter().copied())?,
        })
    }

    /// Whether column c + 1 has the rows of column c (whose last row is its diagonal c)
    /// and then c + 1: S + {c} and S + {c, c + 1}, as the two unknowns of a point.
    fn twin_columns(&self, c: usize) -> bool {
        let a = &self.row_idx[self.col_ptr[c]..self.col_ptr[c + 1]];
        let b = &self.row_idx[self.col_ptr[c + 1]..self.col_ptr[c + 2]];
        a.last() == Some(&c)
            && b.len() == a.len() + 1
            && b[b.len() - 2] == c
            && b[b.len() - 1] == c + 1
            && a[..a.len() - 1] == b[..b.len() - 2]
    }

    /// Position of (r, c), r <= c, in the value array.
    pub fn position(&self, r: usize, c: usize) -> usize {
        let (r, c) = if r <= c { (r, c) } else { (c, r) };
        let s = &self.row_idx[self.col_ptr[c]..self.col_ptr[c + 1]];
        self.col_ptr[c] + s.binary_search(&r).expect("entry not in pattern")
    }

    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Number of unknowns.
    pub fn n(&self) -> usize {
        self.n
    }

    fn symbolic(&self) -> SymbolicSparseColMatRef<'_, usize> {
        SymbolicSparseColMatRef::new_checked(self.n, self.n, &self.col_ptr, None, &self.row_idx)
    }

    /// y = A x for the symmetric matrix stored as its upper triangle.
    ///
    /// Each column's entries scatter into y and gather its transpose part into one
    /// accumulator. The diagonal, when stored, is a column's last entry (rows sorted,
    /// r <= c): the loop over the off-diagonal entries needs no test per entry. Twin
    /// columns (a point's two unknowns, `paired`) share their rows S and are walked
    /// together: one row index for both, and two independent accumulator chains. Every
    /// y entry still gets the same additions in the same order (for r in S, column c's
    /// then column c + 1's, with nothing else touching y[r] in between; then column c's
    /// tail, then column c + 1's), so the bits are those of one column at a time.
    pub fn sym_matvec(&self, values: &[f64], x: &[f64], y: &mut [f64]) {
        let n = self.n;
        assert!(
            x.len() == n && y.len() == n && values.len() >= self.row_idx.len(),
            "sym_matvec: sizes"
        );
        y.iter_mut().for_each(|v| *v = 0.0);
        let mut c = 0;
        while c < n {
            if self.paired[c] {
                let (lo0, lo1) = (self.col_ptr[c], self.col_ptr[c + 1]);
                let m = lo1 - lo0 - 1; // |S|
                let (x0, x1) = (x[c], x[c + 1]);
                let (mut acc0, mut acc1) = (0.0, 0.0);
                for k in 0..m {
                    // SAFETY: `twin_columns` checked the two columns' layouts (S then c,
                    // and S then c, c + 1), `from_entries` that r <= c < n, and k < nnz
                    // <= values.len() (asserted above)
                    unsafe {
                        let r = *self.row_idx.get_unchecked(lo0 + k);
                        let (a0, a1) = (*values.get_unchecked(lo0 + k), *values.get_unchecked(lo1 + k));
                        let xr = *x.get_unchecked(r);
                        let yr = y.get_unchecked_mut(r);
                        *yr += a0 * x0;
                        *yr += a1 * x1;
                        acc0 += a0 * xr;
                        acc1 += a1 * xr;
                    }
                }
                // column c: its diagonal, then its accumulator
                y[c] += values[lo0 + m] * x0;
                y[c] += acc0;
                // column c + 1: the entry (c, c + 1), its diagonal, its accumulator
                let a = values[lo1 + m];
                y[c] += a * x1;
                acc1 += a * x0;
                y[c + 1] += values[lo1 + m + 1] * x1;
                y[c + 1] += acc1;
                c += 2;
                continue;
            }
            let (lo, mut hi) = (self.col_ptr[c], self.col_ptr[c + 1]);
            let xc = x[c];
            let diag = hi > lo && self.row_idx[hi - 1] == c;
            if diag {
                hi -= 1;
            }
            let mut acc = 0.0;
            for k in lo..hi {
                // SAFETY: `from_entries` builds row indices r <= c < n, and k < nnz <=
                // values.len() (asserted above)
                unsafe {
                    let r = *self.row_idx.get_unchecked(k);
                    let a = *values.get_unchecked(k);
                    *y.get_unchecked_mut(r) += a * xc;
                    acc += a * *x.get_unchecked(r);
                }
            }
            if diag {
                y[c] += values[hi] * xc;
            }
            y[c] += acc;
            c += 1;
        }
    }

    /// `sym_matvec` one column at a time, checked (the reference of the paired walk's
    /// test).
    #[cfg(test)]
    pub(crate) fn sym_matvec_by_columns(&self, values: &[f64], x: &[f64], y: &mut [f64]) {
        let n = self.n;
        assert!(
            x.len() == n && y.len() == n && values.len() >= self.row_idx.len(),
            "sym_matvec: sizes"
        );
        y.iter_mut().for_each(|v| *v = 0.0);
        for c in 0..n {
            let (lo, mut hi) = (self.col_ptr[c], self.col_ptr[c + 1]);
            let xc = x[c];
            let diag = hi > lo && self.row_idx[hi - 1] == c;
            if diag {
                hi -= 1;
            }
            let mut acc = 0.0;
            for (&r, &v) in self.row_idx[lo..hi].iter().zip(&values[lo..hi]) {
                y[r] += v * xc;
                acc += v * x[r];
            }
            if diag {
                y[c] += values[hi] * xc;
            }
            y[c] += acc;
        }
    }
}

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

/// faer's work space of `req`, allocated fallibly.
fn scratch(what: &str, req: StackReq) -> Result<MemBuffer> {
    MemBuffer::try_new(req).map_err(|_| PericemError::OutOfMemory {
        what: what.into(),
        bytes: req.size_bytes(),
    })
}

/// Candidate fill-reducing orderings: AMD, plus any caller-supplied permutations (for
/// example banded orderings along each axis of a slender body). `new` keeps the one
/// with the fewest factor entries.
#[derive(Clone, Debug, Default)]
pub struct OrderingCandidates {
    /// Permutations as new position -> old index (`fwd[k]` is the unknown eliminated k-th).
    pub custom: Vec<Vec<usize>>,
}

/// Right-hand sides solved together (one pass over the factor) by `solve_columns_in_place`.
pub const MAX_RHS: usize = 32;

pub struct SparseCholesky {
    pattern: Pattern,
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
    factor_mem: MemBuffer,
    solve_mem: MemBuffer,
    factorized: bool,
    /// pericem's own passes over the supernodal factor (`supernodal_solve.rs`); None
    /// for a simplicial factor (faer's solve, and no split passes).
    own_solve: Option<SupernodalSolve>,
    /// Whole solves by faer's routine (the reference of the tests and benchmark).
    faer_solves: bool,
    /// pericem's numeric factorization into the same layout (`supernodal_factor.rs`),
    /// with a supernodal structure; and the switch to faer's (the reference).
    own_factor: Option<SupernodalFactor>,
    faer_factorization: bool,
    /// The envelope factorization (`profile_cholesky.rs`) on the best custom ordering,
    /// when its envelope is smaller than the supernodal factor; and its switch.
    profile: Option<ProfileCholesky>,
    profile_on: bool,
    /// Numeric factorizations done.
    pub n_factorizations: usize,
    /// Seconds in numeric factorizations (failed ones included), triangular solve pairs
    /// and their time (the profile of `RunStats`).
    pub factor_s: f64,
    pub n_solves: usize,
    /// Right-hand-side columns solved (a multi-column pass counts each column).
    pub n_solve_columns: usize,
    pub solve_s: f64,
}

impl SparseCholesky {
    pub fn new(pattern: Pattern, force_supernodal: bool) -> Result<SparseCholesky> {
        Self::with_orderings(pattern, force_supernodal, &OrderingCandidates::default())
    }

    /// As `new`, trying AMD and each custom ordering; the smallest factor wins (ties:
    /// AMD). Each try is one symbolic analysis, done once per pattern.
    pub fn with_orderings(
        pattern: Pattern,
        force_supernodal: bool,
        candidates: &OrderingCandidates,
    ) -> Result<SparseCholesky> {
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: if force_supernodal {
                SupernodalThreshold::FORCE_SUPERNODAL
            } else {
                SupernodalThreshold::AUTO
            },
            ..Default::default()
        };
        let mut symbolic = factorize_symbolic_cholesky(pattern.symbolic(), Side::Upper, SymmetricOrdering::Amd, params)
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
            let s =
                factorize_symbolic_cholesky(pattern.symbolic(), Side::Upper, SymmetricOrdering::Custom(perm), params)
                    .map_err(symbolic_error)?;
            if s.len_val() < symbolic.len_val() {
                symbolic = s;
            }
        }
        // the envelope of the best custom (band) ordering, kept if it stores fewer
        // entries than the supernodal factor
        let mut best: Option<(usize, &Vec<usize>)> = None;
        for fwd in &candidates.custom {
            let e = envelope_size(&pattern, fwd);
            if best.is_none_or(|(b, _)| e < b) {
                best = Some((e, fwd));
            }
        }
        let profile = match best {
            Some((e, fwd)) if force_supernodal && e <= symbolic.len_val() => {
                Some(ProfileCholesky::try_new(&pattern, fwd, MAX_RHS)?)
            }
            _ => None,
        };
        let l_values = memory::filled("the factor", symbolic.len_val(), 0.0)?;
        let factor_mem = scratch(
            "the factorization's work space",
            symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
        )?;
        let solve_mem = scratch(
            "the solve's work space",
            StackReq::any_of(&[symbolic.solve_in_place_scratch::<f64>(MAX_RHS, Par::Seq)]),
        )?;
        let own_solve = SupernodalSolve::try_from_symbolic(&symbolic, MAX_RHS)?;
        let own_factor = match own_solve.as_ref() {
            Some(st) => Some(SupernodalFactor::try_new(&pattern, st)?),
            None => None,
        };
        Ok(SparseCholesky {
            pattern,
            symbolic,
            l_values,
            factor_mem,
            solve_mem,
            factorized: false,
            own_solve,
            faer_solves: false,
            own_factor,
            faer_factorization: false,
            profile,
            profile_on: true,
            n_factorizations: 0,
            factor_s: 0.0,
            n_solves: 0,
            n_solve_columns: 0,
            solve_s: 0.0,
        })
    }

    /// Whole solves (`solve_in_place`, `solve_columns_in_place`) by faer's routine
    /// instead of `supernodal_solve.rs`: the reference the tests and the benchmark
    /// compare against. The split passes stay pericem's.
    pub fn use_faer_solves(&mut self, yes: bool) {
        self.faer_solves = yes;
        self.factorized &= !self.profile_active();
    }

    /// The envelope factorization (`profile_cholesky.rs`) when one was built (default
    /// on), or the supernodal one. Switching needs a new factorization.
    pub fn use_profile(&mut self, yes: bool) {
        if yes != self.profile_on {
            self.factorized = false;
        }
        self.profile_on = yes;
    }

    /// Whether the envelope factorization is in use: built, switched on, and neither
    /// faer reference path selected.
    pub fn profile_active(&self) -> bool {
        self.profile.is_some() && self.profile_on && !self.faer_solves && !self.faer_factorization
    }

    /// Numeric factorizations by faer's routine instead of `supernodal_factor.rs` (the
    /// reference of the tests and the benchmark).
    pub fn use_faer_factorization(&mut self, yes: bool) {
        self.faer_factorization = yes;
        self.factorized &= !self.profile_active();
    }

    /// Whether numeric factorizations go through `supernodal_factor.rs`.
    pub fn uses_own_factorization(&self) -> bool {
        self.own_factor.is_some() && !self.faer_factorization
    }

    /// The factor's values in faer's layout (tests).
    pub fn factor_values(&self) -> &[f64] {
        &self.l_values
    }

    /// The supernodal structure the own solves use (None: faer's solve).
    pub fn own_solve_structure(&self) -> Option<&SupernodalSolve> {
        self.own_solve.as_ref()
    }

    /// Whether whole solves go through `supernodal_solve.rs`.
    pub fn uses_own_solves(&self) -> bool {
        self.own_solve.is_some() && !self.faer_solves
    }

    /// Whether the split passes (`forward_permuted`, `backward_permuted`) exist: a
    /// supernodal factor.
    pub fn has_split_passes(&self) -> bool {
        self.profile_active() || self.own_solve.is_some()
    }

    fn split(&self) -> &SupernodalSolve {
        self.own_solve
            .as_ref()
            .expect("split passes need a supernodal or an envelope factor")
    }

    /// Position of original unknown `i` in the factor's order.
    pub fn permuted(&self, i: usize) -> usize {
        match &self.profile {
            Some(p) if self.profile_active() => p.permuted(i),
            _ => self.split().permuted(i),
        }
    }

    /// Where a forward pass of a column zero before permuted row `p` may start
    /// (a supernode's or a row block's first row).
    pub fn pass_start(&self, p: usize) -> usize {
        match &self.profile {
            Some(pc) if self.profile_active() => pc.pass_start(p),
            _ => self.split().supernode_start(p),
        }
    }

    /// xp = P b (the factor's order).
    pub fn to_permuted(&self, b: &[f64], xp: &mut [f64]) {
        match &self.profile {
            Some(p) if self.profile_active() => p.to_permuted(b, xp),
            _ => self.split().to_permuted(b, xp),
        }
    }

    /// b = P^T xp.
    pub fn from_permuted(&self, xp: &[f64], b: &mut [f64]) {
        match &self.profile {
            Some(p) if self.profile_active() => p.from_permuted(xp, b),
            _ => self.split().from_permuted(xp, b),
        }
    }

    /// X <- L^-1 X for `k` columns in the factor's order; with `start`, column c is
    /// zero before row start[c] (a `pass_start`).
    pub fn forward_permuted(&mut self, x: &mut [f64], k: usize, start: Option<&[usize]>) {
        assert!(self.factorized, "solve before a successful factorization");
        let t0 = std::time::Instant::now();
        if self.profile_active() {
            self.profile.as_ref().unwrap().forward(x, k, start);
        } else {
            self.own_solve
                .as_mut()
                .expect("split passes need a supernodal factor")
                .forward(&self.l_values, x, k, start);
        }
        self.n_solves += 1;
        self.n_solve_columns += k;
        self.solve_s += t0.elapsed().as_secs_f64();
    }

    /// X <- L^-T X for `k` columns in the factor's order.
    pub fn backward_permuted(&mut self, x: &mut [f64], k: usize) {
        assert!(self.factorized, "solve before a successful factorization");
        let t0 = std::time::Instant::now();
        if self.profile_active() {
            self.profile.as_ref().unwrap().backward(x, k);
        } else {
            self.own_solve
                .as_mut()
                .expect("split passes need a supernodal factor")
                .backward(&self.l_values, x, k);
        }
        self.solve_s += t0.elapsed().as_secs_f64();
    }

    pub fn pattern(&self) -> &Pattern {
        &self.pattern
    }

    pub fn is_factorized(&self) -> bool {
        self.factorized
    }

    /// Number of stored entries of the factor L.
    pub fn factor_nnz(&self) -> usize {
        match &self.profile {
            Some(p) if self.profile_active() => p.nnz(),
            _ => self.l_values.len(),
        }
    }

    /// Numeric factorization of the matrix with the given upper-triangle values.
    pub fn factorize(&mut self, values: &[f64]) -> Result<()> {
        let t0 = std::time::Instant::now();
        let r = self.factorize_untimed(values);
        self.factor_s += t0.elapsed().as_secs_f64();
        r
    }

    fn factorize_untimed(&mut self, values: &[f64]) -> Result<()> {
        self.factorized = false;
        if self.profile_active() {
            let n = self.pattern.n;
            self.profile
                .as_mut()
                .unwrap()
                .factorize(values)
                .map_err(|c| PericemError::NotPositiveDefinite(format!("pivot {c} of {n} is not positive")))?;
            self.factorized = true;
            self.n_factorizations += 1;
            return Ok(());
        }
        if let (Some(f), Some(st), false) = (
            self.own_factor.as_mut(),
            self.own_solve.as_ref(),
            self.faer_factorization,
        ) {
            f.factorize(st, values, &mut self.l_values).map_err(|c| {
                PericemError::NotPositiveDefinite(format!("pivot {c} of {} is not positive", self.pattern.n))
            })?;
        } else {
            self.factorize_faer(values)?;
        }
        if let Some(own) = self.own_solve.as_mut() {
            own.set_factor(&self.l_values);
        }
        self.factorized = true;
        self.n_factorizations += 1;
        Ok(())
    }

    fn factorize_faer(&mut self, values: &[f64]) -> Result<()> {
        let p = &self.pattern;
        let a = SparseColMatRef::new(p.symbolic(), values);
        let stack = MemStack::new(&mut self.factor_mem);
        self.symbolic
            .factorize_numeric_llt::<f64>(
                &mut self.l_values,
                a,
                Side::Upper,
                LltRegularization::default(),
                Par::Seq,
                stack,
                Default::default(),
            )
            .map_err(|e| PericemError::NotPositiveDefinite(format!("{e:?}")))?;
        Ok(())
    }

    /// Solves A x = b in place with the last factorization.
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) {
        assert!(self.factorized, "solve before a successful factorization");
        let t0 = std::time::Instant::now();
        let n = rhs.len();
        if self.profile_active() {
            self.profile.as_mut().unwrap().solve_in_place(rhs, 1);
        } else if let (Some(own), false) = (self.own_solve.as_mut(), self.faer_solves) {
            own.solve_in_place(&self.l_values, rhs, 1);
        } else {
            let llt = LltRef::<'_, usize, f64>::new(&self.symbolic, &self.l_values);
            let stack = MemStack::new(&mut self.solve_mem);
            llt.solve_in_place_with_conj(
                Conj::No,
                MatMut::from_column_major_slice_mut(rhs, n, 1),
                Par::Seq,
                stack,
            );
        }
        self.n_solves += 1;
        self.n_solve_columns += 1;
        self.solve_s += t0.elapsed().as_secs_f64();
    }

    /// Solves A X = B in place for `ncols` right-hand sides stored column-major in `rhs`
    /// (length n * ncols), up to `MAX_RHS` per pass over the factor: a supernodal solve
    /// with several columns reads the factor once for all of them.
    pub fn solve_columns_in_place(&mut self, rhs: &mut [f64], ncols: usize) {
        assert!(self.factorized, "solve before a successful factorization");
        let n = self.pattern.n;
        assert_eq!(rhs.len(), n * ncols);
        let t0 = std::time::Instant::now();
        for chunk in rhs.chunks_mut(n * MAX_RHS) {
            let k = chunk.len() / n;
            if self.profile_active() {
                self.profile.as_mut().unwrap().solve_in_place(chunk, k);
            } else if let (Some(own), false) = (self.own_solve.as_mut(), self.faer_solves) {
                own.solve_in_place(&self.l_values, chunk, k);
            } else {
                let llt = LltRef::<'_, usize, f64>::new(&self.symbolic, &self.l_values);
                let stack = MemStack::new(&mut self.solve_mem);
                llt.solve_in_place_with_conj(
                    Conj::No,
                    MatMut::from_column_major_slice_mut(chunk, n, k),
                    Par::Seq,
                    stack,
                );
            }
            self.n_solves += 1;
            self.n_solve_columns += k;
        }
        self.solve_s += t0.elapsed().as_secs_f64();
    }
}

#[cfg(test)]
impl Pattern {
    /// The tridiagonal pattern of an n-point chain (unit tests).
    pub(crate) fn chain(n: usize) -> Pattern {
        let mut e = Vec::new();
        for i in 0..n {
            e.push((i, i));
            if i + 1 < n {
                e.push((i, i + 1));
            }
        }
        Pattern::from_entries(n, &mut e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_tridiagonal_spd_system_and_reuses_the_symbolic_analysis() {
        let n = 50;
        let p = Pattern::chain(n);
        let mut solver = SparseCholesky::new(p.clone(), true).unwrap();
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
        assert_eq!(solver.n_factorizations, 2);
        // indefinite: reported, not a panic
        let mut v = vec![0.0; p.nnz()];
        for i in 0..n {
            v[p.position(i, i)] = if i == 7 { -1.0 } else { 2.0 };
        }
        assert!(solver.factorize(&v).is_err());
    }

    /// Walking twin columns together gives the bits of one column at a time, on grid
    /// systems (every node's two columns are twins) with an extra unknown coupled to a
    /// few nodes, like a slider (its column is no twin, and the rows it adds break the
    /// twin layout of no other column).
    #[test]
    fn paired_symmetric_product_gives_the_bits_of_the_column_by_column_product() {
        for (nx, ny, reach) in [(9, 12, 2), (3, 5, 1)] {
            let (p0, _) = crate::solvers::linalg::test_systems::grid_system(nx, ny, reach, 3);
            let n = p0.n + 1;
            let mut e: Vec<(usize, usize)> = Vec::new();
            for c in 0..p0.n {
                for k in p0.col_ptr[c]..p0.col_ptr[c + 1] {
                    e.push((p0.row_idx[k], c));
                }
            }
            for d in [0, 1, 6, 7, 2 * nx] {
                e.push((d, n - 1));
            }
            e.push((n - 1, n - 1));
            let p = Pattern::from_entries(n, &mut e);
            let twins = p.paired.iter().filter(|&&t| t).count();
            assert_eq!(twins, nx * ny, "every node's two columns are twins");
            assert!(!p.paired[n - 2] && !p.paired[n - 1]);
            let v: Vec<f64> = (0..p.nnz()).map(|k| 0.3 + (0.71 * k as f64).sin()).collect();
            let x: Vec<f64> = (0..n).map(|i| (1.7 * i as f64).cos()).collect();
            let (mut y, mut y_ref) = (vec![f64::NAN; n], vec![f64::NAN; n]);
            p.sym_matvec(&v, &x, &mut y);
            p.sym_matvec_by_columns(&v, &x, &mut y_ref);
            let bits = |a: &[f64]| a.iter().map(|t| t.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&y), bits(&y_ref));
        }
    }

    /// The symmetric product against the dense matrix it stores, on a pattern where
    /// some columns lack their diagonal (the loop treats a stored diagonal apart) and
    /// one column is empty.
    #[test]
    fn symmetric_product_equals_the_dense_product_with_and_without_stored_diagonals() {
        let n = 9;
        let mut e = Vec::new();
        for c in 0..n {
            if c % 3 != 1 && c != 5 {
                e.push((c, c));
            }
            for r in 0..c {
                if (r * 7 + c * 3) % 4 == 0 && c != 5 {
                    e.push((r, c));
                }
            }
        }
        let p = Pattern::from_entries(n, &mut e);
        let v: Vec<f64> = (0..p.nnz()).map(|k| 1.0 + 0.37 * (k as f64).cos()).collect();
        let mut dense = vec![vec![0.0; n]; n];
        for (c, col) in p.col_ptr.windows(2).enumerate() {
            for (&r, &vk) in p.row_idx[col[0]..col[1]].iter().zip(&v[col[0]..col[1]]) {
                dense[r][c] = vk;
                dense[c][r] = vk;
            }
        }
        let x: Vec<f64> = (0..n).map(|i| (1.3 * i as f64).sin()).collect();
        let mut y = vec![f64::NAN; n];
        p.sym_matvec(&v, &x, &mut y);
        for i in 0..n {
            let want: f64 = (0..n).map(|j| dense[i][j] * x[j]).sum();
            assert!(
                (y[i] - want).abs() <= 1e-14 * (1.0 + want.abs()),
                "row {i}: {} against {want}",
                y[i]
            );
        }
    }
}
