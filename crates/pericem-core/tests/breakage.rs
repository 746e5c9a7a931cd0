//! The staged breakage schedule with linear prediction between breaks: whatever the
//! predicted path, the solve ends in a converged equilibrium with no bond beyond its
//! limit, and broken bonds stay broken and carry no force.

use pericem_core::breakage::BreakageSchedule;
use pericem_core::constraints::ConstraintKind;
use pericem_core::geometry::Shape;
use pericem_core::model::Model;
use pericem_core::stability::equilibrium;

mod common;
use common::{cs, rect, spec};

/// A 4 x 2 strip with an edge notch, pulled apart by its top layer (u_y = lambda).
fn strip(linear_prediction: bool) -> Model {
    let (w, h) = (4.0, 2.0);
    let layer = 0.3;
    let mut sp = spec(
        rect(w, h),
        0.125,
        vec![
            cs("bottom", Shape::Rectangle { min: [-1.0, -1.0], max: [w + 1.0, layer] }, ConstraintKind::Fixed { value: [0.0, 0.0] }),
            cs("top", Shape::Rectangle { min: [-1.0, h - layer], max: [w + 1.0, h + 1.0] }, ConstraintKind::Fixed { value: [0.0, 1.0] }),
        ],
    );
    sp.body.slits = vec![pericem_core::geometry::Slit { a: [0.0, 1.0], b: [1.0, 1.0], width: 0.0125 }];
    sp.tension_limit = true;
    sp.compression_limit = true;
    sp.breakage = BreakageSchedule { linear_prediction, ..Default::default() };
    Model::build(&sp).unwrap()
}

#[test]
fn every_solve_ends_in_equilibrium_with_no_overstrained_bond() {
    for lp in [true, false] {
        let mut m = strip(lp);
        let sched = m.spec_breakage.clone();
        let mut work = Vec::new();
        let mut broken_before = 0;
        let mut predicted = 0;
        let mut peak: f64 = 0.0;
        // load steps through crack initiation and growth
        for step in 1..=12 {
            let lambda = 2.5e-4 * step as f64;
            let rep = equilibrium(&mut m.mechanics, &m.body, lambda, true, &sched, &mut work);
            predicted += rep.predictions;
            if rep.failure.is_some() {
                break;
            }
            // no intact breakable bond beyond its (uninflated) limit
            m.mechanics.overstrained(&m.body, 1.0 + 1e-9, &mut work);
            assert!(work.is_empty(), "lp {lp}, step {step}: {} bonds beyond the limit", work.len());
            // a converged equilibrium: the residual is at Newton's tolerance
            let r = m.mechanics.residual(&m.body, lambda);
            let rn = r.iter().map(|v| v * v).sum::<f64>().sqrt();
            let f = m.mechanics.constraint_forces(&m.body, lambda);
            let reaction = f.iter().map(|p| p[1].abs()).sum::<f64>();
            peak = peak.max(reaction);
            assert!(rn <= 1e-6 * peak, "lp {lp}, step {step}: residual {rn} against the peak reaction {peak}");
            let broken = m.mechanics.broken_count();
            assert!(broken >= broken_before, "breakage is irreversible");
            broken_before = broken;
        }
        assert!(broken_before > 20, "the crack grew: {broken_before} bonds");
        if lp {
            assert!(predicted > 0, "the predicted path was exercised");
        }
    }
}
