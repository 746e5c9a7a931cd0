//! Low-rank corrections of a sparse Cholesky factorization (Sherman-Morrison-Woodbury).
//!
//! After a factorization of K, a few bonds break (and a few points detach). The new
//! matrix is K + U D U^T with U sparse (each column has at most 4 nonzeros: a bond's
//! direction on its two points, or one unknown) and D diagonal (signed). Its inverse is
//!
//! ```text
//! (K + U D U^T)^-1 b = y - Z S^-1 U^T y,   y = K^-1 b,  Z = K^-1 U,  S = D^-1 + U^T Z,
//! ```
//!
//! so one application costs one pair of triangular solves, r sparse dots, one r x r
//! solve and one dense n x r product. Z costs one solve per column, paid once when the
//! column is added. Newton uses it as the PCG preconditioner between factorizations: it
//! is exact for the bonds broken since the factorization (at their state when broken),
//! and only the smooth drift of the other bonds' tangents is left for PCG.
//!
//! S is symmetric but may be indefinite (D has both signs), so it is factorized by LU
//! with partial pivoting. A (near-)singular S, or a full rank budget, makes `apply`
//! refuse; the caller then refactorizes.

use crate::linear_solver::SparseCholesky;

pub struct LowRankUpdate {
    n: usize,
    max_rank: usize,
    rank: usize,
    /// Sparse columns of U: up to 4 (index, value) pairs each.
    cols: Vec<[(u32, f64); 4]>,
    col_len: Vec<u8>,
    sigma: Vec<f64>,
    /// Z = K^-1 U, column-major n x max_rank.
    z: Vec<f64>,
    /// S (row-major max_rank x max_rank, leading r x r used) and its LU.
    s: Vec<f64>,
    lu: Vec<f64>,
    piv: Vec<usize>,
    lu_valid: bool,
    /// Set when a column could not be added (budget) or S is singular.
    pub exhausted: bool,
    t: Vec<f64>,
}

impl LowRankUpdate {
    pub fn new(n: usize, max_rank: usize) -> LowRankUpdate {
        LowRankUpdate {
            n,
            max_rank,
            rank: 0,
            cols: Vec::with_capacity(max_rank),
            col_len: Vec::with_capacity(max_rank),
            sigma: Vec::with_capacity(max_rank),
            // one spare column: a right-hand side solved in the same pass (`push_many`)
            z: vec![0.0; n * (max_rank + 1)],
            s: vec![0.0; max_rank * max_rank],
            lu: vec![0.0; max_rank * max_rank],
            piv: vec![0; max_rank],
            lu_valid: true,
            exhausted: false,
            t: vec![0.0; max_rank],
        }
    }

    pub fn rank(&self) -> usize {
        self.rank
    }

    /// Forget every correction (after a fresh factorization).
    pub fn clear(&mut self) {
        self.rank = 0;
        self.cols.clear();
        self.col_len.clear();
        self.sigma.clear();
        self.lu_valid = true;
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
    /// Z = K^-1 U columns come from one multi-column solve. Columns with sigma = 0 are
    /// skipped. Returns false (and adds nothing) when they exceed the budget.
    pub fn push_many(&mut self, solver: &mut SparseCholesky, new: &[([(usize, f64); 4], usize, f64)]) -> bool {
        self.push_many_solving(solver, new, None)
    }

    /// As `push_many`; with `rhs`, also b <- K^-1 b (the uncorrected solve: `correct`
    /// finishes it) in the same pass over the factor, which the triangular solves of
    /// this size are bound by. On false, `rhs` is untouched.
    pub fn push_many_solving(&mut self, solver: &mut SparseCholesky, new: &[([(usize, f64); 4], usize, f64)], rhs: Option<&mut [f64]>) -> bool {
        let m = new.iter().filter(|c| c.2 != 0.0 && c.1 > 0).count();
        if self.rank + m > self.max_rank {
            self.exhausted = true;
            return false;
        }
        if m == 0 {
            if let Some(b) = rhs {
                solver.solve_in_place(b);
            }
            return true;
        }
        let (n, k0) = (self.n, self.rank);
        let mut k = k0;
        for &(entries, len, sigma) in new {
            if sigma == 0.0 || len == 0 {
                continue;
            }
            let mut col = [(0u32, 0.0); 4];
            let zk = &mut self.z[k * n..(k + 1) * n];
            zk.iter_mut().for_each(|v| *v = 0.0);
            for (c, &(i, v)) in col.iter_mut().zip(entries[..len].iter()) {
                *c = (i as u32, v);
                zk[i] += v;
            }
            self.cols.push(col);
            self.col_len.push(len as u8);
            self.sigma.push(sigma);
            k += 1;
        }
        match rhs {
            Some(b) => {
                self.z[(k0 + m) * n..(k0 + m + 1) * n].copy_from_slice(b);
                solver.solve_columns_in_place(&mut self.z[k0 * n..(k0 + m + 1) * n], m + 1);
                b.copy_from_slice(&self.z[(k0 + m) * n..(k0 + m + 1) * n]);
            }
            None => solver.solve_columns_in_place(&mut self.z[k0 * n..(k0 + m) * n], m),
        }
        // S rows/columns k: u_j^T z_k for j <= k (symmetric), plus 1/sigma on the diagonal
        let mr = self.max_rank;
        for k in k0..k0 + m {
            let zk = &self.z[k * n..(k + 1) * n];
            for j in 0..=k {
                let mut d = 0.0;
                for q in 0..self.col_len[j] as usize {
                    let (i, v) = self.cols[j][q];
                    d += v * zk[i as usize];
                }
                self.s[j * mr + k] = d;
                self.s[k * mr + j] = d;
            }
            self.s[k * mr + k] += 1.0 / self.sigma[k];
        }
        self.rank += m;
        self.lu_valid = false;
        true
    }

    /// b <- (K + U D U^T)^-1 b. Returns false (b unusable) when S is singular.
    pub fn apply(&mut self, solver: &mut SparseCholesky, b: &mut [f64]) -> bool {
        solver.solve_in_place(b);
        self.correct(b)
    }

    /// y <- (K + U D U^T)^-1 b from y = K^-1 b (the second half of `apply`).
    pub fn correct(&mut self, b: &mut [f64]) -> bool {
        let r = self.rank;
        if r == 0 {
            return true;
        }
        if !self.lu_valid && !self.factor_s() {
            self.exhausted = true;
            return false;
        }
        // t = U^T y
        for j in 0..r {
            let mut d = 0.0;
            for q in 0..self.col_len[j] as usize {
                let (i, v) = self.cols[j][q];
                d += v * b[i as usize];
            }
            self.t[j] = d;
        }
        self.solve_s();
        // b -= Z t
        for j in 0..r {
            let tj = self.t[j];
            if tj != 0.0 {
                let zj = &self.z[j * self.n..(j + 1) * self.n];
                for (bi, zi) in b.iter_mut().zip(zj.iter()) {
                    *bi -= tj * zi;
                }
            }
        }
        true
    }

    fn factor_s(&mut self) -> bool {
        let r = self.rank;
        let m = self.max_rank;
        for i in 0..r {
            for j in 0..r {
                self.lu[i * m + j] = self.s[i * m + j];
            }
        }
        let scale = (0..r).map(|i| self.lu[i * m + i].abs()).fold(0.0f64, f64::max).max(1e-300);
        for k in 0..r {
            let mut p = k;
            let mut best = self.lu[k * m + k].abs();
            for i in k + 1..r {
                let a = self.lu[i * m + k].abs();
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
                    self.lu.swap(k * m + j, p * m + j);
                }
            }
            let d = self.lu[k * m + k];
            for i in k + 1..r {
                let f = self.lu[i * m + k] / d;
                self.lu[i * m + k] = f;
                if f != 0.0 {
                    for j in k + 1..r {
                        self.lu[i * m + j] -= f * self.lu[k * m + j];
                    }
                }
            }
        }
        self.lu_valid = true;
        true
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
            for j in 0..i {
                v -= self.lu[i * m + j] * t[j];
            }
            t[i] = v;
        }
        for i in (0..r).rev() {
            let mut v = t[i];
            for j in i + 1..r {
                v -= self.lu[i * m + j] * t[j];
            }
            t[i] = v / self.lu[i * m + i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linear_solver::Pattern;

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
        let mut base = SparseCholesky::new(p.clone(), true).unwrap();
        base.factorize(&assemble(&[], &[])).unwrap();
        let mut lr = LowRankUpdate::new(n, 8);
        for &b in &[5usize, 6, 30] {
            assert!(lr.push(&mut base, &[(b, 1.0), (b + 1, -1.0)], -k(b)));
        }
        assert!(lr.push(&mut base, &[(17, 1.0)], 0.5));
        let mut fresh = SparseCholesky::new(p.clone(), true).unwrap();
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
        // columns pushed together with a right-hand side in one pass, then `correct`:
        // the same solution as the fresh factorization
        let mut lr2 = LowRankUpdate::new(n, 8);
        let col = |b: usize| ([(b, 1.0), (b + 1, -1.0), (0, 0.0), (0, 0.0)], 2usize, -k(b));
        assert!(lr2.push_many(&mut base, &[col(5)]));
        let mut c = rhs.clone();
        assert!(lr2.push_many_solving(&mut base, &[col(6), col(30), ([(17, 1.0), (0, 0.0), (0, 0.0), (0, 0.0)], 1, 0.5)], Some(&mut c)));
        assert!(lr2.correct(&mut c));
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
}
