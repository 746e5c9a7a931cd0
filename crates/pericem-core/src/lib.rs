//! pericem-core: a two-dimensional bond-based peridynamic model of hardened cement paste
//! that degrades by leaching, with quasi-static brittle fracture coupled to peridynamic
//! reactive diffusion. See MODEL.md of the specification. There is no global state:
//! every simulation owns its data, so simulations in one process never interact.

// `!(x > 0.0)` is deliberate throughout: unlike `x <= 0.0` it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod body;
pub mod bond_law;
pub mod breakage;
pub mod constraints;
pub mod coupling;
pub mod error;
pub mod geometry;
pub mod horizon;
pub mod lattice;
pub mod linear_solver;
pub mod low_rank;
pub mod measures;
pub mod mechanics;
pub mod memory;
pub mod model;
pub mod profile_cholesky;
pub mod properties;
pub mod reaction;
pub mod stability;
pub mod static_driver;
pub mod supernodal_factor;
pub mod supernodal_solve;
#[doc(hidden)]
pub mod test_systems;
pub mod transport;
