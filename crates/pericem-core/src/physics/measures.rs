//! Derived outputs: non-local deformation gradient (P8), damage, and the exact
//! homogeneous stiffness tensor of the lattice (SCENARIOS.md A2).

use crate::discretization::body::Body;
use crate::discretization::geometry::P2;
use crate::discretization::horizon::horizon_over_s;
use crate::error::{input_err, Result};

/// F_I = [sum_J (x_J - x_I) (x) Xi dV] [sum_J Xi (x) Xi dV]^-1 over all bonds of the
/// body's bond list (intact or broken). Row-major 2x2 per point.
pub fn deformation_gradient(body: &Body, u: &[P2]) -> Vec<[[f64; 2]; 2]> {
    let n = body.n_points();
    let mut a = vec![[[0.0; 2]; 2]; n];
    let mut m = vec![[[0.0; 2]; 2]; n];
    let bonds = &body.bonds;
    for b in 0..bonds.len() {
        let i = bonds.i[b] as usize;
        let j = bonds.j[b] as usize;
        let x0 = bonds.xi0[b];
        let xc = [x0[0] + u[j][0] - u[i][0], x0[1] + u[j][1] - u[i][1]];
        // the bond enters both ends with Xi -> -Xi, x -> -x: the products are unchanged
        for p in [i, j] {
            for r in 0..2 {
                for c in 0..2 {
                    a[p][r][c] += xc[r] * x0[c];
                    m[p][r][c] += x0[r] * x0[c];
                }
            }
        }
    }
    (0..n)
        .map(|p| {
            let mm = m[p];
            let det = mm[0][0] * mm[1][1] - mm[0][1] * mm[1][0];
            if det.abs() < 1e-300 {
                return [[f64::NAN; 2]; 2];
            }
            let inv = [[mm[1][1] / det, -mm[0][1] / det], [-mm[1][0] / det, mm[0][0] / det]];
            let aa = a[p];
            let mut f = [[0.0; 2]; 2];
            for r in 0..2 {
                for c in 0..2 {
                    f[r][c] = aa[r][0] * inv[0][c] + aa[r][1] * inv[1][c];
                }
            }
            f
        })
        .collect()
}

/// phi_I = 1 - intact / initial mechanical bonds (0 where a point had none), each bond
/// counted with its quadrature fraction (`Bonds::fraction`; 1 under point quadrature,
/// where the sums are the bond counts).
pub fn damage(body: &Body, mech_bond: &[bool], intact: &[bool]) -> Vec<f64> {
    let n = body.n_points();
    let mut init = vec![0.0f64; n];
    let mut now = vec![0.0f64; n];
    for b in 0..body.bonds.len() {
        let (i, j) = (body.bonds.i[b] as usize, body.bonds.j[b] as usize);
        let f = body.bonds.fraction[b];
        if mech_bond[b] {
            init[i] += f;
            init[j] += f;
        }
        if intact[b] {
            now[i] += f;
            now[j] += f;
        }
    }
    (0..n)
        .map(|p| if init[p] == 0.0 { 0.0 } else { 1.0 - now[p] / init[p] })
        .collect()
}

/// The equivalent crack length [cm]: the length of a straight crack in the bulk that
/// holds the body's damage, L = (3 pi / (4 h)) sum_I phi_I dV.
///
/// Why the factor: a straight crack cuts the bonds that cross it, so a point at distance
/// d < h from it has lost the fraction of its horizon disk beyond the crack line,
/// phi(d) = (acos(d/h) - (d/h) sqrt(1 - (d/h)^2)) / pi, and the damage per unit length of
/// crack is the integral of phi over -h < d < h, 4 h / (3 pi). Dividing by it turns the
/// damage integral, a lattice-independent area measure, into a length that does not
/// carry the horizon either: the same crack gives the same L at any spacing and horizon
/// (to the discrete family's approximation of the disk; tested), where the first broken
/// bond, or the number of damaged points, belongs to the lattice. Distributed damage
/// counts as the crack length that would hold it.
pub fn equivalent_crack_length(body: &Body, mech_bond: &[bool], intact: &[bool]) -> f64 {
    let phi_sum: f64 = damage(body, mech_bond, intact).iter().sum();
    3.0 * std::f64::consts::PI / (4.0 * body.horizon) * phi_sum * body.dv
}

/// Independent components of C_ijkl = (k dV / (2 V_h)) sum_J |Xi_J| n_i n_j n_k n_l for
/// an interior point: [C1111, C1122 (= C1212), C2222, C1112, C1222], per unit k.
/// Depends on the lattice only through N and s (k is factored out). `spacing` must be
/// finite and > 0 (at 0 every component is 0/0), `neighbours` admissible.
pub fn lattice_stiffness(neighbours: usize, spacing: f64) -> Result<[f64; 5]> {
    if !(spacing.is_finite() && spacing > 0.0) {
        return input_err("spacing", format!("must be a finite length > 0 cm, got {spacing}"));
    }
    let h = horizon_over_s(neighbours)? * spacing;
    let dv = spacing * spacing / 2.0;
    let vh = std::f64::consts::PI * h * h;
    let m = (2.0 * h / spacing).ceil() as i64 + 1;
    let mut c = [0.0; 5];
    for a in -m..=m {
        for b in -m..=m {
            if (a + b).rem_euclid(2) != 0 || (a == 0 && b == 0) {
                continue;
            }
            let x = [a as f64 * spacing / 2.0, b as f64 * spacing / 2.0];
            let r = (x[0] * x[0] + x[1] * x[1]).sqrt();
            if r > h * (1.0 + 1e-9) {
                continue;
            }
            let n = [x[0] / r, x[1] / r];
            c[0] += r * n[0].powi(4);
            c[1] += r * n[0] * n[0] * n[1] * n[1];
            c[2] += r * n[1].powi(4);
            c[3] += r * n[0].powi(3) * n[1];
            c[4] += r * n[0] * n[1].powi(3);
        }
    }
    let f = dv / (2.0 * vh);
    Ok(c.map(|v| v * f))
}

/// The horizon's moments that set an interior point's elastic tensor and its bulk
/// diffusivity, per unit bond constant, for a horizon h = `m` s, relative to the
/// continuum disk's: [C1111 / (h/8), C1122 / (h/24), g / (1/6)] with
/// C_ijkl = (1 / (2 V_h)) sum_J w_J |Xi_J| n_i n_j n_k n_l and the diffusivity factor
/// g = sum_J w_J |Xi_J| / (4 V_h h) (`transport::lattice_diffusivity_factor`). The
/// weights w_J are dV for the neighbours within h (point quadrature: `partial = false`;
/// exact in the zeroth moment only at an admissible N, MODEL.md section 2) or
/// beta_J dV with the cell's fraction inside the horizon (`partial = true`,
/// `partial_volumes.rs`). 1 is the continuum: the distance from it is the quadrature's
/// error in the bulk, which the lattice coefficients C_k and C_d otherwise absorb.
pub fn horizon_moments(m: f64, spacing: f64, partial: bool) -> Result<[f64; 3]> {
    if !(m.is_finite() && m > 0.5 && spacing.is_finite() && spacing > 0.0) {
        return input_err(
            "m",
            format!("needs m > 0.5 and spacing > 0, got m = {m}, s = {spacing}"),
        );
    }
    let h = m * spacing;
    let dv = spacing * spacing / 2.0;
    let vh = std::f64::consts::PI * h * h;
    use crate::discretization::partial_volumes::{lattice_offsets, neighbour_offsets};
    let offsets: Vec<(P2, f64)> = if partial {
        neighbour_offsets(h, spacing)
    } else {
        lattice_offsets(h, spacing).into_iter().map(|x| (x, 1.0)).collect()
    };
    let (mut c1111, mut c1122, mut g) = (0.0, 0.0, 0.0);
    for (x, beta) in offsets {
        let r = (x[0] * x[0] + x[1] * x[1]).sqrt();
        let (nx, ny) = (x[0] / r, x[1] / r);
        let w = beta * dv;
        c1111 += w * r * nx.powi(4);
        c1122 += w * r * nx * nx * ny * ny;
        g += w * r;
    }
    Ok([
        c1111 / (2.0 * vh) / (h / 8.0),
        c1122 / (2.0 * vh) / (h / 24.0),
        g / (4.0 * vh * h) * 6.0,
    ])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discretization::body::BodySpec;
    use crate::discretization::geometry::Shape;

    #[test]
    fn deformation_gradient_is_exact_for_affine_motion() {
        let b = Body::build(&BodySpec {
            shape: Shape::Rectangle {
                min: [0.0, 0.0],
                max: [4.0, 3.0],
            },
            spacing: 0.5,
            neighbours: 20,
            slits: vec![],
            anchor: None,
            quadrature: Default::default(),
            voids: vec![],
            fixed_horizon: None,
        })
        .unwrap();
        let g = [[1.01, 0.003], [-0.002, 0.995]];
        let u: Vec<P2> = b
            .points
            .iter()
            .map(|x| {
                [
                    (g[0][0] - 1.0) * x[0] + g[0][1] * x[1],
                    g[1][0] * x[0] + (g[1][1] - 1.0) * x[1],
                ]
            })
            .collect();
        for f in deformation_gradient(&b, &u) {
            for r in 0..2 {
                for c in 0..2 {
                    assert!((f[r][c] - g[r][c]).abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn lattice_tensor_has_square_symmetry_and_n20_ratio() {
        let c = lattice_stiffness(20, 0.5).unwrap();
        assert!((c[0] - c[2]).abs() < 1e-12 * c[0]);
        assert!(c[3].abs() < 1e-12 * c[0] && c[4].abs() < 1e-12 * c[0]);
        // by hand from the N = 20 shells (radius r in units of s; per shell the sums of
        // n_x^4 and n_x^2 n_y^2): 4 at 1/sqrt2 (1, 1), 4 at 1 (2, 0), 4 at sqrt2 (1, 1),
        // 8 at sqrt(10)/2 (4 (1 + 81)/100, 8 * 9/100); weight r, factor s dV / (2 V_h)
        // with dV = s^2/2, V_h = pi h^2 = 10 s^2
        let (r1, r3, r4) = (0.5f64.sqrt(), 2f64.sqrt(), 10f64.sqrt() / 2.0);
        let c1111 = r1 + 2.0 + r3 + 3.28 * r4;
        let c1122 = r1 + r3 + 0.72 * r4;
        let s = 0.5;
        let f = s * (s * s / 2.0) / (2.0 * 10.0 * s * s);
        assert!((c[0] - f * c1111).abs() < 1e-12 * c[0], "{} vs {}", c[0], f * c1111);
        assert!((c[1] - f * c1122).abs() < 1e-12 * c[1], "{} vs {}", c[1], f * c1122);
        // SCENARIOS.md A2: C1111/C1122 = 2.86 for N = 20 (3 would be isotropic)
        assert!((c[0] / c[1] - 2.86).abs() < 0.005, "{}", c[0] / c[1]);
    }

    #[test]
    fn lattice_stiffness_refuses_a_zero_nan_or_negative_spacing_and_absurd_neighbours() {
        for s in [0.0, -0.5, f64::NAN, f64::INFINITY] {
            let e = lattice_stiffness(20, s).unwrap_err().to_string();
            assert!(
                e.starts_with("invalid input: spacing: must be a finite length > 0 cm"),
                "{e}"
            );
        }
        let e = lattice_stiffness(1_000_000_000, 0.5).unwrap_err().to_string();
        assert!(
            e.starts_with("invalid input: neighbours: 1000000000 admits no horizon"),
            "{e}"
        );
    }
}
