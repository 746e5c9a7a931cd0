//! The lowest-mode analysis (stability.rs) against Euler's buckling load of a slender
//! pinned-pinned column, and the classification of a structural loss of stability.

use pericem_core::discretization::geometry::Shape;
use pericem_core::model::Model;
use pericem_core::physics::constraints::ConstraintKind;
use pericem_core::solvers::mechanics::SolveFailure;
use pericem_core::solvers::stability::{equilibrium, lowest_mode};

mod common;
use common::{cs, rect, spec};

const W: f64 = 1.0;
const S: f64 = 0.125;

/// A W x L column, pinned at the bottom, pinned on a vertical slider at the top under a
/// compressive force `p` (a dead load, not scaled by the load factor).
fn column(p: f64, l: f64) -> Model {
    let pin = |y: f64| Shape::Disk {
        centre: [W / 2.0, y],
        radius: 0.3,
    };
    let sp = spec(
        rect(W, l),
        S,
        vec![
            cs(
                "bottom",
                pin(0.0),
                ConstraintKind::Pin {
                    centre: [W / 2.0, 0.0],
                    displacement: [0.0, 0.0],
                },
            ),
            cs(
                "top",
                pin(l),
                ConstraintKind::SliderPin {
                    centre: [W / 2.0, l],
                    direction: [0.0, -1.0],
                    force: p,
                },
            ),
        ],
    );
    Model::build(&sp).unwrap()
}

/// Euler's load pi^2 E I / L^2 with the column's own axial modulus E = P L / (W delta),
/// measured from its shortening under a small force (so surface softening of the
/// lattice enters both, and the comparison tests the geometric stiffness and the mode
/// analysis, not the lattice's modulus).
fn euler_load(l: f64) -> f64 {
    let p0 = 1e-6;
    let mut m = column(p0, l);
    let r = m.mechanics.solve(&m.body, 1.0);
    assert!(r.failure.is_none(), "{r:?}");
    let delta = m.mechanics.sliders()[0];
    assert!(delta > 0.0, "the top moves down: {delta}");
    let e = p0 * l / (W * delta);
    std::f64::consts::PI.powi(2) * e * W.powi(3) / 12.0 / (l * l)
}

/// The lowest mode in equilibrium under the force `p` (the slider force is a dead load,
/// not scaled by the load factor).
fn mode_at(p: f64, l: f64) -> pericem_core::solvers::stability::SoftMode {
    let mut m = column(p, l);
    let r = m.mechanics.solve(&m.body, 1.0);
    assert!(r.failure.is_none(), "{:?}", r.failure);
    lowest_mode(&mut m.mechanics, &m.body, false).expect("a mode")
}

/// Buckling load over Euler's for a column of length l, from the zero of the lowest
/// eigenvalue (which falls linearly with the axial force through the geometric
/// stiffness), with the mode at half the Euler load.
fn buckling_ratio(l: f64) -> (f64, pericem_core::solvers::stability::SoftMode, f64) {
    let pe = euler_load(l);
    let (l1, l2) = (0.1, 0.5);
    let a = mode_at(l1 * pe, l);
    let b = mode_at(l2 * pe, l);
    assert!(a.converged && b.converged);
    assert!(
        a.eigenvalue > b.eigenvalue && b.eigenvalue > 0.0,
        "{} {}",
        a.eigenvalue,
        b.eigenvalue
    );
    let n = column(pe, l).body.n_points() as f64;
    (l1 + (l2 - l1) * a.eigenvalue / (a.eigenvalue - b.eigenvalue), b, n)
}

#[test]
fn lowest_eigenvalue_vanishes_at_the_euler_load() {
    // the pin groups stiffen the ends: an O(1/L) excess, removed by Richardson
    // extrapolation from L = 16 and 32 (measured: 1.10 and 1.05)
    let (r16, m16, n16) = buckling_ratio(16.0);
    let (r32, _, _) = buckling_ratio(32.0);
    assert!(r16 > r32 && r32 > 1.0, "end effect shrinks with length: {r16} {r32}");
    let r_inf = 2.0 * r32 - r16;
    assert!(
        (r_inf - 1.0).abs() < 0.02,
        "extrapolated buckling load / Euler = {r_inf} ({r16}, {r32})"
    );
    // the mode is the column's: it spreads over most points, centred at mid-height
    assert!(
        m16.participation > 0.3 * n16,
        "participation {} of {n16}",
        m16.participation
    );
    assert!((m16.centre[1] - 8.0).abs() < 0.8, "centre {:?}", m16.centre);
}

#[test]
fn beyond_the_euler_load_the_failure_is_structural_not_stabilized() {
    let l = 16.0;
    let pe = euler_load(l);
    let mut m = column(1.3 * pe, l);
    // straight column: the symmetric equilibrium exists but is unstable; imperfect it
    // slightly so that Newton meets the indefinite tangent
    for p in 0..m.body.n_points() {
        let y = m.body.points[p][1];
        m.mechanics.u_mut()[p][0] = 1e-4 * (std::f64::consts::PI * y / l).sin();
    }
    let mut work = Vec::new();
    let rep = equilibrium(&mut m.mechanics, &m.body, 1.0, false, &Default::default(), &mut work);
    assert_eq!(rep.failure, Some(SolveFailure::NotPositiveDefinite));
    assert_eq!(rep.local_modes, 0, "a column mode is not a local mechanism");
    let mode = rep.soft_mode.expect("the soft mode is reported");
    assert!(mode.eigenvalue < 0.0);
    assert!(
        mode.participation > 0.3 * m.body.n_points() as f64,
        "{}",
        mode.participation
    );
}
