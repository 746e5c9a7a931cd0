//! pericem-core: a two-dimensional bond-based peridynamic model of hardened cement paste
//! that degrades by leaching, with quasi-static brittle fracture coupled to peridynamic
//! reactive diffusion. See MODEL.md of the specification. There is no global state:
//! every simulation owns its data, so simulations in one process never interact.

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
