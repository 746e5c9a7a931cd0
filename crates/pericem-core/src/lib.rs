//! pericem-core: a two-dimensional bond-based peridynamic model of hardened cement paste
//! that degrades by leaching, with quasi-static brittle fracture coupled to peridynamic
//! reactive diffusion. See MODEL.md of the specification. There is no global state:
//! every simulation owns its data, so simulations in one process never interact.
//!
//! The folders are the architecture:
//! - [`discretization`]: the geometry, the lattice, the horizon and the body built from them;
//! - [`physics`]: bond laws, material properties, reaction laws, transport, constraints and
//!   the measures read off a state;
//! - [`solvers`]: linear algebra, the mechanical Newton solver, the breakage schedule and
//!   the stability classification;
//! - [`drivers`]: the coupled chemo-mechanical run and the static load stepping;
//! - [`model`]: a mechanical problem assembled from its specification.

// `!(x > 0.0)` is deliberate throughout: unlike `x <= 0.0` it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod discretization {
    pub mod body;
    pub mod cut_cells;
    pub mod geometry;
    pub mod horizon;
    pub mod lattice;
    pub mod partial_volumes;
    pub mod probes;
    pub mod source_regions;
}

pub mod physics {
    pub mod bond_laws;
    pub mod cell_trigger;
    pub mod constraints;
    pub mod fields;
    pub mod measures;
    pub mod properties;
    pub mod reaction;
    pub mod reaction_laws;
    pub mod transport;
}

pub mod solvers {
    pub mod breakage;
    pub mod linalg;
    pub mod mechanics;
    pub mod soft_mode;
    pub mod stability;
}

pub mod drivers {
    pub mod coupled;
    pub mod first_crack;
    pub mod reactive_transport;
    pub mod static_load;
    pub mod transport_only;
}

pub mod error;
pub mod memory;
pub mod model;
