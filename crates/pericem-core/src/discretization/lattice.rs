//! The two-points-per-cell lattice and the point set of a body (MODEL.md section 2).
//!
//! Points are `anchor + (a s/2, b s/2)` with `a + b` even: square cells of side `s` with
//! a point at each corner and one at each centre. Symmetry rule (documented decision):
//! the lattice is anchored at the centre of the body's bounding box, which makes that
//! centre a lattice point. The 45-degree lattice has axis-aligned mirror lines only
//! through its point columns and rows, so anchoring at the centre is what makes a
//! rectangle's point set mirror-symmetric about both of its centre lines.

use crate::discretization::geometry::{Shape, Slit, P2};
use crate::error::{input_err, Result};
use crate::memory;

/// Lattice points of `shape`, minus those within `width/2` of a slit, in row-major
/// order (y, then x). `anchor` defaults to the bounding-box centre. The point array
/// grows fallibly (`memory.rs`).
pub fn lattice_points(shape: &Shape, spacing: f64, anchor: Option<P2>, slits: &[Slit]) -> Result<Vec<P2>> {
    if !(spacing.is_finite() && spacing > 0.0) {
        return input_err("spacing", format!("must be a positive length in cm, got {spacing}"));
    }
    let (lo, hi) = shape.bbox();
    let anchor = anchor.unwrap_or_else(|| shape.centre());
    let half = spacing / 2.0;
    let tol = 1e-9 * spacing;
    let count = ((hi[0] - lo[0]) / half).ceil() * ((hi[1] - lo[1]) / half).ceil() / 2.0;
    if !(count.is_finite()) || count > 5.0e7 {
        return input_err("spacing", format!("gives about {count:.3e} points; the limit is 5e7"));
    }
    let a0 = ((lo[0] - anchor[0]) / half).floor() as i64 - 1;
    let a1 = ((hi[0] - anchor[0]) / half).ceil() as i64 + 1;
    let b0 = ((lo[1] - anchor[1]) / half).floor() as i64 - 1;
    let b1 = ((hi[1] - anchor[1]) / half).ceil() as i64 + 1;
    let mut pts = Vec::new();
    for b in b0..=b1 {
        for a in a0..=a1 {
            if (a + b).rem_euclid(2) != 0 {
                continue;
            }
            let p = [anchor[0] + a as f64 * half, anchor[1] + b as f64 * half];
            if shape.contains(p, tol)
                && slits
                    .iter()
                    .all(|s| s.distance(p) >= s.width / 2.0 - tol || s.width == 0.0)
            {
                memory::push(&mut pts, "the lattice points", p)?;
            }
        }
    }
    Ok(pts)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn contains(pts: &[P2], p: P2) -> bool {
        pts.iter()
            .any(|q| (q[0] - p[0]).abs() < 1e-9 && (q[1] - p[1]).abs() < 1e-9)
    }

    #[test]
    fn rectangle_point_set_is_mirror_symmetric() {
        let r = Shape::Rectangle {
            min: [0.0, 0.0],
            max: [8.0, 3.0],
        };
        let pts = lattice_points(&r, 0.5, None, &[]).unwrap();
        for p in &pts {
            assert!(contains(&pts, [8.0 - p[0], p[1]]));
            assert!(contains(&pts, [p[0], 3.0 - p[1]]));
        }
        // density: one point per s^2/2 in the interior
        let interior = pts
            .iter()
            .filter(|p| p[0] > 1.0 && p[0] <= 7.0 && p[1] > 0.5 && p[1] <= 2.5)
            .count();
        assert_eq!(interior, (6.0 * 2.0 / 0.125) as usize);
    }

    #[test]
    fn slit_removes_points_within_its_width() {
        let r = Shape::Rectangle {
            min: [0.0, 0.0],
            max: [8.0, 3.0],
        };
        let s = Slit {
            a: [4.0, -1.0],
            b: [4.0, 1.0],
            width: 0.1,
        };
        let pts = lattice_points(&r, 0.5, None, &[s]).unwrap();
        assert!(!contains(&pts, [4.0, 0.5]));
        assert!(contains(&pts, [4.0, 1.5]));
        assert!(lattice_points(&r, -1.0, None, &[]).is_err());
    }
}
