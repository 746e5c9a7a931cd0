//! Probe points (`discretization/probes.rs`, `Transport::set_probes`): they change
//! nothing, their weights integrate the kernel over the horizon wherever they sit, and
//! they record when they cross 1/2.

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

/// Probes give nothing back: the field is bit for bit the one without probes, and the
/// probes beside the source wet.
#[test]
fn probes_change_nothing() {
    for (q, region) in [
        (Quadrature::Points, false),
        (Quadrature::PartialVolumes, false),
        (Quadrature::PartialVolumes, true),
    ] {
        let b = common::rect_body(4.0, 3.0, 0.25, 20, q);
        let (mut with, water, src) = transport(&b, region);
        let (mut without, _, _) = transport(&b, region);
        let skip = if region {
            water.clone()
        } else {
            vec![false; b.n_points()]
        };
        let regions = if region { vec![src.clone()] } else { vec![] };
        let probes: Vec<_> = (0..12)
            .map(|k| {
                let a = (-90.0 + 15.0 * (k as f64 + 0.5)).to_radians();
                let x = [4.0 - 0.4 * (1.0 + 1e-9) * a.cos(), 1.5 + 0.4 * (1.0 + 1e-9) * a.sin()];
                (
                    probe_bonds(&b, q, None, &skip, x),
                    probe_region_integral(&b, &regions, &shape(), x),
                )
            })
            .collect();
        with.set_probes(&probes).unwrap();
        let dt = with.stable_dt();
        with.advance(dt, 300).unwrap();
        without.advance(dt, 300).unwrap();
        assert!(with
            .w()
            .iter()
            .zip(without.w())
            .all(|(a, b)| a.to_bits() == b.to_bits()));
        assert!(with.probe_wetting().iter().all(|t| t.is_some()), "{q:?} {region}");
    }
}

/// A probe's weights are the kernel's integral over its horizon: with a whole horizon in
/// the lattice, their sum is int_H dA / r = 2 pi h wherever the probe sits (on a lattice
/// point, a hundredth of a spacing off one, between points): within 1 %, where the
/// one-point weight of a point 0.01 s away would alone be 4.5 times the sum (partial
/// volumes; under point quadrature whole cells enter and leave the horizon as a probe
/// moves, and the sum jumps by 10 % over a cell: measured, the reason probes are for
/// partial volumes).
#[test]
fn a_probes_weights_integrate_the_kernel_wherever_it_sits() {
    for q in [Quadrature::Points, Quadrature::PartialVolumes] {
        let b = common::rect_body(4.0, 3.0, 0.25, 20, q);
        let skip = vec![false; b.n_points()];
        let h = b.horizon;
        let exact = 2.0 * std::f64::consts::PI * h;
        let totals: Vec<f64> = [[0.0, 0.0], [0.0025, 0.0], [0.06, 0.03], [0.125, 0.0], [0.09, 0.11]]
            .iter()
            .map(|off| {
                let x = [2.0 + off[0], 1.5 + off[1]];
                probe_bonds(&b, q, None, &skip, x)
                    .iter()
                    .map(|&(_, f, l)| f * b.dv / l)
                    .sum()
            })
            .collect();
        let (lo, hi) = totals
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &t| (a.min(t), b.max(t)));
        if q == Quadrature::PartialVolumes {
            assert!(
                totals.iter().all(|t| (t / exact - 1.0).abs() < 0.01),
                "{totals:?} against {exact}"
            );
        } else {
            assert!(hi / lo - 1.0 > 0.05, "{q:?}: {totals:?}");
        }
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
