//! Bond laws. A bond law maps a bond's current length to its scalar force and tangent,
//! and states its failure limits; the solver core only sees this trait, so a new law
//! (softening, rate-dependent, ...) is a new type here, not a change to the solver.

mod linear_brittle;

pub use linear_brittle::{LinearBond, LinearBrittle};

use crate::discretization::body::Bonds;

/// A bond's force acts along the current bond direction e: f = t(r) e. Its tangent is
/// dt/dr e e^T + t/r (I - e e^T) (MODEL.md (P7) for the linear law).
///
/// A law keeps one `Bond` (its per-bond parameters) per bond, in bond order: the solver's
/// bond loops walk that slice alongside the bond list, so a law's per-bond data is one
/// stream with no per-bond bounds checks.
pub trait BondLaw: Send + Sync {
    /// The per-bond parameters the law derives from the point states.
    type Bond: Copy + Send + Sync;
    /// Recompute the per-bond parameters from the point states `c` (bond state = mean of
    /// its end points). Never changes the bond pattern.
    fn update(&mut self, bonds: &Bonds, horizon: f64, c: &[f64]);
    /// The per-bond parameters, one per bond of the `Bonds` last given to `update`.
    fn bonds(&self) -> &[Self::Bond];
    /// Scalar force t and its derivative dt/dr of a bond with parameters `p` at current
    /// length `r`.
    fn force(&self, p: &Self::Bond, r: f64) -> (f64, f64);
    /// Stretch at current length `r` relative to the rest length.
    fn stretch(&self, p: &Self::Bond, r: f64) -> f64;
    /// Ratio of the stretch to the limit on its side (tension or compression): a value
    /// above 1 means the bond is beyond its true limit.
    fn overstrain(&self, p: &Self::Bond, r: f64) -> f64;
    /// Typical bond stiffness k [GPa/cm], used to scale penalties and tolerances.
    fn stiffness_scale(&self) -> f64;
}
