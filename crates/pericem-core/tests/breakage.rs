//! The staged breakage schedule with linear prediction between breaks: whatever the
//! predicted path (one linear step, or one iterated to equilibrium by chord steps), the
//! solve ends in a converged equilibrium with no bond beyond its limit, and broken
//! bonds stay broken and carry no force.

use pericem_core::discretization::geometry::Shape;
use pericem_core::model::Model;
use pericem_core::physics::bond_laws::BondLaw;
use pericem_core::physics::constraints::ConstraintKind;
use pericem_core::solvers::breakage::BreakageSchedule;
use pericem_core::solvers::stability::equilibrium;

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
            cs(
                "bottom",
                Shape::Rectangle {
                    min: [-1.0, -1.0],
                    max: [w + 1.0, layer],
                },
                ConstraintKind::Fixed { value: [0.0, 0.0] },
            ),
            cs(
                "top",
                Shape::Rectangle {
                    min: [-1.0, h - layer],
                    max: [w + 1.0, h + 1.0],
                },
                ConstraintKind::Fixed { value: [0.0, 1.0] },
            ),
        ],
    );
    sp.body.slits = vec![pericem_core::discretization::geometry::Slit {
        a: [0.0, 1.0],
        b: [1.0, 1.0],
        width: 0.0125,
    }];
    sp.tension_limit = true;
    sp.compression_limit = true;
    sp.breakage = BreakageSchedule {
        linear_prediction,
        ..Default::default()
    };
    Model::build(&sp).unwrap()
}

#[test]
fn every_solve_ends_in_equilibrium_with_no_overstrained_bond() {
    for (lp, converged) in [(true, false), (false, false), (true, true)] {
        let mut m = if converged { strip_converged() } else { strip(lp) };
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
            assert!(
                work.is_empty(),
                "lp {lp}, step {step}: {} bonds beyond the limit",
                work.len()
            );
            // a converged equilibrium: the residual is at Newton's tolerance
            let r = m.mechanics.residual(&m.body, lambda);
            let rn = r.iter().map(|v| v * v).sum::<f64>().sqrt();
            let f = m.mechanics.constraint_forces(&m.body, lambda);
            let reaction = f.iter().map(|p| p[1].abs()).sum::<f64>();
            peak = peak.max(reaction);
            assert!(
                rn <= 1e-6 * peak,
                "lp {lp}, step {step}: residual {rn} against the peak reaction {peak}"
            );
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

/// The schedule without its two shortcuts, as a reference: a new overstrain
/// scan for every stage (written out here), and every evaluation computing its bond
/// forces afresh. The shortcuts (one scan per unchanged state; a prediction reading
/// the forces its scan computed) must give the same bits.
fn reference_solve(
    m: &mut Model,
    lambda: f64,
    schedule: &BreakageSchedule,
    work: &mut Vec<(f64, u32)>,
) -> (usize, usize, usize, usize, bool) {
    let (mech, body) = (&mut m.mechanics, &m.body);
    let (mut rounds, mut predictions, mut newton, mut broken) = (0, 0, 0, 0);
    let (mut equilibrated, mut predicted, mut confirm) = (false, false, false);
    for k in 0..schedule.stages.max(1) {
        let g = schedule.inflation(k);
        loop {
            if !equilibrated && !predicted {
                if schedule.linear_prediction && rounds > 0 && !confirm && mech.predict(body, lambda).is_ok() {
                    predicted = true;
                    predictions += 1;
                } else {
                    let nr = mech.solve(body, lambda);
                    newton += nr.iterations;
                    if nr.failure.is_some() {
                        return (rounds, predictions, newton, broken, true);
                    }
                    equilibrated = true;
                    confirm = false;
                }
            }
            // the plain scan, independent of `Mechanics::overstrained`
            work.clear();
            for b in 0..body.bonds.len() {
                if !mech.intact()[b] || mech.unbreakable()[b] {
                    continue;
                }
                let (i, j) = (body.bonds.i[b] as usize, body.bonds.j[b] as usize);
                let xi0 = body.bonds.xi0[b];
                let xi = [
                    xi0[0] + mech.u()[j][0] - mech.u()[i][0],
                    xi0[1] + mech.u()[j][1] - mech.u()[i][1],
                ];
                let o = mech
                    .law()
                    .overstrain(&mech.law().bonds()[b], (xi[0] * xi[0] + xi[1] * xi[1]).sqrt());
                if o > g {
                    work.push((o, b as u32));
                }
            }
            if work.is_empty() {
                if predicted {
                    predicted = false;
                    confirm = true;
                    continue;
                }
                break;
            }
            rounds += 1;
            let top = work.iter().fold(0.0f64, |a, w| a.max(w.0));
            let cut = (schedule.batch_ratio.min(1.0 - schedule.tie_tolerance) * top).max(g);
            for &(o, b) in work.iter() {
                if o >= cut {
                    mech.break_bond(body, b as usize);
                    broken += 1;
                }
            }
            equilibrated = false;
            predicted = false;
            mech.update_detached_after_breaks(body);
        }
    }
    (rounds, predictions, newton, broken, false)
}

#[test]
fn shared_scans_and_kept_forces_give_the_same_bits_as_the_plain_schedule() {
    let mut fast = strip(true);
    let mut plain = strip(true);
    let sched = fast.spec_breakage.clone();
    let (mut w1, mut w2) = (Vec::new(), Vec::new());
    let mut cascades = 0;
    for step in 1..=12 {
        let lambda = 2.5e-4 * step as f64;
        let rep = pericem_core::solvers::breakage::solve_with_breakage(
            &mut fast.mechanics,
            &fast.body,
            lambda,
            &sched,
            &mut w1,
        );
        let (rounds, predictions, newton, broken, failed) = reference_solve(&mut plain, lambda, &sched, &mut w2);
        assert_eq!(
            (
                rep.rounds,
                rep.predictions,
                rep.newton_iterations,
                rep.broken,
                rep.failure.is_some()
            ),
            (rounds, predictions, newton, broken, failed),
            "step {step}"
        );
        assert!(
            fast.mechanics.intact() == plain.mechanics.intact(),
            "step {step}: broken bonds differ"
        );
        assert!(
            fast.mechanics.u() == plain.mechanics.u(),
            "step {step}: displacements differ (bitwise)"
        );
        // a second prediction in one solve follows a scan of a predicted state: the
        // path that reads the scan's forces
        cascades += (rep.predictions >= 2) as usize;
        if failed {
            break;
        }
    }
    assert!(cascades > 0, "no cascade exercised the kept forces");
}

/// The strip with the converged prediction (`converged_prediction`).
fn strip_converged() -> Model {
    let mut m = strip(true);
    m.spec_breakage.converged_prediction = true;
    m
}

#[test]
fn a_converged_prediction_is_an_equilibrium_of_the_newton_test() {
    // break the most strained bonds of an equilibrium, then compare the chord-iterated
    // prediction with a Newton solve from the same state
    let mut m = strip_converged();
    let lambda = 2.5e-3;
    let mut work = Vec::new();
    assert!(m.mechanics.solve(&m.body, lambda).failure.is_none());
    m.mechanics.overstrained(&m.body, 0.5, &mut work);
    work.sort_by(|a, b| b.0.total_cmp(&a.0));
    assert!(
        work.len() >= 3,
        "the strip is strained at this load: {} bonds",
        work.len()
    );
    let mut newton = strip_converged();
    newton.mechanics.u_mut().copy_from_slice(m.mechanics.u());
    for mech in [&mut m.mechanics, &mut newton.mechanics] {
        for &(_, b) in &work[..3] {
            mech.break_bond(&m.body, b as usize);
        }
    }
    assert!(newton.mechanics.solve(&newton.body, lambda).failure.is_none());
    let steps = m
        .mechanics
        .predict_to_equilibrium(&m.body, lambda, 8, 1.0)
        .expect("the chord iteration converges");
    assert!(steps >= 2, "one linear step is not an equilibrium: {steps}");
    let r = m.mechanics.residual(&m.body, lambda);
    let rn = r.iter().map(|v| v * v).sum::<f64>().sqrt();
    let f = m.mechanics.constraint_forces(&m.body, lambda);
    let reaction = f.iter().map(|p| p[1].abs()).sum::<f64>();
    assert!(rn <= 1e-6 * reaction, "residual {rn} against the reaction {reaction}");
    let umax = newton
        .mechanics
        .u()
        .iter()
        .fold(0.0f64, |a, p| a.max(p[0].abs()).max(p[1].abs()));
    let dmax = m
        .mechanics
        .u()
        .iter()
        .zip(newton.mechanics.u())
        .fold(0.0f64, |a, (p, q)| a.max((p[0] - q[0]).abs()).max((p[1] - q[1]).abs()));
    assert!(
        dmax <= 1e-6 * umax,
        "the two equilibria differ by {dmax} (displacements up to {umax})"
    );
}

#[test]
fn the_converged_prediction_takes_the_exact_paths_break_decisions() {
    // the exact path makes a full Newton solve after every round of breaks; the
    // converged prediction replaces it by chord steps on the reused factorization, so
    // the same bonds must break in the same rounds, load step by load step. (On this
    // small strip the one-step prediction happens to agree too; the column test
    // `tests/test_column_prediction.py` has an input where it does not.)
    let mut fast = strip_converged();
    let mut exact = strip(false);
    let (s_fast, s_exact) = (fast.spec_breakage.clone(), exact.spec_breakage.clone());
    let (mut w1, mut w2) = (Vec::new(), Vec::new());
    let (mut predictions, mut solves_fast, mut solves_exact) = (0, 0, 0);
    for step in 1..=12 {
        let lambda = 2.5e-4 * step as f64;
        let a = equilibrium(&mut fast.mechanics, &fast.body, lambda, true, &s_fast, &mut w1);
        let b = equilibrium(&mut exact.mechanics, &exact.body, lambda, true, &s_exact, &mut w2);
        assert_eq!(
            (a.rounds, a.broken, a.failure.is_some()),
            (b.rounds, b.broken, b.failure.is_some()),
            "step {step}"
        );
        assert!(
            fast.mechanics.intact() == exact.mechanics.intact(),
            "step {step}: broken bonds differ"
        );
        predictions += a.predictions;
        solves_fast += a.solves;
        solves_exact += b.solves;
        if a.failure.is_some() {
            break;
        }
    }
    assert!(exact.mechanics.broken_count() > 20, "the crack grew");
    assert!(
        predictions > 0 && solves_fast < solves_exact,
        "predictions {predictions}, solves {solves_fast} against {solves_exact}"
    );
}
