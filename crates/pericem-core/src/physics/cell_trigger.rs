//! The reaction trigger of (P11) resolved within a lattice cell (the "cell" trigger).
//!
//! The published trigger H(w_I - 1/2) switches a whole point on when its own w reaches
//! 1/2, so the first point to react is the one nearest a water source, at a distance
//! from the source's edge that the lattice sets; the column's t_f follows that distance
//! at 3-4 yr per cm (docs/CONVERGENCE.md, "What sets t_f"). The cell trigger instead
//! reacts the share of the point's cell that is wet:
//!
//! ```text
//! dc_I/dt = -K(c_I) chi_I c_I,   chi_I = |{x in P_I : w_I + g_I . (x - x_I) >= 1/2}| / |P_I|
//! ```
//!
//! with g_I the least-squares gradient of w over the point's nearest neighbours (the two
//! shells within the spacing s: 8 points in the bulk), and P_I the point's cell (the
//! lattice's diamond, half-diagonal s/2) clipped to the paste: by the body's rectangle
//! and, for each disk-shaped source region, by its tangent line (the source's edge to
//! O(s^2 / r)); a cell that stops short of a source region's edge is first swept to it
//! along the normal (the strip between is paste that the source's points' cells held). A cell that touches a source's edge thus starts reacting when the
//! reconstructed w at the edge reaches 1/2, whatever the distance of its point from the
//! edge, and the reacted share grows as the front crosses the cell. As s -> 0, chi_I is
//! 0 or 1 everywhere but on the front and the trigger tends to the published step;
//! c_I is the cell's mean solid. Shortcuts, exact: a cell whose reconstructed w lies on
//! one side of 1/2 at every vertex of P_I (w is linear on the polygon, so its extremes
//! are at vertices) has chi = 0 or 1 without clipping; a point without two
//! non-collinear neighbours (none in a lattice body) falls back to the step.

use crate::discretization::body::Body;
use crate::discretization::cut_cells::{CutCells, CutRegion};
use crate::discretization::geometry::{Shape, P2};
use crate::discretization::partial_volumes::cell;
use crate::error::{input_err, Result};

/// The level of w at which paste reacts (P11).
pub const THRESHOLD: f64 = 0.5;

/// Most vertices a clipped cell can have: the diamond's 4, one more per clip (4 body
/// sides, the source lines and the wet line); the buffers hold 16.
const MAX_VERTICES: usize = 16;

#[derive(Clone, Copy, Debug)]
struct Polygon {
    v: [P2; MAX_VERTICES],
    n: usize,
}

impl Polygon {
    /// The lattice cell of spacing `s` about the origin (`partial_volumes::cell`).
    fn diamond(s: f64) -> Polygon {
        let mut v = [[0.0; 2]; MAX_VERTICES];
        v[..4].copy_from_slice(&cell([0.0, 0.0], s));
        Polygon { v, n: 4 }
    }

    fn vertices(&self) -> &[P2] {
        &self.v[..self.n]
    }

    /// The part where `a . x >= b` (Sutherland-Hodgman against one half-plane).
    fn clip(&self, a: P2, b: f64) -> Polygon {
        let mut out = Polygon {
            v: [[0.0; 2]; MAX_VERTICES],
            n: 0,
        };
        let f = |p: P2| a[0] * p[0] + a[1] * p[1] - b;
        for k in 0..self.n {
            let (p, q) = (self.v[k], self.v[(k + 1) % self.n]);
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

    /// The convex hull of the polygon and its translate by `t` (the polygon swept
    /// along t; Andrew's monotone chain, counter-clockwise).
    fn extruded(&self, t: P2) -> Polygon {
        let mut pts: Vec<P2> = self.vertices().to_vec();
        pts.extend(self.vertices().iter().map(|p| [p[0] + t[0], p[1] + t[1]]));
        pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
        let cross = |o: P2, a: P2, b: P2| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
        let mut hull: Vec<P2> = Vec::with_capacity(2 * pts.len());
        for pass in 0..2 {
            let base = hull.len();
            let iter: Box<dyn Iterator<Item = &P2>> = if pass == 0 {
                Box::new(pts.iter())
            } else {
                Box::new(pts.iter().rev())
            };
            for &p in iter {
                while hull.len() >= base + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
                    hull.pop();
                }
                hull.push(p);
            }
            hull.pop();
        }
        let mut out = Polygon {
            v: [[0.0; 2]; MAX_VERTICES],
            n: 0,
        };
        hull.iter().for_each(|&p| out.push(p));
        out
    }

    fn push(&mut self, p: P2) {
        if self.n < MAX_VERTICES {
            self.v[self.n] = p;
            self.n += 1;
        }
    }

    /// Area by the shoelace formula (counter-clockwise: positive).
    fn area(&self) -> f64 {
        let mut s = 0.0;
        for k in 0..self.n {
            let (p, q) = (self.v[k], self.v[(k + 1) % self.n]);
            s += p[0] * q[1] - q[0] * p[1];
        }
        0.5 * s
    }
}

/// The least-squares gradient's coefficients for a stencil of offsets x_k: g = sum_k
/// c_k (w_k - w_0), c_k = M^-1 x_k with M = sum_k x_k x_k^T; None when M is singular
/// (fewer than two non-collinear offsets).
fn least_squares_coefficients(off: &[P2]) -> Option<Vec<P2>> {
    let (mut m00, mut m01, mut m11) = (0.0, 0.0, 0.0);
    for x in off {
        m00 += x[0] * x[0];
        m01 += x[0] * x[1];
        m11 += x[1] * x[1];
    }
    let det = m00 * m11 - m01 * m01;
    if !(det > 1e-12 * (m00 + m11).powi(2)) {
        return None;
    }
    Some(
        off.iter()
            .map(|x| [(m11 * x[0] - m01 * x[1]) / det, (m00 * x[1] - m01 * x[0]) / det])
            .collect(),
    )
}

/// The cell trigger of a body (module docs): per point its stencil's least-squares
/// coefficients and its paste cell.
#[derive(Clone, Debug)]
pub struct CellTrigger {
    /// Stencil of point p: `nbr[start[p]..start[p + 1]]`, with `coef` (g = sum coef (w_k - w_p)).
    start: Vec<u32>,
    nbr: Vec<u32>,
    coef: Vec<P2>,
    /// Whether the point has a gradient (two non-collinear neighbours).
    has_gradient: Vec<bool>,
    cells: Vec<Polygon>,
    areas: Vec<f64>,
    /// Cut cells ([`CellTrigger::set_cut_cells`]): per point with one, its cell in the
    /// body (absolute coordinates) and the centroid its value stands at.
    cut: Vec<Option<(CutRegion, P2)>>,
}

impl CellTrigger {
    /// The trigger of `body` (shape `body_shape`), with water sources `sources` (disks
    /// clip the cells by their tangent lines; other shapes do not clip) and `excluded`
    /// points (a source's inside: water, not paste) left out of every stencil.
    pub fn new(body: &Body, body_shape: &Shape, sources: &[Shape], excluded: &[bool]) -> Result<CellTrigger> {
        let n = body.n_points();
        if excluded.len() != n {
            return input_err("excluded", format!("has {} values for {n} points", excluded.len()));
        }
        let s = body.spacing;
        let reach = 1.01 * s;
        let mut lists: Vec<Vec<(u32, P2)>> = vec![Vec::new(); n];
        let b = &body.bonds;
        for k in 0..b.len() {
            if b.len0[k] > reach {
                continue;
            }
            let (i, j) = (b.i[k] as usize, b.j[k] as usize);
            let x = b.xi0[k];
            if !excluded[j] {
                lists[i].push((j as u32, x));
            }
            if !excluded[i] {
                lists[j].push((i as u32, [-x[0], -x[1]]));
            }
        }
        let mut start = Vec::with_capacity(n + 1);
        let mut nbr = Vec::new();
        let mut coef = Vec::new();
        let mut has_gradient = vec![false; n];
        start.push(0u32);
        for (p, list) in lists.iter().enumerate() {
            let off: Vec<P2> = list.iter().map(|&(_, x)| x).collect();
            if let Some(c) = least_squares_coefficients(&off) {
                has_gradient[p] = true;
                nbr.extend(list.iter().map(|&(q, _)| q));
                coef.extend(c);
            }
            start.push(nbr.len() as u32);
        }
        let mut cells = Vec::with_capacity(n);
        let mut areas = Vec::with_capacity(n);
        for &x in &body.points {
            let mut poly = Polygon::diamond(s);
            // a paste cell that stops short of a source's edge is extended to it along
            // the normal: the strip between is paste that the source's own points'
            // cells held, and water reaches the paste at the edge, not at the cell
            for src in sources {
                if let Shape::Disk { centre, radius } = src {
                    let d = [x[0] - centre[0], x[1] - centre[1]];
                    let r = (d[0] * d[0] + d[1] * d[1]).sqrt();
                    if r > *radius && r < radius + s {
                        let n = [d[0] / r, d[1] / r];
                        // the diamond's support toward the source: (s/2) max(|n_x|, |n_y|)
                        let gap = (r - radius) - 0.5 * s * n[0].abs().max(n[1].abs());
                        if gap > 0.0 {
                            poly = poly.extruded([-gap * n[0], -gap * n[1]]);
                        }
                    }
                }
            }
            if let Shape::Rectangle { min, max } = body_shape {
                // keep min <= x + xi <= max
                poly = poly.clip([1.0, 0.0], min[0] - x[0]);
                poly = poly.clip([0.0, 1.0], min[1] - x[1]);
                poly = poly.clip([-1.0, 0.0], x[0] - max[0]);
                poly = poly.clip([0.0, -1.0], x[1] - max[1]);
            }
            for src in sources {
                if let Shape::Disk { centre, radius } = src {
                    let d = [x[0] - centre[0], x[1] - centre[1]];
                    let r = (d[0] * d[0] + d[1] * d[1]).sqrt();
                    if r > 0.0 && r < radius + s {
                        // outside the tangent line at the edge point nearest x
                        poly = poly.clip([d[0] / r, d[1] / r], radius - r);
                    }
                }
            }
            let a = poly.area();
            cells.push(poly);
            areas.push(a);
        }
        Ok(CellTrigger {
            start,
            nbr,
            coef,
            has_gradient,
            cells,
            areas,
            cut: vec![None; n],
        })
    }

    /// Replaces the cells of the points that have a cut cell (`cut_cells.rs`) by it,
    /// clipped to the body's rectangle: such a point's value is its cut cell's mean, so
    /// it stands at the cell's centroid, and the reconstruction about it, and the
    /// gradients of every stencil that holds such a point, use the centroids as the
    /// values' positions. Build the trigger without source clipping (`sources` empty)
    /// for this: the cut cells end at the disks' edges themselves.
    pub fn set_cut_cells(&mut self, body: &Body, body_shape: &Shape, cuts: &CutCells) {
        let n = body.n_points();
        let mut pos = body.points.clone();
        for cc in &cuts.cells {
            let p = cc.point as usize;
            let c = cc.region.centroid();
            pos[p] = c;
            let mut region = cc.region.clone();
            if let Shape::Rectangle { min, max } = body_shape {
                region = region
                    .clipped([1.0, 0.0], min[0])
                    .clipped([0.0, 1.0], min[1])
                    .clipped([-1.0, 0.0], -max[0])
                    .clipped([0.0, -1.0], -max[1]);
            }
            self.areas[p] = region.area();
            self.cut[p] = Some((region, c));
        }
        for p in 0..n {
            let (a, b) = (self.start[p] as usize, self.start[p + 1] as usize);
            if a == b || (self.cut[p].is_none() && self.nbr[a..b].iter().all(|&q| self.cut[q as usize].is_none())) {
                continue;
            }
            let off: Vec<P2> = self.nbr[a..b]
                .iter()
                .map(|&q| [pos[q as usize][0] - pos[p][0], pos[q as usize][1] - pos[p][1]])
                .collect();
            // a degenerate stencil keeps the lattice offsets' coefficients
            if let Some(c) = least_squares_coefficients(&off) {
                self.coef[a..b].copy_from_slice(&c);
            }
        }
    }

    /// The area of point `p`'s paste cell P_p [cm^2].
    pub fn cell_area(&self, p: usize) -> f64 {
        self.areas[p]
    }

    /// The wet share chi of every point's cell from `w` (module docs); `out[p]` for
    /// every p (0 where the cell has no area, e.g. a source's inside).
    pub fn wet_fractions(&self, w: &[f64], out: &mut [f64]) {
        for (p, o) in out.iter_mut().enumerate() {
            *o = self.fraction(p, w);
        }
    }

    fn fraction(&self, p: usize, w: &[f64]) -> f64 {
        let wp = w[p];
        let step = if wp >= THRESHOLD { 1.0 } else { 0.0 };
        if !self.has_gradient[p] || self.areas[p] <= 0.0 {
            return step;
        }
        let (a, b) = (self.start[p] as usize, self.start[p + 1] as usize);
        let mut g = [0.0, 0.0];
        for k in a..b {
            let dw = w[self.nbr[k] as usize] - wp;
            g[0] += self.coef[k][0] * dw;
            g[1] += self.coef[k][1] * dw;
        }
        if let Some((region, c)) = &self.cut[p] {
            // w(y) = wp + g . (y - c) on the cut cell, within its polygon
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for v in &region.polygon {
                let x = wp + g[0] * (v[0] - c[0]) + g[1] * (v[1] - c[1]);
                lo = lo.min(x);
                hi = hi.max(x);
            }
            if lo >= THRESHOLD {
                return 1.0;
            }
            if hi < THRESHOLD {
                return 0.0;
            }
            let b = THRESHOLD - wp + g[0] * c[0] + g[1] * c[1];
            return (region.area_where(g, b) / self.areas[p]).clamp(0.0, 1.0);
        }
        let cell = &self.cells[p];
        // w is linear on the cell: its extremes are at vertices
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in cell.vertices() {
            let x = wp + g[0] * v[0] + g[1] * v[1];
            lo = lo.min(x);
            hi = hi.max(x);
        }
        if lo >= THRESHOLD {
            return 1.0;
        }
        if hi < THRESHOLD {
            return 0.0;
        }
        (cell.clip(g, THRESHOLD - wp).area() / self.areas[p]).clamp(0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discretization::body::BodySpec;

    fn body(s: f64) -> (Body, Shape) {
        let shape = Shape::Rectangle {
            min: [0.0, 0.0],
            max: [4.0, 3.0],
        };
        let b = Body::build(&BodySpec {
            shape: shape.clone(),
            spacing: s,
            neighbours: 20,
            slits: vec![],
            anchor: None,
            quadrature: Default::default(),
            voids: vec![],
            fixed_horizon: None,
        })
        .unwrap();
        (b, shape)
    }

    #[test]
    fn clipping_a_diamond_by_lines_gives_the_exact_areas() {
        let d = Polygon::diamond(1.0);
        assert!((d.area() - 0.5).abs() < 1e-15);
        // x >= 0: half; x >= 0.25: the tip triangle, (0.25)^2 = 1/16
        assert!((d.clip([1.0, 0.0], 0.0).area() - 0.25).abs() < 1e-15);
        assert!((d.clip([1.0, 0.0], 0.25).area() - 0.0625).abs() < 1e-15);
        assert_eq!(d.clip([1.0, 0.0], 0.6).area(), 0.0);
        assert!((d.clip([1.0, 0.0], -0.6).area() - 0.5).abs() < 1e-15);
    }

    /// A linear field w = a + g . x is reconstructed exactly (least squares over the
    /// stencil), so chi is the exact share of the cell above 1/2: checked against the
    /// same clip done by hand at an interior point, and 0 / 1 far from the level.
    #[test]
    fn a_linear_field_gives_the_exact_wet_share() {
        let (b, shape) = body(0.25);
        let t = CellTrigger::new(&b, &shape, &[], &vec![false; b.n_points()]).unwrap();
        let g = [0.7, -0.3];
        let w: Vec<f64> = b.points.iter().map(|x| 0.2 + g[0] * x[0] + g[1] * x[1]).collect();
        let mut chi = vec![0.0; b.n_points()];
        t.wet_fractions(&w, &mut chi);
        let mut cut = 0;
        for (p, x) in b.points.iter().enumerate() {
            let inner = x[0] > 0.5 && x[0] < 3.5 && x[1] > 0.5 && x[1] < 2.5;
            if !inner {
                continue;
            }
            let cell = Polygon::diamond(0.25);
            let exact = cell.clip(g, THRESHOLD - w[p]).area() / cell.area();
            assert!((chi[p] - exact).abs() < 1e-12, "point {p}: {} against {exact}", chi[p]);
            if exact > 0.0 && exact < 1.0 {
                cut += 1;
            }
        }
        assert!(cut > 10, "the level line crosses {cut} inner cells");
        // the shares integrate the wet area: sum chi dV against the exact area of
        // {w >= 1/2} over the inner cells' union is the test above cell by cell
    }

    /// Far from the front the trigger is the published step.
    #[test]
    fn away_from_the_front_it_is_the_step() {
        let (b, shape) = body(0.5);
        let t = CellTrigger::new(&b, &shape, &[], &vec![false; b.n_points()]).unwrap();
        let w: Vec<f64> = b.points.iter().map(|x| if x[0] < 1.0 { 1.0 } else { 0.0 }).collect();
        let mut chi = vec![0.0; b.n_points()];
        t.wet_fractions(&w, &mut chi);
        for (p, x) in b.points.iter().enumerate() {
            if x[0] < 0.4 {
                assert_eq!(chi[p], 1.0);
            }
            if x[0] > 1.6 {
                assert_eq!(chi[p], 0.0);
            }
        }
    }

    #[test]
    fn a_swept_diamond_has_the_swept_area() {
        // diamond of area 0.5 swept by t: area 0.5 + |t x support width|; along x by
        // 0.3: the width across x is 1 (the diamond's height), so 0.5 + 0.3
        let d = Polygon::diamond(1.0).extruded([0.3, 0.0]);
        assert!((d.area() - 0.8).abs() < 1e-15, "{}", d.area());
        assert_eq!(d.n, 6);
        // along the diagonal by (0.2, 0.2): width across it 1 / sqrt(2), length 0.2 sqrt(2)
        let e = Polygon::diamond(1.0).extruded([0.2, 0.2]);
        assert!((e.area() - 0.7).abs() < 1e-15, "{}", e.area());
    }

    /// A cell next to a disk source is cut by the source's tangent line: its area is
    /// what lies outside, and a point on the edge keeps the outer half of its diamond.
    #[test]
    fn a_sources_edge_clips_the_cells() {
        let (b, shape) = body(0.25);
        let src = Shape::Disk {
            centre: [2.0, 1.5],
            radius: 0.5,
        };
        let excluded: Vec<bool> = b.points.iter().map(|x| src.contains(*x, 1e-9)).collect();
        let t = CellTrigger::new(&b, &shape, &[src], &excluded).unwrap();
        // the lattice point (2.5, 1.5) lies on the edge: the tangent x = 2.5 halves it
        let p = b
            .points
            .iter()
            .position(|x| (x[0] - 2.5).abs() < 1e-9 && (x[1] - 1.5).abs() < 1e-9);
        let p = p.expect("a point at (2.5, 1.5)");
        assert!((t.areas[p] - 0.5 * b.dv).abs() < 1e-12, "{}", t.areas[p]);
        // and no stencil holds a point inside the source
        assert!(t.nbr.iter().all(|&q| !excluded[q as usize]));
    }
}
