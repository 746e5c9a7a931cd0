//! Triangular solves L L^T x = b on faer's supernodal Cholesky factor, as two plain
//! passes over the factor's own storage.
//!
//! faer's supernodal solve calls a dense triangular solve and a matrix product per
//! supernode, through its runtime SIMD dispatch and temporary-matrix machinery. At the
//! column's size (1,639 unknowns, ~110k factor entries in a few hundred supernodes of
//! a few columns each) that fixed cost per call dominates: faer's solve is about five
//! times the time to stream the factor twice from cache (BENCHMARKS.md, "Linear kernels
//! on the column's tangent"). The passes here do the same arithmetic (the same factor, the same
//! elimination order) with one contiguous axpy (forward) or dot product (backward) per
//! factor column, over the supernode's rows gathered into a small dense vector.
//!
//! Storage (faer 0.24, `SymbolicSupernodalCholesky`): supernode s owns columns
//! [begin_s, end_s) of the permuted matrix; its block is column-major with
//! (end_s - begin_s) + |pattern_s| rows (first the diagonal block, lower triangle
//! significant, then the rows of `pattern_s` in order), at `col_ptr_for_val[s]`.
//! The fill-reducing permutation maps x_perm[i] = b[fwd[i]].
//!
//! Only the rounding differs from faer's solve (sums in another order): the unit tests
//! compare both on random SPD matrices and on a lattice tangent.

use faer::sparse::linalg::cholesky::{SymbolicCholesky, SymbolicCholeskyRaw};

use crate::memory;

/// The supernodal structure in compact arrays, plus work space for `MAX_RHS` columns.
#[derive(Clone, Debug)]
pub struct SupernodalSolve {
    pub n: usize,
    /// x_perm[i] = b[fwd[i]]; b[i] = x_perm[inv[i]].
    pub(crate) fwd: Vec<u32>,
    pub(crate) inv: Vec<u32>,
    /// Supernode s: columns begin[s]..begin[s + 1], pattern rows
    /// row_idx[pat_ptr[s]..pat_ptr[s + 1]], values from val_ptr[s].
    pub(crate) begin: Vec<u32>,
    pub(crate) pat_ptr: Vec<u32>,
    pub(crate) row_idx: Vec<u32>,
    pub(crate) val_ptr: Vec<usize>,
    /// Permuted right-hand sides (n x MAX_RHS, column-major) and one gathered block.
    x: Vec<f64>,
    y: Vec<f64>,
    /// The supernode of each permuted row.
    pub(crate) sn_of: Vec<u32>,
    /// 1 / L_jj of the current factor (`set_factor`).
    inv_diag: Vec<f64>,
    /// The CPU has AVX2 and FMA: the passes (and `supernodal_factor.rs`) are compiled
    /// for them too.
    pub(crate) avx2_fma: bool,
}

impl SupernodalSolve {
    /// The solver for a supernodal symbolic factorization; None for a simplicial one
    /// (whose solve faer does without per-supernode calls). Panics where
    /// [`SupernodalSolve::try_from_symbolic`] returns `OutOfMemory`.
    pub fn from_symbolic(symbolic: &SymbolicCholesky<usize>, max_rhs: usize) -> Option<SupernodalSolve> {
        Self::try_from_symbolic(symbolic, max_rhs).expect("supernodal solve allocation")
    }

    /// [`SupernodalSolve::from_symbolic`] with the per-row arrays, the row indices and
    /// the work space allocated fallibly (`memory.rs`).
    pub fn try_from_symbolic(
        symbolic: &SymbolicCholesky<usize>,
        max_rhs: usize,
    ) -> crate::error::Result<Option<SupernodalSolve>> {
        let s = match symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(s) => s,
            SymbolicCholeskyRaw::Simplicial(_) => return Ok(None),
        };
        let n = s.nrows();
        let what = "the supernodal solve's ordering";
        let (fwd, inv): (Vec<u32>, Vec<u32>) = match symbolic.perm() {
            Some(p) => {
                let (f, i) = p.arrays();
                (
                    memory::collect(what, f.iter().map(|&v| v as u32))?,
                    memory::collect(what, i.iter().map(|&v| v as u32))?,
                )
            }
            None => (memory::collect(what, 0..n as u32)?, memory::collect(what, 0..n as u32)?),
        };
        let ns = s.n_supernodes();
        let mut begin = Vec::with_capacity(ns + 1);
        let mut pat_ptr = Vec::with_capacity(ns + 1);
        let mut row_idx = Vec::new();
        let mut val_ptr = Vec::with_capacity(ns + 1);
        let mut max_rows = 0;
        for k in 0..ns {
            let sn = s.supernode(k);
            begin.push(sn.start() as u32);
            pat_ptr.push(row_idx.len() as u32);
            memory::reserve(&mut row_idx, "the supernodal row indices", sn.pattern().len())?;
            row_idx.extend(sn.pattern().iter().map(|&r| r as u32));
            val_ptr.push(s.col_ptr_for_val()[k]);
            let nc = s.supernode_end()[k] - s.supernode_begin()[k];
            max_rows = max_rows.max(nc + sn.pattern().len());
        }
        begin.push(n as u32);
        pat_ptr.push(row_idx.len() as u32);
        val_ptr.push(s.col_ptr_for_val()[ns]);
        let mut sn_of = memory::filled("the supernode of each row", n, 0u32)?;
        for k in 0..ns {
            sn_of[begin[k] as usize..begin[k + 1] as usize]
                .iter_mut()
                .for_each(|v| *v = k as u32);
        }
        let x = memory::filled(
            "the supernodal solve's work space",
            memory::checked_len("the supernodal solve's work space", n, max_rhs.max(1))?,
            0.0,
        )?;
        let inv_diag = memory::filled("the factor's diagonal", n, 0.0)?;
        Ok(Some(SupernodalSolve {
            n,
            fwd,
            inv,
            begin,
            pat_ptr,
            row_idx,
            val_ptr,
            sn_of,
            x,
            y: vec![0.0; max_rows],
            inv_diag,
            avx2_fma: cpu_has_avx2_fma(),
        }))
    }

    pub fn n_supernodes(&self) -> usize {
        self.begin.len() - 1
    }

    /// Records the reciprocals of the factor's diagonal (after each factorization):
    /// the passes then multiply instead of dividing on their dependency chain.
    pub fn set_factor(&mut self, l: &[f64]) {
        assert_eq!(l.len(), *self.val_ptr.last().unwrap());
        for s in 0..self.n_supernodes() {
            let (b0, b1) = (self.begin[s] as usize, self.begin[s + 1] as usize);
            let m = (b1 - b0) + (self.pat_ptr[s + 1] - self.pat_ptr[s]) as usize;
            for j in 0..b1 - b0 {
                self.inv_diag[b0 + j] = 1.0 / l[self.val_ptr[s] + j * m + j];
            }
        }
    }

    /// Position of original unknown `i` in the permuted order of the factor.
    #[inline]
    pub fn permuted(&self, i: usize) -> usize {
        self.inv[i] as usize
    }

    /// The first row of the supernode holding permuted row `p`: every row of a forward
    /// solve before it stays zero for a right-hand side zero there.
    pub fn supernode_start(&self, p: usize) -> usize {
        self.begin[self.sn_of[p] as usize] as usize
    }

    /// xp = P b (the factor's order).
    pub fn to_permuted(&self, b: &[f64], xp: &mut [f64]) {
        for (xi, &f) in xp.iter_mut().zip(self.fwd.iter()) {
            *xi = b[f as usize];
        }
    }

    /// b = P^T xp.
    pub fn from_permuted(&self, xp: &[f64], b: &mut [f64]) {
        for (bi, &v) in b.iter_mut().zip(self.inv.iter()) {
            *bi = xp[v as usize];
        }
    }

    /// Solves A X = B in place for `k` columns of `rhs` (column-major, n x k), with
    /// `l` the factor values in faer's layout, given to `set_factor` since it last
    /// changed. k must not exceed the `max_rhs` given at construction.
    pub fn solve_in_place(&mut self, l: &[f64], rhs: &mut [f64], k: usize) {
        let n = self.n;
        assert_eq!(rhs.len(), n * k);
        assert!(n * k <= self.x.len(), "more right-hand sides than the work space holds");
        let mut x = std::mem::take(&mut self.x);
        for c in 0..k {
            self.to_permuted(&rhs[c * n..(c + 1) * n], &mut x[c * n..(c + 1) * n]);
        }
        self.forward(l, &mut x[..n * k], k, None);
        self.backward(l, &mut x[..n * k], k);
        for c in 0..k {
            self.from_permuted(&x[c * n..(c + 1) * n], &mut rhs[c * n..(c + 1) * n]);
        }
        self.x = x;
    }

    /// X <- L^-1 X for `k` permuted columns (n x k, column-major). With `start`,
    /// column c is zero above row start[c], a supernode's first row
    /// (`supernode_start`), and the pass skips the supernodes before it for that column.
    pub fn forward(&mut self, l: &[f64], x: &mut [f64], k: usize, start: Option<&[usize]>) {
        assert_eq!(l.len(), *self.val_ptr.last().unwrap());
        assert_eq!(x.len(), self.n * k);
        #[cfg(target_arch = "x86_64")]
        if self.avx2_fma {
            // SAFETY: the CPU was checked for AVX2 and FMA at construction
            unsafe { self.forward_avx2_fma(l, x, k, start) };
            return;
        }
        self.forward_pass(l, x, k, start);
    }

    /// X <- L^-T X for `k` permuted columns.
    pub fn backward(&mut self, l: &[f64], x: &mut [f64], k: usize) {
        assert_eq!(l.len(), *self.val_ptr.last().unwrap());
        assert_eq!(x.len(), self.n * k);
        #[cfg(target_arch = "x86_64")]
        if self.avx2_fma {
            // SAFETY: as in `forward`
            unsafe { self.backward_avx2_fma(l, x, k) };
            return;
        }
        self.backward_pass(l, x, k);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn forward_avx2_fma(&mut self, l: &[f64], x: &mut [f64], k: usize, start: Option<&[usize]>) {
        self.forward_pass(l, x, k, start)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn backward_avx2_fma(&mut self, l: &[f64], x: &mut [f64], k: usize) {
        self.backward_pass(l, x, k)
    }

    #[inline(always)]
    fn forward_pass(&mut self, l: &[f64], xs: &mut [f64], k: usize, start: Option<&[usize]>) {
        let n = self.n;
        let s0 = start
            .and_then(|f| f.iter().copied().min())
            .map_or(0, |r| self.sn_of[r] as usize);
        for s in s0..self.n_supernodes() {
            let (b0, b1, pat, block) = supernode(&self.begin, &self.pat_ptr, &self.row_idx, &self.val_ptr, l, s);
            let (nc, m) = (b1 - b0, b1 - b0 + pat.len());
            let inv_d = &self.inv_diag[b0..b1];
            for c in 0..k {
                if let Some(f) = start {
                    // the whole supernode lies above the column's first nonzero row
                    if b1 <= f[c] {
                        continue;
                    }
                }
                let x = &mut xs[c * n..(c + 1) * n];
                let (top, acc) = self.y[..m].split_at_mut(nc);
                top.copy_from_slice(&x[b0..b1]);
                acc.iter_mut().for_each(|v| *v = 0.0);
                // the diagonal block: a short dependency chain
                for j in 0..nc {
                    let col = &block[j * m..j * m + nc];
                    let yj = top[j] * inv_d[j];
                    top[j] = yj;
                    for (v, &a) in top[j + 1..].iter_mut().zip(col[j + 1..].iter()) {
                        *v -= a * yj;
                    }
                }
                // the rows below: +L x, four columns per sweep over the rows (one load
                // and store of each partial sum per four products); the scatter
                // subtracts it
                let mut j = 0;
                while j + 4 <= nc {
                    let y4 = [top[j], top[j + 1], top[j + 2], top[j + 3]];
                    let c0 = &block[j * m + nc..(j + 1) * m];
                    let c1 = &block[(j + 1) * m + nc..(j + 2) * m];
                    let c2 = &block[(j + 2) * m + nc..(j + 3) * m];
                    let c3 = &block[(j + 3) * m + nc..(j + 4) * m];
                    for t in 0..acc.len() {
                        acc[t] += (c0[t] * y4[0] + c1[t] * y4[1]) + (c2[t] * y4[2] + c3[t] * y4[3]);
                    }
                    j += 4;
                }
                while j < nc {
                    let yj = top[j];
                    for (v, &a) in acc.iter_mut().zip(block[j * m + nc..(j + 1) * m].iter()) {
                        *v += a * yj;
                    }
                    j += 1;
                }
                x[b0..b1].copy_from_slice(top);
                for (&r, &v) in pat.iter().zip(acc.iter()) {
                    x[r as usize] -= v;
                }
            }
        }
    }

    #[inline(always)]
    fn backward_pass(&mut self, l: &[f64], xs: &mut [f64], k: usize) {
        let n = self.n;
        for s in (0..self.n_supernodes()).rev() {
            let (b0, b1, pat, block) = supernode(&self.begin, &self.pat_ptr, &self.row_idx, &self.val_ptr, l, s);
            let (nc, m) = (b1 - b0, b1 - b0 + pat.len());
            let inv_d = &self.inv_diag[b0..b1];
            for c in 0..k {
                let x = &mut xs[c * n..(c + 1) * n];
                let (top, below) = self.y[..m].split_at_mut(nc);
                for (v, &r) in below.iter_mut().zip(pat.iter()) {
                    *v = x[r as usize];
                }
                // the rows below, already solved: independent dot products
                let mut j = 0;
                while j + 4 <= nc {
                    let d = dot4(
                        [
                            &block[j * m + nc..(j + 1) * m],
                            &block[(j + 1) * m + nc..(j + 2) * m],
                            &block[(j + 2) * m + nc..(j + 3) * m],
                            &block[(j + 3) * m + nc..(j + 4) * m],
                        ],
                        below,
                    );
                    for t in 0..4 {
                        top[j + t] = x[b0 + j + t] - d[t];
                    }
                    j += 4;
                }
                while j < nc {
                    top[j] = x[b0 + j] - dot(&block[j * m + nc..(j + 1) * m], below);
                    j += 1;
                }
                // the diagonal block, transposed, from the last column back
                for j in (0..nc).rev() {
                    let col = &block[j * m..j * m + nc];
                    let s = dot(&col[j + 1..], &top[j + 1..]);
                    top[j] = (top[j] - s) * inv_d[j];
                }
                x[b0..b1].copy_from_slice(top);
            }
        }
    }
}

/// Supernode s: its columns [b0, b1), its pattern rows, and its block of factor values
/// (column-major, (b1 - b0) + |pattern| rows).
#[inline(always)]
fn supernode<'a>(
    begin: &[u32],
    pat_ptr: &[u32],
    row_idx: &'a [u32],
    val_ptr: &[usize],
    l: &'a [f64],
    s: usize,
) -> (usize, usize, &'a [u32], &'a [f64]) {
    let (b0, b1) = (begin[s] as usize, begin[s + 1] as usize);
    let pat = &row_idx[pat_ptr[s] as usize..pat_ptr[s + 1] as usize];
    let m = (b1 - b0) + pat.len();
    (b0, b1, pat, &l[val_ptr[s]..val_ptr[s] + m * (b1 - b0)])
}

pub(crate) fn cpu_has_avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Four dot products with the same vector: four independent partial sums, each
/// vector element loaded once.
#[inline(always)]
fn dot4(c: [&[f64]; 4], y: &[f64]) -> [f64; 4] {
    let n = y.len();
    let (c0, c1, c2, c3) = (&c[0][..n], &c[1][..n], &c[2][..n], &c[3][..n]);
    let mut acc = [0.0f64; 4];
    for t in 0..n {
        let v = y[t];
        acc[0] += c0[t] * v;
        acc[1] += c1[t] * v;
        acc[2] += c2[t] * v;
        acc[3] += c3[t] * v;
    }
    acc
}

/// Dot product with four independent partial sums (vectorizable).
#[inline(always)]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for t in 0..4 {
            acc[t] += x[t] * y[t];
        }
    }
    let mut s = (acc[0] + acc[2]) + (acc[1] + acc[3]);
    for (x, y) in ra.iter().zip(rb.iter()) {
        s += x * y;
    }
    s
}

#[cfg(test)]
pub(crate) mod tests {
    use crate::solvers::linalg::sparse_cholesky::SparseCholesky;

    use crate::solvers::linalg::test_systems::grid_system;

    fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
        a.iter().zip(b.iter()).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
    }

    #[test]
    fn own_passes_equal_faers_solve_to_round_off_and_solve_the_system() {
        for (nx, ny, reach) in [(9, 40, 2), (5, 7, 1), (1, 30, 3)] {
            let (p, v) = grid_system(nx, ny, reach, 7 + nx as u64);
            let n = p.n;
            let mut own = SparseCholesky::new(p.clone(), true).unwrap();
            let mut reference = SparseCholesky::new(p.clone(), true).unwrap();
            reference.use_faer_solves(true);
            assert!(own.uses_own_solves() && !reference.uses_own_solves());
            own.factorize(&v).unwrap();
            reference.factorize(&v).unwrap();
            // several columns at once (more than one pass of MAX_RHS), and one at a time
            let k = crate::solvers::linalg::sparse_cholesky::MAX_RHS + 3;
            let x_true: Vec<f64> = (0..n * k).map(|i| (i * 37 % 101) as f64 / 50.0 - 1.0).collect();
            let mut b = vec![0.0; n * k];
            for c in 0..k {
                p.sym_matvec(&v, &x_true[c * n..(c + 1) * n], &mut b[c * n..(c + 1) * n]);
            }
            let (mut b_own, mut b_ref) = (b.clone(), b.clone());
            own.solve_columns_in_place(&mut b_own, k);
            reference.solve_columns_in_place(&mut b_ref, k);
            let scale = x_true.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            assert!(
                max_abs_diff(&b_own, &b_ref) <= 1e-12 * scale,
                "own vs faer: {}",
                max_abs_diff(&b_own, &b_ref)
            );
            assert!(max_abs_diff(&b_own, &x_true) <= 1e-10 * scale);
            let mut one = b[..n].to_vec();
            own.solve_in_place(&mut one);
            assert_eq!(one, b_own[..n].to_vec(), "one column and a batch of columns differ");
        }
    }

    #[test]
    fn the_grid_factor_has_multi_column_supernodes() {
        // guards the test above: it must exercise the dense-block paths
        let (p, _) = grid_system(9, 40, 2, 1);
        let c = SparseCholesky::new(p, true).unwrap();
        let s = c.own_solve_structure().unwrap();
        assert!(
            s.n_supernodes() < s.n / 2,
            "{} supernodes for {} unknowns",
            s.n_supernodes(),
            s.n
        );
    }
}
