//! The mechanical state: displacements, slider positions, which bonds are intact, and
//! which points are detached, stabilized or held (with their hold positions).

use crate::discretization::body::Body;
use crate::discretization::geometry::P2;
use crate::error::Result;
use crate::memory;

use super::layout::TangentLayout;

#[derive(Clone)]
pub(crate) struct MechanicalState {
    /// Displacement of every point (0 for non-mechanical points).
    pub(super) u: Vec<P2>,
    /// Slider positions.
    pub(super) sliders: Vec<f64>,
    /// Intact flag mu of each bond (false for non-mechanical bonds).
    pub(super) intact: Vec<bool>,
    /// Points held as detached fragments, at `hold`.
    pub(super) detached: Vec<bool>,
    /// Points whose compressed bonds carry no initial-stress term in the Newton matrix
    /// (members of a local mechanism, see `SolverOptions::local_mode_points`).
    pub(super) stabilized: Vec<bool>,
    /// Points of a local mechanism that had no equilibrium: held by the detached
    /// fragments' spring (`stability::equilibrium`).
    pub(super) held: Vec<bool>,
    /// Hold positions of the detached points (their displacement at detachment).
    pub(super) hold: Vec<P2>,
    /// Intact mechanical bonds of each point.
    pub(super) intact_count: Vec<u32>,
    /// Points held because breakage left them weakly bonded (`weak_point_bonds`).
    pub(super) n_weak_holds: usize,
}

impl MechanicalState {
    /// The undeformed state of `layout`'s system with `n_slider` sliders: every
    /// mechanical bond intact, no point detached.
    pub(super) fn new(body: &Body, layout: &TangentLayout, n_slider: usize) -> Result<MechanicalState> {
        let n = body.n_points();
        let nb = body.bonds.len();
        let mech_bond = &layout.mech_bond;
        let mut intact_count = memory::filled("the intact-bond counts", n, 0u32)?;
        for b in 0..nb {
            if mech_bond[b] {
                intact_count[body.bonds.i[b] as usize] += 1;
                intact_count[body.bonds.j[b] as usize] += 1;
            }
        }
        Ok(MechanicalState {
            u: memory::filled("the displacements", n, [0.0; 2])?,
            sliders: vec![0.0; n_slider],
            intact: memory::collect("the intact-bond flags", mech_bond.iter().copied())?,
            detached: memory::filled("the point flags", n, false)?,
            stabilized: memory::filled("the point flags", n, false)?,
            held: memory::filled("the point flags", n, false)?,
            hold: memory::filled("the hold positions", n, [0.0; 2])?,
            intact_count,
            n_weak_holds: 0,
        })
    }
}
