//! faer's supernodal Cholesky factorization as a `Factor`: its numeric factorization
//! and solve, and its supernodal forward and backward passes in the factor's order.
//!
//! The symbolic analysis (ordering, elimination tree, supernodes) is made once per
//! pattern (`SparseCholesky::with_orderings`), always with the supernodal structure:
//! on the column's system faer's numeric supernodal factorization took 2.18 ms against
//! 6.23 ms for the simplicial one it picks by itself at that size (BENCHMARKS.md, "One
//! Newton iteration"). Storage and work space are allocated here, once.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::{LltError, LltRegularization};
use faer::sparse::linalg::cholesky::supernodal::{SupernodalLltRef, SymbolicSupernodalCholesky};
use faer::sparse::linalg::cholesky::{LltRef, SymbolicCholesky, SymbolicCholeskyRaw};
use faer::sparse::SparseColMatRef;
use faer::{Conj, MatMut, Par, Side};

use crate::error::{PericemError, Result};
use crate::memory;
use crate::solvers::linalg::factor::{Factor, MAX_RHS};
use crate::solvers::linalg::pattern::Pattern;

pub struct FaerLlt {
    /// Shared by the copies of a checkpoint (`clone_box`): it never changes.
    symbolic: std::sync::Arc<SymbolicCholesky<usize>>,
    n: usize,
    /// x_perm[i] = b[fwd[i]]; b[i] = x_perm[inv[i]].
    fwd: Vec<usize>,
    inv: Vec<usize>,
    /// Shared with a checkpoint's copy until the next factorization (as the envelope's).
    l_values: std::sync::Arc<Vec<f64>>,
    factor_mem: MemBuffer,
    solve_mem: MemBuffer,
}

/// faer's work space of `req`, allocated fallibly.
fn scratch(what: &str, req: StackReq) -> Result<MemBuffer> {
    MemBuffer::try_new(req).map_err(|_| PericemError::OutOfMemory {
        what: what.into(),
        bytes: req.size_bytes(),
    })
}

impl FaerLlt {
    /// The factor of a supernodal symbolic analysis, with the factor's values and the
    /// work space of factorizations and of solves of up to `MAX_RHS` columns allocated
    /// fallibly (`memory.rs`).
    pub fn try_new(symbolic: SymbolicCholesky<usize>) -> Result<FaerLlt> {
        if !matches!(symbolic.raw(), SymbolicCholeskyRaw::Supernodal(_)) {
            return Err(PericemError::LinearAlgebra(
                "faer's factor needs a supernodal symbolic analysis".into(),
            ));
        }
        let n = symbolic.nrows();
        let what = "the factor's ordering";
        let (fwd, inv) = match symbolic.perm() {
            Some(p) => {
                let (f, i) = p.arrays();
                (
                    memory::collect(what, f.iter().copied())?,
                    memory::collect(what, i.iter().copied())?,
                )
            }
            None => (memory::collect(what, 0..n)?, memory::collect(what, 0..n)?),
        };
        let l_values = std::sync::Arc::new(memory::filled("the factor", symbolic.len_val(), 0.0)?);
        let factor_mem = scratch(
            "the factorization's work space",
            symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
        )?;
        let solve_mem = scratch(
            "the solve's work space",
            symbolic.solve_in_place_scratch::<f64>(MAX_RHS, Par::Seq),
        )?;
        Ok(FaerLlt {
            symbolic: std::sync::Arc::new(symbolic),
            n,
            fwd,
            inv,
            l_values,
            factor_mem,
            solve_mem,
        })
    }

    /// faer's factor of `pattern` on the AMD ordering (tests).
    #[cfg(test)]
    pub(crate) fn amd(pattern: &Pattern) -> FaerLlt {
        use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, CholeskySymbolicParams, SymmetricOrdering};
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: faer::sparse::linalg::SupernodalThreshold::FORCE_SUPERNODAL,
            ..Default::default()
        };
        let s = factorize_symbolic_cholesky(pattern.faer_symbolic(), Side::Upper, SymmetricOrdering::Amd, params)
            .expect("symbolic analysis");
        FaerLlt::try_new(s).expect("faer factor")
    }

    /// Supernodes of the structure.
    pub fn n_supernodes(&self) -> usize {
        supernodal(&self.symbolic).n_supernodes()
    }
}

/// The supernodal structure of a symbolic analysis that `FaerLlt::try_new` accepted.
fn supernodal(symbolic: &SymbolicCholesky<usize>) -> &SymbolicSupernodalCholesky<usize> {
    match symbolic.raw() {
        SymbolicCholeskyRaw::Supernodal(s) => s,
        SymbolicCholeskyRaw::Simplicial(_) => unreachable!("faer's factor is supernodal"),
    }
}

impl FaerLlt {
    /// The L pass (`transpose` false) or the L^T pass on the `k` columns of `x`, in
    /// chunks of at most `MAX_RHS` columns (the work space's size).
    fn pass(&mut self, x: &mut [f64], k: usize, transpose: bool) {
        assert_eq!(x.len(), self.n * k);
        let n = self.n;
        let llt = SupernodalLltRef::<'_, usize, f64>::new(supernodal(&self.symbolic), &self.l_values);
        for chunk in x.chunks_mut(n * MAX_RHS) {
            let kc = chunk.len() / n;
            let stack = MemStack::new(&mut self.solve_mem);
            let rhs = MatMut::from_column_major_slice_mut(chunk, n, kc);
            if transpose {
                llt.l_transpose_solve_with_conj(Conj::No, rhs, Par::Seq, stack);
            } else {
                llt.l_solve_with_conj(Conj::No, rhs, Par::Seq, stack);
            }
        }
    }
}

/// The factor's values to write: its own buffer, or a fresh one where a checkpoint shares
/// it (faer's numeric factorization writes every value).
fn unique(l: &mut std::sync::Arc<Vec<f64>>) -> &mut Vec<f64> {
    if std::sync::Arc::get_mut(l).is_none() {
        let fresh = memory::zeroed("a new factor beside a checkpoint's", l.len()).unwrap_or_else(|e| panic!("{e}"));
        *l = std::sync::Arc::new(fresh);
    }
    std::sync::Arc::get_mut(l).expect("a buffer of its own")
}

impl Factor for FaerLlt {
    fn factorize(&mut self, pattern: &Pattern, values: &[f64]) -> std::result::Result<(), usize> {
        let a = SparseColMatRef::new(pattern.faer_symbolic(), values);
        let stack = MemStack::new(&mut self.factor_mem);
        match self.symbolic.factorize_numeric_llt::<f64>(
            unique(&mut self.l_values),
            a,
            Side::Upper,
            LltRegularization::default(),
            Par::Seq,
            stack,
            Default::default(),
        ) {
            Ok(_) => Ok(()),
            Err(LltError::NonPositivePivot { index }) => Err(index),
        }
    }

    /// faer's passes cover every row; `start` only promises zeros, which stay exact
    /// zeros through them.
    fn forward(&mut self, x: &mut [f64], k: usize, _start: Option<&[usize]>) {
        self.pass(x, k, false);
    }

    fn backward(&mut self, x: &mut [f64], k: usize) {
        self.pass(x, k, true);
    }

    fn solve(&mut self, rhs: &mut [f64], k: usize) {
        let n = self.n;
        assert!(rhs.len() == n * k && k <= MAX_RHS);
        let llt = LltRef::<'_, usize, f64>::new(&self.symbolic, &self.l_values);
        let stack = MemStack::new(&mut self.solve_mem);
        llt.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(rhs, n, k),
            Par::Seq,
            stack,
        );
    }

    fn permuted(&self, i: usize) -> usize {
        self.inv[i]
    }

    fn pass_start(&self, p: usize) -> usize {
        p
    }

    fn permute(&self, b: &[f64], xp: &mut [f64]) {
        for (xi, &f) in xp.iter_mut().zip(self.fwd.iter()) {
            *xi = b[f];
        }
    }

    fn unpermute(&self, xp: &[f64], b: &mut [f64]) {
        for (bi, &v) in b.iter_mut().zip(self.inv.iter()) {
            *bi = xp[v];
        }
    }

    fn nnz(&self) -> usize {
        self.l_values.len()
    }

    /// The symbolic analysis is shared (reference-counted inside faer); the values and
    /// the work spaces are new allocations.
    fn clone_box(&self) -> Result<Box<dyn Factor + Send>> {
        let symbolic = &self.symbolic;
        Ok(Box::new(FaerLlt {
            symbolic: self.symbolic.clone(),
            n: self.n,
            fwd: self.fwd.clone(),
            inv: self.inv.clone(),
            l_values: self.l_values.clone(),
            factor_mem: scratch(
                "the factorization's work space",
                symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
            )?,
            solve_mem: scratch(
                "the solve's work space",
                symbolic.solve_in_place_scratch::<f64>(MAX_RHS, Par::Seq),
            )?,
        }))
    }
}
