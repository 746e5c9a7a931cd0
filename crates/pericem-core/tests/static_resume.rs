//! Resuming a load-stepping run from a checkpoint (`drivers/static_load.rs`) is exact: the
//! resumed steps are, to the bit, the steps a run from zero takes, on the same grid and on
//! a grid refined after the checkpoint (the refinement passes of A4 and A5 resume there).

mod common;

use common::{rect, spec};
use pericem_core::discretization::geometry::Shape;
use pericem_core::drivers::static_load::{resume_static, run_static, run_static_checkpointed, StepRecord, StopRule};
use pericem_core::model::{Model, ProblemSpec};

/// A 4 x 6 cm specimen with an edge slit at mid-height, clamped in layers at the bottom
/// and pulled at the top (1e-4 of the height per unit load factor): it cracks from the
/// slit and the top reaction peaks, then falls.
fn notched_tension() -> ProblemSpec {
    let (w, hgt, layer, strain) = (4.0, 6.0, 0.6, 1e-4);
    let mut sp = spec(rect(w, hgt), 0.5, common::tension_rollers(w, hgt, layer, strain * hgt));
    sp.body.slits = vec![pericem_core::discretization::geometry::Slit {
        a: [-1.0, hgt / 2.0],
        b: [1.0, hgt / 2.0],
        width: 0.05,
    }];
    sp.tension_limit = true;
    sp.no_fail = vec![
        Shape::Rectangle {
            min: [-1.0, -1.0],
            max: [w + 1.0, 1.5],
        },
        Shape::Rectangle {
            min: [-1.0, hgt - 1.5],
            max: [w + 1.0, hgt + 1.0],
        },
    ];
    sp
}

const STOP: StopRule = StopRule {
    constraint: 1,
    component: 1,
    fraction: 0.3,
};

fn assert_same(a: &[StepRecord], b: &[StepRecord]) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert_eq!(x.load_factor.to_bits(), y.load_factor.to_bits());
        for (p, q) in x.reactions.iter().zip(&y.reactions) {
            assert_eq!(
                [p[0].to_bits(), p[1].to_bits()],
                [q[0].to_bits(), q[1].to_bits()],
                "at {}",
                x.load_factor
            );
        }
        assert_eq!(x.broken_total, y.broken_total);
        assert_eq!(x.report.newton_iterations, y.report.newton_iterations);
        assert_eq!(x.report.rounds, y.report.rounds);
        assert_eq!(x.report.failure, y.report.failure);
    }
}

fn same_state(a: &Model, b: &Model) {
    for (p, q) in a.mechanics.u().iter().zip(b.mechanics.u()) {
        assert_eq!([p[0].to_bits(), p[1].to_bits()], [q[0].to_bits(), q[1].to_bits()]);
    }
    assert_eq!(a.mechanics.intact(), b.mechanics.intact());
}

fn grid(lo: f64, hi: f64, d: f64) -> Vec<f64> {
    let n = ((hi - lo) / d + 1e-7).floor() as usize;
    (1..=n).map(|k| lo + d * k as f64).collect()
}

#[test]
fn resumed_steps_repeat_the_run_from_zero_to_the_bit() {
    let sp = notched_tension();
    let steps = grid(0.0, 4.0, 0.1);
    let mut full = Model::build(&sp).unwrap();
    let from_zero = run_static(&mut full, &steps, &sp.breakage, Some(&STOP)).unwrap();
    // the run cracks: a peak with steps before it and a fall after it
    let force: Vec<f64> = from_zero.iter().map(|r| r.reactions[1][1].abs()).collect();
    let k_peak = (0..force.len()).fold(0, |k, i| if force[i] > force[k] { i } else { k });
    assert!(
        k_peak >= 2 && k_peak + 1 < force.len(),
        "peak at step {k_peak} of {}",
        force.len()
    );
    assert!(from_zero[k_peak + 1..].iter().any(|r| r.broken_total > 0));
    // and the solver reuses factorizations across steps, so a checkpoint must carry the
    // factor and its Woodbury correction, not only the displacements
    assert!(full.mechanics.n_factorizations() < from_zero.len());

    let mut m = Model::build(&sp).unwrap();
    let (same, cp) = run_static_checkpointed(&mut m, &steps, &sp.breakage, Some(&STOP)).unwrap();
    assert_same(&same, &from_zero);
    let cp = cp.expect("a checkpoint before the peak");
    assert_eq!(cp.steps, k_peak);
    assert_eq!(cp.load_factor, Some(steps[k_peak - 1]));

    // the same grid after the checkpoint
    let r = resume_static(&cp, &steps[k_peak..], &sp.breakage, Some(&STOP)).unwrap();
    assert_same(&r.records, &from_zero[k_peak..]);
    same_state(&r.model, &full);

    // a grid ten times finer on the bracket around the peak, as A4's refinement pass
    let (lo, hi) = (steps[k_peak - 1], steps[k_peak + 1]);
    let mut refined: Vec<f64> = grid(lo, hi - 1e-9, 0.01);
    refined.extend_from_slice(&steps[k_peak + 1..]);
    let mut union: Vec<f64> = steps[..k_peak].to_vec();
    union.extend_from_slice(&refined);
    let mut again = Model::build(&sp).unwrap();
    let refined_from_zero = run_static(&mut again, &union, &sp.breakage, Some(&STOP)).unwrap();
    let r = resume_static(&cp, &refined, &sp.breakage, Some(&STOP)).unwrap();
    assert_same(&r.records, &refined_from_zero[k_peak..]);
    same_state(&r.model, &again);
}
