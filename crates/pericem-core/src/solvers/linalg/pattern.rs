//! Upper-triangular CSC pattern of the symmetric tangent, and its symmetric product.
//!
//! The pattern holds every entry the tangent can ever have (every mechanical bond,
//! intact or broken), so it is built once per body; every factorization backend
//! (`factor.rs`) and the PCG product work on it.

use faer::sparse::SymbolicSparseColMatRef;

use crate::error::Result;
use crate::memory;

/// Upper-triangular CSC pattern of a symmetric matrix.
///
/// Built only by `from_entries`, which guarantees the invariant that `sym_matvec`'s
/// unchecked indexing relies on (every row index r <= c < n, rows sorted within a
/// column); the fields are therefore not writable outside the crate.
#[derive(Clone, Debug)]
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

    /// The pattern as faer's symbolic sparse matrix (the input of its symbolic analysis
    /// and numeric factorization).
    pub(crate) fn faer_symbolic(&self) -> SymbolicSparseColMatRef<'_, usize> {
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
