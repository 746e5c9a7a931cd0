//! Mechanics checks against independent references: finite-difference tangent, rigid
//! motions, the lattice's exact homogeneous response, and penalty insensitivity.

use pericem_core::discretization::geometry::Shape;
use pericem_core::drivers::static_load::run_static;
use pericem_core::model::{Model, StateRegion};
use pericem_core::physics::constraints::ConstraintKind;
use pericem_core::physics::measures::{deformation_gradient, lattice_stiffness};

mod common;
use common::{cs, rect, spec};

#[test]
fn tangent_matches_finite_difference_of_residual() {
    let mut sp = spec(
        rect(2.0, 1.5),
        0.5,
        vec![
            cs(
                "pin",
                Shape::Disk {
                    centre: [0.0, 0.0],
                    radius: 0.6,
                },
                ConstraintKind::Pin {
                    centre: [0.0, 0.0],
                    displacement: [0.01, 0.0],
                },
            ),
            cs(
                "slide",
                Shape::Disk {
                    centre: [2.0, 1.5],
                    radius: 0.6,
                },
                ConstraintKind::SliderPin {
                    centre: [2.0, 1.5],
                    direction: [0.0, -1.0],
                    force: 1e-3,
                },
            ),
            cs(
                "roll",
                Shape::Disk {
                    centre: [2.0, 0.0],
                    radius: 0.3,
                },
                ConstraintKind::Roller {
                    normal: [0.0, 1.0],
                    value: 0.0,
                },
            ),
        ],
    );
    sp.state = vec![StateRegion {
        region: Shape::Disk {
            centre: [1.0, 0.75],
            radius: 0.6,
        },
        c: 0.3,
    }];
    let mut m = Model::build(&sp).unwrap();
    let n = m.mechanics.n_unknowns();
    // a generic, non-symmetric state
    for k in 0..n {
        m.mechanics.set_unknown(k, 1e-2 * ((k as f64) * 1.7).sin());
    }
    // pin groups stretched radially outward (g > 0), where the pin tangent is exact
    // (for g < 0 its indefinite transverse part is dropped by design: constraints.rs)
    for (c, ctr) in [(0usize, [0.0, 0.0]), (1usize, [2.0, 1.5])] {
        let pts = m.mechanics.constraints()[c].points.clone();
        for p in pts {
            let x = m.body.points[p as usize];
            let d = [x[0] - ctr[0], x[1] - ctr[1]];
            let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
            if l > 0.0 {
                let u = m.mechanics.u()[p as usize];
                m.mechanics.u_mut()[p as usize] = [u[0] + 0.05 * d[0] / l, u[1] + 0.05 * d[1] / l];
            }
        }
    }
    let lf = 0.8;
    let a = m.mechanics.dense_tangent(&m.body, lf);
    let h = 1e-7;
    let mut worst: f64 = 0.0;
    let scale = a.iter().flatten().fold(0.0f64, |s, v| s.max(v.abs()));
    for k in 0..n {
        let v0 = m.mechanics.get_unknown(k);
        m.mechanics.set_unknown(k, v0 + h);
        let rp = m.mechanics.residual(&m.body, lf);
        m.mechanics.set_unknown(k, v0 - h);
        let rm = m.mechanics.residual(&m.body, lf);
        m.mechanics.set_unknown(k, v0);
        for ((&p, &q), row) in rp.iter().zip(&rm).zip(&a) {
            let fd = (p - q) / (2.0 * h);
            worst = worst.max((fd - row[k]).abs());
        }
    }
    assert!(worst < 1e-6 * scale, "worst {worst} scale {scale}");
}

#[test]
fn rigid_motions_produce_no_bond_force() {
    let mut sp = spec(rect(3.0, 2.0), 0.5, vec![]);
    // free body: switch off the (tiny, documented) stabilization and hold springs
    sp.solver.stabilization = 0.0;
    sp.solver.detached_spring = 0.0;
    let mut m = Model::build(&sp).unwrap();
    let th: f64 = 0.3;
    let (cth, sth) = (th.cos(), th.sin());
    for p in 0..m.body.n_points() {
        let x = m.body.points[p];
        m.mechanics.u_mut()[p] = [
            cth * x[0] - sth * x[1] + 0.7 - x[0],
            sth * x[0] + cth * x[1] - 0.2 - x[1],
        ];
    }
    let r = m.mechanics.residual(&m.body, 0.0);
    let fmax = r.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let k = pericem_core::physics::bond_laws::BondLaw::stiffness_scale(m.mechanics.law());
    assert!(fmax < 1e-12 * k * m.body.dv, "{fmax}");
}

/// The A2 tension specimen (4 x 8 cm, clamped layers 0.6 cm) at a strain of 1e-4 per unit
/// load factor.
fn tension_spec(beta: f64, spacing: f64) -> pericem_core::model::ProblemSpec {
    let w = 4.0;
    let hgt = 8.0;
    let strain = 1e-4;
    let layer = 0.6;
    let mut sp = spec(
        rect(w, hgt),
        spacing,
        common::tension_rollers(w, hgt, layer, strain * hgt),
    );
    sp.solver.penalty_beta = beta;
    sp
}

/// Plane-strain tension (SCENARIOS.md A2): interior moduli against the lattice's exact
/// homogeneous response.
fn tension(beta: f64, spacing: f64) -> (f64, f64) {
    let (w, hgt) = (4.0, 8.0);
    let mut m = Model::build(&tension_spec(beta, spacing)).unwrap();
    let rec = run_static(&mut m, &[1.0], &Default::default(), None).unwrap();
    assert!(rec[0].report.failure.is_none());
    let f = deformation_gradient(&m.body, m.mechanics.u());
    // central region, away from penalty layers and free surfaces
    let mut e11 = 0.0;
    let mut e22 = 0.0;
    let mut cnt = 0.0;
    for (x, fp) in m.body.points.iter().zip(&f) {
        if (x[0] - w / 2.0).abs() < 0.6 && (x[1] - hgt / 2.0).abs() < 1.0 {
            e11 += fp[0][0] - 1.0;
            e22 += fp[1][1] - 1.0;
            cnt += 1.0;
        }
    }
    let (e11, e22) = (e11 / cnt, e22 / cnt);
    // mean axial stress from the top reaction
    let fy = rec[0].reactions[1][1];
    let stress = fy / w;
    (stress / e22, -e11 / e22)
}

#[test]
fn tension_interior_poisson_ratio_matches_lattice_tensor() {
    let c = lattice_stiffness(20, 0.5).unwrap();
    let nu_lattice = c[1] / c[2];
    let (_, nu) = tension(1e3, 0.5);
    assert!(
        (nu - nu_lattice).abs() / nu_lattice < 0.01,
        "nu {nu} lattice {nu_lattice}"
    );
}

#[test]
fn tension_is_insensitive_to_penalty_factor() {
    let (e2, n2) = tension(1e2, 0.5);
    let (e4, n4) = tension(1e4, 0.5);
    assert!((e2 - e4).abs() / e4 < 0.01, "{e2} {e4}");
    assert!((n2 - n4).abs() / n4 < 0.01, "{n2} {n4}");
}

/// The connectivity shortcut after breaks (`update_detached_after_breaks`) gives the
/// same detached points as the full union-find, round after round, while bonds break
/// in scattered batches and along two lines that finally cut a corner fragment off.
#[test]
fn connectivity_shortcut_equals_the_full_update() {
    let pin = |x: f64| {
        cs(
            "pin",
            Shape::Disk {
                centre: [x, 0.0],
                radius: 0.3,
            },
            ConstraintKind::Pin {
                centre: [x, 0.0],
                displacement: [0.0, 0.0],
            },
        )
    };
    let sp = spec(rect(4.0, 3.0), 0.25, vec![pin(0.5)]);
    let mut fast = Model::build(&sp).unwrap();
    let mut full = Model::build(&sp).unwrap();
    let body = &fast.body;
    let nb = body.bonds.len();
    // a bond crosses the cut when its ends lie on both sides of x = 3 (above y = 2) or of
    // y = 2 (right of x = 3): the corner [3, 4] x [2, 3] comes off once all are broken
    let side = |p: [f64; 2]| p[0] > 3.0 && p[1] > 2.0;
    let crossing: Vec<usize> = (0..nb)
        .filter(|&b| side(body.points[body.bonds.i[b] as usize]) != side(body.points[body.bonds.j[b] as usize]))
        .collect();
    let mut order: Vec<usize> = Vec::new();
    let mut state = 12345u64;
    let mut scattered = Vec::new();
    for _ in 0..200 {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        scattered.push((state >> 33) as usize % nb);
    }
    // interleave: scattered breaks, then the cut in batches of 7
    for (k, chunk) in crossing.chunks(7).enumerate() {
        order.extend_from_slice(&scattered[(k * 5).min(200)..((k + 1) * 5).min(200)]);
        order.extend_from_slice(chunk);
    }
    let mut rounds_with_change = 0;
    for batch in order.chunks(6) {
        for &b in batch {
            fast.mechanics.break_bond(&fast.body, b);
            full.mechanics.break_bond(&full.body, b);
        }
        let before = fast.mechanics.detached().to_vec();
        fast.mechanics.update_detached_after_breaks(&fast.body);
        full.mechanics.update_detached(&full.body);
        assert_eq!(fast.mechanics.detached(), full.mechanics.detached());
        rounds_with_change += (fast.mechanics.detached() != before.as_slice()) as usize;
    }
    // the corner did come off (and maybe single points cut by the scattered breaks)
    let corner = (0..fast.body.n_points()).filter(|&p| side(fast.body.points[p])).count();
    assert!(corner > 10);
    assert!((0..fast.body.n_points())
        .filter(|&p| side(fast.body.points[p]))
        .all(|p| fast.mechanics.detached()[p]));
    assert!(rounds_with_change >= 1);
}

/// Breaks every bond of point `p` but `keep`, in index order.
fn strip_point(m: &mut Model, p: usize, keep: usize) -> Vec<bool> {
    let bonds: Vec<usize> = (0..m.body.bonds.len())
        .filter(|&b| m.body.bonds.i[b] as usize == p || m.body.bonds.j[b] as usize == p)
        .collect();
    assert!(bonds.len() > keep + 2);
    let mut held_after = Vec::new();
    for &b in &bonds[..bonds.len() - keep] {
        m.mechanics.break_bond(&m.body, b);
        held_after.push(m.mechanics.held()[p]);
    }
    held_after
}

#[test]
fn a_point_left_with_two_bonds_is_held_by_the_detached_spring() {
    let pin = |x: f64, ux: f64| {
        cs(
            "pin",
            Shape::Disk {
                centre: [x, 0.0],
                radius: 0.3,
            },
            ConstraintKind::Pin {
                centre: [x, 0.0],
                displacement: [ux, 0.0],
            },
        )
    };
    // the right pin pulled by 5e-3 cm: the plate is stretched
    let sp = spec(rect(4.0, 3.0), 0.25, vec![pin(0.5, 0.0), pin(3.5, 5e-3)]);
    let mut m = Model::build(&sp).unwrap();
    let p = (0..m.body.n_points())
        .min_by(|&a, &b| {
            let d = |q: usize| (m.body.points[q][0] - 2.0).powi(2) + (m.body.points[q][1] - 1.5).powi(2);
            d(a).partial_cmp(&d(b)).unwrap()
        })
        .unwrap();
    // held exactly when the third-last bond breaks (two left), not before
    let held = strip_point(&mut m, p, 2);
    assert!(held[..held.len() - 1].iter().all(|h| !h) && held[held.len() - 1]);
    assert!(m.mechanics.detached()[p]);
    assert_eq!(m.mechanics.n_weak_holds(), 1);
    // its neighbours lost one bond each: not weak
    assert_eq!((0..m.body.n_points()).filter(|&q| m.mechanics.held()[q]).count(), 1);
    // the connectivity update keeps it held (it is still bonded to the structure)
    m.mechanics.update_detached(&m.body);
    assert!(m.mechanics.detached()[p]);
    // the stretched equilibrium converges with the point on its spring
    let r = m.mechanics.solve(&m.body, 1.0);
    assert!(r.failure.is_none(), "{:?}", r.failure);

    // switched off: the same breaks hold nothing
    let mut sp0 = sp.clone();
    sp0.solver.weak_point_bonds = 0;
    let mut m0 = Model::build(&sp0).unwrap();
    assert!(strip_point(&mut m0, p, 2).iter().all(|h| !h));
    assert_eq!(m0.mechanics.n_weak_holds(), 0);
    let r0 = m0.mechanics.solve(&m0.body, 1.0);
    assert!(r0.failure.is_none(), "{:?}", r0.failure);
    // the spring (1e-6 of the point stiffness, anchored where the point was: here at
    // u = 0, before the plate was stretched) is negligible. It pulls the point with
    // 1e-6 of the point stiffness times |u_p - hold| (half the largest displacement),
    // which its two bonds pass to the plate. A point force moves its neighbourhood by
    // at most about the family size (20) times a uniform load would, so the rest of
    // the plate moves by at most 20 * 1e-6 * 0.5 = 1e-5 of the largest displacement.
    // The point itself moves by less than 1e-3 of its own: its two bonds are a tenth
    // of a full family's stiffness.
    let umax = m0
        .mechanics
        .u()
        .iter()
        .fold(0.0f64, |a, v| a.max(v[0].abs()).max(v[1].abs()));
    assert!(umax > 1e-3);
    let diff = |q: usize| {
        (m.mechanics.u()[q][0] - m0.mechanics.u()[q][0]).hypot(m.mechanics.u()[q][1] - m0.mechanics.u()[q][1])
    };
    let rest = (0..m.body.n_points())
        .filter(|&q| q != p)
        .map(diff)
        .fold(0.0f64, f64::max);
    assert!(
        rest <= 1e-5 * umax,
        "the held point moves the rest of the plate by {rest} (u max {umax})"
    );
    let up = m0.mechanics.u()[p][0].hypot(m0.mechanics.u()[p][1]);
    assert!(
        up > 1e-4 && diff(p) <= 1e-3 * up,
        "the held point moves by {} of its {up}",
        diff(p)
    );
    // a point stripped of every bond is detached by connectivity, not counted as weak
    let mut m1 = Model::build(&sp).unwrap();
    let held = strip_point(&mut m1, p, 0);
    assert_eq!(m1.mechanics.n_weak_holds(), 1); // held on the way, at two bonds left
    assert!(held[held.len() - 1]);
    m1.mechanics.update_detached(&m1.body);
    assert!(m1.mechanics.detached()[p]);
}

/// The load-step predictor (`SolverOptions::load_step_predictor`) changes where Newton
/// starts, not the equilibrium: over eight equal steps of the elastic tension specimen
/// the reactions with and without it agree to well within the residual tolerance, and
/// from the third step on (two smooth steps to extrapolate from, three from the fourth)
/// Newton takes fewer iterations with it.
#[test]
fn load_step_predictor_reaches_the_same_equilibria_in_fewer_iterations() {
    let steps: Vec<f64> = (1..=8).map(|k| k as f64 * 5.0).collect();
    let run = |predict: bool| {
        let mut sp = tension_spec(1e3, 0.5);
        sp.solver.load_step_predictor = predict;
        let mut m = Model::build(&sp).unwrap();
        run_static(&mut m, &steps, &Default::default(), None).unwrap()
    };
    let (on, off) = (run(true), run(false));
    assert_eq!(on.len(), steps.len());
    for (a, b) in on.iter().zip(&off) {
        assert!(a.report.failure.is_none() && b.report.failure.is_none());
        let (fa, fb) = (a.reactions[1][1], b.reactions[1][1]);
        assert!(
            (fa - fb).abs() <= 1e-6 * fb.abs(),
            "step {}: {fa} vs {fb}",
            a.load_factor
        );
    }
    let its = |r: &[pericem_core::drivers::static_load::StepRecord]| -> usize {
        r[2..].iter().map(|s| s.report.newton_iterations).sum()
    };
    assert!(its(&on) < its(&off), "{} vs {}", its(&on), its(&off));
    // the first two steps have nothing to extrapolate from: the same iterations
    for k in 0..2 {
        assert_eq!(on[k].report.newton_iterations, off[k].report.newton_iterations);
    }
}
