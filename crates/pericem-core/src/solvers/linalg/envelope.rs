//! Envelope (profile, "skyline") Cholesky for band-ordered systems.
//!
//! A slender body ordered along its length (the column: 17 points across, 97 along)
//! has a tangent whose nonzeros lie in a band of ~50 unknowns around the diagonal.
//! Row i of the factor L then fills exactly the envelope [first(i), i], first(i) the
//! column of row i's first nonzero in A: fill never leaves the envelope (George & Liu,
//! "Computer Solution of Large Sparse Positive Definite Systems", ch. 4). Stored by
//! rows, every kernel is a contiguous dot product or axpy of about the band's width,
//! with no index lists, no gathers and no per-supernode set-up. On the column, faer's
//! supernodal structure of the same ordering has 100 supernodes and 27 % more stored
//! entries (110,517 against 87,252: explicit zeros of relaxed supernodes), and its
//! passes are latency-bound by the per-supernode work (BENCHMARKS.md, "Linear kernels: the two backends").
//!
//! Rows are taken in blocks of `ROWS` (4) that share one first column: the smallest of
//! the block's, rounded down to a multiple of 4 (the few entries this adds are explicit
//! zeros). Every dot product then runs over whole, aligned groups of four. One step of
//! the factorization is a 4 x 4 block: the row block against a block of four earlier
//! rows, 16 independent dot products (4 rows x 2 columns of accumulators at a time,
//! no dependency chain between them), then the block's own small triangle for the four
//! rows at once (one vector lane per row), stored back as one vector per row. The
//! AVX2/FMA build is picked at run time; a portable build does the same arithmetic in
//! another rounding order.
//!
//! The passes are latency-bound, not bandwidth-bound: a block's dots cannot finish
//! before the previous block's triangle, and its triangle is a chain of dependent
//! multiply-subtracts. The AVX2 passes are therefore software-pipelined (the next
//! block's dots over the columns already final run beside the current triangle; the
//! backward pass updates the four rows the next triangle needs first), and the forward
//! pass takes two columns per sweep. Each keeps every entry's operations and their
//! order, so the bits are those of the plain passes (tested). On a system of the
//! column's size this took a pass from ~32 to ~19-21 us (BENCHMARKS.md, "Envelope passes").
//!
//! Factorization (row-oriented, left-looking): for row i and j < i,
//!     L_ij = (A_ij - sum_{k < j} L_ik L_jk) / L_jj,   L_ii = sqrt(A_ii - sum_{k < i} L_ik^2),
//! the sums over the rows' common envelope. The passes: forward L y = P b by rows (a dot
//! per row), backward L^T x = y by rows read as columns (an axpy per row). Only the
//! rounding differs from any other exact Cholesky of the same matrix; the unit tests
//! compare with faer's supernodal factorization.

use crate::memory;
use crate::solvers::linalg::factor::Factor;
use crate::solvers::linalg::kernels::cpu_has_avx2_fma;
use crate::solvers::linalg::pattern::Pattern;

/// Rows per block (the dot products computed together).
const ROWS: usize = 4;

#[derive(Clone, Debug)]
pub struct ProfileCholesky {
    pub n: usize,
    /// x_perm[i] = b[fwd[i]]; b[i] = x_perm[inv[i]].
    fwd: Vec<u32>,
    inv: Vec<u32>,
    /// First stored column of each permuted row (the same for the rows of a block).
    first: Vec<u32>,
    /// Row i's entries (columns first[i]..=i) at ptr[i]..ptr[i + 1]; the last is L_ii.
    ptr: Vec<usize>,
    /// For each stored entry of A's upper triangle (the pattern's order), its position
    /// in `l`.
    a_to_l: Vec<usize>,
    /// Shared with the copies a checkpoint took (`clone_box`) until the next
    /// factorization, which writes a buffer of its own (`unique_l`).
    l: std::sync::Arc<Vec<f64>>,
    inv_diag: Vec<f64>,
    /// Work space for whole solves: n x max_rhs permuted columns.
    x: Vec<f64>,
    avx2_fma: bool,
}

/// Stored entries of the envelope of `pattern` under the ordering `fwd` (new position
/// -> old index), with rows in blocks of `ROWS` sharing their first column: the size of
/// the factor `ProfileCholesky::new` would store.
pub fn envelope_size(pattern: &Pattern, fwd: &[usize]) -> usize {
    let first = block_first(pattern, fwd, &inverse(fwd));
    first.iter().enumerate().map(|(i, &f)| i - f as usize + 1).sum()
}

fn inverse(fwd: &[usize]) -> Vec<u32> {
    let mut inv = vec![0u32; fwd.len()];
    for (k, &i) in fwd.iter().enumerate() {
        inv[i] = k as u32;
    }
    inv
}

fn block_first(pattern: &Pattern, fwd: &[usize], inv: &[u32]) -> Vec<u32> {
    let n = pattern.n;
    assert_eq!(fwd.len(), n);
    let mut first: Vec<u32> = (0..n as u32).collect();
    for c in 0..n {
        for &r in &pattern.row_idx[pattern.col_ptr[c]..pattern.col_ptr[c + 1]] {
            let (pr, pc) = (inv[r], inv[c]);
            let (i, j) = (pr.max(pc) as usize, pr.min(pc));
            first[i] = first[i].min(j);
        }
    }
    for b in (0..n).step_by(ROWS) {
        let e = (b + ROWS).min(n);
        let f = *first[b..e].iter().min().unwrap();
        let f = f - f % ROWS as u32;
        first[b..e].iter_mut().for_each(|v| *v = f);
    }
    first
}

/// The factor's values to write: `l` itself when no checkpoint shares it, else a fresh
/// zeroed buffer of the same size (the checkpoint keeps the old one; a factorization
/// overwrites every entry). A failed allocation panics with its message (the binding
/// turns it into an exception).
fn unique_l(l: &mut std::sync::Arc<Vec<f64>>) -> &mut Vec<f64> {
    if std::sync::Arc::get_mut(l).is_none() {
        let fresh = memory::zeroed("a new factor beside a checkpoint's", l.len()).unwrap_or_else(|e| panic!("{e}"));
        *l = std::sync::Arc::new(fresh);
    }
    std::sync::Arc::get_mut(l).expect("a buffer of its own")
}

impl ProfileCholesky {
    /// The envelope structure of `pattern` (upper triangle, original numbering) under
    /// the ordering `fwd`, with work space for `max_rhs` right-hand sides per solve.
    /// Panics where [`ProfileCholesky::try_new`] returns `OutOfMemory`.
    pub fn new(pattern: &Pattern, fwd: &[usize], max_rhs: usize) -> ProfileCholesky {
        Self::try_new(pattern, fwd, max_rhs).expect("envelope factor allocation")
    }

    /// [`ProfileCholesky::new`] with the envelope, its index maps and the work space
    /// allocated fallibly (`memory.rs`).
    pub fn try_new(pattern: &Pattern, fwd: &[usize], max_rhs: usize) -> crate::error::Result<ProfileCholesky> {
        let n = pattern.n;
        let inv = inverse(fwd);
        let first = block_first(pattern, fwd, &inv);
        let mut ptr = memory::with_capacity("the envelope factor's row pointers", n + 1)?;
        ptr.push(0usize);
        for i in 0..n {
            ptr.push(ptr[i] + i - first[i] as usize + 1);
        }
        let mut a_to_l = memory::with_capacity("the envelope factor's index map", pattern.nnz())?;
        for c in 0..n {
            for &r in &pattern.row_idx[pattern.col_ptr[c]..pattern.col_ptr[c + 1]] {
                let (pr, pc) = (inv[r] as usize, inv[c] as usize);
                let (i, j) = (pr.max(pc), pr.min(pc));
                a_to_l.push(ptr[i] + j - first[i] as usize);
            }
        }
        let work = memory::checked_len("the envelope solve's work space", n, max_rhs.max(1))?;
        Ok(ProfileCholesky {
            n,
            fwd: memory::collect("the envelope factor's ordering", fwd.iter().map(|&v| v as u32))?,
            inv,
            first,
            l: std::sync::Arc::new(memory::filled("the envelope factor", ptr[n], 0.0)?),
            ptr,
            a_to_l,
            inv_diag: memory::filled("the envelope factor's diagonal", n, 0.0)?,
            x: memory::filled("the envelope solve's work space", work, 0.0)?,
            avx2_fma: cpu_has_avx2_fma(),
        })
    }

    /// Stored entries of L.
    pub fn nnz(&self) -> usize {
        self.l.len()
    }

    /// Position of original unknown `i` in the factor's order.
    #[inline]
    pub fn permuted(&self, i: usize) -> usize {
        self.inv[i] as usize
    }

    /// The first row of the block holding permuted row `p`: a forward pass of a column
    /// that is zero before `p` may start there.
    pub fn pass_start(&self, p: usize) -> usize {
        p - p % ROWS
    }

    /// xp = P b.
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

    /// Entry (i, j), j <= i, of the factor (permuted numbering; 0 outside the envelope).
    pub fn entry(&self, i: usize, j: usize) -> f64 {
        let f = self.first[i] as usize;
        if j < f || j > i {
            return 0.0;
        }
        self.l[self.ptr[i] + j - f]
    }

    /// Numeric factorization of the matrix with the upper-triangle `values` (the
    /// pattern's order). Err(row) at the first pivot that is not positive and finite.
    pub fn factorize(&mut self, values: &[f64]) -> Result<(), usize> {
        assert_eq!(values.len(), self.a_to_l.len());
        let l = unique_l(&mut self.l);
        l.iter_mut().for_each(|v| *v = 0.0);
        for (&p, &v) in self.a_to_l.iter().zip(values) {
            l[p] = v;
        }
        #[cfg(target_arch = "x86_64")]
        if self.avx2_fma {
            // SAFETY: the CPU was checked for AVX2 and FMA at construction
            return unsafe { self.factorize_avx2_fma() };
        }
        self.factorize_rows::<false>()
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn factorize_avx2_fma(&mut self) -> Result<(), usize> {
        self.factorize_rows::<true>()
    }

    #[inline(always)]
    fn factorize_rows<const SIMD: bool>(&mut self) -> Result<(), usize> {
        let n = self.n;
        let (first, ptr, inv_diag) = (&self.first, &self.ptr, &mut self.inv_diag);
        let l = unique_l(&mut self.l);
        for i0 in (0..n).step_by(ROWS) {
            let nr = (i0 + ROWS).min(n) - i0;
            let fb = first[i0] as usize;
            // the row block against each block of four earlier rows j0..j0+4 in its
            // envelope, then against itself (j0 = i0, the diagonal block)
            for j0 in (fb..=i0).step_by(ROWS) {
                let diagonal = j0 == i0;
                let nc = if diagonal { nr } else { ROWS };
                let fj = first[j0] as usize;
                let k0 = fb.max(fj);
                // s[r][c] = sum over k0 <= k < j0 of L[i0 + r, k] L[j0 + c, k]: all entries
                // of earlier blocks, so the 16 sums are independent
                let rows: [usize; ROWS] = std::array::from_fn(|r| ptr[i0 + r.min(nr - 1)] + k0 - fb);
                let cols: [usize; ROWS] = std::array::from_fn(|c| ptr[j0 + c.min(nc - 1)] + k0 - fj);
                #[cfg(target_arch = "x86_64")]
                if SIMD && !diagonal && nr == ROWS {
                    // the common case: dots, triangle and stores in vector registers
                    let m = j0 - k0;
                    for &p in rows.iter().chain(cols.iter()) {
                        assert!(p + m + ROWS <= l.len());
                    }
                    assert!(j0 + ROWS <= inv_diag.len());
                    // SAFETY: SIMD only in the AVX2/FMA build (after the CPU check);
                    // every row read or written lies inside `l` (checked above: the
                    // entries at j0..j0 + 4 follow the dot ranges in each row)
                    unsafe { offdiagonal_block_avx2_fma(l, rows, cols, m, &inv_diag[j0..j0 + ROWS]) };
                    continue;
                }
                let s = block_dots::<SIMD>(l, rows, cols, j0 - k0, nr == ROWS && nc == ROWS);
                // then the small triangle of the dependencies inside the column block
                let mut out = [[0.0f64; ROWS]; ROWS];
                for c in 0..nc {
                    let j = j0 + c;
                    let rj = ptr[j] + j0 - fj;
                    if diagonal {
                        let mut v = l[rj + c] - s[c][c];
                        for &o in &out[c][..c] {
                            v -= o * o;
                        }
                        if !(v > 0.0 && v.is_finite()) {
                            return Err(j);
                        }
                        let d = v.sqrt();
                        out[c][c] = d;
                        inv_diag[j] = 1.0 / d;
                    }
                    let dj = inv_diag[j];
                    for r in if diagonal { c + 1 } else { 0 }..nr {
                        let pi = ptr[i0 + r] + j0 - fb;
                        let mut v = l[pi + c] - s[r][c];
                        for c2 in 0..c {
                            v -= out[r][c2] * if diagonal { out[c][c2] } else { l[rj + c2] };
                        }
                        out[r][c] = v * dj;
                    }
                }
                // one store of four per row (the next block's vector loads then read
                // whole earlier stores)
                for (r, o) in out.iter().enumerate().take(nr) {
                    let pi = ptr[i0 + r] + j0 - fb;
                    let w = if diagonal { r + 1 } else { ROWS };
                    l[pi..pi + w].copy_from_slice(&o[..w]);
                }
            }
        }
        Ok(())
    }

    /// Solves A X = B in place for `k` columns of `rhs` (column-major, n x k).
    pub fn solve_in_place(&mut self, rhs: &mut [f64], k: usize) {
        let n = self.n;
        assert_eq!(rhs.len(), n * k);
        assert!(n * k <= self.x.len(), "more right-hand sides than the work space holds");
        let mut x = std::mem::take(&mut self.x);
        for c in 0..k {
            self.to_permuted(&rhs[c * n..(c + 1) * n], &mut x[c * n..(c + 1) * n]);
        }
        self.forward(&mut x[..n * k], k, None);
        self.backward(&mut x[..n * k], k);
        for c in 0..k {
            self.from_permuted(&x[c * n..(c + 1) * n], &mut rhs[c * n..(c + 1) * n]);
        }
        self.x = x;
    }

    /// X <- L^-1 X for `k` permuted columns (n x k, column-major). With `start`,
    /// column c is zero before row start[c] (a `pass_start`), and its pass begins there.
    /// The AVX2/FMA build takes the columns two at a time, reading the factor once for
    /// both (`forward_pair_avx2_fma`); every column gets the same bits as its own pass.
    pub fn forward(&self, x: &mut [f64], k: usize, start: Option<&[usize]>) {
        assert_eq!(x.len(), self.n * k);
        let n = self.n;
        let s0 = |c: usize| start.map_or(0, |s| s[c]);
        let mut c = 0;
        #[cfg(target_arch = "x86_64")]
        if self.avx2_fma {
            while c + 2 <= k {
                let (a, b) = x[c * n..(c + 2) * n].split_at_mut(n);
                debug_assert!(s0(c) % ROWS == 0 && s0(c + 1) % ROWS == 0);
                // SAFETY: as in `factorize`
                unsafe { self.forward_pair_avx2_fma(a, b, s0(c), s0(c + 1)) };
                c += 2;
            }
        }
        for c in c..k {
            debug_assert_eq!(s0(c) % ROWS, 0);
            let col = &mut x[c * n..(c + 1) * n];
            #[cfg(target_arch = "x86_64")]
            if self.avx2_fma {
                // SAFETY: as in `factorize`
                unsafe { self.forward_avx2_fma(col, s0(c)) };
                continue;
            }
            self.forward_column::<false>(col, s0(c));
        }
    }

    /// X <- L^-T X for `k` permuted columns.
    pub fn backward(&self, x: &mut [f64], k: usize) {
        assert_eq!(x.len(), self.n * k);
        for c in 0..k {
            let col = &mut x[c * self.n..(c + 1) * self.n];
            #[cfg(target_arch = "x86_64")]
            if self.avx2_fma {
                // SAFETY: as in `factorize`
                unsafe { self.backward_avx2_fma(col) };
                continue;
            }
            self.backward_column(col);
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn forward_avx2_fma(&self, x: &mut [f64], s0: usize) {
        self.forward_pipelined_avx2_fma(x, s0)
    }

    /// The plain (not pipelined) AVX2 pass, the pipelined one's reference in the tests.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn forward_plain_avx2_fma(&self, x: &mut [f64], s0: usize) {
        self.forward_column::<true>(x, s0)
    }

    /// One column's forward pass (zero before `s0`) without the software pipelining:
    /// the reference of the tests. Same bits as
    /// `forward`.
    #[doc(hidden)]
    pub fn forward_plain(&self, x: &mut [f64], s0: usize) {
        assert_eq!(x.len(), self.n);
        #[cfg(target_arch = "x86_64")]
        if self.avx2_fma {
            // SAFETY: as in `factorize`
            return unsafe { self.forward_plain_avx2_fma(x, s0) };
        }
        self.forward_column::<false>(x, s0)
    }

    /// One column's backward pass without the reordering for latency (the reference,
    /// as `forward_plain`). Same bits as `backward`.
    #[doc(hidden)]
    pub fn backward_plain(&self, x: &mut [f64]) {
        assert_eq!(x.len(), self.n);
        #[cfg(target_arch = "x86_64")]
        if self.avx2_fma {
            // SAFETY: as in `factorize`
            return unsafe { self.backward_plain_avx2_fma(x) };
        }
        self.backward_column(x)
    }

    /// `forward_column::<true>`, software-pipelined. A full block's dots run over the
    /// block's columns lo..i0; all but their last group of four (the previous block's
    /// values) are final one block earlier. So each step finishes the current block's
    /// dots with that last group, starts the next block's over the rest, and only then
    /// solves the current block's triangle: the next block's accumulator chain runs
    /// beside this triangle instead of after it. Every partial sum takes the same
    /// fused multiply-adds in the same order as `dot4_avx2_fma` (a carried register
    /// instead of a fresh loop), so the bits are those of the plain pass.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn forward_pipelined_avx2_fma(&self, x: &mut [f64], s0: usize) {
        let n = self.n;
        let full_end = n - n % ROWS;
        self.forward_pipelined_blocks(x, s0, full_end);
        if full_end < n && s0 <= full_end {
            self.forward_block::<true>(x, full_end, s0);
        }
    }

    /// The full blocks s0..end (end a multiple of 4, at most the last full block's
    /// end) of `forward_pipelined_avx2_fma`.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn forward_pipelined_blocks(&self, x: &mut [f64], s0: usize, end: usize) {
        use std::arch::x86_64::*;
        let n = self.n;
        assert!(x.len() == n && end <= n - n % ROWS && end.is_multiple_of(ROWS));
        let full_end = end;
        let (ptr, l) = (&self.ptr, &self.l);
        // the dots' range of block i0, and where its last group starts (= i0 when the
        // range is empty)
        let range = |i0: usize| {
            let (fb, lo) = self.dot_range(i0, s0);
            debug_assert!((i0 - lo).is_multiple_of(4));
            (fb, lo, if lo < i0 { i0 - 4 } else { i0 })
        };
        // partial sums of block i0 over lo..last, the same loop as `dot4_avx2_fma`'s
        let partial = |i0: usize, x: &[f64]| {
            let (fb, lo, last) = range(i0);
            let mut acc = [_mm256_setzero_pd(); 4];
            let rows = [ptr[i0] - fb, ptr[i0 + 1] - fb, ptr[i0 + 2] - fb, ptr[i0 + 3] - fb];
            let mut t = lo;
            while t < last {
                let y = _mm256_loadu_pd(x.as_ptr().add(t));
                for r in 0..4 {
                    acc[r] = _mm256_fmadd_pd(_mm256_loadu_pd(l.as_ptr().add(rows[r] + t)), y, acc[r]);
                }
                t += 4;
            }
            acc
        };
        let mut i0 = s0;
        let mut acc = if i0 < full_end {
            partial(i0, x)
        } else {
            [_mm256_setzero_pd(); 4]
        };
        // the previous block's four results, kept in a register for the next block's
        // last group (the same values as the ones stored to x)
        let mut prev = _mm256_setzero_pd();
        while i0 < full_end {
            let (fb, _, last) = range(i0);
            assert!(i0 + ROWS <= n && ptr[i0 + ROWS] <= l.len());
            if last < i0 {
                let y = if i0 > s0 {
                    prev
                } else {
                    _mm256_loadu_pd(x.as_ptr().add(last))
                };
                for r in 0..4 {
                    acc[r] = _mm256_fmadd_pd(_mm256_loadu_pd(l.as_ptr().add(ptr[i0 + r] - fb + last)), y, acc[r]);
                }
            }
            let s = [hsum(acc[0]), hsum(acc[1]), hsum(acc[2]), hsum(acc[3])];
            if i0 + ROWS < full_end {
                acc = partial(i0 + ROWS, x);
            }
            // the block's triangle written out (the loop of `forward_block`, same order):
            // row r's entries in the block's columns start at ptr[i0 + r] + i0 - fb
            let e = |r: usize, q: usize| *l.get_unchecked(ptr[i0 + r] + i0 - fb + q);
            let d = |r: usize| *self.inv_diag.get_unchecked(i0 + r);
            let x0 = (x[i0] - s[0]) * d(0);
            let x1 = ((x[i0 + 1] - s[1]) - e(1, 0) * x0) * d(1);
            let x2 = (((x[i0 + 2] - s[2]) - e(2, 0) * x0) - e(2, 1) * x1) * d(2);
            let x3 = ((((x[i0 + 3] - s[3]) - e(3, 0) * x0) - e(3, 1) * x1) - e(3, 2) * x2) * d(3);
            prev = _mm256_set_pd(x3, x2, x1, x0);
            _mm256_storeu_pd(x.as_mut_ptr().add(i0), prev);
            i0 += ROWS;
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn backward_avx2_fma(&self, x: &mut [f64]) {
        self.backward_pipelined_avx2_fma(x)
    }

    /// The plain (not pipelined) AVX2 backward pass, the pipelined one's reference in
    /// the tests.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn backward_plain_avx2_fma(&self, x: &mut [f64]) {
        self.backward_column(x)
    }

    /// `backward_column`, reordered for latency. A full block's update of the rows
    /// left of it touches the previous block's four rows last in program order, yet
    /// the previous block's triangle waits for exactly those four values. So each step
    /// updates that last group first and hands it to the next triangle in a register,
    /// then updates the rest, which runs beside the next triangle. Every entry gets the
    /// same operations in the same order as in `backward_column` (each y[t] is updated
    /// once per block, blocks in the same order), so the bits are the same.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn backward_pipelined_avx2_fma(&self, x: &mut [f64]) {
        use std::arch::x86_64::*;
        let n = self.n;
        assert_eq!(x.len(), n);
        let (first, ptr, l) = (&self.first, &self.ptr, &self.l);
        let full_nb = n / ROWS;
        if full_nb * ROWS < n {
            self.backward_block(x, full_nb);
        }
        let lane = |v: __m256d, k: usize| {
            let h = if k < 2 {
                _mm256_castpd256_pd128(v)
            } else {
                _mm256_extractf128_pd(v, 1)
            };
            _mm_cvtsd_f64(if k.is_multiple_of(2) { h } else { _mm_unpackhi_pd(h, h) })
        };
        // the four values of the next block's rows after their last update, when this
        // pass made it (else they are read from x)
        let mut prev: Option<__m256d> = None;
        for blk in (0..full_nb).rev() {
            let i0 = blk * ROWS;
            let fb = first[i0] as usize;
            assert!(ptr[i0 + ROWS] <= l.len());
            let v = prev.unwrap_or_else(|| _mm256_loadu_pd(x.as_ptr().add(i0)));
            let e = |r: usize, q: usize| *l.get_unchecked(ptr[i0 + r] + i0 - fb + q);
            let d = |r: usize| *self.inv_diag.get_unchecked(i0 + r);
            // the triangle, last row first (the loop of `backward_block`, written out)
            let (mut y0, mut y1, mut y2) = (lane(v, 0), lane(v, 1), lane(v, 2));
            let x3 = lane(v, 3) * d(3);
            y0 -= e(3, 0) * x3;
            y1 -= e(3, 1) * x3;
            y2 -= e(3, 2) * x3;
            let x2 = y2 * d(2);
            y0 -= e(2, 0) * x2;
            y1 -= e(2, 1) * x2;
            let x1 = y1 * d(1);
            y0 -= e(1, 0) * x1;
            let x0 = y0 * d(0);
            _mm256_storeu_pd(x.as_mut_ptr().add(i0), _mm256_set_pd(x3, x2, x1, x0));
            if fb == i0 {
                prev = None;
                continue;
            }
            let c = [
                _mm256_set1_pd(x0),
                _mm256_set1_pd(x1),
                _mm256_set1_pd(x2),
                _mm256_set1_pd(x3),
            ];
            let rows = [ptr[i0] - fb, ptr[i0 + 1] - fb, ptr[i0 + 2] - fb, ptr[i0 + 3] - fb];
            // y[t..t + 4] -= (r0 c0 + r1 c1) + (r2 c2 + r3 c3), as in `backward_block`
            let update = |x: &mut [f64], t: usize| {
                let r = |k: usize| _mm256_mul_pd(_mm256_loadu_pd(l.as_ptr().add(rows[k] + t)), c[k]);
                let y = _mm256_sub_pd(
                    _mm256_loadu_pd(x.as_ptr().add(t)),
                    _mm256_add_pd(_mm256_add_pd(r(0), r(1)), _mm256_add_pd(r(2), r(3))),
                );
                _mm256_storeu_pd(x.as_mut_ptr().add(t), y);
                y
            };
            prev = Some(update(x, i0 - ROWS));
            let mut t = fb;
            while t < i0 - ROWS {
                update(x, t);
                t += ROWS;
            }
        }
    }

    #[inline(always)]
    fn forward_column<const SIMD: bool>(&self, x: &mut [f64], s0: usize) {
        for i0 in (s0..self.n).step_by(ROWS) {
            self.forward_block::<SIMD>(x, i0, s0);
        }
    }

    /// The first stored column fb of block i0 and where its forward dots start, lo,
    /// for a column that is zero before s0: rows before s0 are skipped, rounded down
    /// to keep the four-element grouping (the skipped terms would add exact zeros to
    /// the partial sums, so the result is bit-identical to the full pass).
    #[inline(always)]
    fn dot_range(&self, i0: usize, s0: usize) -> (usize, usize) {
        let fb = self.first[i0] as usize;
        (fb, fb + (fb.max(s0) - fb) / 4 * 4)
    }

    /// Rows i0..i0 + ROWS of the forward pass of one column that is zero before s0.
    #[inline(always)]
    fn forward_block<const SIMD: bool>(&self, x: &mut [f64], i0: usize, s0: usize) {
        let n = self.n;
        let (ptr, l) = (&self.ptr, &self.l);
        let i1 = (i0 + ROWS).min(n);
        let (fb, lo) = self.dot_range(i0, s0);
        let mut s = [0.0; ROWS];
        if i1 - i0 == ROWS {
            s = dot4::<SIMD>(self.block_rows(i0, lo - fb, i0 - fb), &x[lo..i0]);
        } else {
            for i in i0..i1 {
                s[i - i0] = crate::solvers::linalg::kernels::dot(&l[ptr[i] + lo - fb..ptr[i] + i0 - fb], &x[lo..i0]);
            }
        }
        // the block's triangle, written back as one block (the next block's
        // vector loads then read a whole earlier store)
        let mut xs = [0.0f64; ROWS];
        for i in i0..i1 {
            let row = &l[ptr[i] + i0 - fb..ptr[i + 1]];
            let mut v = x[i] - s[i - i0];
            for (q, &lv) in row[..i - i0].iter().enumerate() {
                v -= lv * xs[q];
            }
            xs[i - i0] = v * self.inv_diag[i];
        }
        x[i0..i1].copy_from_slice(&xs[..i1 - i0]);
    }

    /// Entries a..b (counted from the block's first column) of the four rows of the
    /// full block starting at row i0.
    #[inline(always)]
    fn block_rows(&self, i0: usize, a: usize, b: usize) -> [&[f64]; 4] {
        let (ptr, l) = (&self.ptr, &self.l);
        let w = ptr[i0 + 1] - ptr[i0];
        let base = ptr[i0];
        [
            &l[base + a..base + b],
            &l[base + w + a..base + w + b],
            &l[base + 2 * w + 1 + a..base + 2 * w + 1 + b],
            &l[base + 3 * w + 3 + a..base + 3 * w + 3 + b],
        ]
    }

    /// The forward passes of two columns, zero before s0 and s1, in one sweep. Until
    /// the later start only the earlier column runs (`forward_pipelined_blocks`). From
    /// there a full block's dots run over both columns at once from the earlier
    /// column's first entry: for the later column the extra terms multiply its zeros,
    /// exact zeros added to partial sums that start at +0, so each column gets the bits
    /// of its own pass. Pipelined as `forward_pipelined_avx2_fma`, with the two
    /// triangles interleaved (two independent dependency chains).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn forward_pair_avx2_fma(&self, x0: &mut [f64], x1: &mut [f64], s0: usize, s1: usize) {
        use std::arch::x86_64::*;
        let n = self.n;
        assert!(x0.len() == n && x1.len() == n);
        let full_end = n - n % ROWS;
        let (xa, xb, sa, sb) = if s0 <= s1 { (x0, x1, s0, s1) } else { (x1, x0, s1, s0) };
        self.forward_pipelined_blocks(xa, sa, sb.min(full_end));
        let (ptr, l) = (&self.ptr, &self.l);
        // the earlier column's range: the later one reads its zeros there
        let range = |i0: usize| {
            let (fb, lo) = self.dot_range(i0, sa);
            (fb, lo, if lo < i0 { i0 - 4 } else { i0 })
        };
        let partial = |i0: usize, xa: &[f64], xb: &[f64]| {
            let (fb, lo, last) = range(i0);
            let (mut aa, mut ab) = ([_mm256_setzero_pd(); 4], [_mm256_setzero_pd(); 4]);
            let rows = [ptr[i0] - fb, ptr[i0 + 1] - fb, ptr[i0 + 2] - fb, ptr[i0 + 3] - fb];
            let mut t = lo;
            while t < last {
                let (ya, yb) = (_mm256_loadu_pd(xa.as_ptr().add(t)), _mm256_loadu_pd(xb.as_ptr().add(t)));
                for r in 0..4 {
                    let lr = _mm256_loadu_pd(l.as_ptr().add(rows[r] + t));
                    aa[r] = _mm256_fmadd_pd(lr, ya, aa[r]);
                    ab[r] = _mm256_fmadd_pd(lr, yb, ab[r]);
                }
                t += 4;
            }
            (aa, ab)
        };
        let mut i0 = sb;
        let (mut aa, mut ab) = if i0 < full_end {
            partial(i0, xa, xb)
        } else {
            ([_mm256_setzero_pd(); 4], [_mm256_setzero_pd(); 4])
        };
        let (mut pa, mut pb) = (_mm256_setzero_pd(), _mm256_setzero_pd());
        while i0 < full_end {
            let (fb, _, last) = range(i0);
            assert!(ptr[i0 + ROWS] <= l.len());
            if last < i0 {
                let (ya, yb) = if i0 > sb {
                    (pa, pb)
                } else {
                    (
                        _mm256_loadu_pd(xa.as_ptr().add(last)),
                        _mm256_loadu_pd(xb.as_ptr().add(last)),
                    )
                };
                for r in 0..4 {
                    let lr = _mm256_loadu_pd(l.as_ptr().add(ptr[i0 + r] - fb + last));
                    aa[r] = _mm256_fmadd_pd(lr, ya, aa[r]);
                    ab[r] = _mm256_fmadd_pd(lr, yb, ab[r]);
                }
            }
            let da = [hsum(aa[0]), hsum(aa[1]), hsum(aa[2]), hsum(aa[3])];
            let db = [hsum(ab[0]), hsum(ab[1]), hsum(ab[2]), hsum(ab[3])];
            if i0 + ROWS < full_end {
                (aa, ab) = partial(i0 + ROWS, xa, xb);
            }
            let e = |r: usize, q: usize| *l.get_unchecked(ptr[i0 + r] + i0 - fb + q);
            let d = |r: usize| *self.inv_diag.get_unchecked(i0 + r);
            let a0 = (xa[i0] - da[0]) * d(0);
            let b0 = (xb[i0] - db[0]) * d(0);
            let a1 = ((xa[i0 + 1] - da[1]) - e(1, 0) * a0) * d(1);
            let b1 = ((xb[i0 + 1] - db[1]) - e(1, 0) * b0) * d(1);
            let a2 = (((xa[i0 + 2] - da[2]) - e(2, 0) * a0) - e(2, 1) * a1) * d(2);
            let b2 = (((xb[i0 + 2] - db[2]) - e(2, 0) * b0) - e(2, 1) * b1) * d(2);
            let a3 = ((((xa[i0 + 3] - da[3]) - e(3, 0) * a0) - e(3, 1) * a1) - e(3, 2) * a2) * d(3);
            let b3 = ((((xb[i0 + 3] - db[3]) - e(3, 0) * b0) - e(3, 1) * b1) - e(3, 2) * b2) * d(3);
            pa = _mm256_set_pd(a3, a2, a1, a0);
            pb = _mm256_set_pd(b3, b2, b1, b0);
            _mm256_storeu_pd(xa.as_mut_ptr().add(i0), pa);
            _mm256_storeu_pd(xb.as_mut_ptr().add(i0), pb);
            i0 += ROWS;
        }
        if full_end < n {
            if sa <= full_end {
                self.forward_block::<true>(xa, full_end, sa);
            }
            if sb <= full_end {
                self.forward_block::<true>(xb, full_end, sb);
            }
        }
    }

    #[inline(always)]
    fn backward_column(&self, x: &mut [f64]) {
        for blk in (0..self.n.div_ceil(ROWS)).rev() {
            self.backward_block(x, blk);
        }
    }

    /// Block `blk` (rows 4 blk..) of the backward pass: its triangle, then its rows'
    /// entries left of it applied to the earlier rows.
    #[inline(always)]
    fn backward_block(&self, x: &mut [f64], blk: usize) {
        let n = self.n;
        let (first, ptr, l) = (&self.first, &self.ptr, &self.l);
        {
            let i0 = blk * ROWS;
            let i1 = (i0 + ROWS).min(n);
            let fb = first[i0] as usize;
            // the block's triangle, last row first, on registers (no store-to-load
            // chain through x; the same operations in the same order)
            let mut xs = [0.0f64; ROWS];
            xs[..i1 - i0].copy_from_slice(&x[i0..i1]);
            for i in (i0..i1).rev() {
                let xi = xs[i - i0] * self.inv_diag[i];
                xs[i - i0] = xi;
                let row = &l[ptr[i] + i0 - fb..ptr[i + 1] - 1];
                for (q, &lv) in row.iter().enumerate() {
                    xs[q] -= lv * xi;
                }
            }
            x[i0..i1].copy_from_slice(&xs[..i1 - i0]);
            // then its rows' entries left of it, as one four-column axpy
            let (a, b) = (fb, i0);
            if b == a {
                return;
            }
            if i1 - i0 == ROWS {
                let w = ptr[i0 + 1] - ptr[i0];
                let base = ptr[i0];
                let m = b - a;
                let rows = [
                    &l[base..base + m],
                    &l[base + w..base + w + m],
                    &l[base + 2 * w + 1..base + 2 * w + 1 + m],
                    &l[base + 3 * w + 3..base + 3 * w + 3 + m],
                ];
                let c = [x[i0], x[i0 + 1], x[i0 + 2], x[i0 + 3]];
                let y = &mut x[a..b];
                for t in 0..m {
                    y[t] -= (rows[0][t] * c[0] + rows[1][t] * c[1]) + (rows[2][t] * c[2] + rows[3][t] * c[3]);
                }
            } else {
                for i in i0..i1 {
                    let xi = x[i];
                    for t in a..b {
                        x[t] -= l[ptr[i] + t - fb] * xi;
                    }
                }
            }
        }
    }
}

/// One off-diagonal block step of the factorization, for 4 rows i0..i0 + 4 against
/// the 4 rows j0..j0 + 4 of an earlier block: with `rows[r]` and `cols[c]` the
/// positions of entry k0 in those rows and m = j0 - k0,
///     L[i, j0 + c] = (A[i, j0 + c] - sum_k L[i, k] L[j0 + c, k]
///                     - sum_{c2 < c} L[i, j0 + c2] L[j0 + c, j0 + c2]) / L[j0 + c, j0 + c],
/// the first sum over k0 <= k < j0 (16 independent dots, 4 rows x 2 columns at a time),
/// the second the block's own triangle, computed for the four rows at once (one vector
/// lane per row) and stored back as one 4-vector per row.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
// The dot kernel is written out here and in `block_dots_avx2_fma` on purpose: shared
// through a helper returning the sums, the factorization is 13 %
// slower (the sums went through memory).
unsafe fn offdiagonal_block_avx2_fma(l: &mut [f64], rows: [usize; 4], cols: [usize; 4], m: usize, inv_d: &[f64]) {
    use std::arch::x86_64::*;
    let base = l.as_mut_ptr();
    let r: [*const f64; 4] = std::array::from_fn(|k| base.add(rows[k]) as *const f64);
    let mut scol = [_mm256_setzero_pd(); 4];
    for half in 0..2 {
        let (c0, c1) = (
            base.add(cols[2 * half]) as *const f64,
            base.add(cols[2 * half + 1]) as *const f64,
        );
        let mut acc = [[_mm256_setzero_pd(); 2]; 4];
        let mut t = 0;
        while t < m {
            let (b0, b1) = (_mm256_loadu_pd(c0.add(t)), _mm256_loadu_pd(c1.add(t)));
            for k in 0..4 {
                let a = _mm256_loadu_pd(r[k].add(t));
                acc[k][0] = _mm256_fmadd_pd(a, b0, acc[k][0]);
                acc[k][1] = _mm256_fmadd_pd(a, b1, acc[k][1]);
            }
            t += 4;
        }
        // per row [sum for column 2h, sum for column 2h + 1], then as columns over rows
        let p: [__m128d; 4] = std::array::from_fn(|k| {
            let h = _mm256_hadd_pd(acc[k][0], acc[k][1]);
            _mm_add_pd(_mm256_castpd256_pd128(h), _mm256_extractf128_pd(h, 1))
        });
        scol[2 * half] = _mm256_set_m128d(_mm_unpacklo_pd(p[2], p[3]), _mm_unpacklo_pd(p[0], p[1]));
        scol[2 * half + 1] = _mm256_set_m128d(_mm_unpackhi_pd(p[2], p[3]), _mm_unpackhi_pd(p[0], p[1]));
    }
    // A's (partly updated) entries at columns j0..j0 + 4, as columns
    let out: [*mut f64; 4] = std::array::from_fn(|k| base.add(rows[k] + m));
    let a = transpose4([
        _mm256_loadu_pd(out[0]),
        _mm256_loadu_pd(out[1]),
        _mm256_loadu_pd(out[2]),
        _mm256_loadu_pd(out[3]),
    ]);
    // the earlier block's triangle: t[c][c2] = L[j0 + c, j0 + c2]
    let t = |c: usize, c2: usize| _mm256_broadcast_sd(&*base.add(cols[c] + m + c2));
    let d = |c: usize| _mm256_broadcast_sd(&inv_d[c]);
    let o0 = _mm256_mul_pd(_mm256_sub_pd(a[0], scol[0]), d(0));
    let o1 = _mm256_mul_pd(_mm256_fnmadd_pd(o0, t(1, 0), _mm256_sub_pd(a[1], scol[1])), d(1));
    let o2 = _mm256_mul_pd(
        _mm256_fnmadd_pd(o1, t(2, 1), _mm256_fnmadd_pd(o0, t(2, 0), _mm256_sub_pd(a[2], scol[2]))),
        d(2),
    );
    let o3 = _mm256_mul_pd(
        _mm256_fnmadd_pd(
            o2,
            t(3, 2),
            _mm256_fnmadd_pd(o1, t(3, 1), _mm256_fnmadd_pd(o0, t(3, 0), _mm256_sub_pd(a[3], scol[3]))),
        ),
        d(3),
    );
    let w = transpose4([o0, o1, o2, o3]);
    for k in 0..4 {
        _mm256_storeu_pd(out[k], w[k]);
    }
}

/// 4 x 4 transpose of four AVX vectors (rows to columns).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn transpose4(v: [std::arch::x86_64::__m256d; 4]) -> [std::arch::x86_64::__m256d; 4] {
    use std::arch::x86_64::*;
    let t0 = _mm256_unpacklo_pd(v[0], v[1]);
    let t1 = _mm256_unpackhi_pd(v[0], v[1]);
    let t2 = _mm256_unpacklo_pd(v[2], v[3]);
    let t3 = _mm256_unpackhi_pd(v[2], v[3]);
    [
        _mm256_permute2f128_pd(t0, t2, 0x20),
        _mm256_permute2f128_pd(t1, t3, 0x20),
        _mm256_permute2f128_pd(t0, t2, 0x31),
        _mm256_permute2f128_pd(t1, t3, 0x31),
    ]
}

/// The 4 x 4 dot products of rows l[rows[r]..][..m] with l[cols[c]..][..m], m a
/// multiple of 4 (the envelope's firsts and the blocks are aligned to 4). `full`: all
/// four rows and columns are distinct and real (otherwise some repeat the last one and
/// their sums are not used).
#[inline(always)]
fn block_dots<const SIMD: bool>(l: &[f64], rows: [usize; 4], cols: [usize; 4], m: usize, full: bool) -> [[f64; 4]; 4] {
    debug_assert_eq!(m % 4, 0);
    for &p in rows.iter().chain(cols.iter()) {
        assert!(p + m <= l.len());
    }
    #[cfg(target_arch = "x86_64")]
    if SIMD && full {
        // SAFETY: as in `dot4`; every slice was checked to lie inside `l`
        return unsafe { block_dots_avx2_fma(l, rows, cols, m) };
    }
    let _ = full;
    let mut s = [[0.0; 4]; 4];
    for r in 0..4 {
        for c in 0..4 {
            s[r][c] = crate::solvers::linalg::kernels::dot(&l[rows[r]..rows[r] + m], &l[cols[c]..cols[c] + m]);
        }
    }
    s
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn block_dots_avx2_fma(l: &[f64], rows: [usize; 4], cols: [usize; 4], m: usize) -> [[f64; 4]; 4] {
    use std::arch::x86_64::*;
    let base = l.as_ptr();
    let r: [*const f64; 4] = std::array::from_fn(|k| base.add(rows[k]));
    let mut s = [[0.0f64; 4]; 4];
    // two passes of 4 rows x 2 columns: 8 accumulators, 6 loads per 8 FMAs
    for half in 0..2 {
        let (c0, c1) = (base.add(cols[2 * half]), base.add(cols[2 * half + 1]));
        let mut acc = [[_mm256_setzero_pd(); 2]; 4];
        let mut t = 0;
        while t < m {
            let (b0, b1) = (_mm256_loadu_pd(c0.add(t)), _mm256_loadu_pd(c1.add(t)));
            for k in 0..4 {
                let a = _mm256_loadu_pd(r[k].add(t));
                acc[k][0] = _mm256_fmadd_pd(a, b0, acc[k][0]);
                acc[k][1] = _mm256_fmadd_pd(a, b1, acc[k][1]);
            }
            t += 4;
        }
        for k in 0..4 {
            // [x0 + x1, y0 + y1, x2 + x3, y2 + y3] -> [sum x, sum y]
            let h = _mm256_hadd_pd(acc[k][0], acc[k][1]);
            let p = _mm_add_pd(_mm256_castpd256_pd128(h), _mm256_extractf128_pd(h, 1));
            s[k][2 * half] = _mm_cvtsd_f64(p);
            s[k][2 * half + 1] = _mm_cvtsd_f64(_mm_unpackhi_pd(p, p));
        }
    }
    s
}

/// Four dot products of the rows `a` with the same vector `b` (all of b's length),
/// with four partial sums each (the grouping of `kernels::dot`). With SIMD
/// (only inside the AVX2/FMA builds) each row's partial sums are one vector register.
#[inline(always)]
fn dot4<const SIMD: bool>(a: [&[f64]; 4], b: &[f64]) -> [f64; 4] {
    let m = b.len();
    let (a0, a1, a2, a3) = (&a[0][..m], &a[1][..m], &a[2][..m], &a[3][..m]);
    #[cfg(target_arch = "x86_64")]
    if SIMD {
        // SAFETY: SIMD is true only in the functions compiled for AVX2 and FMA, which
        // run after the CPU check; every load is within the first m entries
        return unsafe { dot4_avx2_fma(a0, a1, a2, a3, b) };
    }
    let mut acc = [[0.0f64; 4]; 4];
    let cb = b.chunks_exact(4);
    let tail = cb.remainder();
    for ((((x0, x1), x2), x3), y) in a0
        .chunks_exact(4)
        .zip(a1.chunks_exact(4))
        .zip(a2.chunks_exact(4))
        .zip(a3.chunks_exact(4))
        .zip(cb)
    {
        for u in 0..4 {
            acc[0][u] += x0[u] * y[u];
            acc[1][u] += x1[u] * y[u];
            acc[2][u] += x2[u] * y[u];
            acc[3][u] += x3[u] * y[u];
        }
    }
    let mut s = [0.0; 4];
    for r in 0..4 {
        s[r] = (acc[r][0] + acc[r][2]) + (acc[r][1] + acc[r][3]);
    }
    let full = m - tail.len();
    for (q, &y) in tail.iter().enumerate() {
        s[0] += a0[full + q] * y;
        s[1] += a1[full + q] * y;
        s[2] += a2[full + q] * y;
        s[3] += a3[full + q] * y;
    }
    s
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn dot4_avx2_fma(a0: &[f64], a1: &[f64], a2: &[f64], a3: &[f64], b: &[f64]) -> [f64; 4] {
    use std::arch::x86_64::*;
    let m = b.len();
    debug_assert!(a0.len() >= m && a1.len() >= m && a2.len() >= m && a3.len() >= m);
    let full = m - m % 4;
    let (p0, p1, p2, p3, pb) = (a0.as_ptr(), a1.as_ptr(), a2.as_ptr(), a3.as_ptr(), b.as_ptr());
    let (mut s0, mut s1, mut s2, mut s3) = (
        _mm256_setzero_pd(),
        _mm256_setzero_pd(),
        _mm256_setzero_pd(),
        _mm256_setzero_pd(),
    );
    let mut t = 0;
    while t < full {
        let y = _mm256_loadu_pd(pb.add(t));
        s0 = _mm256_fmadd_pd(_mm256_loadu_pd(p0.add(t)), y, s0);
        s1 = _mm256_fmadd_pd(_mm256_loadu_pd(p1.add(t)), y, s1);
        s2 = _mm256_fmadd_pd(_mm256_loadu_pd(p2.add(t)), y, s2);
        s3 = _mm256_fmadd_pd(_mm256_loadu_pd(p3.add(t)), y, s3);
        t += 4;
    }
    let mut s = [hsum(s0), hsum(s1), hsum(s2), hsum(s3)];
    for q in full..m {
        let y = *pb.add(q);
        s[0] += *p0.add(q) * y;
        s[1] += *p1.add(q) * y;
        s[2] += *p2.add(q) * y;
        s[3] += *p3.add(q) * y;
    }
    s
}

/// A vector's lanes summed as (0 + 2) + (1 + 3), the portable `dot4`'s order.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn hsum(v: std::arch::x86_64::__m256d) -> f64 {
    use std::arch::x86_64::*;
    let p = _mm_add_pd(_mm256_castpd256_pd128(v), _mm256_extractf128_pd(v, 1));
    _mm_cvtsd_f64(_mm_add_sd(p, _mm_unpackhi_pd(p, p)))
}

impl Factor for ProfileCholesky {
    fn factorize(&mut self, _pattern: &Pattern, values: &[f64]) -> Result<(), usize> {
        ProfileCholesky::factorize(self, values)
    }
    fn forward(&mut self, x: &mut [f64], k: usize, start: Option<&[usize]>) {
        ProfileCholesky::forward(self, x, k, start)
    }
    fn backward(&mut self, x: &mut [f64], k: usize) {
        ProfileCholesky::backward(self, x, k)
    }
    fn solve(&mut self, rhs: &mut [f64], k: usize) {
        self.solve_in_place(rhs, k)
    }
    fn permuted(&self, i: usize) -> usize {
        ProfileCholesky::permuted(self, i)
    }
    fn pass_start(&self, p: usize) -> usize {
        ProfileCholesky::pass_start(self, p)
    }
    fn permute(&self, b: &[f64], xp: &mut [f64]) {
        ProfileCholesky::to_permuted(self, b, xp)
    }
    fn unpermute(&self, xp: &[f64], b: &mut [f64]) {
        ProfileCholesky::from_permuted(self, xp, b)
    }
    fn nnz(&self) -> usize {
        ProfileCholesky::nnz(self)
    }

    fn clone_box(&self) -> crate::error::Result<Box<dyn Factor + Send>> {
        let what = "a copy of the factor";
        Ok(Box::new(ProfileCholesky {
            n: self.n,
            fwd: self.fwd.clone(),
            inv: self.inv.clone(),
            first: self.first.clone(),
            ptr: crate::memory::copy(what, &self.ptr)?,
            a_to_l: crate::memory::copy(what, &self.a_to_l)?,
            l: self.l.clone(),
            inv_diag: self.inv_diag.clone(),
            x: crate::memory::zeroed(what, self.x.len())?,
            avx2_fma: self.avx2_fma,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solvers::linalg::faer_llt::FaerLlt;
    use crate::solvers::linalg::test_systems::grid_system;

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// A band ordering of the grid: nodes row by row (y, then x), 2 unknowns each.
    fn band_order(nx: usize, ny: usize) -> Vec<usize> {
        (0..ny)
            .flat_map(|y| (0..nx).flat_map(move |x| [2 * (y * nx + x), 2 * (y * nx + x) + 1]))
            .collect()
    }

    #[test]
    fn envelope_factor_equals_a_dense_cholesky_of_the_permuted_matrix() {
        // independent reference: a textbook dense Cholesky of P A P^T
        let (p, v) = grid_system(5, 9, 2, 3);
        let n = p.n;
        let fwd = band_order(5, 9);
        let mut pc = ProfileCholesky::new(&p, &fwd, 1);
        // the portable build first, then the vector build (if this CPU has it)
        let mut portable = pc.clone();
        portable.avx2_fma = false;
        portable.factorize(&v).unwrap();
        pc.factorize(&v).unwrap();
        let inv = inverse(&fwd);
        let mut a = vec![vec![0.0; n]; n];
        for c in 0..n {
            for k in p.col_ptr[c]..p.col_ptr[c + 1] {
                let (i, j) = (inv[p.row_idx[k]] as usize, inv[c] as usize);
                a[i][j] = v[k];
                a[j][i] = v[k];
            }
        }
        let mut worst = 0.0f64;
        for j in 0..n {
            let d = (a[j][j] - (0..j).map(|k| a[j][k] * a[j][k]).sum::<f64>()).sqrt();
            a[j][j] = d;
            for i in j + 1..n {
                a[i][j] = (a[i][j] - (0..j).map(|k| a[i][k] * a[j][k]).sum::<f64>()) / d;
            }
            for i in j..n {
                worst = worst.max((a[i][j] - pc.entry(i, j)).abs() / a[j][j]);
                worst = worst.max((a[i][j] - portable.entry(i, j)).abs() / a[j][j]);
            }
        }
        assert!(worst < 1e-13, "factor differs by {worst:e}");
        // and the dense factor's fill lies inside the envelope (the theorem the storage relies on)
        for (i, row) in a.iter().enumerate() {
            for (j, &aij) in row[..pc.first[i] as usize].iter().enumerate() {
                assert_eq!(aij, 0.0, "fill outside the envelope at ({i}, {j})");
            }
        }
    }

    #[test]
    fn solves_match_faer_and_partial_forward_passes_are_exact() {
        for (nx, ny, reach, seed) in [(6, 20, 2, 1), (7, 13, 3, 2), (3, 5, 1, 4)] {
            let (p, v) = grid_system(nx, ny, reach, seed);
            let n = p.n;
            let fwd = band_order(nx, ny);
            let mut pc = ProfileCholesky::new(&p, &fwd, 4);
            pc.factorize(&v).unwrap();
            let mut faer = FaerLlt::amd(&p);
            Factor::factorize(&mut faer, &p, &v).unwrap();
            let b: Vec<f64> = (0..2 * n).map(|i| ((i * 7 + 3) as f64).sin()).collect();
            let mut x1 = b.clone();
            pc.solve_in_place(&mut x1, 2);
            let mut x2 = b.clone();
            faer.solve(&mut x2, 2);
            let scale = x2.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let diff = x1.iter().zip(&x2).fold(0.0f64, |a, (p, q)| a.max((p - q).abs()));
            assert!(diff < 1e-12 * scale, "solutions differ by {diff:e} (scale {scale:e})");
            // a column zero before row p: the pass started at pass_start(p) equals the full pass
            for p0 in [0, 5, n / 2, n - 1] {
                let mut col = vec![0.0; n];
                for (i, c) in col.iter_mut().enumerate().skip(p0) {
                    *c = ((i + 1) as f64).cos();
                }
                let mut full = col.clone();
                pc.forward(&mut full, 1, None);
                pc.forward(&mut col, 1, Some(&[pc.pass_start(p0)]));
                assert_eq!(full, col);
            }
        }
    }

    #[test]
    fn columns_passed_together_get_the_bits_of_their_own_passes() {
        // the AVX2 build pairs columns (one read of the factor for two); each must be
        // bit-identical to the column's pass alone, whichever of the two starts first
        for (nx, ny, reach, seed) in [(6, 20, 2, 1), (7, 13, 3, 2), (5, 9, 2, 3)] {
            let (p, v) = grid_system(nx, ny, reach, seed);
            let n = p.n;
            let fwd = band_order(nx, ny);
            let mut pc = ProfileCholesky::new(&p, &fwd, 1);
            pc.factorize(&v).unwrap();
            let rows = [n / 3, 0, n - 1, 7, n / 2];
            let starts: Vec<usize> = rows.iter().map(|&r| pc.pass_start(r)).collect();
            let mut x = vec![0.0; n * rows.len()];
            for (c, &r) in rows.iter().enumerate() {
                for i in r..n {
                    x[c * n + i] = ((i * (c + 2) + 1) as f64).sin() * if i % 5 == c { -3.0 } else { 1.0 };
                }
            }
            for k in 1..=rows.len() {
                let mut together = x[..k * n].to_vec();
                pc.forward(&mut together, k, Some(&starts[..k]));
                for c in 0..k {
                    let mut alone = x[c * n..(c + 1) * n].to_vec();
                    pc.forward(&mut alone, 1, Some(&starts[c..c + 1]));
                    assert_eq!(bits(&together[c * n..(c + 1) * n]), bits(&alone), "k = {k}, column {c}");
                    let mut full = x[c * n..(c + 1) * n].to_vec();
                    pc.forward(&mut full, 1, None);
                    assert_eq!(
                        bits(&full),
                        bits(&alone),
                        "column {c}: started pass against the full one"
                    );
                }
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_pipelined_forward_pass_has_the_bits_of_the_plain_one() {
        for (nx, ny, reach, seed) in [(6, 20, 2, 1), (7, 13, 3, 2), (5, 9, 2, 3), (1, 7, 1, 5)] {
            let (p, v) = grid_system(nx, ny, reach, seed);
            let n = p.n;
            let mut pc = ProfileCholesky::new(&p, &band_order(nx, ny), 1);
            if !pc.avx2_fma {
                return; // nothing to compare: both are the portable pass
            }
            pc.factorize(&v).unwrap();
            for r in [0, 3, n / 2, n - 1] {
                let s0 = pc.pass_start(r);
                let x: Vec<f64> = (0..n)
                    .map(|i| if i < r { 0.0 } else { ((3 * i + 1) as f64).cos() })
                    .collect();
                let (mut a, mut b) = (x.clone(), x.clone());
                // SAFETY: the CPU has AVX2 and FMA (checked above)
                unsafe {
                    pc.forward_plain_avx2_fma(&mut a, s0);
                    pc.forward_pipelined_avx2_fma(&mut b, s0);
                }
                assert_eq!(bits(&a), bits(&b), "grid {nx} x {ny}, pass from row {r}");
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_pipelined_backward_pass_has_the_bits_of_the_plain_one() {
        for (nx, ny, reach, seed) in [(6, 20, 2, 1), (7, 13, 3, 2), (5, 9, 2, 3), (1, 7, 1, 5), (1, 2, 1, 6)] {
            let (p, v) = grid_system(nx, ny, reach, seed);
            let n = p.n;
            let mut pc = ProfileCholesky::new(&p, &band_order(nx, ny), 1);
            if !pc.avx2_fma {
                return; // nothing to compare: both are the portable pass
            }
            pc.factorize(&v).unwrap();
            let x: Vec<f64> = (0..n).map(|i| ((5 * i + 2) as f64).sin()).collect();
            let (mut a, mut b) = (x.clone(), x);
            // SAFETY: the CPU has AVX2 and FMA (checked above)
            unsafe {
                pc.backward_plain_avx2_fma(&mut a);
                pc.backward_pipelined_avx2_fma(&mut b);
            }
            assert_eq!(bits(&a), bits(&b), "grid {nx} x {ny}");
        }
    }

    #[test]
    fn a_non_positive_pivot_is_refused_at_its_row() {
        let p = Pattern::chain(10);
        let mut v = vec![0.0; p.nnz()];
        for i in 0..10 {
            v[p.position(i, i)] = if i == 6 { -1.0 } else { 2.0 };
        }
        let fwd: Vec<usize> = (0..10).collect();
        let mut pc = ProfileCholesky::new(&p, &fwd, 1);
        assert_eq!(pc.factorize(&v), Err(6));
    }
}
