//! Low-rank corrections of a sparse Cholesky factorization (Sherman-Morrison-Woodbury).
//!
//! After a factorization K = L L^T (in the factor's permuted order), a few bonds break
//! (and a few points detach). The new matrix is K + U D U^T with U sparse (each column
//! has at most 4 nonzeros: a bond's direction on its two points, or one unknown) and D
//! diagonal (signed). With V = L^-1 U,
//!
//! ```text
//! K + U D U^T = L (I + V D V^T) L^T,
//! (K + U D U^T)^-1 b = L^-T (y - V S^-1 V^T y),   y = L^-1 b,   S = D^-1 + V^T V,
//! ```
//!
//! so one application costs the two triangular passes, with r dots and r axpys between
//! them and one r x r solve. A column of V costs one forward pass only, and the envelope
//! factor's pass starts at the row block of its first nonzero: every row before it
//! stays exactly zero (`Factor::pass_start`), so the dots and axpys start there too
//! (faer's passes cover every row, and the dots start at the first nonzero). (The form
//! Z = K^-1 U would pay a forward and a backward pass over the whole
//! factor per column: with the column's band ordering along its length, about four
//! times the work.) Newton uses it as the PCG preconditioner between factorizations:
//! it is exact for the bonds broken since the factorization (at their state when
//! broken), and only the smooth drift of the other bonds' tangents is left for PCG.
//!
//! S is symmetric but may be indefinite (D has both signs), so it is factorized by LU
//! with partial pivoting. A (near-)singular S or a full rank budget makes it refuse; the
//! caller then refactorizes.

use crate::solvers::linalg::kernels::dot;
use crate::solvers::linalg::sparse_cholesky::SparseCholesky;

/// One column of U with its sigma, as `push_many` takes it: up to four (row, value)
/// entries, how many of them are used, and sigma.
pub type UpdateColumn = ([(usize, f64); 4], usize, f64);

#[derive(Clone)]
pub struct LowRankUpdate {
    n: usize,
    max_rank: usize,
    rank: usize,
    sigma: Vec<f64>,
    /// V = L^-1 P U, column-major n x (max_rank + 1) in the factor's order (the spare
    /// column carries a right-hand side through the columns' forward pass).
    v: Vec<f64>,
    /// First row of column k that can be nonzero: the `pass_start` of its first nonzero.
    start: Vec<usize>,
    /// S (row-major max_rank x max_rank, leading r x r used) and its LU.
    s: Vec<f64>,
    lu: Vec<f64>,
    piv: Vec<usize>,
    /// The rank whose LU `lu` holds (valid when it equals `rank`; 0: none).
    lu_rank: usize,
    /// Row permutation scratch of `extend_lu`.
    perm: Vec<usize>,
    /// Set when a column could not be added (budget) or S is singular.
    exhausted: bool,
    t: Vec<f64>,
    /// A right-hand side in the factor's order.
    w: Vec<f64>,
}

impl LowRankUpdate {
    /// Room for `max_rank` columns on `n` unknowns. Panics where
    /// [`LowRankUpdate::try_new`] returns `OutOfMemory`.
    pub fn new(n: usize, max_rank: usize) -> LowRankUpdate {
        Self::try_new(n, max_rank).expect("Woodbury column allocation")
    }

    /// [`LowRankUpdate::new`] with V (n x (max_rank + 1) values, the largest array)
    /// allocated fallibly (`memory.rs`); the rank-sized arrays are small.
    pub fn try_new(n: usize, max_rank: usize) -> crate::error::Result<LowRankUpdate> {
        let what = "the Woodbury columns V";
        let v = crate::memory::filled(
            what,
            crate::memory::checked_len(what, n, max_rank.saturating_add(1))?,
            0.0,
        )?;
        Ok(LowRankUpdate {
            n,
            max_rank,
            rank: 0,
            sigma: Vec::with_capacity(max_rank),
            v,
            start: vec![0; max_rank + 1],
            s: vec![0.0; max_rank * max_rank],
            lu: vec![0.0; max_rank * max_rank],
            piv: vec![0; max_rank],
            lu_rank: 0,
            perm: Vec::with_capacity(max_rank),
            exhausted: false,
            t: vec![0.0; max_rank],
            w: crate::memory::filled("the Woodbury work vector", n, 0.0)?,
        })
    }

    pub fn rank(&self) -> usize {
        self.rank
    }

    /// A copy holding the same correction (a checkpoint's): the `rank` columns of V in
    /// use are copied, the rest of V and the work vectors are zeroed work space.
    pub fn try_clone(&self) -> crate::error::Result<LowRankUpdate> {
        let what = "a copy of the Woodbury columns V";
        let mut v = crate::memory::zeroed(what, self.v.len())?;
        v[..self.rank * self.n].copy_from_slice(&self.v[..self.rank * self.n]);
        Ok(LowRankUpdate {
            n: self.n,
            max_rank: self.max_rank,
            rank: self.rank,
            sigma: self.sigma.clone(),
            v,
            start: self.start.clone(),
            s: self.s.clone(),
            lu: self.lu.clone(),
            piv: self.piv.clone(),
            lu_rank: self.lu_rank,
            perm: self.perm.clone(),
            exhausted: self.exhausted,
            t: self.t.clone(),
            w: crate::memory::zeroed(what, self.w.len())?,
        })
    }

    /// Whether a column could not be added (budget) or S is singular since the last
    /// `clear`: the correction is unusable until then.
    pub fn is_exhausted(&self) -> bool {
        self.exhausted
    }

    /// Forget every correction (after a fresh factorization).
    pub fn clear(&mut self) {
        self.rank = 0;
        self.sigma.clear();
        self.lu_rank = 0;
        self.exhausted = false;
    }

    /// Adds sigma u u^T, u given by up to 4 (index, value) pairs. Needs the factorization
    /// of K (the matrix the corrections refer to). Returns false when the budget is full.
    pub fn push(&mut self, solver: &mut SparseCholesky, entries: &[(usize, f64)], sigma: f64) -> bool {
        if entries.len() > 4 {
            self.exhausted = true;
            return false;
        }
        let mut col = [(0usize, 0.0); 4];
        col[..entries.len()].copy_from_slice(entries);
        self.push_many(solver, &[(col, entries.len(), sigma)])
    }

    /// Adds several columns (entries, number of entries used, sigma) at once: their
    /// V columns come from one multi-column forward pass. Columns with sigma = 0 are
    /// skipped. Returns false (and adds nothing) when they exceed the budget.
    pub fn push_many(&mut self, solver: &mut SparseCholesky, new: &[UpdateColumn]) -> bool {
        self.push_many_solving(solver, new, None)
    }

    /// As `push_many`; with `rhs`, also b <- (K + U D U^T)^-1 b with every column,
    /// the new ones included, its forward pass shared with theirs. On false, `rhs` is
    /// untouched.
    pub fn push_many_solving(
        &mut self,
        solver: &mut SparseCholesky,
        new: &[UpdateColumn],
        rhs: Option<&mut [f64]>,
    ) -> bool {
        let m = new.iter().filter(|c| c.2 != 0.0 && c.1 > 0).count();
        if self.rank + m > self.max_rank {
            self.exhausted = true;
            return false;
        }
        if m == 0 {
            return match rhs {
                Some(b) => self.apply(solver, b),
                None => true,
            };
        }
        let (n, k0) = (self.n, self.rank);
        let mut k = k0;
        {
            for &(entries, len, sigma) in new {
                if sigma == 0.0 || len == 0 {
                    continue;
                }
                let vk = &mut self.v[k * n..(k + 1) * n];
                vk.iter_mut().for_each(|v| *v = 0.0);
                let mut lo = n;
                for &(i, val) in &entries[..len] {
                    let p = solver.permuted(i);
                    vk[p] += val;
                    lo = lo.min(p);
                }
                self.start[k] = solver.pass_start(lo);
                self.sigma.push(sigma);
                k += 1;
            }
        }
        let with_rhs = rhs.is_some();
        if let Some(b) = rhs.as_deref() {
            solver.to_permuted(b, &mut self.v[(k0 + m) * n..(k0 + m + 1) * n]);
            self.start[k0 + m] = 0;
        }
        let cols = m + with_rhs as usize;
        solver.forward_permuted(
            &mut self.v[k0 * n..(k0 + cols) * n],
            cols,
            Some(&self.start[k0..k0 + cols]),
        );
        self.fill_s(k0, m);
        self.rank += m;
        if let Some(b) = rhs {
            let mut w = std::mem::take(&mut self.w);
            w.copy_from_slice(&self.v[(k0 + m) * n..(k0 + m + 1) * n]);
            let ok = self.finish(solver, &mut w, b);
            self.w = w;
            return ok;
        }
        true
    }

    /// S rows/columns k0..k0 + m: v_j . v_k for j <= k (symmetric), from the later start
    /// of the two, plus 1/sigma on the diagonal. A bond's two columns share their
    /// entries' rows, hence their start: such twins are taken together (`dots`), each
    /// product with the arithmetic of `dot`, so S has the bits of the one-by-one loop
    /// (the reference of `twin_columns_give_the_bits_of_one_column_at_a_time`).
    fn fill_s(&mut self, k0: usize, m: usize) {
        let (n, mr) = (self.n, self.max_rank);
        let (v, st, s) = (&self.v, &self.start, &mut self.s);
        let col = |j: usize, lo: usize| &v[j * n + lo..(j + 1) * n];
        fn put(s: &mut [f64], mr: usize, j: usize, k: usize, d: f64) {
            s[j * mr + k] = d;
            s[k * mr + j] = d;
        }
        macro_rules! set {
            ($j:expr, $k:expr, $d:expr) => {
                put(s, mr, $j, $k, $d)
            };
        }
        let mut k = k0;
        while k < k0 + m {
            if k + 1 < k0 + m && st[k + 1] == st[k] {
                let mut j = 0;
                while j < k {
                    let lo = st[j].max(st[k]);
                    if j + 1 < k && st[j + 1] == st[j] {
                        let d = dots::<2, 2>([col(j, lo), col(j + 1, lo)], [col(k, lo), col(k + 1, lo)]);
                        set!(j, k, d[0][0]);
                        set!(j, k + 1, d[0][1]);
                        set!(j + 1, k, d[1][0]);
                        set!(j + 1, k + 1, d[1][1]);
                        j += 2;
                    } else {
                        let d = dots::<1, 2>([col(j, lo)], [col(k, lo), col(k + 1, lo)]);
                        set!(j, k, d[0][0]);
                        set!(j, k + 1, d[0][1]);
                        j += 1;
                    }
                }
                let lo = st[k];
                let d = dots::<2, 2>([col(k, lo), col(k + 1, lo)], [col(k, lo), col(k + 1, lo)]);
                set!(k, k, d[0][0]);
                set!(k, k + 1, d[0][1]);
                set!(k + 1, k + 1, d[1][1]);
                s[k * mr + k] += 1.0 / self.sigma[k];
                s[(k + 1) * mr + k + 1] += 1.0 / self.sigma[k + 1];
                k += 2;
            } else {
                for j in 0..=k {
                    let lo = st[j].max(st[k]);
                    set!(j, k, dot(col(j, lo), col(k, lo)));
                }
                s[k * mr + k] += 1.0 / self.sigma[k];
                k += 1;
            }
        }
    }

    /// b <- (K + U D U^T)^-1 b. Returns false (b unusable) when S is singular.
    pub fn apply(&mut self, solver: &mut SparseCholesky, b: &mut [f64]) -> bool {
        if self.rank == 0 {
            solver.solve_in_place(b);
            return true;
        }
        let mut w = std::mem::take(&mut self.w);
        solver.to_permuted(b, &mut w);
        solver.forward_permuted(&mut w, 1, None);
        let ok = self.finish(solver, &mut w, b);
        self.w = w;
        ok
    }

    /// From y = L^-1 P b in `w`: the correction, the backward pass, b = P^T (...).
    fn finish(&mut self, solver: &mut SparseCholesky, w: &mut [f64], b: &mut [f64]) -> bool {
        if !self.correct_forward(w) {
            return false;
        }
        solver.backward_permuted(w, 1);
        solver.from_permuted(w, b);
        true
    }

    /// y <- y - V S^-1 V^T y, between the forward and the backward pass.
    fn correct_forward(&mut self, y: &mut [f64]) -> bool {
        let (r, n) = (self.rank, self.n);
        if r == 0 {
            return true;
        }
        if self.lu_rank != r && !self.factor_s() {
            self.exhausted = true;
            return false;
        }
        // twin columns (one start) together, with the bits of one at a time
        {
            let (v, st, t) = (&self.v, &self.start, &mut self.t);
            let col = |j: usize, lo: usize| &v[j * n + lo..(j + 1) * n];
            let mut j = 0;
            while j < r {
                let lo = st[j];
                if j + 1 < r && st[j + 1] == lo {
                    let d = dots::<2, 1>([col(j, lo), col(j + 1, lo)], [&y[lo..]]);
                    t[j] = d[0][0];
                    t[j + 1] = d[1][0];
                    j += 2;
                } else {
                    t[j] = dot(col(j, lo), &y[lo..]);
                    j += 1;
                }
            }
        }
        self.solve_s();
        let (v, st, t) = (&self.v, &self.start, &self.t);
        let col = |j: usize, lo: usize| &v[j * n + lo..(j + 1) * n];
        let mut j = 0;
        while j < r {
            let (tj, lo) = (t[j], st[j]);
            if j + 1 < r && st[j + 1] == lo && tj != 0.0 && t[j + 1] != 0.0 {
                // y_i - t_j v_ji - t_j+1 v_j+1,i: the order of two single passes
                let tk = t[j + 1];
                for ((yi, a), b) in y[lo..].iter_mut().zip(col(j, lo)).zip(col(j + 1, lo)) {
                    *yi = (*yi - tj * a) - tk * b;
                }
                j += 2;
            } else {
                if tj != 0.0 {
                    for (yi, vi) in y[lo..].iter_mut().zip(col(j, lo)) {
                        *yi -= tj * vi;
                    }
                }
                j += 1;
            }
        }
        true
    }

    /// LU with partial pivoting of S (leading r x r). When the LU of the leading r0 x r0
    /// block is at hand (the columns pushed before) and no new row would have won an
    /// old step's pivot search, the old steps are only extended to the new rows and
    /// columns (`extend_lu`, O(r^2 m) for m new columns instead of O(r^3)); every entry
    /// then receives the same operations in the same order as here, so the factors have
    /// the same bits. Otherwise, and for r0 = 0, from scratch.
    fn factor_s(&mut self) -> bool {
        let r0 = self.lu_rank;
        self.lu_rank = 0;
        let ok = (r0 > 0 && r0 < self.rank && self.extend_lu(r0)) || self.factor_s_from_scratch();
        if ok {
            self.lu_rank = self.rank;
        }
        ok
    }

    fn factor_s_from_scratch(&mut self) -> bool {
        let r = self.rank;
        let m = self.max_rank;
        for i in 0..r {
            for j in 0..r {
                self.lu[i * m + j] = self.s[i * m + j];
            }
        }
        let scale = self.s_scale();
        (0..r).all(|k| self.lu_step(k, scale))
    }

    /// The pivots' reference scale: the largest |S_ii|.
    fn s_scale(&self) -> f64 {
        let m = self.max_rank;
        (0..self.rank)
            .map(|i| self.s[i * m + i].abs())
            .fold(0.0f64, f64::max)
            .max(1e-300)
    }

    /// Elimination step k of the leading r x r block (pivot search over rows k..r, the
    /// whole rows swapped, multipliers stored below the diagonal). False on a pivot
    /// below 1e-13 of `scale`.
    fn lu_step(&mut self, k: usize, scale: f64) -> bool {
        let (r, m) = (self.rank, self.max_rank);
        let lu = &mut self.lu;
        let mut p = k;
        let mut best = lu[k * m + k].abs();
        for i in k + 1..r {
            let a = lu[i * m + k].abs();
            if a > best {
                best = a;
                p = i;
            }
        }
        if !(best > 1e-13 * scale) {
            return false;
        }
        self.piv[k] = p;
        if p != k {
            for j in 0..r {
                lu.swap(k * m + j, p * m + j);
            }
        }
        let d = lu[k * m + k];
        for i in k + 1..r {
            let f = lu[i * m + k] / d;
            lu[i * m + k] = f;
            if f != 0.0 {
                for j in k + 1..r {
                    lu[i * m + j] -= f * lu[k * m + j];
                }
            }
        }
        true
    }

    /// Extends the LU of the leading r0 x r0 block to r x r (see `factor_s`); false (LU
    /// unusable, to be redone from scratch) when a new row would have been an old
    /// step's pivot or an old pivot falls below the new scale's threshold.
    ///
    /// From scratch, a row carries its values through every swap, and the row that
    /// ends at position i receives -L_ik U_kj for k = 0, 1, ..., i - 1 in turn (a zero
    /// multiplier skipped): so the old rows' new columns are S's entries of the row
    /// that ends there (the old swaps composed), reduced by the final multipliers in
    /// step order. The new rows stay in place through the old steps (their pivots are
    /// old rows) and are eliminated as from scratch.
    fn extend_lu(&mut self, r0: usize) -> bool {
        let (r, m) = (self.rank, self.max_rank);
        let scale = self.s_scale();
        {
            let (lu, s, piv, perm) = (&mut self.lu, &self.s, &self.piv, &mut self.perm);
            perm.clear();
            perm.extend(0..r0);
            for (k, &pk) in piv[..r0].iter().enumerate() {
                perm.swap(k, pk);
            }
            for i in 0..r0 {
                let src = perm[i];
                lu[i * m + r0..i * m + r].copy_from_slice(&s[src * m + r0..src * m + r]);
            }
            for i in r0..r {
                lu[i * m..i * m + r].copy_from_slice(&s[i * m..i * m + r]);
            }
            for k in 0..r0 {
                // the old pivot, and the new rows' candidates in column k (first maximum
                // wins, and the new rows come last: they win only when strictly larger)
                let best = lu[k * m + k].abs();
                if !(best > 1e-13 * scale) || (r0..r).any(|i| lu[i * m + k].abs() > best) {
                    return false;
                }
                let d = lu[k * m + k];
                for i in k + 1..r0 {
                    let f = lu[i * m + k];
                    if f != 0.0 {
                        for j in r0..r {
                            lu[i * m + j] -= f * lu[k * m + j];
                        }
                    }
                }
                for i in r0..r {
                    let f = lu[i * m + k] / d;
                    lu[i * m + k] = f;
                    if f != 0.0 {
                        for j in k + 1..r {
                            lu[i * m + j] -= f * lu[k * m + j];
                        }
                    }
                }
            }
        }
        (r0..r).all(|k| self.lu_step(k, scale))
    }

    fn solve_s(&mut self) {
        let r = self.rank;
        let m = self.max_rank;
        let t = &mut self.t;
        for k in 0..r {
            t.swap(k, self.piv[k]);
        }
        for i in 0..r {
            let mut v = t[i];
            for (&l, &tj) in self.lu[i * m..i * m + i].iter().zip(&t[..i]) {
                v -= l * tj;
            }
            t[i] = v;
        }
        for i in (0..r).rev() {
            let mut v = t[i];
            for (&l, &tj) in self.lu[i * m + i + 1..i * m + r].iter().zip(&t[i + 1..r]) {
                v -= l * tj;
            }
            t[i] = v / self.lu[i * m + i];
        }
    }
}

/// The P x Q products a_p . b_q of slices of one length, each with exactly the
/// arithmetic of `dot` (four lanes over chunks of four, the lanes summed as
/// (0 + 2) + (1 + 3), the remainder added in order): the same bits as P Q calls, with
/// P Q independent chains of additions instead of one, and each slice read once.
#[inline(always)]
fn dots<const P: usize, const Q: usize>(a: [&[f64]; P], b: [&[f64]; Q]) -> [[f64; Q]; P] {
    let n = b[0].len();
    assert!(
        a.iter().all(|x| x.len() == n) && b.iter().all(|x| x.len() == n),
        "dots: slices of unequal length"
    );
    let full = n - n % 4;
    let mut acc = [[[0.0f64; 4]; Q]; P];
    let mut c = 0;
    while c < full {
        for p in 0..P {
            for q in 0..Q {
                for (l, s) in acc[p][q].iter_mut().enumerate() {
                    // SAFETY: c + l < full <= n, the length of every slice (checked above)
                    unsafe {
                        *s += a[p].get_unchecked(c + l) * b[q].get_unchecked(c + l);
                    }
                }
            }
        }
        c += 4;
    }
    let mut out = [[0.0f64; Q]; P];
    for p in 0..P {
        for q in 0..Q {
            let x = &acc[p][q];
            let mut s = (x[0] + x[2]) + (x[1] + x[3]);
            for i in full..n {
                s += a[p][i] * b[q][i];
            }
            out[p][q] = s;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solvers::linalg::factor::Backend;
    use crate::solvers::linalg::pattern::Pattern;

    /// A spring chain; removing and adding springs through the update must equal a
    /// fresh factorization of the changed matrix.
    #[test]
    fn woodbury_equals_a_fresh_factorization_of_the_changed_matrix() {
        let n = 40;
        let p = Pattern::chain(n);
        let k = |i: usize| 1.0 + 0.1 * (i as f64).sin().abs();
        let assemble = |removed: &[usize], extra: &[(usize, f64)]| {
            let mut v = vec![0.0; p.nnz()];
            for i in 0..n {
                v[p.position(i, i)] += 0.01;
            }
            for i in 0..n - 1 {
                if removed.contains(&i) {
                    continue;
                }
                v[p.position(i, i)] += k(i);
                v[p.position(i + 1, i + 1)] += k(i);
                v[p.position(i, i + 1)] -= k(i);
            }
            for &(i, s) in extra {
                v[p.position(i, i)] += s;
            }
            v
        };
        let mut base = SparseCholesky::new(p.clone()).unwrap();
        base.factorize(&assemble(&[], &[])).unwrap();
        let mut lr = LowRankUpdate::new(n, 8);
        for &b in &[5usize, 6, 30] {
            assert!(lr.push(&mut base, &[(b, 1.0), (b + 1, -1.0)], -k(b)));
        }
        assert!(lr.push(&mut base, &[(17, 1.0)], 0.5));
        let mut fresh = SparseCholesky::new(p.clone()).unwrap();
        fresh.factorize(&assemble(&[5, 6, 30], &[(17, 0.5)])).unwrap();
        let rhs: Vec<f64> = (0..n).map(|i| (0.3 * i as f64).cos()).collect();
        let mut a = rhs.clone();
        assert!(lr.apply(&mut base, &mut a));
        let mut b = rhs.clone();
        fresh.solve_in_place(&mut b);
        let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for i in 0..n {
            assert!((a[i] - b[i]).abs() < 1e-10 * scale, "{i}: {} vs {}", a[i], b[i]);
        }
        // columns pushed together with a right-hand side in one pass: the same solution
        // as the fresh factorization
        let mut lr2 = LowRankUpdate::new(n, 8);
        let col = |b: usize| ([(b, 1.0), (b + 1, -1.0), (0, 0.0), (0, 0.0)], 2usize, -k(b));
        assert!(lr2.push_many(&mut base, &[col(5)]));
        let mut c = rhs.clone();
        assert!(lr2.push_many_solving(
            &mut base,
            &[col(6), col(30), ([(17, 1.0), (0, 0.0), (0, 0.0), (0, 0.0)], 1, 0.5)],
            Some(&mut c)
        ));
        for i in 0..n {
            assert!((c[i] - b[i]).abs() < 1e-10 * scale, "{i}: {} vs {}", c[i], b[i]);
        }
        // over budget: refused, the right-hand side untouched
        let mut d = rhs.clone();
        assert!(!lr2.push_many_solving(&mut base, &[col(1), col(2), col(3), col(4), col(7)], Some(&mut d)));
        assert_eq!(d, rhs);
        // the budget is enforced
        let mut small = LowRankUpdate::new(n, 1);
        assert!(small.push(&mut base, &[(1, 1.0)], 1.0));
        assert!(!small.push(&mut base, &[(2, 1.0)], 1.0));
        assert!(small.exhausted);
    }

    /// On a lattice-like system with faer's factor (multi-column supernodes, a
    /// fill-reducing ordering): bond-like columns anywhere in the matrix, added over
    /// several pushes (each V column's dots starting at its first nonzero), equal a
    /// fresh factorization of the changed matrix.
    #[test]
    fn v_columns_started_at_their_first_nonzero_equal_a_fresh_factorization() {
        v_columns_started_late_equal_a_fresh_factorization(
            &|p: &Pattern| SparseCholesky::new(p.clone()).unwrap(),
            false,
        );
    }

    /// The same with the envelope factorization (`envelope.rs`), each V column
    /// starting at its own row block. The grid's natural order (row by row) is its band
    /// ordering.
    #[test]
    fn v_columns_started_at_their_first_row_block_equal_a_fresh_factorization() {
        let band = |p: &Pattern| {
            let c = crate::solvers::linalg::sparse_cholesky::OrderingCandidates {
                custom: vec![(0..p.n).collect()],
            };
            SparseCholesky::with_orderings(p.clone(), &c, None).unwrap()
        };
        v_columns_started_late_equal_a_fresh_factorization(&band, true);
    }

    /// The 9 x 40 grid system factorized in its band (natural) order: (unknowns, factor).
    fn band_factorized_grid() -> (usize, SparseCholesky) {
        let (p, v) = crate::solvers::linalg::test_systems::grid_system(9, 40, 2, 5);
        let band = crate::solvers::linalg::sparse_cholesky::OrderingCandidates {
            custom: vec![(0..p.n).collect()],
        };
        let mut base = SparseCholesky::with_orderings(p.clone(), &band, None).unwrap();
        base.factorize(&v).unwrap();
        (p.n, base)
    }

    /// S and the correction of a right-hand side, with twin columns (a bond's two, one
    /// start) taken together, against the one-product-at-a-time loops: the same bits.
    /// Bonds and single unknowns (a detached point's two columns, which may start
    /// apart) are mixed over several pushes, so that twins meet singles at odd offsets.
    #[test]
    fn twin_columns_give_the_bits_of_one_column_at_a_time() {
        let (n, mut base) = band_factorized_grid();
        let mut lr = LowRankUpdate::new(n, 40);
        let bond = |q: usize| {
            let a = 2 * ((q * 389) % (n / 2 - 20));
            let (c, s) = ((0.7 * q as f64).cos(), (0.7 * q as f64).sin());
            [
                (
                    [(a, -c), (a + 1, -s), (a + 18, c), (a + 19, s)],
                    4usize,
                    -0.3 - 0.01 * q as f64,
                ),
                (
                    [(a, s), (a + 1, -c), (a + 18, -s), (a + 19, c)],
                    4usize,
                    0.05 + 0.001 * q as f64,
                ),
            ]
        };
        let point = |d: usize| {
            [
                ([(d, 1.0), (0, 0.0), (0, 0.0), (0, 0.0)], 1usize, 1e-3),
                ([(d + 1, 1.0), (0, 0.0), (0, 0.0), (0, 0.0)], 1usize, 1e-3),
            ]
        };
        let pushes: Vec<Vec<UpdateColumn>> = vec![
            bond(1).to_vec(),
            [point(7 * 18 + 5).to_vec(), bond(2).to_vec()].concat(),
            [bond(3).to_vec(), bond(4).to_vec(), vec![point(301)[0]]].concat(),
            [
                vec![point(301)[1]],
                bond(5).to_vec(),
                bond(6).to_vec(),
                point(17).to_vec(),
            ]
            .concat(),
        ];
        for cols in &pushes {
            assert!(lr.push_many(&mut base, cols));
        }
        let r = lr.rank();
        assert_eq!(r, 2 + 4 + 5 + 7);
        // twins did occur, and singles among them
        let twins = (0..r - 1).filter(|&j| lr.start[j] == lr.start[j + 1]).count();
        assert!(twins >= 6 && twins < r - 1, "{twins} of {r}");
        let mr = lr.max_rank;
        for k in 0..r {
            for j in 0..=k {
                let lo = lr.start[j].max(lr.start[k]);
                let mut d = dot(&lr.v[j * n + lo..(j + 1) * n], &lr.v[k * n + lo..(k + 1) * n]);
                if j == k {
                    d += 1.0 / lr.sigma[k];
                }
                assert_eq!(lr.s[j * mr + k].to_bits(), d.to_bits(), "S[{j}][{k}]");
                assert_eq!(lr.s[k * mr + j].to_bits(), d.to_bits(), "S[{k}][{j}]");
            }
        }
        // the correction y - V S^-1 V^T y, one column at a time
        let y0: Vec<f64> = (0..n).map(|i| (0.13 * i as f64).sin() + 0.01).collect();
        let mut reference = y0.clone();
        {
            let mut one = LowRankUpdate::new(n, 40);
            for cols in &pushes {
                assert!(one.push_many(&mut base, cols));
            }
            assert!(one.factor_s());
            for j in 0..r {
                let lo = one.start[j];
                one.t[j] = dot(&one.v[j * n + lo..(j + 1) * n], &reference[lo..]);
            }
            one.solve_s();
            for j in 0..r {
                let (tj, lo) = (one.t[j], one.start[j]);
                if tj != 0.0 {
                    for (yi, vi) in reference[lo..].iter_mut().zip(one.v[j * n + lo..(j + 1) * n].iter()) {
                        *yi -= tj * vi;
                    }
                }
            }
        }
        let mut y = y0.clone();
        assert!(lr.correct_forward(&mut y));
        assert!(y.iter().zip(&reference).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert!(y.iter().zip(&y0).any(|(a, b)| a != b));
    }

    /// S's LU extended push by push has the bits (and pivots) of the LU from scratch,
    /// on the S of bonds and points pushed into a lattice-like system.
    #[test]
    fn extended_lu_of_s_gives_the_bits_of_the_lu_from_scratch() {
        let (n, mut base) = band_factorized_grid();
        let mut lr = LowRankUpdate::new(n, 48);
        let mut y: Vec<f64> = (0..n).map(|i| (0.29 * i as f64).cos()).collect();
        let mut extended = 0;
        for q in 0..12 {
            let a = 2 * ((q * 211 + 7) % (n / 2 - 20));
            let (c, sn) = ((1.3 * q as f64).cos(), (1.3 * q as f64).sin());
            let mut cols = vec![
                (
                    [(a, -c), (a + 1, -sn), (a + 18, c), (a + 19, sn)],
                    4usize,
                    -0.4 + 0.02 * q as f64,
                ),
                (
                    [(a, sn), (a + 1, -c), (a + 18, -sn), (a + 19, c)],
                    4usize,
                    0.03 * (q as f64 - 5.5),
                ),
            ];
            if q % 4 == 3 {
                cols.push(([(a + 40, 1.0), (0, 0.0), (0, 0.0), (0, 0.0)], 1, 1e-3));
            }
            let r0 = lr.rank();
            assert!(lr.push_many(&mut base, &cols));
            if r0 > 0 {
                assert_eq!(lr.lu_rank, r0);
                let mut ext = lr.clone();
                let mut full = lr.clone();
                let full_ok = full.factor_s_from_scratch();
                if ext.extend_lu(r0) {
                    extended += 1;
                    assert!(full_ok);
                    let (r, m) = (lr.rank(), lr.max_rank);
                    assert_eq!(ext.piv[..r], full.piv[..r]);
                    for i in 0..r {
                        for j in 0..r {
                            assert_eq!(
                                ext.lu[i * m + j].to_bits(),
                                full.lu[i * m + j].to_bits(),
                                "LU[{i}][{j}] at rank {r}"
                            );
                        }
                    }
                }
            }
            // the correction factorizes S (extending the LU when it can)
            assert!(lr.correct_forward(&mut y));
            assert_eq!(lr.lu_rank, lr.rank());
        }
        assert!(extended >= 8, "extended {extended} of 11");
    }

    /// A new row that would win an old step's pivot search stops the extension; the LU
    /// from scratch then pivots on it.
    #[test]
    fn a_new_row_winning_an_old_pivot_makes_the_lu_start_afresh() {
        let mut lr = LowRankUpdate::new(1, 4);
        let m = lr.max_rank;
        // S = [[1, 0, 5], [0, 2, 0], [5, 0, 1]]: after the leading 2 x 2 block, row 2's
        // entry 5 in column 0 beats the old pivot 1
        let full = [[1.0, 0.0, 5.0], [0.0, 2.0, 0.0], [5.0, 0.0, 1.0]];
        for (i, row) in full.iter().enumerate() {
            lr.s[i * m..i * m + 3].copy_from_slice(row);
        }
        lr.rank = 2;
        assert!(lr.factor_s());
        assert_eq!(lr.lu_rank, 2);
        lr.rank = 3;
        let mut ext = lr.clone();
        assert!(!ext.extend_lu(2));
        assert!(lr.factor_s());
        assert_eq!(lr.lu_rank, 3);
        assert_eq!(lr.piv[0], 2);
        // and with the new row below the pivots, the extension is taken and is exact
        lr.s[2 * m] = 0.5;
        lr.s[2] = 0.5;
        lr.rank = 2;
        lr.lu_rank = 0;
        assert!(lr.factor_s());
        lr.rank = 3;
        let mut ext = lr.clone();
        assert!(ext.extend_lu(2));
        let mut fresh = lr.clone();
        assert!(fresh.factor_s_from_scratch());
        assert!((0..3).all(|i| (0..3).all(|j| ext.lu[i * m + j].to_bits() == fresh.lu[i * m + j].to_bits())));
    }

    /// The extension with row swaps among the old rows (an indefinite S with small
    /// diagonal): the same bits as from scratch, step by step of r.
    #[test]
    fn extended_lu_with_old_row_swaps_gives_the_bits_of_the_lu_from_scratch() {
        let r = 9;
        let mut lr = LowRankUpdate::new(1, r);
        let m = lr.max_rank;
        let x = |i: usize, j: usize| (((i * 7 + j * 13) % 17) as f64 - 8.0) / 3.0;
        for i in 0..r {
            for j in 0..=i {
                // later rows smaller, so that they do not win the old steps' pivots
                let v = if i == j {
                    0.05 * x(i, i)
                } else {
                    x(i, j) * 0.01f64.powi((i / 3) as i32)
                };
                lr.s[i * m + j] = v;
                lr.s[j * m + i] = v;
            }
        }
        let mut swaps = 0;
        let mut extended = 0;
        for (r0, r1) in [(3usize, 5usize), (5, 6), (6, 9)] {
            lr.rank = r0;
            lr.lu_rank = 0;
            assert!(lr.factor_s());
            swaps += (0..r0).filter(|&k| lr.piv[k] != k).count();
            lr.rank = r1;
            let mut ext = lr.clone();
            let mut fresh = lr.clone();
            assert!(fresh.factor_s_from_scratch());
            if ext.extend_lu(r0) {
                extended += 1;
                assert_eq!(ext.piv[..r1], fresh.piv[..r1]);
                assert!(
                    (0..r1).all(|i| (0..r1).all(|j| ext.lu[i * m + j].to_bits() == fresh.lu[i * m + j].to_bits())),
                    "{r0} -> {r1}"
                );
            }
        }
        assert!(swaps >= 2 && extended >= 2, "swaps {swaps}, extended {extended}");
    }

    fn v_columns_started_late_equal_a_fresh_factorization(make: &dyn Fn(&Pattern) -> SparseCholesky, profile: bool) {
        let (p, mut v) = crate::solvers::linalg::test_systems::grid_system(9, 40, 2, 5);
        let n = p.n;
        let mut base = make(&p);
        base.factorize(&v).unwrap();
        assert_eq!(base.backend() == Backend::Envelope, profile);
        // "bonds" between unknown a and the same component of the node above (a + 2 nx),
        // stiffness -0.3 (removed) or +0.2 (added), spread over the whole matrix
        let pairs: Vec<(usize, usize, f64)> = (0..12)
            .map(|q| {
                let a = (q * 997) % (n - 18);
                (a, a + 18, if q % 3 == 0 { 0.2 } else { -0.3 })
            })
            .collect();
        let mut lr = LowRankUpdate::new(n, 32);
        let cols: Vec<UpdateColumn> = pairs
            .iter()
            .map(|&(a, b, sg)| ([(a, 1.0), (b, -1.0), (0, 0.0), (0, 0.0)], 2, sg))
            .collect();
        let rhs: Vec<f64> = (0..n).map(|i| (0.37 * i as f64).sin()).collect();
        assert!(lr.push_many(&mut base, &cols[..5]));
        let mut x_mid = rhs.clone();
        assert!(lr.push_many_solving(&mut base, &cols[5..9], Some(&mut x_mid)));
        assert!(lr.push_many(&mut base, &cols[9..]));
        let mut x = rhs.clone();
        assert!(lr.apply(&mut base, &mut x));
        // the changed matrix, factorized afresh
        let add = |v: &mut Vec<f64>, upto: usize| {
            for &(a, b, sg) in &pairs[..upto] {
                v[p.position(a, a)] += sg;
                v[p.position(b, b)] += sg;
                v[p.position(a, b)] -= sg;
            }
        };
        let check = |v: &Vec<f64>, x: &[f64]| {
            let mut fresh = make(&p);
            fresh.factorize(v).unwrap();
            let mut y = rhs.clone();
            fresh.solve_in_place(&mut y);
            let scale = y.iter().fold(0.0f64, |m, t| m.max(t.abs()));
            let d = x.iter().zip(y.iter()).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(d < 1e-10 * scale, "difference {d} (scale {scale})");
        };
        let mut v9 = v.clone();
        add(&mut v9, 9);
        check(&v9, &x_mid);
        add(&mut v, 12);
        check(&v, &x);
        // the columns did start late: most V columns skip leading rows
        assert!(lr.start[..lr.rank()].iter().filter(|&&s| s > 0).count() >= lr.rank() / 2);
    }
}
