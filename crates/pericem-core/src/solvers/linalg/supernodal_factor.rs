//! Numeric supernodal Cholesky factorization A = L L^T into faer's factor layout, on
//! faer's symbolic analysis (ordering, supernodes, patterns), without faer's numeric
//! routine.
//!
//! Why: at the column's size (1,639 unknowns, 110k factor entries, ~7 Mflop per
//! factorization) faer's numeric factorization took ~2-3 ms, an order of magnitude
//! above its flop count at this machine's rate. Part of that is fixed cost per call
//! (it permutes the matrix, P A P^T, into a new sparse matrix on every call, and
//! dispatches dense kernels per supernode); here the map from each entry of A to its
//! place in L is computed once per pattern, and the dense work of each supernode is
//! done by plain loops the compiler vectorizes.
//!
//! Algorithm (right-looking, supernode by supernode, in elimination order):
//! 1. L <- the lower triangle of P A P^T, scattered into the supernodal blocks through
//!    the precomputed map (every other entry zero).
//! 2. For each supernode s (columns [b0, b1), block of m = nc + |pattern| rows): its
//!    block already holds every update from earlier supernodes. Factor the block's
//!    columns in turn (pivot, scale, update the later columns of the block).
//! 3. Subtract its update L_below L_below^T from the blocks of the later supernodes
//!    that own its pattern's columns, through precomputed local row indices.
//!
//! The arithmetic is that of any column Cholesky, in another order than faer's: the
//! factors agree to rounding (unit tests compare them). A pivot that is not positive
//! (or not finite) is reported like faer's, as not positive definite.

use crate::memory;
use crate::solvers::linalg::sparse_cholesky::Pattern;
use crate::solvers::linalg::supernodal_solve::SupernodalSolve;

/// Precomputed maps for one sparsity pattern and one supernodal structure.
#[derive(Clone, Debug)]
pub struct SupernodalFactor {
    /// For each stored entry of A (upper CSC order): its position in the factor values.
    a_to_l: Vec<u32>,
    /// For supernode s, its update targets: groups[group_ptr[s]..group_ptr[s + 1]].
    group_ptr: Vec<u32>,
    groups: Vec<UpdateGroup>,
    /// Local row indices (in the target's block) of pattern rows, per group:
    /// rel[g.rel_start..] for the pattern rows from g.first onwards.
    rel: Vec<u32>,
    /// One column of the update, per target column.
    work: Vec<f64>,
}

/// The pattern columns first..last of a supernode that fall in target supernode t.
#[derive(Clone, Copy, Debug)]
struct UpdateGroup {
    target: u32,
    first: u32,
    last: u32,
    rel_start: u32,
}

impl SupernodalFactor {
    /// The update plan of `st`'s supernodes and the pattern-to-factor map. Panics where
    /// [`SupernodalFactor::try_new`] returns `OutOfMemory`.
    pub fn new(pattern: &Pattern, st: &SupernodalSolve) -> SupernodalFactor {
        Self::try_new(pattern, st).expect("supernodal factor allocation")
    }

    /// [`SupernodalFactor::new`] with the index maps allocated fallibly (`memory.rs`).
    /// Positions in the factor are `u32`: a factor of `u32::MAX` entries or more is an
    /// input error naming the body (it could not be addressed).
    pub fn try_new(pattern: &Pattern, st: &SupernodalSolve) -> crate::error::Result<SupernodalFactor> {
        let len_val = *st.val_ptr.last().unwrap_or(&0);
        if len_val >= u32::MAX as usize {
            return crate::error::input_err(
                "body",
                format!("its factor has {len_val} entries; the supernodal kernels address at most {} (use a coarser spacing or a smaller body)", u32::MAX - 1),
            );
        }
        let ns = st.n_supernodes();
        let rows_of = |s: usize| -> (usize, usize, &[u32]) {
            let (b0, b1) = (st.begin[s] as usize, st.begin[s + 1] as usize);
            (b0, b1, &st.row_idx[st.pat_ptr[s] as usize..st.pat_ptr[s + 1] as usize])
        };
        // local row of permuted row r in supernode t's block
        let local_row = |t: usize, r: usize| -> usize {
            let (b0, b1, pat) = rows_of(t);
            if r < b1 {
                debug_assert!(r >= b0);
                r - b0
            } else {
                (b1 - b0)
                    + pat
                        .binary_search(&(r as u32))
                        .expect("row not in the supernode's pattern")
            }
        };
        let mut a_to_l = memory::with_capacity("the supernodal factor's index map", pattern.nnz())?;
        for c in 0..pattern.n {
            for k in pattern.col_ptr[c]..pattern.col_ptr[c + 1] {
                let r = pattern.row_idx[k];
                let (pr, pc) = (st.inv[r] as usize, st.inv[c] as usize);
                let (row, col) = if pr >= pc { (pr, pc) } else { (pc, pr) };
                let t = st.sn_of[col] as usize;
                let (b0, b1, pat) = rows_of(t);
                let m = (b1 - b0) + pat.len();
                a_to_l.push((st.val_ptr[t] + (col - b0) * m + local_row(t, row)) as u32);
            }
        }
        let mut group_ptr = Vec::with_capacity(ns + 1);
        let mut groups = Vec::new();
        let mut rel = Vec::new();
        let mut max_rows = 0;
        for s in 0..ns {
            group_ptr.push(groups.len() as u32);
            let (_, _, pat) = rows_of(s);
            max_rows = max_rows.max(pat.len());
            let mut b = 0;
            while b < pat.len() {
                let t = st.sn_of[pat[b] as usize] as usize;
                let end_t = st.begin[t + 1];
                let mut e = b;
                while e < pat.len() && pat[e] < end_t {
                    e += 1;
                }
                let rel_start = rel.len() as u32;
                memory::reserve(&mut rel, "the supernodal update map", pat.len() - b)?;
                for &r in &pat[b..] {
                    rel.push(local_row(t, r as usize) as u32);
                }
                groups.push(UpdateGroup {
                    target: t as u32,
                    first: b as u32,
                    last: e as u32,
                    rel_start,
                });
                b = e;
            }
        }
        group_ptr.push(groups.len() as u32);
        Ok(SupernodalFactor {
            a_to_l,
            group_ptr,
            groups,
            rel,
            work: vec![0.0; max_rows],
        })
    }

    /// Factorizes the matrix with upper-triangle `values` (in `pattern`'s order) into
    /// `l` (faer's layout for `st`). Err(column) at the first pivot that is not
    /// positive.
    pub fn factorize(&mut self, st: &SupernodalSolve, values: &[f64], l: &mut [f64]) -> std::result::Result<(), usize> {
        #[cfg(target_arch = "x86_64")]
        if st.avx2_fma {
            // SAFETY: the CPU was checked for AVX2 and FMA when `st` was built
            return unsafe { self.factorize_avx2_fma(st, values, l) };
        }
        self.factorize_generic(st, values, l)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn factorize_avx2_fma(
        &mut self,
        st: &SupernodalSolve,
        values: &[f64],
        l: &mut [f64],
    ) -> std::result::Result<(), usize> {
        self.factorize_generic(st, values, l)
    }

    #[inline(always)]
    fn factorize_generic(
        &mut self,
        st: &SupernodalSolve,
        values: &[f64],
        l: &mut [f64],
    ) -> std::result::Result<(), usize> {
        assert_eq!(values.len(), self.a_to_l.len());
        l.iter_mut().for_each(|v| *v = 0.0);
        for (&p, &v) in self.a_to_l.iter().zip(values.iter()) {
            l[p as usize] += v;
        }
        let ns = st.n_supernodes();
        for s in 0..ns {
            let (b0, b1) = (st.begin[s] as usize, st.begin[s + 1] as usize);
            let nc = b1 - b0;
            let mb = (st.pat_ptr[s + 1] - st.pat_ptr[s]) as usize;
            let m = nc + mb;
            let v0 = st.val_ptr[s];
            // (2) the block's own columns
            {
                let block = &mut l[v0..v0 + m * nc];
                for j in 0..nc {
                    let d = block[j * m + j];
                    if !(d > 0.0) || !d.is_finite() {
                        return Err(b0 + j);
                    }
                    let ljj = d.sqrt();
                    let inv = 1.0 / ljj;
                    block[j * m + j] = ljj;
                    block[j * m + j + 1..(j + 1) * m].iter_mut().for_each(|v| *v *= inv);
                    let (done, rest) = block.split_at_mut((j + 1) * m);
                    let cj = &done[j * m..];
                    for k in j + 1..nc {
                        let lkj = cj[k];
                        if lkj != 0.0 {
                            let ck = &mut rest[(k - j - 1) * m..(k - j) * m];
                            for (v, &a) in ck[k..].iter_mut().zip(cj[k..].iter()) {
                                *v -= a * lkj;
                            }
                        }
                    }
                }
            }
            // (3) L_below L_below^T into the later supernodes
            if mb == 0 {
                continue;
            }
            let (head, tail) = l.split_at_mut(v0 + m * nc);
            let block = &head[v0..];
            for g in &self.groups[self.group_ptr[s] as usize..self.group_ptr[s + 1] as usize] {
                let t = g.target as usize;
                let (tb0, tb1) = (st.begin[t] as usize, st.begin[t + 1] as usize);
                let tm = (tb1 - tb0) + (st.pat_ptr[t + 1] - st.pat_ptr[t]) as usize;
                let tv0 = st.val_ptr[t] - (v0 + m * nc);
                let rel = &self.rel[g.rel_start as usize..];
                let pat = &st.row_idx[st.pat_ptr[s] as usize..st.pat_ptr[s + 1] as usize];
                for b in g.first as usize..g.last as usize {
                    // column pat[b] of the update, rows pat[b..]: sum_k L[a,k] L[b,k]
                    let len = mb - b;
                    let w = &mut self.work[..len];
                    w.iter_mut().for_each(|v| *v = 0.0);
                    // four block columns per sweep: one load and store of w per four
                    // products
                    let mut k = 0;
                    while k + 4 <= nc {
                        let c0 = &block[k * m + nc + b..(k + 1) * m];
                        let c1 = &block[(k + 1) * m + nc + b..(k + 2) * m];
                        let c2 = &block[(k + 2) * m + nc + b..(k + 3) * m];
                        let c3 = &block[(k + 3) * m + nc + b..(k + 4) * m];
                        let (l0, l1, l2, l3) = (c0[0], c1[0], c2[0], c3[0]);
                        for a in 0..len {
                            w[a] += (c0[a] * l0 + c1[a] * l1) + (c2[a] * l2 + c3[a] * l3);
                        }
                        k += 4;
                    }
                    while k < nc {
                        let ck = &block[k * m + nc + b..(k + 1) * m];
                        let lbk = ck[0];
                        for (v, &a) in w.iter_mut().zip(ck.iter()) {
                            *v += a * lbk;
                        }
                        k += 1;
                    }
                    let col = (pat[b] as usize - tb0) * tm;
                    let target = &mut tail[tv0 + col..tv0 + col + tm];
                    for (&r, &v) in rel[b - g.first as usize..].iter().zip(w.iter()) {
                        target[r as usize] -= v;
                    }
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::solvers::linalg::sparse_cholesky::SparseCholesky;

    #[test]
    fn own_factor_equals_faers_to_round_off_and_reports_a_non_positive_pivot() {
        for (nx, ny, reach) in [(9, 40, 2), (5, 7, 1), (1, 30, 3), (17, 30, 2)] {
            let (p, v) = crate::solvers::linalg::test_systems::grid_system(nx, ny, reach, 11 + ny as u64);
            let mut own = SparseCholesky::new(p.clone(), true).unwrap();
            let mut reference = SparseCholesky::new(p.clone(), true).unwrap();
            reference.use_faer_factorization(true);
            assert!(own.uses_own_factorization() && !reference.uses_own_factorization());
            own.factorize(&v).unwrap();
            reference.factorize(&v).unwrap();
            let (a, b) = (own.factor_values(), reference.factor_values());
            // the significant entries: every block's lower part (faer leaves what it
            // likes above the diagonal of a diagonal block)
            let st = own.own_solve_structure().unwrap();
            let mut lower = vec![false; a.len()];
            for s in 0..st.n_supernodes() {
                let (b0, b1) = (st.begin[s] as usize, st.begin[s + 1] as usize);
                let m = (b1 - b0) + (st.pat_ptr[s + 1] - st.pat_ptr[s]) as usize;
                for j in 0..b1 - b0 {
                    for i in j..m {
                        lower[st.val_ptr[s] + j * m + i] = true;
                    }
                }
            }
            assert!(lower.iter().filter(|&&x| x).count() > a.len() / 2);
            let scale = b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let diff = (0..a.len())
                .filter(|&k| lower[k])
                .fold(0.0f64, |m, k| m.max((a[k] - b[k]).abs()));
            assert!(
                diff <= 1e-13 * scale,
                "{nx}x{ny}: factors differ by {diff} (scale {scale})"
            );
            // an indefinite matrix: the same refusal as faer's
            let mut bad = v.clone();
            let d = p.position(p.n / 2, p.n / 2);
            bad[d] = -bad[d];
            assert!(own.factorize(&bad).is_err() && reference.factorize(&bad).is_err());
            assert!(!own.is_factorized());
        }
    }
}
