//! A discretized body: its points, horizon and bond list (MODEL.md section 2).
//!
//! Bonds are every unordered pair within the horizon (relative tolerance `1e-9`), minus
//! pairs whose segment crosses a slit. The neighbour search is a cell list with cells of
//! the horizon's size: O(n) for the fixed lattice density.

use serde::{Deserialize, Serialize};

use crate::error::{input_err, Result};
use crate::geometry::{Shape, Slit, P2};
use crate::horizon::horizon_over_s;
use crate::lattice::lattice_points;

/// What a body is made from: its shape, resolution, horizon and cuts.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodySpec {
    pub shape: Shape,
    /// Cell size s [cm].
    pub spacing: f64,
    /// Neighbour count N defining the horizon.
    #[serde(default = "default_neighbours")]
    pub neighbours: usize,
    #[serde(default)]
    pub slits: Vec<Slit>,
    /// Lattice anchor (defaults to the bounding-box centre).
    #[serde(default)]
    pub anchor: Option<P2>,
}

fn default_neighbours() -> usize {
    20
}

/// Bond list in structure-of-arrays form; `i < j` for every bond.
#[derive(Clone, Debug, Default)]
pub struct Bonds {
    pub i: Vec<u32>,
    pub j: Vec<u32>,
    /// Reference bond vector X_j - X_i.
    pub xi0: Vec<P2>,
    /// Reference length |X_j - X_i|.
    pub len0: Vec<f64>,
}

impl Bonds {
    pub fn len(&self) -> usize {
        self.i.len()
    }
    pub fn is_empty(&self) -> bool {
        self.i.is_empty()
    }
}

/// Point-to-bond adjacency in compressed form: bonds of point p are
/// `bond_of[start[p]..start[p+1]]`.
#[derive(Clone, Debug, Default)]
pub struct Adjacency {
    pub start: Vec<u32>,
    pub bond_of: Vec<u32>,
}

impl Adjacency {
    pub fn bonds(&self, p: usize) -> &[u32] {
        &self.bond_of[self.start[p] as usize..self.start[p + 1] as usize]
    }
}

#[derive(Clone, Debug)]
pub struct Body {
    pub points: Vec<P2>,
    pub spacing: f64,
    /// Point volume dV = s^2/2 (area per unit thickness).
    pub dv: f64,
    pub horizon: f64,
    /// Horizon area V_h = pi h^2.
    pub vh: f64,
    pub bonds: Bonds,
    pub adjacency: Adjacency,
}

impl Body {
    /// Points of one full family, the point and its N neighbours: V_h / dV + 1 (the
    /// horizon is tuned so that V_h = N dV; rounded, so exactly N + 1).
    pub fn family_points(&self) -> f64 {
        (self.vh / self.dv).round() + 1.0
    }

    pub fn build(spec: &BodySpec) -> Result<Body> {
        if !(spec.spacing.is_finite() && spec.spacing > 0.0) {
            return input_err("body.spacing", format!("must be > 0 cm, got {}", spec.spacing));
        }
        let h = horizon_over_s(spec.neighbours).map_err(|e| match e {
            crate::error::PericemError::Input { message, .. } => crate::error::PericemError::Input {
                field: "body.neighbours".into(),
                message,
            },
            other => other,
        })? * spec.spacing;
        for (k, s) in spec.slits.iter().enumerate() {
            if !(s.width >= 0.0 && s.width < spec.spacing) {
                return input_err(&format!("body.slits[{k}].width"), format!("must be in [0, s = {}) cm, got {}", spec.spacing, s.width));
            }
        }
        let points = lattice_points(&spec.shape, spec.spacing, spec.anchor, &spec.slits)?;
        if points.is_empty() {
            return input_err("body.shape", "contains no lattice point at this spacing");
        }
        let bonds = find_bonds(&points, h, &spec.slits);
        let adjacency = adjacency(points.len(), &bonds);
        let dv = spec.spacing * spec.spacing / 2.0;
        Ok(Body { points, spacing: spec.spacing, dv, horizon: h, vh: std::f64::consts::PI * h * h, bonds, adjacency })
    }

    pub fn n_points(&self) -> usize {
        self.points.len()
    }

    /// Indices of the points inside `shape` (e.g. a support half-disk).
    pub fn select(&self, shape: &Shape) -> Vec<u32> {
        let tol = 1e-9 * self.spacing;
        (0..self.points.len() as u32).filter(|&p| shape.contains(self.points[p as usize], tol)).collect()
    }
}

/// Cell-list neighbour search: O(n) at fixed density.
pub fn find_bonds(points: &[P2], h: f64, slits: &[Slit]) -> Bonds {
    let n = points.len();
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in points {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let nx = (((hi[0] - lo[0]) / h).floor() as usize) + 1;
    let ny = (((hi[1] - lo[1]) / h).floor() as usize) + 1;
    let cell_of = |p: &P2| -> (usize, usize) {
        (
            (((p[0] - lo[0]) / h).floor() as usize).min(nx - 1),
            (((p[1] - lo[1]) / h).floor() as usize).min(ny - 1),
        )
    };
    // counting sort of points into cells
    let mut start = vec![0u32; nx * ny + 1];
    for p in points {
        let (cx, cy) = cell_of(p);
        start[cy * nx + cx + 1] += 1;
    }
    for c in 0..nx * ny {
        start[c + 1] += start[c];
    }
    let mut fill = start.clone();
    let mut members = vec![0u32; n];
    for (idx, p) in points.iter().enumerate() {
        let (cx, cy) = cell_of(p);
        let c = cy * nx + cx;
        members[fill[c] as usize] = idx as u32;
        fill[c] += 1;
    }
    let r2max = (h * (1.0 + 1e-9)).powi(2);
    let mut bonds = Bonds::default();
    for (i, p) in points.iter().enumerate() {
        let (cx, cy) = cell_of(p);
        for dy in -1i64..=1 {
            for dx in -1i64..=1 {
                let x = cx as i64 + dx;
                let y = cy as i64 + dy;
                if x < 0 || y < 0 || x >= nx as i64 || y >= ny as i64 {
                    continue;
                }
                let c = y as usize * nx + x as usize;
                for &j in &members[start[c] as usize..start[c + 1] as usize] {
                    let j = j as usize;
                    if j <= i {
                        continue;
                    }
                    let q = points[j];
                    let d = [q[0] - p[0], q[1] - p[1]];
                    let r2 = d[0] * d[0] + d[1] * d[1];
                    if r2 > r2max || slits.iter().any(|s| s.cuts(*p, q)) {
                        continue;
                    }
                    bonds.i.push(i as u32);
                    bonds.j.push(j as u32);
                    bonds.xi0.push(d);
                    bonds.len0.push(r2.sqrt());
                }
            }
        }
    }
    // deterministic order independent of the cell traversal: sort by (i, j)
    let mut order: Vec<usize> = (0..bonds.len()).collect();
    order.sort_unstable_by_key(|&b| (bonds.i[b], bonds.j[b]));
    Bonds {
        i: order.iter().map(|&b| bonds.i[b]).collect(),
        j: order.iter().map(|&b| bonds.j[b]).collect(),
        xi0: order.iter().map(|&b| bonds.xi0[b]).collect(),
        len0: order.iter().map(|&b| bonds.len0[b]).collect(),
    }
}

pub fn adjacency(n: usize, bonds: &Bonds) -> Adjacency {
    let mut start = vec![0u32; n + 1];
    for b in 0..bonds.len() {
        start[bonds.i[b] as usize + 1] += 1;
        start[bonds.j[b] as usize + 1] += 1;
    }
    for p in 0..n {
        start[p + 1] += start[p];
    }
    let mut fill = start.clone();
    let mut bond_of = vec![0u32; 2 * bonds.len()];
    for b in 0..bonds.len() {
        for p in [bonds.i[b], bonds.j[b]] {
            bond_of[fill[p as usize] as usize] = b as u32;
            fill[p as usize] += 1;
        }
    }
    Adjacency { start, bond_of }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute_force(points: &[P2], h: f64) -> usize {
        let mut c = 0;
        for i in 0..points.len() {
            for j in i + 1..points.len() {
                let d = ((points[j][0] - points[i][0]).powi(2) + (points[j][1] - points[i][1]).powi(2)).sqrt();
                if d <= h * (1.0 + 1e-9) {
                    c += 1;
                }
            }
        }
        c
    }

    #[test]
    fn cell_list_matches_brute_force_and_interior_points_have_n_bonds() {
        let spec = BodySpec {
            shape: Shape::Rectangle { min: [0.0, 0.0], max: [6.0, 4.0] },
            spacing: 0.5,
            neighbours: 20,
            slits: vec![],
            anchor: None,
        };
        let b = Body::build(&spec).unwrap();
        assert_eq!(b.bonds.len(), brute_force(&b.points, b.horizon));
        for p in 0..b.n_points() {
            let x = b.points[p];
            if x[0] > 1.0 && x[0] < 5.0 && x[1] > 1.0 && x[1] < 3.0 {
                assert_eq!(b.adjacency.bonds(p).len(), 20);
            }
        }
        // zeroth-order quadrature is exact: N dV = V_h
        assert!((20.0 * b.dv - b.vh).abs() < 1e-12);
    }

    #[test]
    fn a_family_is_the_point_and_its_n_interior_neighbours_on_every_lattice() {
        // the default local-mechanism limit: counted here as the bonds of an interior
        // point plus itself, independently of the V_h / dV identity it is computed from
        for n in [4usize, 8, 20, 36, 44, 80, 120] {
            let spec = BodySpec { shape: Shape::Rectangle { min: [0.0, 0.0], max: [8.0, 8.0] }, spacing: 0.5, neighbours: n, slits: vec![], anchor: None };
            let b = Body::build(&spec).unwrap();
            let centre = (0..b.n_points())
                .min_by(|&p, &q| {
                    let d = |k: usize| (b.points[k][0] - 4.0).hypot(b.points[k][1] - 4.0);
                    d(p).partial_cmp(&d(q)).unwrap()
                })
                .unwrap();
            assert_eq!(b.family_points(), (b.adjacency.bonds(centre).len() + 1) as f64, "N = {n}");
            assert_eq!(b.family_points(), (n + 1) as f64);
        }
    }

    #[test]
    fn slit_cuts_bonds_across_it_only() {
        let shape = Shape::Rectangle { min: [0.0, 0.0], max: [6.0, 4.0] };
        let slit = Slit { a: [3.0, -1.0], b: [3.0, 1.0], width: 0.05 };
        let spec = BodySpec { shape, spacing: 0.5, neighbours: 20, slits: vec![slit.clone()], anchor: None };
        let b = Body::build(&spec).unwrap();
        for k in 0..b.bonds.len() {
            let p = b.points[b.bonds.i[k] as usize];
            let q = b.points[b.bonds.j[k] as usize];
            assert!(!slit.cuts(p, q));
        }
        let full = Body::build(&BodySpec { slits: vec![], ..spec }).unwrap();
        assert!(b.bonds.len() < full.bonds.len());
    }
}
