//! Penalty boundary conditions (MODEL.md section 5).
//!
//! Each condition acts on a group of points; per point it is a constraint g(x) = 0 with
//! potential `dV eps/2 |g|^2` (nodal units), `eps = beta k / h`. Prescribed values scale
//! with the step's load factor `lambda`. A pin on a slider carries one extra unknown,
//! its position `s` along the slider, and the term `-P s` in the potential, so the
//! extended system is the Hessian of one energy and stays symmetric.

use serde::{Deserialize, Serialize};

use crate::discretization::geometry::{check_point, Shape, P2};
use crate::error::{input_err, Result};

/// The kind of condition and its prescribed values (per unit load factor).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ConstraintKind {
    /// u = lambda * value (both components).
    Fixed {
        #[serde(default)]
        value: P2,
    },
    /// (u - lambda * value n) . n = 0 along the unit normal n.
    Roller {
        normal: P2,
        #[serde(default)]
        value: f64,
    },
    /// |x - x_bar| = |X - X_bar|, x_bar = centre + lambda * displacement: rotation free.
    Pin {
        centre: P2,
        #[serde(default)]
        displacement: P2,
    },
    /// A pin whose centre slides along `direction` under the force `force` [GPa cm],
    /// positive along `direction`. Its position along the slider is an unknown.
    SliderPin { centre: P2, direction: P2, force: f64 },
}

/// (Unknown keys are still rejected: by the flattened kind's `deny_unknown_fields`.)
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ConstraintSpec {
    pub name: String,
    /// Points of the body inside this region form the group.
    pub region: Shape,
    #[serde(flatten)]
    pub kind: ConstraintKind,
}

impl ConstraintSpec {
    /// Checks the region's numbers and the prescribed values: finite values, a finite
    /// normal or slider direction of non-zero length (it is normalised), a finite force.
    /// Fields are named `constraints.<name>.<field>`.
    pub fn validate(&self) -> Result<()> {
        let f = |x: &str| format!("constraints.{}.{x}", self.name);
        self.region.validate(&f("region"))?;
        match &self.kind {
            ConstraintKind::Fixed { value } => check_point(&f("value"), *value),
            ConstraintKind::Roller { normal, value } => {
                check_direction(&f("normal"), *normal)?;
                check_finite(&f("value"), *value)
            }
            ConstraintKind::Pin { centre, displacement } => {
                check_point(&f("centre"), *centre)?;
                check_point(&f("displacement"), *displacement)
            }
            ConstraintKind::SliderPin {
                centre,
                direction,
                force,
            } => {
                check_point(&f("centre"), *centre)?;
                check_direction(&f("direction"), *direction)?;
                check_finite(&f("force"), *force)
            }
        }
    }
}

/// Checks that `v` (named `field`) is finite.
fn check_finite(field: &str, v: f64) -> Result<()> {
    if !v.is_finite() {
        return input_err(field, format!("must be finite, got {v}"));
    }
    Ok(())
}

/// Checks that `v` (named `field`) is a finite vector of non-zero length, whose unit
/// vector [`unit`] is therefore finite.
fn check_direction(field: &str, v: P2) -> Result<()> {
    let l = (v[0] * v[0] + v[1] * v[1]).sqrt();
    if !(v[0].is_finite() && v[1].is_finite() && l > 0.0 && l.is_finite()) {
        return input_err(
            field,
            format!("must be a finite vector of non-zero length, got [{}, {}]", v[0], v[1]),
        );
    }
    Ok(())
}

/// A condition bound to its point group.
#[derive(Clone, Debug)]
pub struct Constraint {
    pub name: String,
    pub kind: ConstraintKind,
    pub points: Vec<u32>,
    /// Reference distance |X - X_bar| for pins (0 for other kinds).
    pub ref_dist: Vec<f64>,
    /// Index of the extra unknown (slider position) among the extra unknowns.
    pub slider: Option<usize>,
}

/// The per-point penalty term: energy gradient (2-vector) and Hessian (2x2) with
/// respect to x, and the derivative of the centre with respect to the slider position.
pub struct PointTerm {
    pub energy: f64,
    pub grad: P2,
    pub hess: [[f64; 2]; 2],
}

impl Constraint {
    /// Centre of a pin at load factor `lambda` and slider position `s`.
    pub fn centre(&self, lambda: f64, s: f64) -> Option<P2> {
        match &self.kind {
            ConstraintKind::Pin { centre, displacement } => Some([
                centre[0] + lambda * displacement[0],
                centre[1] + lambda * displacement[1],
            ]),
            ConstraintKind::SliderPin { centre, direction, .. } => {
                Some([centre[0] + s * direction[0], centre[1] + s * direction[1]])
            }
            _ => None,
        }
    }

    /// Centre displacement of a pin at load factor `lambda` and slider position `s`.
    fn centre_shift(&self, lambda: f64, s: f64) -> P2 {
        match &self.kind {
            ConstraintKind::Pin { displacement, .. } => [lambda * displacement[0], lambda * displacement[1]],
            ConstraintKind::SliderPin { direction, .. } => [s * direction[0], s * direction[1]],
            _ => [0.0, 0.0],
        }
    }

    /// Penalty term of the k-th group point at reference X with displacement u, scaled
    /// by `w = dV eps`. Decision: everything is formed from differences of reference
    /// positions plus differences of displacements, never from absolute current
    /// positions, because g is tiny (the penalty error) and X + u - X loses the digits
    /// of u that set it.
    pub fn point_term(&self, k: usize, x_ref: P2, u: P2, lambda: f64, s: f64, w: f64) -> PointTerm {
        match &self.kind {
            ConstraintKind::Fixed { value } => {
                let g = [u[0] - lambda * value[0], u[1] - lambda * value[1]];
                PointTerm {
                    energy: 0.5 * w * (g[0] * g[0] + g[1] * g[1]),
                    grad: [w * g[0], w * g[1]],
                    hess: [[w, 0.0], [0.0, w]],
                }
            }
            ConstraintKind::Roller { normal, value } => {
                let n = unit(*normal);
                let g = u[0] * n[0] + u[1] * n[1] - lambda * value;
                PointTerm {
                    energy: 0.5 * w * g * g,
                    grad: [w * g * n[0], w * g * n[1]],
                    hess: [[w * n[0] * n[0], w * n[0] * n[1]], [w * n[1] * n[0], w * n[1] * n[1]]],
                }
            }
            ConstraintKind::Pin { .. } | ConstraintKind::SliderPin { .. } => {
                let c0 = self.centre(0.0, 0.0).unwrap();
                let dc = self.centre_shift(lambda, s);
                let r = [(x_ref[0] - c0[0]) + (u[0] - dc[0]), (x_ref[1] - c0[1]) + (u[1] - dc[1])];
                let r0 = self.ref_dist[k];
                if r0 == 0.0 {
                    // a point at the pin's centre: g = |r| and g^2 = |r|^2 is smooth, so the
                    // pin is exactly a fixed condition there.
                    return PointTerm {
                        energy: 0.5 * w * (r[0] * r[0] + r[1] * r[1]),
                        grad: [w * r[0], w * r[1]],
                        hess: [[w, 0.0], [0.0, w]],
                    };
                }
                let rl = (r[0] * r[0] + r[1] * r[1]).sqrt();
                let n = [r[0] / rl, r[1] / rl];
                let g = rl - r0;
                // Decision: the transverse term g/|r| (I - n n^T) is kept only where it
                // is positive. For g < 0 (the centre moved toward the point, e.g. at the
                // start of a displacement step) the exact Hessian of the penalty is
                // indefinite, an artefact of the penalty, not of the structure; dropping
                // it keeps the tangent positive definite so that a non-positive pivot
                // always means a structural loss of stability. At equilibrium |g| is the
                // small penalty error, so Newton's convergence is practically unchanged.
                let a = g.max(0.0) / rl;
                let mut hess = [[0.0; 2]; 2];
                for i in 0..2 {
                    for j in 0..2 {
                        let d = if i == j { 1.0 } else { 0.0 };
                        hess[i][j] = w * (n[i] * n[j] + a * (d - n[i] * n[j]));
                    }
                }
                PointTerm {
                    energy: 0.5 * w * g * g,
                    grad: [w * g * n[0], w * g * n[1]],
                    hess,
                }
            }
        }
    }

    /// Slider direction (unit) if this is a slider pin.
    pub fn slider_direction(&self) -> Option<P2> {
        match &self.kind {
            ConstraintKind::SliderPin { direction, .. } => Some(unit(*direction)),
            _ => None,
        }
    }

    pub fn slider_force(&self) -> f64 {
        match &self.kind {
            ConstraintKind::SliderPin { force, .. } => *force,
            _ => 0.0,
        }
    }
}

pub fn unit(v: P2) -> P2 {
    let l = (v[0] * v[0] + v[1] * v[1]).sqrt();
    [v[0] / l, v[1] / l]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fd_check(c: &Constraint, x_ref: P2, x: P2) {
        let w = 3.0;
        let t = c.point_term(0, x_ref, [x[0] - x_ref[0], x[1] - x_ref[1]], 0.7, 0.1, w);
        let e = 1e-6;
        for i in 0..2 {
            let mut xp = x;
            xp[i] += e;
            let mut xm = x;
            xm[i] -= e;
            let tp = c.point_term(0, x_ref, [xp[0] - x_ref[0], xp[1] - x_ref[1]], 0.7, 0.1, w);
            let tm = c.point_term(0, x_ref, [xm[0] - x_ref[0], xm[1] - x_ref[1]], 0.7, 0.1, w);
            assert!(((tp.energy - tm.energy) / (2.0 * e) - t.grad[i]).abs() < 1e-6);
            for j in 0..2 {
                let fd = (tp.grad[j] - tm.grad[j]) / (2.0 * e);
                assert!((fd - t.hess[j][i]).abs() < 1e-6, "{:?}", c.kind);
            }
        }
    }

    #[test]
    fn penalty_gradients_and_hessians_match_finite_differences() {
        let kinds = vec![
            ConstraintKind::Fixed { value: [0.1, -0.2] },
            ConstraintKind::Roller {
                normal: [0.6, 0.8],
                value: 0.05,
            },
            ConstraintKind::Pin {
                centre: [0.0, 0.0],
                displacement: [0.0, -0.1],
            },
            ConstraintKind::SliderPin {
                centre: [0.0, 0.0],
                direction: [0.0, -1.0],
                force: 1.0,
            },
        ];
        for kind in kinds {
            let c = Constraint {
                name: "c".into(),
                kind,
                points: vec![0],
                ref_dist: vec![0.5],
                slider: Some(0),
            };
            fd_check(&c, [0.3, 0.4], [0.33, 0.37]); // pins: g > 0 here (exact Hessian)
        }
    }
}
