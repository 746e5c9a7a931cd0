//! The transport-only driver (A7, A8) takes the coupled column's own fractional step
//! (`drivers::reactive_transport`). References: the exact solution of (P11) under a
//! constant rate, water conservation against the recorded inflow, and the step-for-step
//! equality of the driver with a hand-written loop over `ReactiveTransport::step`.

use pericem_core::discretization::body::Body;
use pericem_core::drivers::reactive_transport::{Conductances, ReactiveTransport};
use pericem_core::drivers::transport_only::{run_transport, run_transport_with, TransportSpec};
use pericem_core::physics::properties::{Linear, Material};
use pericem_core::physics::reaction::Reaction;
use pericem_core::physics::reaction_laws::StepTrigger;
use pericem_core::physics::transport::{SteppingPolicy, Transport};

/// A 4 x 2 cm bar, wetted from its left edge, nominal material, 20 neighbours.
fn bar(reaction: bool) -> TransportSpec {
    serde_json::from_value(serde_json::json!({
        "body": {"shape": {"kind": "rectangle", "min": [0.0, 0.0], "max": [4.0, 2.0]},
                 "spacing": 0.5, "neighbours": 20},
        "material": Material::nominal(),
        "coefficients": {"c_k": 9.0, "c_t": 0.96, "c_c": 1.19, "c_d": 5.7},
        "sources": [{"region": {"kind": "rectangle", "min": [-0.1, -0.1], "max": [0.1, 2.1]}}],
        "dt": 1.0e-3,
        "times": [0.05, 0.1, 0.2],
        "reaction": reaction,
        "policy": "subcycle",
    }))
    .unwrap()
}

/// Water transport on `body` as the driver builds it for `bar`: its source held at 1,
/// subcycling.
fn wetted(body: &Body, spec: &TransportSpec) -> Transport {
    let mut t = Transport::from_material(body, &spec.material, &spec.coefficients).unwrap();
    for p in body.select(&spec.sources[0].region) {
        t.hold_value(p as usize, 1.0).unwrap();
    }
    t.set_policy(SteppingPolicy::Subcycle { safety: 1.0 }).unwrap();
    t
}

#[test]
fn a_constant_rate_on_held_water_gives_the_exact_exponential() {
    let mut spec = bar(true);
    spec.material.reaction_rate = Linear::constant(22.0);
    // every point held wet: w = 1 everywhere, so c = exp(-K t) at every point
    spec.sources[0].region =
        serde_json::from_value(serde_json::json!({"kind": "rectangle", "min": [-1.0, -1.0], "max": [5.0, 3.0]}))
            .unwrap();
    let out = run_transport(&spec).unwrap();
    let n = out.points.len();
    for (k, &t) in spec.times.iter().enumerate() {
        let exact = (-22.0 * t).exp();
        for &c in &out.c[k * n..(k + 1) * n] {
            assert!((c - exact).abs() <= 1e-12 * exact, "t = {t}: c = {c}, exact {exact}");
        }
    }
}

#[test]
fn water_is_conserved_against_the_inflow_of_the_held_points() {
    let out = run_transport(&bar(true)).unwrap();
    for k in 0..out.total_water.len() {
        let change = out.total_water[k] - out.total_water0;
        assert!(out.inflow[k] > 0.0);
        assert!(
            (change - out.inflow[k]).abs() <= 1e-12 * out.inflow[k],
            "time {k}: change {change}, inflow {}",
            out.inflow[k]
        );
    }
}

#[test]
fn the_driver_is_the_fractional_step_of_the_coupled_column() {
    // the driver's run, against a loop over the same `ReactiveTransport::step` that
    // `Coupled` takes, with the conductances refreshed every step (D depends on c)
    let spec = bar(true);
    let out = run_transport(&spec).unwrap();
    let body = Body::build(&spec.body).unwrap();
    let n = body.n_points();
    let reaction = Reaction::new(StepTrigger::from_material(&spec.material), n);
    let mut split = ReactiveTransport::new(wetted(&body, &spec), Some(reaction), Conductances::EveryStep);
    let mut c = vec![1.0; n];
    let mut time = 0.0;
    for (k, &target) in spec.times.iter().enumerate() {
        let m = out.steps[k] as usize;
        let h = (target - time) / m as f64;
        for _ in 0..m {
            split.step(&body, h, &mut c).unwrap();
        }
        time = target;
        assert_eq!(&out.w[k * n..(k + 1) * n], split.water().w());
        assert_eq!(&out.c[k * n..(k + 1) * n], &c[..]);
    }
    // and the reaction moved: the wet end leached, the dry end did not
    assert!(c.iter().any(|&x| x < 0.5) && c.contains(&1.0));
}

#[test]
fn without_a_reaction_the_solid_stays_pristine() {
    let out = run_transport_with::<StepTrigger>(&bar(true), None).unwrap();
    assert!(out.c.iter().all(|&x| x == 1.0));
    assert!(out.w.iter().any(|&x| x > 0.0 && x < 1.0));
}

#[test]
fn a_second_species_leaves_the_water_unchanged_and_a_copy_of_water_follows_it_exactly() {
    let spec = bar(true);
    let body = Body::build(&spec.body).unwrap();
    let n = body.n_points();
    let water = || wetted(&body, &spec);
    let law = || Some(Reaction::new(StepTrigger::from_material(&spec.material), n));
    let mut one = ReactiveTransport::new(water(), law(), Conductances::EveryStep);
    let mut two = ReactiveTransport::new(water(), law(), Conductances::EveryStep);
    assert_eq!(two.add_species(water()).unwrap(), 1);
    let (mut c1, mut c2) = (vec![1.0; n], vec![1.0; n]);
    for _ in 0..200 {
        one.step(&body, 1.0e-3, &mut c1).unwrap();
        two.step(&body, 1.0e-3, &mut c2).unwrap();
    }
    assert_eq!(one.water().w(), two.water().w());
    assert_eq!(c1, c2);
    assert_eq!(two.species()[1].w(), two.water().w());
    assert_eq!(two.values().len(), 2);
    // a species on another body is refused
    let mut finer = bar(true).body;
    finer.spacing = 0.25;
    let other = Body::build(&finer).unwrap();
    let foreign = Transport::from_material(&other, &spec.material, &spec.coefficients).unwrap();
    assert!(two.add_species(foreign).is_err());
}
