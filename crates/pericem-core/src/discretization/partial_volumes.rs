//! Partial-volume quadrature of the horizon: each neighbour counts with the fraction of
//! its lattice cell that lies inside the horizon disk, instead of all or nothing.
//!
//! The cell of a lattice point (`lattice.rs`: points at (a s/2, b s/2), a + b even) is
//! its Voronoi cell, the diamond |x| + |y| <= s/2 of area dV = s^2/2; the diamonds tile
//! the plane. The fraction beta_J = |cell_J ∩ H| / dV is exact (`disk_polygon_area`, an
//! area by Green's theorem over the polygon's edges, round-off only), so
//! sum_J beta_J dV = pi h^2 for every horizon (the tiling), where point quadrature needs
//! the horizon tuned to a neighbour count for its zeroth moment to hold (MODEL.md
//! section 2) and leaves the higher moments to the shells' positions. With fractions
//! the horizon is any length: m = h / s need not be one of the admissible N's.
//!
//! The quadrature follows the partial-volume algorithms of Seleson (2014, "Improved
//! one-point quadrature algorithms for two-dimensional peridynamic models based on
//! analytical calculations", CMAME 282) with the exact cell-disk area, here for the
//! rotated-square cells of this lattice.

use crate::discretization::geometry::P2;

fn cross(a: P2, b: P2) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

fn dot(a: P2, b: P2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// Signed area of the intersection of the disk of radius `r` about the origin with the
/// triangle (origin, a, b): positive when a -> b turns counter-clockwise.
fn disk_triangle_area(a: P2, b: P2, r: f64) -> f64 {
    let d = [b[0] - a[0], b[1] - a[1]];
    let (dd, ad, aa) = (dot(d, d), dot(a, d), dot(a, a));
    if dd == 0.0 {
        return 0.0;
    }
    // |a + t d|^2 = r^2: the segment's parameters where it meets the circle
    let disc = ad * ad - dd * (aa - r * r);
    let arc = |p: P2, q: P2| 0.5 * r * r * cross(p, q).atan2(dot(p, q));
    let tri = |p: P2, q: P2| 0.5 * cross(p, q);
    if disc <= 0.0 {
        return arc(a, b); // the line misses the open disk: the sector only
    }
    let sq = disc.sqrt();
    let t1 = ((-ad - sq) / dd).clamp(0.0, 1.0);
    let t2 = ((-ad + sq) / dd).clamp(0.0, 1.0);
    let at = |t: f64| [a[0] + t * d[0], a[1] + t * d[1]];
    let (p1, p2) = (at(t1), at(t2));
    // outside from a to p1, inside from p1 to p2, outside from p2 to b
    arc(a, p1) + tri(p1, p2) + arc(p2, b)
}

/// Area of the intersection of the disk (`centre`, `r`) with the polygon `poly`
/// (vertices in counter-clockwise order; convex or not, simple).
pub fn disk_polygon_area(centre: P2, r: f64, poly: &[P2]) -> f64 {
    let rel: Vec<P2> = poly.iter().map(|p| [p[0] - centre[0], p[1] - centre[1]]).collect();
    (0..rel.len())
        .map(|k| disk_triangle_area(rel[k], rel[(k + 1) % rel.len()], r))
        .sum()
}

/// The lattice cell of the point at `x`: the diamond |X - x|_1 <= s/2, counter-clockwise.
pub fn cell(x: P2, spacing: f64) -> [P2; 4] {
    let q = spacing / 2.0;
    [[x[0] + q, x[1]], [x[0], x[1] + q], [x[0] - q, x[1]], [x[0], x[1] - q]]
}

/// beta: the fraction of the cell of the neighbour at offset `xi` inside the horizon
/// disk of radius `h` about the origin, in [0, 1].
pub fn neighbour_fraction(xi: P2, h: f64, spacing: f64) -> f64 {
    let dv = spacing * spacing / 2.0;
    let r = (xi[0] * xi[0] + xi[1] * xi[1]).sqrt();
    let q = spacing / 2.0; // the cell's circumradius
    if r + q <= h {
        return 1.0;
    }
    if r - q >= h {
        return 0.0;
    }
    (disk_polygon_area([0.0, 0.0], h, &cell(xi, spacing)) / dv).clamp(0.0, 1.0)
}

/// The lattice offsets (a s/2, b s/2), a + b even, other than the origin, within
/// `radius` (relative tolerance 1e-9).
pub fn lattice_offsets(radius: f64, spacing: f64) -> Vec<P2> {
    let m = (radius / (spacing / 2.0)).ceil() as i64 + 1;
    let mut out = Vec::new();
    for b in -m..=m {
        for a in -m..=m {
            if (a + b).rem_euclid(2) != 0 || (a == 0 && b == 0) {
                continue;
            }
            let xi = [a as f64 * spacing / 2.0, b as f64 * spacing / 2.0];
            if xi[0].hypot(xi[1]) <= radius * (1.0 + 1e-9) {
                out.push(xi);
            }
        }
    }
    out
}

/// The lattice offsets whose cells meet the horizon disk of radius `h` (within h + s/2,
/// the cell's circumradius), with their fractions beta (> 0).
pub fn neighbour_offsets(h: f64, spacing: f64) -> Vec<(P2, f64)> {
    lattice_offsets(h + spacing / 2.0, spacing)
        .into_iter()
        .map(|xi| (xi, neighbour_fraction(xi, h, spacing)))
        .filter(|&(_, beta)| beta > 0.0)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn square(c: P2, half: f64) -> [P2; 4] {
        [
            [c[0] - half, c[1] - half],
            [c[0] + half, c[1] - half],
            [c[0] + half, c[1] + half],
            [c[0] - half, c[1] + half],
        ]
    }

    #[test]
    fn a_polygon_inside_the_disk_keeps_its_area_and_a_disk_inside_the_polygon_its_own() {
        assert!((disk_polygon_area([0.0, 0.0], 10.0, &square([0.3, -0.2], 1.0)) - 4.0).abs() < 1e-12);
        assert!((disk_polygon_area([0.1, 0.2], 0.5, &square([0.0, 0.0], 3.0)) - PI * 0.25).abs() < 1e-12);
        // a disk far away: nothing
        assert!(disk_polygon_area([9.0, 9.0], 1.0, &square([0.0, 0.0], 1.0)).abs() < 1e-12);
    }

    #[test]
    fn a_disk_centred_on_an_edge_or_a_corner_keeps_a_half_or_a_quarter() {
        let sq = square([0.0, 0.0], 2.0);
        assert!((disk_polygon_area([2.0, 0.3], 1.0, &sq) - PI / 2.0).abs() < 1e-12);
        assert!((disk_polygon_area([2.0, 2.0], 1.5, &sq) - PI * 2.25 / 4.0).abs() < 1e-12);
    }

    /// A chord at distance d from the centre cuts the segment r^2 acos(d/r) - d sqrt(r^2 - d^2).
    #[test]
    fn a_circular_segment_has_its_closed_form_area() {
        let (r, d) = (1.3f64, 0.4f64);
        let seg = r * r * (d / r).acos() - d * (r * r - d * d).sqrt();
        // the half-plane x >= d as a big square
        let sq = [[d, -5.0], [d + 10.0, -5.0], [d + 10.0, 5.0], [d, 5.0]];
        assert!((disk_polygon_area([0.0, 0.0], r, &sq) - seg).abs() < 1e-12);
    }

    /// The cells tile the plane: the fractions of the neighbours and the own cell sum to
    /// the horizon's area, for admissible and non-admissible horizons alike.
    #[test]
    fn the_fractions_integrate_the_horizon_area_exactly() {
        let s = 0.5;
        let dv = s * s / 2.0;
        for m in [0.9, 1.784, 2.0, 2.5, 3.3, 4.37, 6.1] {
            let h = m * s;
            let sum: f64 = neighbour_offsets(h, s).iter().map(|(_, b)| b * dv).sum();
            let own = disk_polygon_area([0.0, 0.0], h, &cell([0.0, 0.0], s));
            let exact = PI * h * h;
            assert!(
                (sum + own - exact).abs() < 1e-11 * exact,
                "m = {m}: {} vs {exact}",
                sum + own
            );
        }
    }

    #[test]
    fn fractions_are_one_inside_zero_outside_and_symmetric() {
        let (h, s) = (1.0, 0.25);
        assert_eq!(neighbour_fraction([0.25, 0.0], h, s), 1.0);
        assert_eq!(neighbour_fraction([1.5, 0.0], h, s), 0.0);
        let b = neighbour_fraction([1.0, 0.0], h, s);
        assert!(b > 0.3 && b < 0.7, "{b}");
        assert!((neighbour_fraction([0.0, -1.0], h, s) - b).abs() < 1e-14);
        assert!((neighbour_fraction([-0.75, 0.25], h, s) - neighbour_fraction([0.25, 0.75], h, s)).abs() < 1e-14);
    }
}
