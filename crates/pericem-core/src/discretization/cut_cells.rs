//! Cut cells at the edge of a disk-shaped water source (issue "converged predictions":
//! a water-paste interface that is the disk's, not the lattice's).
//!
//! With the source as a region (`source_regions.rs`) the water is the exact disk, but
//! the paste next to it is still the lattice's: the points inside the disk are water,
//! and the parts of their cells that lie outside the disk belong to no paste point, while
//! a paste point near the edge keeps the part of its cell that lies inside the disk.
//! So the paste's edge is a staircase at a distance from the disk that the lattice sets.
//! A cut cell gives that strip to the paste points beside it and takes the disk away
//! from them:
//!
//! ```text
//! C_J = V_J \ D,   V_J = {y : |y - x_J| <= |y - x_K| for every lattice position K outside D}
//! ```
//!
//! V_J is the Voronoi cell of J among the lattice positions outside the disks (inside
//! the body or not: the body's other boundary cells are the unclipped diamonds too, so
//! the cut cells treat the free surface as every other cell does), convex, and equal to
//! J's diamond unless J has a nearest lattice neighbour (at s/sqrt 2) inside a disk or
//! its diamond meets one; those are the points that get a cut cell (within
//! s / sqrt 2 of a disk's edge). The cut cells, the other points' diamonds and the
//! disks tile the plane, so the paste's edge is the disk's on every lattice.
//!
//! Areas are exact up to round-off where one disk meets a polygon
//! (`partial_volumes::disk_polygon_area`): |C_J| = |V_J| - |V_J cap D| and the part of
//! C_J on one side of a line (the cell trigger's wet share). Where two disks meet (the
//! part of C_J inside a horizon) the source disk is its area-matched regular polygon of
//! [`DISK_SIDES`] sides (an error below 1e-5 of the cell, measured in the tests).
//!
//! In the transport ([`CutCells::transport_inputs`]) a cut point's water is |C_J| w_J,
//! its source the mean of the region integral G over C_J, and a bond with a cut end
//! carries the symmetric fraction (|C_J cap H_I| |C_I| + |C_I cap H_J| |C_J|) / (2 dV^2),
//! so water is conserved. The body's partial-volume bonds reach h + s/2, and a cut cell
//! reaches a little beyond its diamond, so a horizon can miss a sliver of a cut cell:
//! below 5e-4 of the horizon's area (measured 3.6e-4 at s = 1/4, 3.9e-5 at s = 1/5,
//! `tests/cut_cells.rs`).

use crate::discretization::body::{Body, Quadrature};
use crate::discretization::geometry::{Shape, P2};
use crate::discretization::partial_volumes::{disk_polygon_area, lattice_offsets};
use crate::discretization::source_regions::inverse_distance_integral;
use crate::error::{input_err, Result};

/// Sides of the regular polygon, of the disk's area, that stands for a source disk where
/// a second disk (a horizon) meets a cut cell.
pub const DISK_SIDES: usize = 1024;

/// Samples per side of the grid over a cut cell's bounding box that averages a field
/// over the cell ([`CutRegion::samples`]).
pub const GRID: usize = 16;

/// Rays and steps of the region integral G at a cut cell's samples (a coarser ray set
/// than `source_regions::RAYS`: its error, rays^-2, is below 5e-4 of G at 1024, and the
/// cell mean over [`crate::discretization::cut_cells::GRID`]^2 samples errs by more).
const CELL_RAYS: usize = 1024;
const CELL_STEPS: usize = 128;

fn cross(a: P2, b: P2) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

/// The part of the polygon where `a . x >= b` (Sutherland-Hodgman against one
/// half-plane; a convex polygon stays convex, the orientation is kept).
pub fn clip(poly: &[P2], a: P2, b: f64) -> Vec<P2> {
    let f = |p: P2| a[0] * p[0] + a[1] * p[1] - b;
    let mut out = Vec::with_capacity(poly.len() + 1);
    for k in 0..poly.len() {
        let (p, q) = (poly[k], poly[(k + 1) % poly.len()]);
        let (fp, fq) = (f(p), f(q));
        if fp >= 0.0 {
            out.push(p);
        }
        if (fp >= 0.0) != (fq >= 0.0) {
            let t = fp / (fp - fq);
            out.push([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
        }
    }
    out
}

/// The part of `poly` inside the convex counter-clockwise polygon `by`.
pub fn clip_to_convex(poly: &[P2], by: &[P2]) -> Vec<P2> {
    let mut out = poly.to_vec();
    for k in 0..by.len() {
        if out.is_empty() {
            break;
        }
        let (p, q) = (by[k], by[(k + 1) % by.len()]);
        // left of p -> q: cross(q - p, x - p) >= 0
        let a = [-(q[1] - p[1]), q[0] - p[0]];
        out = clip(&out, a, a[0] * p[0] + a[1] * p[1]);
    }
    out
}

/// Area and first moments (int x dA, int y dA) by the shoelace formula.
pub fn area_moments(poly: &[P2]) -> (f64, f64, f64) {
    let (mut a, mut mx, mut my) = (0.0, 0.0, 0.0);
    for k in 0..poly.len() {
        let (p, q) = (poly[k], poly[(k + 1) % poly.len()]);
        let c = cross(p, q);
        a += c;
        mx += (p[0] + q[0]) * c;
        my += (p[1] + q[1]) * c;
    }
    (0.5 * a, mx / 6.0, my / 6.0)
}

pub fn area(poly: &[P2]) -> f64 {
    area_moments(poly).0
}

/// The regular polygon of `n` sides about `centre` with the disk's area pi r^2.
pub fn disk_polygon(centre: P2, r: f64, n: usize) -> Vec<P2> {
    let t = 2.0 * std::f64::consts::PI / n as f64;
    let big = r * (t / t.sin()).sqrt();
    (0..n)
        .map(|k| {
            let (s, c) = (k as f64 * t).sin_cos();
            [centre[0] + big * c, centre[1] + big * s]
        })
        .collect()
}

/// A convex polygon less the disks it meets (disjoint disks): a cut cell, or a part of
/// one. Coordinates are absolute.
#[derive(Clone, Debug)]
pub struct CutRegion {
    /// The convex polygon, counter-clockwise.
    pub polygon: Vec<P2>,
    /// The disks (centre, radius) taken away.
    pub disks: Vec<(P2, f64)>,
}

impl CutRegion {
    /// |polygon| - sum |polygon cap disk|, exact.
    pub fn area(&self) -> f64 {
        self.area_of(&self.polygon)
    }

    fn area_of(&self, poly: &[P2]) -> f64 {
        if poly.len() < 3 {
            return 0.0;
        }
        let inner: f64 = self.disks.iter().map(|&(c, r)| disk_polygon_area(c, r, poly)).sum();
        (area(poly) - inner).max(0.0)
    }

    /// The area where `a . x >= b`, exact.
    pub fn area_where(&self, a: P2, b: f64) -> f64 {
        self.area_of(&clip(&self.polygon, a, b))
    }

    /// The region cut by a half-plane (`a . x >= b`).
    pub fn clipped(&self, a: P2, b: f64) -> CutRegion {
        CutRegion {
            polygon: clip(&self.polygon, a, b),
            disks: self.disks.clone(),
        }
    }

    /// The parts of the polygon inside each disk, the disks as area-matched polygons of
    /// [`DISK_SIDES`] sides.
    fn inside_parts(&self) -> Vec<Vec<P2>> {
        self.disks
            .iter()
            .map(|&(c, r)| clip_to_convex(&self.polygon, &disk_polygon(c, r, DISK_SIDES)))
            .filter(|q| q.len() >= 3)
            .collect()
    }

    /// Its centroid (the disks' parts as [`DISK_SIDES`]-gons).
    pub fn centroid(&self) -> P2 {
        let (mut a, mut mx, mut my) = area_moments(&self.polygon);
        for q in self.inside_parts() {
            let (qa, qx, qy) = area_moments(&q);
            a -= qa;
            mx -= qx;
            my -= qy;
        }
        [mx / a, my / a]
    }

    /// Its area inside the disk (`centre`, `h`): the horizon's share of the cell.
    pub fn area_in_disk(&self, centre: P2, h: f64) -> f64 {
        let whole = disk_polygon_area(centre, h, &self.polygon);
        let inner: f64 = self
            .inside_parts()
            .iter()
            .map(|q| disk_polygon_area(centre, h, q))
            .sum();
        (whole - inner).max(0.0)
    }

    /// Whether `x` lies in the region (in the polygon, outside every disk).
    pub fn contains(&self, x: P2) -> bool {
        let n = self.polygon.len();
        n >= 3
            && self.disks.iter().all(|&(c, r)| (x[0] - c[0]).hypot(x[1] - c[1]) > r)
            && (0..n).all(|k| {
                let (p, q) = (self.polygon[k], self.polygon[(k + 1) % n]);
                cross([q[0] - p[0], q[1] - p[1]], [x[0] - p[0], x[1] - p[1]]) >= 0.0
            })
    }

    /// The midpoints of a [`GRID`] x [`GRID`] grid over the bounding box that lie in the
    /// region, each standing for the same share of its area (an equal-weight quadrature
    /// of the region; its error is the grid's at the region's edges, O(1 / GRID)).
    pub fn samples(&self) -> Vec<P2> {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &self.polygon {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let mut out = Vec::new();
        for a in 0..GRID {
            for b in 0..GRID {
                let x = [
                    lo[0] + (a as f64 + 0.5) / GRID as f64 * (hi[0] - lo[0]),
                    lo[1] + (b as f64 + 0.5) / GRID as f64 * (hi[1] - lo[1]),
                ];
                if self.contains(x) {
                    out.push(x);
                }
            }
        }
        out
    }
}

/// What the cut cells change in the transport ([`CutCells::transport_inputs`],
/// `Transport::set_cut_cells`): (point, |C_J| [cm^2]) and (bond, fraction).
#[derive(Clone, Debug)]
pub struct TransportInputs {
    pub volumes: Vec<(u32, f64)>,
    pub fractions: Vec<(usize, f64)>,
}

/// A lattice point's cut cell.
#[derive(Clone, Debug)]
pub struct CutCell {
    pub point: u32,
    /// C_J (module docs), unclipped by the body.
    pub region: CutRegion,
    /// |C_J| [cm^2].
    pub area: f64,
}

/// The cut cells of a body's points beside its source disks.
#[derive(Clone, Debug)]
pub struct CutCells {
    pub cells: Vec<CutCell>,
    /// Index into `cells` of each point's cut cell (`u32::MAX`: none, the diamond).
    index: Vec<u32>,
}

impl CutCells {
    /// The cut cells of `body`'s points within s / sqrt 2 of the edge of a disk of
    /// `disks` (centre, radius; disjoint), `water` marking the points inside (the ones
    /// `Body::select` picks; they get none). A lattice position is water when it lies in
    /// a disk by `Body::select`'s rule (distance <= radius + 1e-9 s).
    pub fn build(body: &Body, disks: &[(P2, f64)], water: &[bool]) -> Result<CutCells> {
        let n = body.n_points();
        if water.len() != n {
            return input_err("cut_cells", format!("{} water flags for {n} points", water.len()));
        }
        for (k, &(c, r)) in disks.iter().enumerate() {
            if !(r > 0.0 && r.is_finite() && c[0].is_finite() && c[1].is_finite()) {
                return input_err("cut_cells", format!("disk {k}: needs a finite radius > 0"));
            }
            for &(c2, r2) in &disks[..k] {
                if (c[0] - c2[0]).hypot(c[1] - c2[1]) < r + r2 {
                    return input_err("cut_cells", "the source disks overlap");
                }
            }
        }
        let s = body.spacing;
        let tol = 1e-9 * s;
        let is_water = |x: P2| disks.iter().any(|&(c, r)| (x[0] - c[0]).hypot(x[1] - c[1]) <= r + tol);
        let reach = s / std::f64::consts::SQRT_2 * (1.0 + 1e-9);
        let big = disks.iter().map(|d| 2.0 * d.1).fold(0.0, f64::max) + 2.0 * s;
        let offsets = lattice_offsets(2.0 * std::f64::consts::SQRT_2 * big, s);
        let mut cells = Vec::new();
        let mut index = vec![u32::MAX; n];
        for (p, &x) in body.points.iter().enumerate() {
            if water[p] {
                continue;
            }
            if is_water(x) {
                return input_err(
                    "cut_cells",
                    format!("point {p} lies in a source disk but is not marked water"),
                );
            }
            let near = disks.iter().any(|&(c, r)| (x[0] - c[0]).hypot(x[1] - c[1]) - r < reach);
            if !near {
                continue;
            }
            // the Voronoi cell among the lattice positions outside the disks, in
            // coordinates about x: keep xi . y <= |xi|^2 / 2 for every such position
            let mut poly = vec![[-big, -big], [big, -big], [big, big], [-big, big]];
            for &xi in &offsets {
                if is_water([x[0] + xi[0], x[1] + xi[1]]) {
                    continue;
                }
                poly = clip(&poly, [-xi[0], -xi[1]], -0.5 * (xi[0] * xi[0] + xi[1] * xi[1]));
            }
            let polygon: Vec<P2> = poly.iter().map(|v| [v[0] + x[0], v[1] + x[1]]).collect();
            let region = CutRegion {
                polygon,
                disks: disks.to_vec(),
            };
            let area = region.area();
            // a point outside a convex disk keeps at least the part of its diamond
            // beyond the tangent line: about half of dV
            if !(area > 0.25 * body.dv) {
                return input_err(
                    "cut_cells",
                    format!("point {p}'s cut cell has area {area:.3e}, below a quarter of dV"),
                );
            }
            index[p] = cells.len() as u32;
            cells.push(CutCell {
                point: p as u32,
                region,
                area,
            });
        }
        Ok(CutCells { cells, index })
    }

    /// The cut cells beside the source disks (`cut_cells.rs`): every source must be a disk
    /// and the body a rectangle.
    pub fn from_sources(body: &Body, sources: &[Shape], body_shape: &Shape, water: &[bool]) -> Result<CutCells> {
        if !matches!(body_shape, Shape::Rectangle { .. }) {
            return input_err("transport.cut_cells", "needs a rectangular body");
        }
        let mut disks = Vec::new();
        for s in sources {
            match s {
                Shape::Disk { centre, radius } => disks.push((*centre, *radius)),
                _ => return input_err("transport.cut_cells", "every source must be a disk"),
            }
        }
        CutCells::build(body, &disks, water)
    }

    /// The transport's side of the cut cells: each cut point's volume |C_J|, its source
    /// integral as the mean of G over its cell times |C_J| / dV (the cell's water, not the
    /// point's), and every bond with a cut end the fraction
    /// (|C_J cap H_I| |C_I| + |C_I cap H_J| |C_J|) / (2 dV^2), symmetric, which is the bond's
    /// own fraction where neither end is cut (|C| = dV, |C_J cap H_I| = beta dV). Under point
    /// quadrature a neighbour's whole cell counts: |C_J cap H_I| = |C_J|.
    pub fn transport_inputs(
        &self,
        body: &Body,
        quadrature: Quadrature,
        integrals: &mut Vec<(u32, f64)>,
        sources: &[Shape],
        body_shape: &Shape,
    ) -> TransportInputs {
        let (h, dv) = (body.horizon, body.dv);
        let inside = |y: P2| body_shape.contains(y, 0.0) && sources.iter().any(|s| s.contains(y, 0.0));
        let mut g: std::collections::BTreeMap<u32, f64> = integrals.iter().copied().collect();
        let mut volumes = Vec::with_capacity(self.cells.len());
        for cc in &self.cells {
            let samples = cc.region.samples();
            let mean = if samples.is_empty() {
                inverse_distance_integral(cc.region.centroid(), h, &inside, CELL_RAYS, CELL_STEPS)
            } else {
                samples
                    .iter()
                    .map(|&y| inverse_distance_integral(y, h, &inside, CELL_RAYS, CELL_STEPS))
                    .sum::<f64>()
                    / samples.len() as f64
            };
            g.insert(cc.point, mean * cc.area / dv);
            volumes.push((cc.point, cc.area));
        }
        *integrals = g.into_iter().filter(|&(_, v)| v > 0.0).collect();
        let b = &body.bonds;
        let mut fractions = Vec::new();
        for k in 0..b.len() {
            let (i, j) = (b.i[k] as usize, b.j[k] as usize);
            let (ci, cj) = (self.of(i), self.of(j));
            if ci.is_none() && cj.is_none() {
                continue;
            }
            let vol = |c: Option<&CutCell>| c.map_or(dv, |c| c.area);
            // |C_other cap H_at|
            let part = |c: Option<&CutCell>, at: P2| match (c, quadrature) {
                (Some(c), Quadrature::PartialVolumes) => c.region.area_in_disk(at, h),
                (Some(c), Quadrature::Points) => c.area,
                (None, _) => b.fraction[k] * dv,
            };
            let (xi, xj) = (body.points[i], body.points[j]);
            let f = (part(cj, xi) * vol(ci) + part(ci, xj) * vol(cj)) / (2.0 * dv * dv);
            fractions.push((k, f));
        }
        TransportInputs { volumes, fractions }
    }

    /// The cut cell of point `p`, if it has one.
    pub fn of(&self, p: usize) -> Option<&CutCell> {
        match self.index.get(p) {
            Some(&k) if k != u32::MAX => Some(&self.cells[k as usize]),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discretization::body::BodySpec;
    use crate::discretization::geometry::Shape;
    use crate::discretization::partial_volumes::cell;
    use std::f64::consts::PI;

    fn body(s: f64) -> Body {
        Body::build(&BodySpec {
            shape: Shape::Rectangle {
                min: [0.0, 0.0],
                max: [4.0, 4.0],
            },
            spacing: s,
            neighbours: 20,
            slits: vec![],
            anchor: None,
            quadrature: Default::default(),
            voids: vec![],
            fixed_horizon: None,
        })
        .unwrap()
    }

    fn water(b: &Body, disks: &[(P2, f64)]) -> Vec<bool> {
        b.points
            .iter()
            .map(|x| {
                disks
                    .iter()
                    .any(|&(c, r)| (x[0] - c[0]).hypot(x[1] - c[1]) <= r + 1e-9 * b.spacing)
            })
            .collect()
    }

    #[test]
    fn clipping_and_moments_of_a_square() {
        let sq = vec![[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]];
        let (a, mx, my) = area_moments(&sq);
        assert!((a - 2.0).abs() < 1e-15 && (mx / a - 1.0).abs() < 1e-15 && (my / a - 0.5).abs() < 1e-15);
        assert!((area(&clip(&sq, [1.0, 0.0], 1.5)) - 0.5).abs() < 1e-15);
        let tri = vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        assert!((area(&clip_to_convex(&sq, &tri)) - 0.5).abs() < 1e-15);
        assert!((area(&disk_polygon([0.3, 0.1], 0.7, DISK_SIDES)) - PI * 0.49).abs() < 1e-12);
    }

    /// The cut cells and the disk cover exactly what the water points' and the cut
    /// points' diamonds cover (every other diamond is untouched), and every horizon near
    /// the disk is tiled: the other diamonds' parts, the cut cells' parts and the disk's
    /// part add up to pi h^2.
    #[test]
    fn the_cells_tile_the_plane_around_an_interior_disk() {
        for (s, r, c) in [
            (0.5, 0.5, [2.0, 2.0]),
            (0.25, 0.5, [2.03, 1.96]),
            (0.2, 0.37, [1.9, 2.11]),
        ] {
            let b = body(s);
            let disks = [(c, r)];
            let w = water(&b, &disks);
            let cuts = CutCells::build(&b, &disks, &w).unwrap();
            assert!(!cuts.cells.is_empty());
            let mut diamonds = 0.0;
            let mut cut = 0.0;
            for (p, &wp) in w.iter().enumerate() {
                if wp || cuts.of(p).is_some() {
                    diamonds += b.dv;
                }
                if let Some(cc) = cuts.of(p) {
                    cut += cc.area;
                }
            }
            let exact = diamonds;
            let got = cut + PI * r * r;
            assert!((got - exact).abs() < 1e-9 * exact, "s {s}: {got} against {exact}");
            let h = 0.89;
            for (i, &xi) in b.points.iter().enumerate() {
                if w[i] || (xi[0] - c[0]).hypot(xi[1] - c[1]) > r + 0.5 {
                    continue;
                }
                let mut sum = disk_polygon_area(xi, h, &disk_polygon(c, r, DISK_SIDES));
                for (j, &xj) in b.points.iter().enumerate() {
                    if w[j] {
                        continue;
                    }
                    sum += match cuts.of(j) {
                        Some(cc) => cc.region.area_in_disk(xi, h),
                        None => disk_polygon_area(xi, h, &cell(xj, s)),
                    };
                }
                let exact = PI * h * h;
                assert!(
                    (sum - exact).abs() < 1e-9 * exact,
                    "s {s}, point {i}: {sum} against {exact}"
                );
            }
        }
    }

    /// Points with no water position among their nearest neighbours, and whose diamond
    /// stays clear of the disk, have no cut cell; those that have one have a convex cell
    /// containing their own point and their diamond's part outside the disk.
    #[test]
    fn cut_cells_are_only_where_the_disk_changes_the_cell() {
        let s = 0.25;
        let b = body(s);
        let disks = [([2.03, 1.96], 0.5)];
        let w = water(&b, &disks);
        let cuts = CutCells::build(&b, &disks, &w).unwrap();
        for (p, &x) in b.points.iter().enumerate() {
            let d = (x[0] - 2.03).hypot(x[1] - 1.96) - 0.5;
            if w[p] {
                assert!(cuts.of(p).is_none());
                continue;
            }
            match cuts.of(p) {
                Some(cc) => {
                    assert!(d < s / 2f64.sqrt() + 1e-12);
                    let own = CutRegion {
                        polygon: cell(x, s).to_vec(),
                        disks: disks.to_vec(),
                    };
                    // the diamond's part outside the disk lies in the cut cell
                    let both = CutRegion {
                        polygon: clip_to_convex(&cell(x, s), &cc.region.polygon),
                        disks: disks.to_vec(),
                    };
                    assert!((both.area() - own.area()).abs() < 1e-12, "point {p}");
                    assert!(cc.area >= own.area() - 1e-12);
                }
                None => assert!(d >= s / 2f64.sqrt()),
            }
        }
    }

    /// The polygonal disk's error where a horizon meets a cut cell: the horizon about
    /// the disk's centre holds the whole disk, so a cell's part in it is the cell's part
    /// in the horizon less nothing; against an exact value for a horizon that covers
    /// the cell, |C| (1e-5 of the cell at DISK_SIDES).
    #[test]
    fn the_polygonal_disk_costs_below_1e_5_of_a_cell() {
        let s = 0.25;
        let b = body(s);
        let disks = [([2.03, 1.96], 0.5)];
        let w = water(&b, &disks);
        let cuts = CutCells::build(&b, &disks, &w).unwrap();
        for cc in &cuts.cells {
            let all = cc.region.area_in_disk([2.03, 1.96], 3.0);
            assert!((all - cc.area).abs() < 1e-5 * cc.area, "{all} against {}", cc.area);
        }
    }

    #[test]
    fn samples_average_over_the_region() {
        let r = CutRegion {
            polygon: vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
            disks: vec![([0.0, 0.0], 0.5)],
        };
        let pts = r.samples();
        // the share of samples matches the share of area (a quarter disk removed)
        let share = pts.len() as f64 / (GRID * GRID) as f64;
        assert!((share - (1.0 - PI / 16.0)).abs() < 2.0 / GRID as f64, "{share}");
        let exact = r.centroid();
        let mean = pts.iter().fold([0.0, 0.0], |m, p| [m[0] + p[0], m[1] + p[1]]);
        let mean = [mean[0] / pts.len() as f64, mean[1] / pts.len() as f64];
        assert!((mean[0] - exact[0]).abs() < 0.02 && (mean[1] - exact[1]).abs() < 0.02);
        assert!((r.area() - (1.0 - PI / 16.0)).abs() < 1e-14);
    }
}
