//! Sparse linear algebra for the mechanical tangent: its pattern, the Cholesky
//! backends behind one trait, the solver that picks one per pattern, and the low-rank
//! (Woodbury) correction of a factor after bond breaks.
//!
//! Imports go one way: `pattern` and `kernels` import nothing here; `factor` the
//! pattern; `envelope` and `faer_llt` those three; `sparse_cholesky` the backends;
//! `low_rank` the solver.

pub mod envelope;
pub mod factor;
pub mod faer_llt;
pub mod kernels;
pub mod low_rank;
pub mod pattern;
pub mod sparse_cholesky;
#[doc(hidden)]
pub mod test_systems;
