//! A discretized body: its points, horizon and bond list (MODEL.md section 2).
//!
//! Bonds are every unordered pair within the horizon (relative tolerance `1e-9`), minus
//! pairs whose segment crosses a slit. The neighbour search is a cell list with cells of
//! the horizon's size: O(n) for the fixed lattice density.

use serde::{Deserialize, Serialize};

use crate::discretization::geometry::{check_point, Shape, Slit, P2};
use crate::discretization::horizon::horizon_over_s;
use crate::discretization::lattice::lattice_points;
use crate::discretization::partial_volumes::neighbour_fraction;
use crate::error::{input_err, PericemError, Result};
use crate::memory;

/// Most lattice points a body may have: the estimate of [`BodySpec::estimated_points`]
/// is refused above it, before any point is made (5e7 points carry about 5e8 bonds at
/// N = 20, some 250 GB for the mechanics: far beyond any machine this runs on, so the
/// cap only refuses mistakes such as a spacing in the wrong unit).
pub const MAX_POINTS: f64 = 5.0e7;

/// Most bonds a body may have (estimated as points times N / 2): bond ids, the
/// point-to-bond adjacency (2 entries per bond) and the tangent's value positions (about
/// 4 per bond) are stored as `u32`.
pub const MAX_BONDS: f64 = 1.0e9;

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
    /// How a neighbour's volume enters the horizon's sums (`Quadrature`).
    #[serde(default)]
    pub quadrature: Quadrature,
    /// Empty regions (disks) that no bond may cross: a bond between two points outside
    /// a void whose segment passes through its interior is left out (line of sight, as
    /// for a hole cut from the body). Bonds with an end inside a void are kept (the
    /// column's flaw points stay, as water sources). Empty: none (the published body).
    #[serde(default)]
    pub voids: Vec<Shape>,
    /// The horizon as a length [cm] instead of N's (h/s)(N) s, for a refinement study at
    /// one horizon exactly: partial-volume quadrature only (its sums hold for any
    /// horizon; point quadrature needs the horizon tuned to N), 1 <= h/s <= 8. None:
    /// N's horizon (the published).
    #[serde(default)]
    pub fixed_horizon: Option<f64>,
}

fn default_neighbours() -> usize {
    20
}

/// The quadrature of the horizon sums of the bond forces and the water fluxes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quadrature {
    /// The published one: every neighbour within h counts with its whole volume dV, the
    /// horizon tuned to the neighbour count N (MODEL.md section 2). Every bond's
    /// fraction is 1.
    #[default]
    Points,
    /// Each neighbour whose cell meets the horizon counts with the fraction of its cell
    /// inside it (`partial_volumes.rs`); the bonds reach to h + s/2, the cell's
    /// circumradius. The horizon is still h = (h/s)(N) s, so a level keeps its horizon.
    PartialVolumes,
}

impl BodySpec {
    /// The horizon `h = (h/s)(N) s` [cm], or `fixed_horizon`; an error naming
    /// `body.neighbours` when N is not admissible (the admissible counts are listed), or
    /// `body.fixed_horizon` outside its range.
    pub fn horizon(&self) -> Result<f64> {
        if let Some(h) = self.fixed_horizon {
            if self.quadrature != Quadrature::PartialVolumes {
                return input_err("body.fixed_horizon", "needs quadrature = partial_volumes");
            }
            let m = h / self.spacing;
            if !(m.is_finite() && (1.0..=8.0).contains(&m)) {
                return input_err(
                    "body.fixed_horizon",
                    format!(
                        "must be 1 to 8 spacings ({} to {} cm), got {h}",
                        self.spacing,
                        8.0 * self.spacing
                    ),
                );
            }
            return Ok(h);
        }
        let h_over_s = horizon_over_s(self.neighbours).map_err(|e| match e {
            PericemError::Input { message, .. } => PericemError::Input {
                field: "body.neighbours".into(),
                message,
            },
            other => other,
        })?;
        Ok(h_over_s * self.spacing)
    }

    /// Lattice points in the shape's bounding box at this spacing (one per `s^2 / 2`):
    /// an upper bound on the body's points for every shape (the lattice loop visits
    /// that box, so it also bounds the time of building the point set).
    pub fn estimated_points(&self) -> f64 {
        let (lo, hi) = self.shape.bbox();
        let half = self.spacing / 2.0;
        ((hi[0] - lo[0]) / half).ceil() * ((hi[1] - lo[1]) / half).ceil() / 2.0
    }

    /// Checks the whole specification before anything is built: a finite spacing > 0,
    /// an admissible N, finite shape and slit numbers, a finite anchor, and at most
    /// [`MAX_POINTS`] points and [`MAX_BONDS`] bonds by the estimate. Each error names
    /// its field (`body.spacing`, `body.neighbours`, `body.shape...`, `body.slits[k]...`,
    /// `body.anchor`) and the allowed range.
    pub fn validate(&self) -> Result<()> {
        if !(self.spacing.is_finite() && self.spacing > 0.0) {
            return input_err(
                "body.spacing",
                format!("must be a finite length > 0 cm, got {}", self.spacing),
            );
        }
        self.horizon()?;
        self.shape.validate("body.shape")?;
        for (k, sl) in self.slits.iter().enumerate() {
            sl.validate(&format!("body.slits[{k}]"), self.spacing)?;
        }
        if let Some(a) = self.anchor {
            check_point("body.anchor", a)?;
        }
        for (k, v) in self.voids.iter().enumerate() {
            if !matches!(v, Shape::Disk { .. }) {
                return input_err(&format!("body.voids[{k}]"), "must be a disk");
            }
            v.validate(&format!("body.voids[{k}]"))?;
        }
        let points = self.estimated_points();
        if !(points.is_finite() && points <= MAX_POINTS) {
            return input_err(
                "body.spacing",
                format!(
                    "s = {} cm gives about {points:.3e} lattice points in the shape's bounding box; the limit is {MAX_POINTS:e} (use a coarser spacing or a smaller body)",
                    self.spacing
                ),
            );
        }
        let per_point = match self.quadrature {
            Quadrature::Points => self.neighbours as f64,
            // the cells within h + s/2: pi (h + s/2)^2 / dV
            Quadrature::PartialVolumes => {
                let r = self.horizon()? + self.spacing / 2.0;
                std::f64::consts::PI * r * r / (self.spacing * self.spacing / 2.0)
            }
        };
        let bonds = points * per_point / 2.0;
        if bonds > MAX_BONDS {
            return input_err(
                "body.neighbours",
                format!(
                    "N = {} on about {points:.3e} points gives about {bonds:.3e} bonds; the limit is {MAX_BONDS:e} (use fewer neighbours, a coarser spacing or a smaller body)",
                    self.neighbours
                ),
            );
        }
        Ok(())
    }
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
    /// The bond's quadrature fraction beta in (0, 1]: the share of the neighbour's
    /// volume the bond stands for (1 for every bond of `Quadrature::Points`). A bond law
    /// multiplies its stiffness by it, the transport its conductance, so one bond
    /// carries beta times the force and the flux of a whole neighbour.
    pub fraction: Vec<f64>,
}

impl Bonds {
    pub fn len(&self) -> usize {
        self.i.len()
    }
    /// The bonds `keep` holds true for, in order (arrays allocated fallibly).
    fn retain(&self, keep: impl Fn(usize) -> bool) -> Result<Bonds> {
        let what = "the bond list";
        let mut idx: Vec<usize> = memory::with_capacity(what, self.len())?;
        for b in (0..self.len()).filter(|&b| keep(b)) {
            idx.push(b); // within the capacity reserved above
        }
        Ok(Bonds {
            i: memory::collect(what, idx.iter().map(|&b| self.i[b]))?,
            j: memory::collect(what, idx.iter().map(|&b| self.j[b]))?,
            xi0: memory::collect(what, idx.iter().map(|&b| self.xi0[b]))?,
            len0: memory::collect(what, idx.iter().map(|&b| self.len0[b]))?,
            fraction: memory::collect(what, idx.iter().map(|&b| self.fraction[b]))?,
        })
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

    /// The body of a specification ([`BodySpec::validate`] first). The point set, the
    /// bond list and the adjacency are allocated fallibly (`memory.rs`): a body too
    /// large for the machine is `OutOfMemory`, not an abort.
    pub fn build(spec: &BodySpec) -> Result<Body> {
        spec.validate()?;
        let h = spec.horizon()?;
        let points = lattice_points(&spec.shape, spec.spacing, spec.anchor, &spec.slits)?;
        if points.is_empty() {
            return input_err("body.shape", "contains no lattice point at this spacing");
        }
        let mut bonds = match spec.quadrature {
            Quadrature::Points => find_bonds(&points, h, &spec.slits, spec.neighbours)?,
            Quadrature::PartialVolumes => partial_volume_bonds(&points, h, spec.spacing, &spec.slits, spec.neighbours)?,
        };
        if !spec.voids.is_empty() {
            bonds = without_bonds_across(&bonds, &points, &spec.voids, 1e-9 * spec.spacing)?;
        }
        let adjacency = adjacency(points.len(), &bonds)?;
        let dv = spec.spacing * spec.spacing / 2.0;
        Ok(Body {
            points,
            spacing: spec.spacing,
            dv,
            horizon: h,
            vh: std::f64::consts::PI * h * h,
            bonds,
            adjacency,
        })
    }

    pub fn n_points(&self) -> usize {
        self.points.len()
    }

    /// Indices of the points inside `shape` (e.g. a support half-disk).
    pub fn select(&self, shape: &Shape) -> Vec<u32> {
        let tol = 1e-9 * self.spacing;
        (0..self.points.len() as u32)
            .filter(|&p| shape.contains(self.points[p as usize], tol))
            .collect()
    }
}

/// Cell-list neighbour search: O(n) at fixed density. `neighbours` (N) only sizes the
/// first reservation of the bond list (at most N bonds per point, counted once: n N / 2);
/// every array is allocated fallibly.
pub fn find_bonds(points: &[P2], h: f64, slits: &[Slit], neighbours: usize) -> Result<Bonds> {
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
    let mut start = memory::filled(
        "the neighbour-search cells",
        memory::checked_len("the neighbour-search cells", nx, ny)? + 1,
        0u32,
    )?;
    for p in points {
        let (cx, cy) = cell_of(p);
        start[cy * nx + cx + 1] += 1;
    }
    for c in 0..nx * ny {
        start[c + 1] += start[c];
    }
    let mut fill = memory::collect("the neighbour-search cells", start.iter().copied())?;
    let mut members = memory::filled("the neighbour-search cells", n, 0u32)?;
    for (idx, p) in points.iter().enumerate() {
        let (cx, cy) = cell_of(p);
        let c = cy * nx + cx;
        members[fill[c] as usize] = idx as u32;
        fill[c] += 1;
    }
    let r2max = (h * (1.0 + 1e-9)).powi(2);
    let expected = n.saturating_mul(neighbours) / 2;
    let what = "the bond list";
    let mut bonds = Bonds {
        i: memory::with_capacity(what, expected)?,
        j: memory::with_capacity(what, expected)?,
        xi0: memory::with_capacity(what, expected)?,
        len0: memory::with_capacity(what, expected)?,
        fraction: Vec::new(),
    };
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
                    memory::push(&mut bonds.i, what, i as u32)?;
                    memory::push(&mut bonds.j, what, j as u32)?;
                    memory::push(&mut bonds.xi0, what, d)?;
                    memory::push(&mut bonds.len0, what, r2.sqrt())?;
                }
            }
        }
    }
    // deterministic order independent of the cell traversal: sort by (i, j)
    let mut order: Vec<usize> = memory::collect("the bond order", 0..bonds.len())?;
    order.sort_unstable_by_key(|&b| (bonds.i[b], bonds.j[b]));
    Ok(Bonds {
        i: memory::collect(what, order.iter().map(|&b| bonds.i[b]))?,
        j: memory::collect(what, order.iter().map(|&b| bonds.j[b]))?,
        xi0: memory::collect(what, order.iter().map(|&b| bonds.xi0[b]))?,
        len0: memory::collect(what, order.iter().map(|&b| bonds.len0[b]))?,
        fraction: memory::filled(what, order.len(), 1.0)?,
    })
}

/// `bonds` less those between two points outside a void whose segment passes through
/// the void's interior (`BodySpec::voids`; disks: the segment's distance from the
/// centre below the radius by more than `tol`).
fn without_bonds_across(bonds: &Bonds, points: &[P2], voids: &[Shape], tol: f64) -> Result<Bonds> {
    let crosses = |b: usize| -> bool {
        let (p, q) = (points[bonds.i[b] as usize], points[bonds.j[b] as usize]);
        voids.iter().any(|v| match v {
            Shape::Disk { centre, radius } => {
                let inside = |x: P2| (x[0] - centre[0]).hypot(x[1] - centre[1]) <= radius + tol;
                if inside(p) || inside(q) {
                    return false;
                }
                let d = [q[0] - p[0], q[1] - p[1]];
                let t = (((centre[0] - p[0]) * d[0] + (centre[1] - p[1]) * d[1]) / (d[0] * d[0] + d[1] * d[1]))
                    .clamp(0.0, 1.0);
                let c = [p[0] + t * d[0], p[1] + t * d[1]];
                (c[0] - centre[0]).hypot(c[1] - centre[1]) < radius - tol
            }
            _ => false, // `validate` admits disks only
        })
    };
    bonds.retain(|b| !crosses(b))
}

/// The bonds of partial-volume quadrature: every pair whose cells meet the horizon
/// (within h + s/2, found by `find_bonds` at that radius), each with its fraction, the
/// pairs of fraction 0 left out.
fn partial_volume_bonds(points: &[P2], h: f64, spacing: f64, slits: &[Slit], neighbours: usize) -> Result<Bonds> {
    let mut all = find_bonds(points, h + spacing / 2.0, slits, neighbours)?;
    for (f, &x) in all.fraction.iter_mut().zip(&all.xi0) {
        *f = neighbour_fraction(x, h, spacing);
    }
    all.retain(|b| all.fraction[b] > 0.0)
}

/// The point-to-bond adjacency (fallibly allocated); its `u32` offsets hold up to
/// `u32::MAX / 2` bonds, which [`MAX_BONDS`] keeps far below.
pub fn adjacency(n: usize, bonds: &Bonds) -> Result<Adjacency> {
    if bonds.len() > u32::MAX as usize / 2 {
        return input_err(
            "body",
            format!(
                "has {} bonds; the adjacency holds at most {}",
                bonds.len(),
                u32::MAX / 2
            ),
        );
    }
    let what = "the point-to-bond adjacency";
    let mut start = memory::filled(what, n + 1, 0u32)?;
    for b in 0..bonds.len() {
        start[bonds.i[b] as usize + 1] += 1;
        start[bonds.j[b] as usize + 1] += 1;
    }
    for p in 0..n {
        start[p + 1] += start[p];
    }
    let mut fill = memory::collect(what, start.iter().copied())?;
    let mut bond_of = memory::filled(what, 2 * bonds.len(), 0u32)?;
    for b in 0..bonds.len() {
        for p in [bonds.i[b], bonds.j[b]] {
            bond_of[fill[p as usize] as usize] = b as u32;
            fill[p as usize] += 1;
        }
    }
    Ok(Adjacency { start, bond_of })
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
            shape: Shape::Rectangle {
                min: [0.0, 0.0],
                max: [6.0, 4.0],
            },
            spacing: 0.5,
            neighbours: 20,
            slits: vec![],
            anchor: None,
            quadrature: Default::default(),
            voids: vec![],
            fixed_horizon: None,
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
            let spec = BodySpec {
                shape: Shape::Rectangle {
                    min: [0.0, 0.0],
                    max: [8.0, 8.0],
                },
                spacing: 0.5,
                neighbours: n,
                slits: vec![],
                anchor: None,
                quadrature: Default::default(),
                voids: vec![],
                fixed_horizon: None,
            };
            let b = Body::build(&spec).unwrap();
            let centre = (0..b.n_points())
                .min_by(|&p, &q| {
                    let d = |k: usize| (b.points[k][0] - 4.0).hypot(b.points[k][1] - 4.0);
                    d(p).partial_cmp(&d(q)).unwrap()
                })
                .unwrap();
            assert_eq!(
                b.family_points(),
                (b.adjacency.bonds(centre).len() + 1) as f64,
                "N = {n}"
            );
            assert_eq!(b.family_points(), (n + 1) as f64);
        }
    }

    #[test]
    fn slit_cuts_bonds_across_it_only() {
        let shape = Shape::Rectangle {
            min: [0.0, 0.0],
            max: [6.0, 4.0],
        };
        let slit = Slit {
            a: [3.0, -1.0],
            b: [3.0, 1.0],
            width: 0.05,
        };
        let spec = BodySpec {
            shape,
            spacing: 0.5,
            neighbours: 20,
            slits: vec![slit.clone()],
            anchor: None,
            quadrature: Default::default(),
            voids: vec![],
            fixed_horizon: None,
        };
        let b = Body::build(&spec).unwrap();
        for k in 0..b.bonds.len() {
            let p = b.points[b.bonds.i[k] as usize];
            let q = b.points[b.bonds.j[k] as usize];
            assert!(!slit.cuts(p, q));
        }
        let full = Body::build(&BodySpec { slits: vec![], ..spec }).unwrap();
        assert!(b.bonds.len() < full.bonds.len());
        // and only those: the bonds are exactly the uncut bonds of the body without the
        // slit between the points both bodies have (the slit's width removes the points
        // on x = 3, y <= 1). Points by their lattice indices (multiples of s/2 = 0.25).
        let key = |p: P2| ((p[0] * 4.0).round() as i64, (p[1] * 4.0).round() as i64);
        let kept: std::collections::HashSet<_> = b.points.iter().map(|&p| key(p)).collect();
        assert_eq!(kept.len(), b.n_points());
        assert!(!kept.contains(&key([3.0, 0.5])) && kept.contains(&key([3.0, 1.5])));
        let pairs = |body: &Body, keep: &dyn Fn(P2, P2) -> bool| -> std::collections::BTreeSet<_> {
            (0..body.bonds.len())
                .map(|k| {
                    (
                        body.points[body.bonds.i[k] as usize],
                        body.points[body.bonds.j[k] as usize],
                    )
                })
                .filter(|&(p, q)| keep(p, q))
                .map(|(p, q)| (key(p), key(q)))
                .collect()
        };
        let want = pairs(&full, &|p, q| {
            kept.contains(&key(p)) && kept.contains(&key(q)) && !slit.cuts(p, q)
        });
        assert_eq!(pairs(&b, &|_, _| true), want);
        assert_eq!(want.len(), b.bonds.len());
    }

    fn spec(spacing: f64, neighbours: usize) -> BodySpec {
        BodySpec {
            shape: Shape::Rectangle {
                min: [0.0, 0.0],
                max: [8.0, 3.0],
            },
            spacing,
            neighbours,
            slits: vec![],
            anchor: None,
            quadrature: Default::default(),
            voids: vec![],
            fixed_horizon: None,
        }
    }

    fn message(s: &BodySpec) -> String {
        Body::build(s).unwrap_err().to_string()
    }

    #[test]
    fn a_nan_zero_negative_or_infinite_spacing_is_refused_by_name() {
        for v in [f64::NAN, 0.0, -0.5, f64::INFINITY] {
            let m = message(&spec(v, 20));
            assert!(
                m.starts_with("invalid input: body.spacing: must be a finite length > 0 cm"),
                "{m}"
            );
        }
    }

    /// A horizon given as a length is the body's horizon under partial volumes, its
    /// fractions tile it (an interior point's bonds and its own cell: pi h^2, exactly),
    /// and it is refused under point quadrature and outside 1-8 spacings, by name.
    #[test]
    fn a_fixed_horizon_is_the_bodys_under_partial_volumes_only() {
        let mut sp = spec(0.25, 44);
        sp.quadrature = Quadrature::PartialVolumes;
        sp.fixed_horizon = Some(0.89);
        let b = Body::build(&sp).unwrap();
        assert_eq!(b.horizon, 0.89);
        assert!((b.vh - std::f64::consts::PI * 0.89 * 0.89).abs() < 1e-15);
        let p = b
            .points
            .iter()
            .position(|x| (x[0] - 4.0).abs() < 1e-9 && (x[1] - 1.5).abs() < 1e-9)
            .unwrap();
        let sum: f64 = (0..b.bonds.len())
            .filter(|&k| b.bonds.i[k] as usize == p || b.bonds.j[k] as usize == p)
            .map(|k| b.bonds.fraction[k] * b.dv)
            .sum();
        let own = crate::discretization::partial_volumes::disk_polygon_area(
            b.points[p],
            0.89,
            &crate::discretization::partial_volumes::cell(b.points[p], 0.25),
        );
        assert!(
            (sum + own - b.vh).abs() < 1e-11 * b.vh,
            "{} against {}",
            sum + own,
            b.vh
        );
        sp.quadrature = Quadrature::Points;
        assert!(message(&sp).contains("body.fixed_horizon: needs quadrature = partial_volumes"));
        sp.quadrature = Quadrature::PartialVolumes;
        for bad in [0.2, 2.1, f64::NAN] {
            sp.fixed_horizon = Some(bad);
            assert!(
                message(&sp).contains("body.fixed_horizon: must be 1 to 8 spacings"),
                "{bad}"
            );
        }
    }

    #[test]
    fn an_absurd_neighbour_count_is_refused_at_once() {
        let m = message(&spec(0.5, 1_000_000_000));
        assert!(
            m.starts_with("invalid input: body.neighbours: 1000000000 admits no horizon; allowed: 4, 8, 20"),
            "{m}"
        );
    }

    #[test]
    fn a_body_beyond_the_point_or_bond_cap_is_refused_before_any_point_is_made() {
        // 8 x 3 cm at s = 1e-4 cm: 4.8e9 points
        let m = message(&spec(1e-4, 20));
        assert!(
            m.starts_with("invalid input: body.spacing: s = 0.0001 cm gives about 4.800e9 lattice points"),
            "{m}"
        );
        assert!(m.contains("the limit is 5e7"), "{m}");
        // 1.2e7 points are allowed by the point cap, but at N = 884 they carry 5.3e9 bonds
        let m = message(&spec(0.002, 884));
        assert!(
            m.starts_with("invalid input: body.neighbours: N = 884 on about 1.20"),
            "{m}"
        );
        assert!(m.contains("the limit is 1e9"), "{m}");
        let mut big = spec(0.5, 20);
        big.shape = Shape::Rectangle {
            min: [0.0, 0.0],
            max: [1e30, 1.0],
        };
        assert!(message(&big).starts_with("invalid input: body.spacing: s = 0.5 cm gives about"));
    }

    #[test]
    fn non_finite_shape_slit_and_anchor_numbers_are_refused_by_name() {
        let mut s = spec(0.5, 20);
        s.shape = Shape::Rectangle {
            min: [0.0, f64::NAN],
            max: [8.0, 3.0],
        };
        assert!(message(&s).starts_with("invalid input: body.shape.min: must be a finite point"));
        let mut s = spec(0.5, 20);
        s.slits = vec![Slit {
            a: [4.0, -1.0],
            b: [4.0, f64::INFINITY],
            width: 0.0,
        }];
        assert!(message(&s).starts_with("invalid input: body.slits[0].b: must be a finite point"));
        let mut s = spec(0.5, 20);
        s.slits = vec![Slit {
            a: [4.0, -1.0],
            b: [4.0, 1.0],
            width: f64::NAN,
        }];
        assert!(message(&s).starts_with("invalid input: body.slits[0].width: must be in [0, s = 0.5) cm"));
        let mut s = spec(0.5, 20);
        s.anchor = Some([f64::NAN, 0.0]);
        assert!(message(&s).starts_with("invalid input: body.anchor: must be a finite point"));
    }

    #[test]
    fn the_fallible_build_gives_the_bonds_of_the_sorted_brute_force_list() {
        // the bond list, in (i, j) order, is exactly the pairs within the horizon
        let b = Body::build(&spec(0.5, 36)).unwrap();
        let mut pairs = Vec::new();
        let r2max = (b.horizon * (1.0 + 1e-9)).powi(2);
        for i in 0..b.n_points() {
            for j in i + 1..b.n_points() {
                let d = [b.points[j][0] - b.points[i][0], b.points[j][1] - b.points[i][1]];
                if d[0] * d[0] + d[1] * d[1] <= r2max {
                    pairs.push((i as u32, j as u32));
                }
            }
        }
        let got: Vec<(u32, u32)> = b.bonds.i.iter().copied().zip(b.bonds.j.iter().copied()).collect();
        assert_eq!(got, pairs);
        assert_eq!(b.adjacency.bond_of.len(), 2 * b.bonds.len());
    }
}
