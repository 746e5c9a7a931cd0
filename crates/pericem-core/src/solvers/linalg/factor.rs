//! What a numeric Cholesky backend provides (`Factor`), and which backends exist
//! (`Backend`).
//!
//! A factor is A = P^T L L^T P for one sparsity pattern and one ordering P, both fixed
//! at construction; `factorize` recomputes L for new values. Besides whole solves it
//! exposes the two triangular passes in the factor's order, which the Woodbury
//! correction (`low_rank.rs`) runs separately (its columns need only the forward pass).

use serde::{Deserialize, Serialize};

use crate::solvers::linalg::pattern::Pattern;

/// Right-hand sides solved together (one pass over the factor) by a whole solve.
pub const MAX_RHS: usize = 32;

/// The numeric factorization and its passes.
pub trait Factor {
    /// L of the matrix with upper-triangle `values` (in `pattern`'s order, the pattern
    /// the factor was built for). Err(k) at the first pivot k (factor order) that is
    /// not positive and finite.
    fn factorize(&mut self, pattern: &Pattern, values: &[f64]) -> std::result::Result<(), usize>;
    /// X <- L^-1 X for `k` columns in the factor's order (n x k, column-major). With
    /// `start`, column c is zero before row start[c] (a `pass_start`).
    fn forward(&mut self, x: &mut [f64], k: usize, start: Option<&[usize]>);
    /// X <- L^-T X for `k` columns in the factor's order.
    fn backward(&mut self, x: &mut [f64], k: usize);
    /// Solves A X = B in place for `k` <= `MAX_RHS` columns in the original order.
    fn solve(&mut self, rhs: &mut [f64], k: usize);
    /// Position of original unknown `i` in the factor's order.
    fn permuted(&self, i: usize) -> usize;
    /// Where a forward pass of a column that is zero before permuted row `p` may start
    /// (at most `p`).
    fn pass_start(&self, p: usize) -> usize;
    /// xp = P b.
    fn permute(&self, b: &[f64], xp: &mut [f64]);
    /// b = P^T xp.
    fn unpermute(&self, xp: &[f64], b: &mut [f64]);
    /// Stored entries of L.
    fn nnz(&self) -> usize;
    /// A copy with the same structure and values (a checkpoint of the solver state:
    /// solves with the copy give the same bits as with the original).
    fn clone_box(&self) -> crate::error::Result<Box<dyn Factor + Send>>;
}

/// The numeric factorization used for a tangent, chosen once per pattern.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Backend {
    /// pericem's envelope (profile) factorization on the best band ordering
    /// (`envelope.rs`): row storage, every kernel a contiguous dot or axpy. For a
    /// slender body ordered along its length.
    Envelope,
    /// faer's supernodal factorization on the ordering with the fewest factor entries
    /// (AMD or a band ordering), with faer's solve and triangular passes (`faer_llt.rs`).
    Faer,
}
