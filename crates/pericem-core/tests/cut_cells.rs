//! Cut cells at a disk source's edge (`discretization/cut_cells.rs`,
//! `Transport::set_cut_cells`, `CellTrigger::set_cut_cells`) against references outside
//! the code under test: the body's area and every horizon's area (the cells tile them),
//! the conservation of water, and the exact wet area behind a straight front.

mod common;

use std::f64::consts::PI;

use pericem_core::discretization::body::{Body, Quadrature};
use pericem_core::discretization::cut_cells::{disk_polygon, CutCells, CutRegion, DISK_SIDES};
use pericem_core::discretization::geometry::{Shape, P2};
use pericem_core::discretization::partial_volumes::{cell, disk_polygon_area};
use pericem_core::discretization::source_regions::region_source_integrals;
use pericem_core::physics::cell_trigger::CellTrigger;
use pericem_core::physics::properties::Linear;
use pericem_core::physics::transport::Transport;

const W: f64 = 4.0;
const H: f64 = 6.0;

/// The column's kind of flaw: a disk centred on the body's right edge.
fn flaw(s: f64) -> (P2, f64) {
    ([W, 3.0 + 0.37 * s], 0.5)
}

fn setup(s: f64, n: usize) -> (Body, Shape, Shape, Vec<bool>, CutCells) {
    let b = common::rect_body(W, H, s, n, Quadrature::PartialVolumes);
    let shape = common::rect(W, H);
    let (c, r) = flaw(s);
    let src = Shape::Disk { centre: c, radius: r };
    let water: Vec<bool> = b.points.iter().map(|&x| src.contains(x, 1e-9 * s)).collect();
    let cuts = CutCells::from_sources(&b, std::slice::from_ref(&src), &shape, &water).unwrap();
    (b, shape, src, water, cuts)
}

/// The trigger's cells (cut cells and diamonds, clipped to the body) and the disk's part
/// in the body add up to the body's area, to round-off and the polygonal disk's 1e-5.
#[test]
fn the_trigger_cells_and_the_disk_tile_the_body() {
    for (s, n) in [(0.5, 20), (0.25, 80), (0.2, 120)] {
        let (b, shape, src, water, cuts) = setup(s, n);
        assert!(!cuts.cells.is_empty());
        let mut t = CellTrigger::new(&b, &shape, &[], &water).unwrap();
        t.set_cut_cells(&b, &shape, &cuts);
        let paste: f64 = (0..b.n_points()).filter(|&p| !water[p]).map(|p| t.cell_area(p)).sum();
        let r = flaw(s).1;
        let _ = src;
        // the half disk beyond x = W is outside the body
        let disk_in_body = PI * r * r / 2.0;
        let got = paste + disk_in_body;
        assert!((got - W * H).abs() < 1e-9 * W * H, "s {s}: {got} against {}", W * H);
    }
}

/// The horizon of every paste point near a disk inside a body is tiled by the cells of
/// the points it is bonded to (partial-volume bonds, within h + s/2) and the disk: the
/// bonds miss no part of a cut cell, though a cut cell reaches beyond its diamond.
#[test]
fn the_bonds_reach_every_cut_cell_part_in_a_horizon() {
    for (s, n) in [(0.25, 80), (0.2, 120)] {
        let b = common::rect_body(8.0, 6.0, s, n, Quadrature::PartialVolumes);
        let (c, r) = ([4.0, 3.0 + 0.37 * s], 0.5);
        let water: Vec<bool> = b
            .points
            .iter()
            .map(|x| (x[0] - c[0]).hypot(x[1] - c[1]) <= r + 1e-9 * s)
            .collect();
        let cuts = CutCells::build(&b, &[(c, r)], &water).unwrap();
        let h = b.horizon;
        let part = |other: usize, at: P2| match cuts.of(other) {
            Some(cc) => cc.region.area_in_disk(at, h),
            None => disk_polygon_area(at, h, &cell(b.points[other], s)),
        };
        let mut parts = vec![0.0; b.n_points()];
        for k in 0..b.bonds.len() {
            let (i, j) = (b.bonds.i[k] as usize, b.bonds.j[k] as usize);
            if !water[j] {
                parts[i] += part(j, b.points[i]);
            }
            if !water[i] {
                parts[j] += part(i, b.points[j]);
            }
        }
        let disk = disk_polygon(c, r, DISK_SIDES);
        let (mut checked, mut worst) = (0, 0.0f64);
        for (p, &x) in b.points.iter().enumerate() {
            if water[p] || (x[0] - c[0]).hypot(x[1] - c[1]) > r + 0.6 {
                continue;
            }
            let sum = parts[p] + part(p, x) + disk_polygon_area(x, h, &disk);
            let exact = PI * h * h;
            worst = worst.max((sum - exact).abs() / exact);
            checked += 1;
        }
        eprintln!("s {s}: worst {worst:e} over {checked}");
        assert!(worst < 5e-4, "s {s}: a horizon misses {worst:e} of its area");
        assert!(checked > 40, "{checked} points checked");
    }
}

/// Water is conserved with cut cells: the water in the paste, sum V_I w_I with the cut
/// cells' own volumes, grows by exactly the inflow from the region.
#[test]
fn water_is_conserved_with_cut_cells() {
    let (b, shape, src, water, cuts) = setup(0.25, 80);
    let mut t = Transport::new(&b, Linear::constant(1.0), 1.0).unwrap();
    for (p, &w) in water.iter().enumerate() {
        if w {
            t.hold(p).unwrap();
        }
    }
    let (inside, mut integrals) = region_source_integrals(&b, &src, &shape);
    let cut = cuts.transport_inputs(
        &b,
        Quadrature::PartialVolumes,
        &mut integrals,
        std::slice::from_ref(&src),
        &shape,
    );
    t.set_region_source(&inside, integrals).unwrap();
    t.set_cut_cells(&cut.volumes, &cut.fractions).unwrap();
    let held: f64 = inside.len() as f64 * b.dv;
    let before = t.total_water() - held;
    let dt = 0.5 * t.stable_dt();
    t.advance(dt, 400).unwrap();
    let after = t.total_water() - held;
    let inflow = t.inflow();
    assert!(inflow > 0.0);
    assert!(
        ((after - before) - inflow).abs() < 1e-12 * inflow,
        "{} against {inflow}",
        after - before
    );
    // the paste beside the flaw has taken water and is not yet saturated
    let wmax = cuts.cells.iter().map(|cc| t.w()[cc.point as usize]).fold(0.0, f64::max);
    assert!(wmax > 0.0 && wmax < 1.0);
}

/// A linear field w = a + g . x sampled at the values' positions (a cut cell's
/// centroid, a point elsewhere) is reconstructed exactly, so the wet shares add up to
/// the exact area of {w >= 1/2} in the paste (the body less the disk), on every front
/// position: the cut cells carry the paste up to the disk's edge.
#[test]
fn behind_a_straight_front_the_wet_shares_are_the_exact_wet_paste() {
    let s = 0.25;
    let (b, shape, _, water, cuts) = setup(s, 80);
    let mut t = CellTrigger::new(&b, &shape, &[], &water).unwrap();
    t.set_cut_cells(&b, &shape, &cuts);
    let (c, r) = flaw(s);
    let mut pos = b.points.clone();
    for cc in &cuts.cells {
        pos[cc.point as usize] = cc.region.centroid();
    }
    let g = [-0.9, 0.35];
    let paste = CutRegion {
        polygon: vec![[0.0, 0.0], [W, 0.0], [W, H], [0.0, H]],
        disks: vec![(c, r)],
    };
    for a in [3.5, 3.8, 4.1, 4.6] {
        let w: Vec<f64> = pos.iter().map(|x| a + g[0] * x[0] + g[1] * x[1]).collect();
        let mut chi = vec![0.0; b.n_points()];
        t.wet_fractions(&w, &mut chi);
        let wet: f64 = (0..b.n_points())
            .filter(|&p| !water[p])
            .map(|p| chi[p] * t.cell_area(p))
            .sum();
        // {a + g . x >= 1/2}
        let exact = paste.area_where(g, 0.5 - a);
        assert!((wet - exact).abs() < 1e-9 * W * H, "a {a}: {wet} against {exact}");
    }
}
