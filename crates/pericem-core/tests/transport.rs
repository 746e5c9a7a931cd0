//! Integration tests of peridynamic water transport (P9)-(P10) and the portlandite
//! reaction (P11), each against a reference that does not come from the code under test:
//! conservation laws, exact solutions, hand-derived lattice sums, symmetry.

use pericem_core::discretization::body::{Body, BodySpec};
use pericem_core::discretization::geometry::Shape;
use pericem_core::error::PericemError;
use pericem_core::physics::properties::Linear;
use pericem_core::physics::reaction::Reaction;
use pericem_core::physics::reaction_laws::StepTrigger;
use pericem_core::physics::transport::{lattice_diffusivity_factor, SteppingPolicy, Transport};

const S: f64 = 0.5;

fn rect(w: f64, h: f64) -> Body {
    Body::build(&BodySpec {
        shape: Shape::Rectangle {
            min: [0.0, 0.0],
            max: [w, h],
        },
        spacing: S,
        neighbours: 20,
        slits: vec![],
        anchor: None,
        quadrature: Default::default(),
        voids: vec![],
        fixed_horizon: None,
    })
    .unwrap()
}

/// Deterministic pseudo-random numbers in [0, 1) (64-bit LCG, top 53 bits).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn find(body: &Body, x: [f64; 2]) -> Option<usize> {
    body.points
        .iter()
        .position(|p| (p[0] - x[0]).abs() < 1e-9 && (p[1] - x[1]).abs() < 1e-9)
}

/// erfc by the continued fraction / series pair (relative accuracy ~1e-12 on [0, 6]),
/// independent of the code under test.
fn erfc(x: f64) -> f64 {
    assert!(x >= 0.0);
    if x < 2.0 {
        // erf series: 2/sqrt(pi) sum (-1)^n x^(2n+1) / (n! (2n+1))
        let mut term = x;
        let mut sum = x;
        for n in 1..200 {
            term *= -x * x / n as f64;
            let t = term / (2 * n + 1) as f64;
            sum += t;
            if t.abs() < 1e-17 {
                break;
            }
        }
        1.0 - 2.0 / std::f64::consts::PI.sqrt() * sum
    } else {
        // Lentz continued fraction: erfc x = exp(-x^2)/sqrt(pi) * 1/(x + 1/2/(x + 1/(x + 3/2/(x + ...))))
        let mut f = x;
        for k in (1..200).rev() {
            f = x + (k as f64 / 2.0) / f;
        }
        (-x * x).exp() / std::f64::consts::PI.sqrt() / f
    }
}

/// The reference erfc against tabulated values (and the front constant erfc^-1(1/2)).
#[test]
fn reference_erfc_is_accurate() {
    for (x, v) in [
        (0.0, 1.0),
        (0.476_936_276_204_469_9, 0.5),
        (1.0, 0.157_299_207_050_285_13),
        (1.999, 0.004_698_443_348_629_488),
        (2.0, 0.004_677_734_981_047_266),
        (3.0, 2.209_049_699_858_544e-5),
    ] {
        assert!(
            (erfc(x) - v).abs() < 1e-13 * v.max(1e-3),
            "erfc({x}) = {} vs {v}",
            erfc(x)
        );
    }
}

/// Test 1: Closed body, random initial w and random degradation state: total water is constant
/// to round-off, and the state relaxes to the initial mean (the only conserved mode).
#[test]
fn closed_body_conserves_water_and_relaxes_to_the_mean() {
    let b = rect(6.0, 4.0);
    let n = b.n_points();
    let mut t = Transport::new(
        &b,
        Linear {
            pristine: 1.4,
            change: 15.3,
        },
        6.0,
    )
    .unwrap();
    let mut rng = Lcg(7);
    let c: Vec<f64> = (0..n).map(|_| rng.next()).collect();
    t.update_properties(&b, &c).unwrap();
    let w0: Vec<f64> = (0..n).map(|_| rng.next()).collect();
    t.set_w(&w0).unwrap();
    let mean = w0.iter().sum::<f64>() / n as f64;
    let m0 = t.total_water();
    assert!((m0 - mean * n as f64 * b.dv).abs() < 1e-12 * m0);
    let dt = 0.9 * t.stable_dt();
    let mut worst: f64 = 0.0;
    for _ in 0..200 {
        t.advance(dt, 10).unwrap();
        worst = worst.max((t.total_water() - m0).abs() / m0);
    }
    eprintln!("closed body: worst relative drift of total water {worst:e} over 2000 steps");
    assert!(worst < 1e-12, "relative drift of total water {worst:e}");
    assert_eq!(t.inflow(), 0.0);
    let spread = t.w().iter().fold(0.0f64, |m, &x| m.max((x - mean).abs()));
    assert!(spread < 1e-6, "not relaxed to the mean: {spread:e}");
}

/// Test 2: Sources (w = 1 on the left edge) and sinks (w = 0 held on the right edge): the
/// change of total water equals the integrated net boundary inflow to round-off.
#[test]
fn change_of_water_equals_integrated_inflow() {
    let b = rect(6.0, 3.0);
    let mut t = Transport::new(
        &b,
        Linear {
            pristine: 1.4,
            change: 15.3,
        },
        6.0,
    )
    .unwrap();
    let c: Vec<f64> = b
        .points
        .iter()
        .map(|p| 0.5 + 0.5 * (p[0] / 6.0) * (p[1] / 3.0))
        .collect();
    t.update_properties(&b, &c).unwrap();
    let mut sources = vec![];
    let mut sinks = vec![];
    for (k, p) in b.points.iter().enumerate() {
        if p[0] < 0.3 {
            t.hold(k).unwrap();
            sources.push(k);
        } else if p[0] > 5.7 {
            t.hold_value(k, 0.0).unwrap();
            sinks.push(k);
        }
    }
    let m0 = t.total_water();
    let dt = t.stable_dt();
    for _ in 0..50 {
        t.advance(dt, 7).unwrap();
        let change = t.total_water() - m0;
        assert!(
            (change - t.inflow()).abs() < 1e-12 * m0.max(t.inflow().abs()),
            "{change} vs {}",
            t.inflow()
        );
    }
    assert!(t.inflow() > 0.0);
    // w stays within the held values (maximum principle at dt = stable_dt)
    assert!(t.w().iter().all(|&x| (-1e-15..=1.0 + 1e-15).contains(&x)));
}

/// Test 3: Uniformly wet region (held at w = 1) against the exact solution of
/// dc/dt = -(K1 + dK (1 - c)) c, c(0) = 1: c = exp(-a t)/(1 - dK phi), a = K1 + dK,
/// phi = (1 - exp(-a t))/a. The dry region (held at w = 0) keeps c = 1. The frozen-rate
/// exponential is first order: halving dt halves the error.
#[test]
fn reaction_matches_the_exact_logistic_solution_at_first_order() {
    let b = rect(4.0, 2.0);
    let n = b.n_points();
    let (k1, dk): (f64, f64) = (22.0, 31.0);
    let a = k1 + dk;
    let t_end: f64 = 0.05;
    let exact = {
        let phi = (1.0 - (-a * t_end).exp()) / a;
        (-a * t_end).exp() / (1.0 - dk * phi)
    };
    let mut errors = vec![];
    for &dt in &[1e-3, 5e-4] {
        let mut tr = Transport::new(
            &b,
            Linear {
                pristine: 1.4,
                change: 15.3,
            },
            6.0,
        )
        .unwrap();
        let wet: Vec<bool> = b.points.iter().map(|p| p[0] <= 2.0 + 1e-9).collect();
        for (p, &is_wet) in wet.iter().enumerate() {
            tr.hold_value(p, if is_wet { 1.0 } else { 0.0 }).unwrap();
        }
        let re = Reaction::new(
            StepTrigger::new(Linear {
                pristine: k1,
                change: dk,
            }),
            n,
        );
        let mut c = vec![1.0; n];
        let steps = (t_end / dt).round() as usize;
        for _ in 0..steps {
            tr.advance(dt, 1).unwrap();
            re.advance(dt, tr.w(), &mut c).unwrap();
            tr.update_properties(&b, &c).unwrap();
        }
        let mut err: f64 = 0.0;
        for p in 0..n {
            if wet[p] {
                err = err.max((c[p] - exact).abs());
                // frozen rate lags the rising K: c is overestimated
                assert!(c[p] > exact);
            } else {
                assert_eq!(c[p], 1.0);
            }
        }
        errors.push(err);
    }
    let ratio = errors[0] / errors[1];
    eprintln!("reaction: exact c(0.05) = {exact}, errors {errors:?}, ratio {ratio}");
    assert!(
        errors[0] < 0.02 * exact,
        "error {} at dt = 1e-3 (exact {exact})",
        errors[0]
    );
    assert!((ratio - 2.0).abs() < 0.1, "error ratio {ratio} (errors {errors:?})");
}

/// Test 4: A step above the bound is refused with an error naming dt (state untouched);
/// subcycling equals the same number of manual substeps; at the bound the discrete
/// maximum principle holds for a rough initial field.
#[test]
fn stability_bound_refuse_and_subcycle() {
    let b = rect(5.0, 3.0);
    let n = b.n_points();
    let mut t = Transport::new(
        &b,
        Linear {
            pristine: 1.4,
            change: 15.3,
        },
        6.0,
    )
    .unwrap();
    let mut rng = Lcg(11);
    let c: Vec<f64> = (0..n).map(|_| rng.next()).collect();
    t.update_properties(&b, &c).unwrap();
    let w0: Vec<f64> = (0..n).map(|_| rng.next()).collect();
    t.set_w(&w0).unwrap();
    t.hold(3).unwrap();
    let bound = t.stable_dt();
    // the bound from the row sums, recomputed here independently from P10
    let mut rows = vec![0.0; n];
    for k in 0..b.bonds.len() {
        let (i, j) = (b.bonds.i[k] as usize, b.bonds.j[k] as usize);
        let kappa = 6.0 * (1.4 + 15.3 * (1.0 - 0.5 * (c[i] + c[j]))) / b.horizon;
        let g = b.dv / b.vh * kappa / b.bonds.len0[k];
        rows[i] += g;
        rows[j] += g;
    }
    let max_row = (0..n).filter(|&p| p != 3).map(|p| rows[p]).fold(0.0, f64::max);
    assert!((bound * max_row - 1.0).abs() < 1e-12);

    let err = t.advance(1.01 * bound, 1).unwrap_err();
    match &err {
        PericemError::Input { field, message } => {
            assert_eq!(field, "dt");
            assert!(message.contains(&format!("{bound:.6e}")), "{message}");
        }
        other => panic!("wrong error {other:?}"),
    }
    assert_eq!(t.w(), &w0_with_hold(&w0, 3)[..]);

    let mut sub = t.clone();
    sub.set_policy(SteppingPolicy::Subcycle { safety: 1.0 }).unwrap();
    let dt = 3.4 * bound;
    let rep = sub.advance(dt, 4).unwrap();
    assert_eq!(rep.substeps_per_step, 4);
    assert_eq!(rep.substep, dt / 4.0);
    let mut manual = t.clone();
    let rep_m = manual.advance(dt / 4.0, 16).unwrap();
    for p in 0..n {
        assert!((sub.w()[p] - manual.w()[p]).abs() <= 1e-15, "point {p}");
    }
    assert!((rep.inflow - rep_m.inflow).abs() <= 1e-15 * rep.inflow.abs().max(1e-300));
    // safety 2 doubles the substeps; steps inside the bound are not split
    let mut sub2 = t.clone();
    sub2.set_policy(SteppingPolicy::Subcycle { safety: 2.0 }).unwrap();
    assert_eq!(sub2.advance(dt, 1).unwrap().substeps_per_step, 7);
    assert_eq!(sub2.advance(0.4 * bound, 1).unwrap().substeps_per_step, 1);

    // maximum principle at exactly the bound: w stays within [min, max] of the data
    let (lo, hi) = w0.iter().fold((1.0f64, 1.0f64), |(l, h), &x| (l.min(x), h.max(x)));
    let mut m = t.clone();
    for _ in 0..100 {
        m.advance(bound, 1).unwrap();
        assert!(m.w().iter().all(|&x| x >= lo - 1e-14 && x <= hi + 1e-14));
    }
}

fn w0_with_hold(w0: &[f64], p: usize) -> Vec<f64> {
    let mut v = w0.to_vec();
    v[p] = 1.0;
    v
}

/// The bulk lattice sums of an interior point of a real body, against the hand-derived
/// shell sums: sum_J Xi_x^2/|Xi| = sum_J Xi_y^2/|Xi| = (1/2) sum_J |Xi|, cross term 0,
/// and D_eff / (C_d D) = dV sum_J Xi_x^2/|Xi| / (2 V_h h).
#[test]
fn bulk_lattice_factor_from_the_bond_sums_of_a_body() {
    let b = rect(8.0, 8.0);
    let centre = find(&b, [4.0, 4.0]).unwrap();
    let (mut sxx, mut syy, mut sxy, mut sr) = (0.0, 0.0, 0.0, 0.0);
    for &k in b.adjacency.bonds(centre) {
        let x = b.bonds.xi0[k as usize];
        let r = b.bonds.len0[k as usize];
        sxx += x[0] * x[0] / r;
        syy += x[1] * x[1] / r;
        sxy += x[0] * x[1] / r;
        sr += r;
    }
    assert!((sxx - syy).abs() < 1e-12 && sxy.abs() < 1e-12 && (sxx - sr / 2.0).abs() < 1e-12);
    // 4 at s/sqrt2, 4 at s, 4 at sqrt2 s, 8 at sqrt(10)/2 s
    let by_hand = S * (4.0 * 0.5f64.sqrt() + 4.0 + 4.0 * 2f64.sqrt() + 8.0 * 10f64.sqrt() / 2.0);
    assert!((sr - by_hand).abs() < 1e-12);
    let g = b.dv * sxx / (2.0 * b.vh * b.horizon);
    assert!((g - lattice_diffusivity_factor(20).unwrap()).abs() < 1e-12);
    assert!((g - 0.1761).abs() < 1e-4, "{g}");
    // continuum value 1/6 (C_d = 6 gives D_eff = D only in the continuum limit)
    assert!(g > 1.0 / 6.0 && g / (1.0 / 6.0) < 1.06);
}

/// Diffusion front in a bar with w = 1 held on its left boundary layer, against the erfc
/// solution: front at 2 erfc^-1(1/2) sqrt(D t), profile w = erfc(x / (2 sqrt(D t))) plus
/// the images of the impermeable right end, with the diffusivity `d_of_bar` (from
/// lattice sums). The held layer is the first full lattice layer, the points with x <= s/2 (the
/// columns x = 0 and x = s/2 together hold as many points as any slab of width s);
/// holding the column x = 0 alone gives a weaker contact that puts the effective
/// boundary about 0.4 cm inside the bar. Returns ((t, front, reference front), max
/// profile error on the centre row).
fn front_run(height: f64, d_of_bar: impl Fn(&Body, f64) -> f64) -> (Vec<(f64, f64, f64)>, f64) {
    let b = rect(20.0, height);
    let d = 1.4;
    let c_d = 6.0;
    let mut t = Transport::new(&b, Linear::constant(d), c_d).unwrap();
    for (k, p) in b.points.iter().enumerate() {
        if p[0] <= 0.5 * S + 1e-9 {
            t.hold(k).unwrap();
        }
    }
    let kappa = c_d * d / b.horizon;
    let d_eff = d_of_bar(&b, kappa);
    // the centre row y = height/2 holds points at x = 0, s, 2s, ...
    let yc = height / 2.0;
    let row: Vec<usize> = (0..=40).map(|k| find(&b, [k as f64 * S, yc]).unwrap()).collect();
    let dt = t.stable_dt() / 1.0001;
    let mut time = 0.0;
    let mut out = vec![];
    let mut profile_err: f64 = 0.0;
    for &t_obs in &[2.5, 5.0, 10.0, 20.0, 40.0] {
        let steps = ((t_obs - time) / dt).ceil() as usize;
        let h = (t_obs - time) / steps as f64;
        t.advance(h, steps).unwrap();
        time = t_obs;
        let w = t.w();
        let k = (0..40).find(|&k| w[row[k]] >= 0.5 && w[row[k + 1]] < 0.5).unwrap();
        let (w0, w1) = (w[row[k]], w[row[k + 1]]);
        let x = S * (k as f64 + (w0 - 0.5) / (w0 - w1));
        // 2 erfc^-1(1/2) = 0.953873
        let x_ref = 2.0 * 0.476_936_276_204_469_9 * (d_eff * t_obs).sqrt();
        out.push((t_obs, x, x_ref));
        for &p in &row {
            let xp = b.points[p][0];
            profile_err = profile_err.max((w[p] - bar_solution(xp, 20.0, d_eff * t_obs)).abs());
        }
    }
    eprintln!("height {height}: D_eff {d_eff}, fronts {out:?}, profile error {profile_err}");
    (out, profile_err)
}

/// w(x, t) on 0 < x < L with w(0) = 1, dw/dx(L) = 0, w(x, 0) = 0, by images:
/// sum_n (-1)^n [erfc((2nL + x)/(2 sqrt(Dt))) + erfc((2(n+1)L - x)/(2 sqrt(Dt)))].
/// `dt_prod` is D t.
fn bar_solution(x: f64, l: f64, dt_prod: f64) -> f64 {
    let r = 2.0 * dt_prod.sqrt();
    let mut sum = 0.0;
    for n in 0..20 {
        let sign = if n % 2 == 0 { 1.0 } else { -1.0 };
        let nf = n as f64;
        sum += sign * (erfc((2.0 * nf * l + x) / r) + erfc((2.0 * (nf + 1.0) * l - x) / r));
    }
    sum
}

fn cross_section_mean(b: &Body, kappa: f64) -> f64 {
    // one x-period (width s) of points in the middle of the bar
    let pts: Vec<usize> = (0..b.n_points())
        .filter(|&p| b.points[p][0] > 8.0 + 1e-9 && b.points[p][0] <= 8.5 + 1e-9)
        .collect();
    let mut total = 0.0;
    for &p in &pts {
        for &k in b.adjacency.bonds(p) {
            let x = b.bonds.xi0[k as usize];
            total += x[0] * x[0] / b.bonds.len0[k as usize];
        }
    }
    kappa * b.dv / (2.0 * b.vh) * total / pts.len() as f64
}

/// Test 5a: Quasi-1D bar 20 x 1.5: the front follows 0.954 sqrt(D_bar t) within s/2, where
/// D_bar is the bar's own cross-section conductance (0.833 of the bulk D_eff: in a bar
/// as narrow as 1.7 h every point is a surface point); the front's growth between
/// t = 10 and 40 gives D_bar within 2 % (independent of any boundary offset).
#[test]
fn front_in_a_narrow_bar_follows_erfc_with_the_bar_diffusivity() {
    let b = rect(20.0, 1.5);
    let kappa = 6.0 * 1.4 / b.horizon;
    let d_bar = cross_section_mean(&b, kappa);
    let (front, profile) = front_run(1.5, cross_section_mean);
    for (t, x, x_ref) in &front {
        assert!((x - x_ref).abs() < 0.5 * S, "t = {t}: front {x} vs {x_ref}");
    }
    assert!(profile < 0.05, "profile error {profile}");
    let (x10, x40) = (front[2].1, front[4].1);
    let d_slope = ((x40 - x10) / (40f64.sqrt() - 10f64.sqrt()) / (2.0 * 0.476_936_276_204_469_9)).powi(2);
    assert!(
        (d_slope / d_bar - 1.0).abs() < 0.02,
        "D from the front speed {d_slope} vs D_bar {d_bar}"
    );
    // D_bar by hand from the lattice's definition, not from the body's bond list: the
    // bar's 7 rows y = 0.75 + b s/2 (b = -3..3) each hold one point of the period; a
    // point's bonds are the offsets (a, b') s/2 with a + b' even, within h, whose row
    // stays in the bar (no x end within h of x = 8)
    let h = (10.0 / std::f64::consts::PI).sqrt() * S;
    let mut total = 0.0;
    for row in -3i64..=3 {
        for a in -6i64..=6 {
            for db in -6i64..=6 {
                if (a + db).rem_euclid(2) != 0 || (a == 0 && db == 0) || (row + db).abs() > 3 {
                    continue;
                }
                let r = 0.5 * S * ((a * a + db * db) as f64).sqrt();
                if r <= h * (1.0 + 1e-9) {
                    total += (0.5 * S * a as f64).powi(2) / r;
                }
            }
        }
    }
    let by_hand = 6.0 * 1.4 / h * (S * S / 2.0) / (2.0 * 10.0 * S * S) * total / 7.0;
    assert!((d_bar - by_hand).abs() < 1e-12 * by_hand, "{d_bar} vs {by_hand}");
    // the narrow bar conducts 0.833 of the bulk (0.83335)
    let ratio = d_bar / (6.0 * 1.4 * lattice_diffusivity_factor(20).unwrap());
    assert!((ratio - 0.833).abs() < 0.0005, "{ratio}");
}

/// Test 5b: A wide strip 20 x 8: on its centre line the front follows 0.954 sqrt(D_eff t) with
/// the bulk D_eff = C_d D g (g = 0.1761 for N = 20) within s/2.
#[test]
fn front_in_a_wide_strip_follows_erfc_with_the_bulk_diffusivity() {
    let (front, profile) = front_run(8.0, |_, _| 6.0 * 1.4 * lattice_diffusivity_factor(20).unwrap());
    for (t, x, x_ref) in &front {
        assert!((x - x_ref).abs() < 0.5 * S, "t = {t}: front {x} vs {x_ref}");
    }
    assert!(profile < 0.05, "profile error {profile}");
}

/// Test 6: Source on the vertical centre line of a rectangle, with a mirror-symmetric
/// degradation field: w stays mirror-symmetric about both centre lines to round-off.
#[test]
fn symmetric_problem_keeps_mirror_symmetry() {
    let (lx, ly) = (8.0, 4.0);
    let b = rect(lx, ly);
    let n = b.n_points();
    let mirror_x: Vec<usize> = b.points.iter().map(|p| find(&b, [lx - p[0], p[1]]).unwrap()).collect();
    let mirror_y: Vec<usize> = b.points.iter().map(|p| find(&b, [p[0], ly - p[1]]).unwrap()).collect();
    let mut t = Transport::new(
        &b,
        Linear {
            pristine: 1.4,
            change: 15.3,
        },
        6.0,
    )
    .unwrap();
    let c: Vec<f64> = b
        .points
        .iter()
        .map(|p| 1.0 - 0.8 * ((p[0] - 4.0).abs() / 4.0) * ((p[1] - 2.0).abs() / 2.0))
        .collect();
    t.update_properties(&b, &c).unwrap();
    let mut held = 0;
    for (k, p) in b.points.iter().enumerate() {
        if (p[0] - lx / 2.0).abs() < 1e-9 {
            t.hold(k).unwrap();
            held += 1;
        }
    }
    assert!(held > 0);
    let dt = t.stable_dt();
    let mut asym: f64 = 0.0;
    for _ in 0..40 {
        t.advance(dt, 10).unwrap();
        for p in 0..n {
            asym = asym.max((t.w()[p] - t.w()[mirror_x[p]]).abs());
            asym = asym.max((t.w()[p] - t.w()[mirror_y[p]]).abs());
        }
    }
    eprintln!("symmetry: max mirror asymmetry {asym:e}");
    assert!(asym < 1e-13, "asymmetry {asym:e}");
    // the run is not trivial: water has spread towards both ends
    let end = find(&b, [1.0, 2.0]).unwrap();
    assert!(t.w()[end] > 0.05);
}

/// Test 7: Current configuration: a uniform stretch by (1 + e) divides every bond weight by
/// (1 + e), so a run of n steps of dt on the stretched body equals n steps of
/// dt / (1 + e) on the reference body.
#[test]
fn uniform_stretch_rescales_time() {
    let b = rect(5.0, 3.0);
    let n = b.n_points();
    let e = 0.02;
    let mut rng = Lcg(5);
    let w0: Vec<f64> = (0..n).map(|_| rng.next()).collect();
    let mut a = Transport::new(&b, Linear::constant(1.4), 6.0).unwrap();
    a.set_w(&w0).unwrap();
    a.hold(0).unwrap();
    let mut s = a.clone();
    let u: Vec<[f64; 2]> = b.points.iter().map(|p| [e * p[0], e * p[1]]).collect();
    s.set_lengths(&b, &u).unwrap();
    let dt = 0.5 * a.stable_dt();
    s.advance(dt, 100).unwrap();
    a.advance(dt / (1.0 + e), 100).unwrap();
    for p in 0..n {
        assert!((s.w()[p] - a.w()[p]).abs() < 1e-13, "point {p}");
    }
    // one step visits every bond of the body once
    assert_eq!(s.step_cost_bonds(), b.bonds.len());
}
