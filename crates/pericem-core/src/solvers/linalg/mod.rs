//! Sparse linear algebra for the mechanical tangent: the Cholesky factorization and its
//! kernels, and the low-rank (Woodbury) correction of a factor after bond breaks.

pub mod envelope;
pub mod low_rank;
pub mod sparse_cholesky;
pub mod supernodal_factor;
pub mod supernodal_solve;
#[doc(hidden)]
pub mod test_systems;
