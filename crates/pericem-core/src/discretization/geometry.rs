//! Geometry primitives, composable by union and difference, and slit cuts.
//!
//! Shapes are closed sets: a lattice point on the boundary belongs to the body (within a
//! relative tolerance of `1e-9 s`). Decision: with the lattice anchored at the body's
//! centre (see `lattice.rs`), boundary rows and columns of an axis-aligned rectangle fall
//! exactly on the edges, so including them keeps the point set mirror-symmetric and puts
//! lattice points on the surfaces where supports act.

use serde::{Deserialize, Serialize};

use crate::error::{input_err, Result};

pub type P2 = [f64; 2];

/// Checks that both coordinates of `p` (named `field`) are finite.
pub(crate) fn check_point(field: &str, p: P2) -> Result<()> {
    if !(p[0].is_finite() && p[1].is_finite()) {
        return input_err(
            field,
            format!("must be a finite point [x, y] in cm, got [{}, {}]", p[0], p[1]),
        );
    }
    Ok(())
}

/// Checks that the length `v` (named `field`) is finite and >= 0.
fn check_length(field: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v >= 0.0) {
        return input_err(field, format!("must be a finite length >= 0 cm, got {v}"));
    }
    Ok(())
}

/// A closed planar region.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Shape {
    Rectangle { min: P2, max: P2 },
    Disk { centre: P2, radius: f64 },
    Annulus { centre: P2, inner: f64, outer: f64 },
    Union { parts: Vec<Shape> },
    Difference { base: Box<Shape>, minus: Vec<Shape> },
}

impl Shape {
    /// Checks the shape's numbers (its name in messages is `field`): finite coordinates,
    /// finite radii >= 0 and `inner <= outer`, part by part. A NaN coordinate would make
    /// every containment test false and the lattice's bounding box NaN.
    pub fn validate(&self, field: &str) -> Result<()> {
        match self {
            Shape::Rectangle { min, max } => {
                check_point(&format!("{field}.min"), *min)?;
                check_point(&format!("{field}.max"), *max)
            }
            Shape::Disk { centre, radius } => {
                check_point(&format!("{field}.centre"), *centre)?;
                check_length(&format!("{field}.radius"), *radius)
            }
            Shape::Annulus { centre, inner, outer } => {
                check_point(&format!("{field}.centre"), *centre)?;
                check_length(&format!("{field}.inner"), *inner)?;
                check_length(&format!("{field}.outer"), *outer)?;
                if inner > outer {
                    return input_err(
                        &format!("{field}.inner"),
                        format!("must be <= outer = {outer} cm, got {inner}"),
                    );
                }
                Ok(())
            }
            Shape::Union { parts } => parts
                .iter()
                .enumerate()
                .try_for_each(|(k, p)| p.validate(&format!("{field}.parts[{k}]"))),
            Shape::Difference { base, minus } => {
                base.validate(&format!("{field}.base"))?;
                minus
                    .iter()
                    .enumerate()
                    .try_for_each(|(k, p)| p.validate(&format!("{field}.minus[{k}]")))
            }
        }
    }

    /// Whether `p` lies in the closed shape, with absolute tolerance `tol`.
    pub fn contains(&self, p: P2, tol: f64) -> bool {
        match self {
            Shape::Rectangle { min, max } => {
                p[0] >= min[0] - tol && p[0] <= max[0] + tol && p[1] >= min[1] - tol && p[1] <= max[1] + tol
            }
            Shape::Disk { centre, radius } => dist(p, *centre) <= radius + tol,
            Shape::Annulus { centre, inner, outer } => {
                let d = dist(p, *centre);
                d >= inner - tol && d <= outer + tol
            }
            Shape::Union { parts } => parts.iter().any(|s| s.contains(p, tol)),
            // the removed parts are open sets: their boundary stays in the body
            Shape::Difference { base, minus } => base.contains(p, tol) && !minus.iter().any(|s| s.contains(p, -tol)),
        }
    }

    /// Axis-aligned bounding box `(min, max)`.
    pub fn bbox(&self) -> (P2, P2) {
        match self {
            Shape::Rectangle { min, max } => (*min, *max),
            Shape::Disk { centre, radius }
            | Shape::Annulus {
                centre, outer: radius, ..
            } => (
                [centre[0] - radius, centre[1] - radius],
                [centre[0] + radius, centre[1] + radius],
            ),
            Shape::Union { parts } => {
                let mut lo = [f64::INFINITY; 2];
                let mut hi = [f64::NEG_INFINITY; 2];
                for s in parts {
                    let (a, b) = s.bbox();
                    for k in 0..2 {
                        lo[k] = lo[k].min(a[k]);
                        hi[k] = hi[k].max(b[k]);
                    }
                }
                (lo, hi)
            }
            Shape::Difference { base, .. } => base.bbox(),
        }
    }

    /// Centre of the bounding box: the default lattice anchor.
    pub fn centre(&self) -> P2 {
        let (a, b) = self.bbox();
        [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0]
    }
}

/// A zero-width cut (notch or crack) from `a` to `b`. Points closer than `width/2` to the
/// segment are removed; bonds whose segment crosses it are cut (MODEL.md section 2).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Slit {
    pub a: P2,
    pub b: P2,
    #[serde(default)]
    pub width: f64,
}

impl Slit {
    /// Checks the end points (finite) and the width (finite, `0 <= width < spacing`: a
    /// wider slit removes whole lattice rows); `field` names the slit in messages.
    pub fn validate(&self, field: &str, spacing: f64) -> Result<()> {
        check_point(&format!("{field}.a"), self.a)?;
        check_point(&format!("{field}.b"), self.b)?;
        if !(self.width >= 0.0 && self.width < spacing) {
            return input_err(
                &format!("{field}.width"),
                format!("must be in [0, s = {spacing}) cm, got {}", self.width),
            );
        }
        Ok(())
    }

    /// Distance from `p` to the slit segment.
    pub fn distance(&self, p: P2) -> f64 {
        let d = [self.b[0] - self.a[0], self.b[1] - self.a[1]];
        let l2 = d[0] * d[0] + d[1] * d[1];
        let t = if l2 > 0.0 {
            (((p[0] - self.a[0]) * d[0] + (p[1] - self.a[1]) * d[1]) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        dist(p, [self.a[0] + t * d[0], self.a[1] + t * d[1]])
    }

    /// Whether the bond segment `p`-`q` crosses the slit (endpoints of the slit included,
    /// a bond that only touches the slit's line at one of its own ends is not cut).
    pub fn cuts(&self, p: P2, q: P2) -> bool {
        segments_cross(p, q, self.a, self.b)
    }
}

fn dist(a: P2, b: P2) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

fn cross(o: P2, a: P2, b: P2) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Proper or tip crossing of segment p-q with segment a-b. The bond's own end points are
/// excluded (strict sign test on p, q); the slit's tips are included.
fn segments_cross(p: P2, q: P2, a: P2, b: P2) -> bool {
    let scale = dist(p, q).max(dist(a, b)).max(1e-300);
    let tol = 1e-10 * scale * scale;
    let d1 = cross(a, b, p);
    let d2 = cross(a, b, q);
    // p and q strictly on opposite sides of the slit line
    if !((d1 > tol && d2 < -tol) || (d1 < -tol && d2 > tol)) {
        return false;
    }
    let d3 = cross(p, q, a);
    let d4 = cross(p, q, b);
    // a and b on opposite sides of the bond line, or one of them on it (tip included)
    (d3 >= -tol && d4 <= tol) || (d3 <= tol && d4 >= -tol)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rectangle_difference_and_annulus() {
        let r = Shape::Rectangle {
            min: [0.0, 0.0],
            max: [2.0, 1.0],
        };
        assert!(r.contains([0.0, 0.0], 1e-12));
        assert!(!r.contains([2.1, 0.5], 1e-12));
        let d = Shape::Difference {
            base: Box::new(r),
            minus: vec![Shape::Disk {
                centre: [1.0, 0.5],
                radius: 0.2,
            }],
        };
        assert!(!d.contains([1.0, 0.5], 1e-12));
        assert!(d.contains([1.2, 0.5], 1e-9)); // on the hole's boundary: kept
        let a = Shape::Annulus {
            centre: [0.0, 0.0],
            inner: 1.0,
            outer: 2.0,
        };
        assert!(a.contains([1.5, 0.0], 0.0));
        assert!(!a.contains([0.5, 0.0], 0.0));
    }

    #[test]
    fn slit_cuts_crossing_bonds_symmetrically() {
        let s = Slit {
            a: [0.0, -1.0],
            b: [0.0, 1.0],
            width: 0.0,
        };
        assert!(s.cuts([-0.5, 0.0], [0.5, 0.0]));
        assert!(s.cuts([-0.5, 0.5], [0.5, 1.5])); // through the tip
        assert!(s.cuts([0.5, 0.5], [-0.5, 1.5])); // its mirror image
        assert!(!s.cuts([-0.5, 1.5], [0.5, 1.5])); // above the tip
        assert!(!s.cuts([0.0, 1.5], [0.5, 0.0])); // touches the line only at its own end
        assert!((s.distance([0.3, 0.0]) - 0.3).abs() < 1e-15);
    }

    #[test]
    fn validation_names_the_bad_number_of_a_nested_shape() {
        let msg = |s: &Shape| s.validate("body.shape").unwrap_err().to_string();
        let bad = Shape::Difference {
            base: Box::new(Shape::Rectangle {
                min: [0.0, 0.0],
                max: [8.0, 3.0],
            }),
            minus: vec![
                Shape::Disk {
                    centre: [1.0, 1.0],
                    radius: 0.2,
                },
                Shape::Disk {
                    centre: [f64::NAN, 1.0],
                    radius: 0.2,
                },
            ],
        };
        assert!(
            msg(&bad).starts_with("invalid input: body.shape.minus[1].centre: must be a finite point"),
            "{}",
            msg(&bad)
        );
        let r = Shape::Disk {
            centre: [0.0, 0.0],
            radius: -1.0,
        };
        assert!(msg(&r).starts_with("invalid input: body.shape.radius: must be a finite length >= 0 cm, got -1"));
        let a = Shape::Annulus {
            centre: [0.0, 0.0],
            inner: 2.0,
            outer: 1.0,
        };
        assert!(msg(&a).starts_with("invalid input: body.shape.inner: must be <= outer"));
        let u = Shape::Union {
            parts: vec![Shape::Rectangle {
                min: [0.0, f64::INFINITY],
                max: [1.0, 1.0],
            }],
        };
        assert!(msg(&u).starts_with("invalid input: body.shape.parts[0].min"));
        assert!(Shape::Rectangle {
            min: [0.0, 0.0],
            max: [8.0, 3.0]
        }
        .validate("x")
        .is_ok());
        let s = Slit {
            a: [0.0, 0.0],
            b: [0.0, f64::NAN],
            width: 0.0,
        };
        assert!(s
            .validate("body.slits[0]", 0.5)
            .unwrap_err()
            .to_string()
            .contains("body.slits[0].b"));
        let s = Slit {
            a: [0.0, 0.0],
            b: [0.0, 1.0],
            width: 0.5,
        };
        assert!(s
            .validate("body.slits[0]", 0.5)
            .unwrap_err()
            .to_string()
            .contains("body.slits[0].width: must be in [0, s = 0.5)"));
    }
}
