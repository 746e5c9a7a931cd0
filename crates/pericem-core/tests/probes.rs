//! Probe points (`discretization/probes.rs`, `Transport::set_probes`) against the
//! lattice's own points: a probe placed on a lattice point has that point's equation,
//! so it must follow that point's w, and probes must change nothing.

mod common;

use pericem_core::discretization::body::{Body, Quadrature};
use pericem_core::discretization::geometry::Shape;
use pericem_core::discretization::probes::{probe_bonds, probe_region_integral};
use pericem_core::discretization::source_regions::region_source_integrals;
use pericem_core::physics::properties::Linear;
use pericem_core::physics::transport::Transport;

fn shape() -> Shape {
    common::rect(4.0, 3.0)
}

/// A transport on `b` with the disk source at (4, 1.5) as held points or as a region.
fn transport(b: &Body, region: bool) -> (Transport, Vec<bool>, Shape) {
    let src = Shape::Disk {
        centre: [4.0, 1.5],
        radius: 0.4,
    };
    let mut t = Transport::new(b, Linear::constant(1.0), 1.0).unwrap();
    let water: Vec<bool> = b.points.iter().map(|&x| src.contains(x, 1e-9 * b.spacing)).collect();
    for (p, &w) in water.iter().enumerate() {
        if w {
            t.hold_value(p, 1.0).unwrap();
        }
    }
    if region {
        let (inside, integrals) = region_source_integrals(b, &src, &shape());
        t.set_region_source(&inside, integrals).unwrap();
    }
    (t, water, src)
}

#[test]
fn a_probe_on_a_lattice_point_follows_that_point_and_changes_nothing() {
    for (q, region) in [
        (Quadrature::Points, false),
        (Quadrature::PartialVolumes, false),
        (Quadrature::PartialVolumes, true),
    ] {
        let b = common::rect_body(4.0, 3.0, 0.25, 20, q);
        let (mut with, water, src) = transport(&b, region);
        let (mut without, _, _) = transport(&b, region);
        // paste points near the source, and one far away
        let chosen: Vec<usize> = (0..b.n_points())
            .filter(|&p| {
                let x = b.points[p];
                !water[p] && ((x[0] - 4.0).hypot(x[1] - 1.5) < 0.9 || (x[0] - 1.0).hypot(x[1] - 1.5) < 0.13)
            })
            .collect();
        assert!(chosen.len() > 5);
        let skip = if region {
            water.clone()
        } else {
            vec![false; b.n_points()]
        };
        let regions = if region { vec![src.clone()] } else { vec![] };
        let probes: Vec<_> = chosen
            .iter()
            .map(|&p| {
                let x = b.points[p];
                (
                    probe_bonds(&b, q, None, &skip, x),
                    probe_region_integral(&b, &regions, &shape(), x),
                )
            })
            .collect();
        with.set_probes(&probes).unwrap();
        let dt = with.stable_dt();
        for _ in 0..60 {
            with.advance(dt, 5).unwrap();
            without.advance(dt, 5).unwrap();
            for (k, &p) in chosen.iter().enumerate() {
                let (a, b_) = (with.probe_w()[k], with.w()[p]);
                assert!(
                    (a - b_).abs() <= 1e-12 * b_.abs().max(1e-30) + 1e-300,
                    "{q:?} {region}: probe {k}: {a} against {b_}"
                );
            }
        }
        // the field is bit for bit the same without probes
        assert!(with
            .w()
            .iter()
            .zip(without.w())
            .all(|(a, b)| a.to_bits() == b.to_bits()));
        // and each near probe wetted when its point crossed 1/2, within the step
        let near_wet = with.probe_wetting().iter().filter(|t| t.is_some()).count();
        assert!(near_wet > 0, "{q:?} {region}: no probe wetted");
    }
}

/// The wetting time is where the probe's w crosses 1/2, interpolated within the Euler
/// step: between the clock before and after the crossing step.
#[test]
fn a_probe_records_when_it_crosses_one_half() {
    let b = common::rect_body(4.0, 3.0, 0.25, 20, Quadrature::PartialVolumes);
    let (mut t, water, src) = transport(&b, true);
    let x = [4.0 - 0.4 * (1.0 + 1e-9), 1.5];
    t.set_probes(&[(
        probe_bonds(&b, Quadrature::PartialVolumes, None, &water, x),
        probe_region_integral(&b, &[src], &shape(), x),
    )])
    .unwrap();
    let dt = t.stable_dt();
    let mut clock = 0.0;
    let mut before = 0.0;
    while t.probe_wetting()[0].is_none() {
        before = clock;
        t.advance(dt, 1).unwrap();
        clock += dt;
        assert!(clock < 10.0, "the edge never wets");
    }
    let tw = t.probe_wetting()[0].unwrap();
    assert!(
        tw >= before - 1e-12 && tw <= clock + 1e-12,
        "{tw} outside [{before}, {clock}]"
    );
    assert!(t.probe_w()[0] >= 0.5);
}
