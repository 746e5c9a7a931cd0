//! The soft mode of a tangent that lost positive definiteness: what
//! `stability::lowest_mode` finds, and what an equilibrium report carries when the
//! loss was judged structural. Its own file, so that the breakage schedule (whose
//! report holds it) and the stability analysis (which calls the schedule) do not
//! import each other.

use serde::{Deserialize, Serialize};

use crate::discretization::geometry::P2;

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct SoftMode {
    /// Lowest eigenvalue of the tangent, relative to the point stiffness scale dV k / h.
    pub eigenvalue: f64,
    /// Effective number of points taking part in the mode.
    pub participation: f64,
    /// Amplitude-weighted centre of the mode [cm].
    pub centre: P2,
    /// The point with the largest amplitude.
    pub peak_point: u32,
    /// Share of the mode's norm on the sliders (load points).
    pub slider_share: f64,
    /// Inverse iterations used, and whether the eigen-residual met the tolerance.
    pub iterations: usize,
    pub converged: bool,
    /// The mode itself: displacement per point (0 off the mechanical system), normalised.
    #[serde(skip)]
    pub shape: Vec<P2>,
}
