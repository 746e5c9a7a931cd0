//! Diagnostic benchmark: variants of the gradient bond loop on the nominal column's
//! lattice (4 x 24 cm, s = 0.5, 825 points, 7,346 bonds), with a generic displacement.
//!
//!     cargo run --release -p pericem-core --example bond_loop [-- CALLS]
//!
//! The variants alternate call by call. Each prints its median, ns per bond, the ratio
//! plain / variant measured in this run, and whether it gives the plain loop's bits:
//! - plain: one read-modify-write of the gradient per bond end (the loop as it was);
//! - i in registers: the first end's entries kept in registers over its run of bonds
//!   (what `Mechanics::evaluate` does, same bits);
//! - 4 lengths per vector: square roots and divisions of four bonds in one AVX2
//!   instruction each (same bits);
//! - diagnostics with other bits, to locate the cost: no square root or division, no
//!   scatter, scatter only, and a plain sum over one per-bond array.

use pericem_core::body::{Body, BodySpec};
use std::time::Instant;

type P2 = [f64; 2];

fn median(mut t: Vec<f64>) -> f64 {
    t.sort_by(|a, b| a.partial_cmp(b).unwrap());
    t[t.len() / 2]
}

struct Data {
    i: Vec<u32>,
    j: Vec<u32>,
    xi0: Vec<P2>,
    intact: Vec<bool>,
    k: Vec<f64>,
    rest: Vec<f64>,
    dof: Vec<u32>,
    u: Vec<P2>,
    run: Vec<u32>,
}

#[inline(always)]
fn bld(xi0: &P2, ui: &P2, uj: &P2) -> (f64, P2) {
    let xi = [xi0[0] + uj[0] - ui[0], xi0[1] + uj[1] - ui[1]];
    let r = (xi[0] * xi[0] + xi[1] * xi[1]).sqrt();
    (r, [xi[0] / r, xi[1] / r])
}

fn plain(d: &Data, grad: &mut [f64], w: f64) -> f64 {
    grad.iter_mut().for_each(|g| *g = 0.0);
    let mut scale2 = 0.0;
    for b in 0..d.i.len() {
        if !d.intact[b] {
            continue;
        }
        let (i, j) = (d.i[b] as usize, d.j[b] as usize);
        let (r, e) = bld(&d.xi0[b], &d.u[i], &d.u[j]);
        let t = d.k[b] * (r / d.rest[b] - 1.0);
        let f = [w * t * e[0], w * t * e[1]];
        scale2 += f[0] * f[0] + f[1] * f[1];
        let di = d.dof[i] as usize;
        let dj = d.dof[j] as usize;
        grad[di] -= f[0];
        grad[di + 1] -= f[1];
        grad[dj] += f[0];
        grad[dj + 1] += f[1];
    }
    scale2
}

/// Diagnostic only: no square root or division (wrong values, same memory traffic).
fn no_chain(d: &Data, grad: &mut [f64], w: f64) -> f64 {
    grad.iter_mut().for_each(|g| *g = 0.0);
    let mut scale2 = 0.0;
    for b in 0..d.i.len() {
        if !d.intact[b] {
            continue;
        }
        let (i, j) = (d.i[b] as usize, d.j[b] as usize);
        let (ui, uj, xi0) = (&d.u[i], &d.u[j], &d.xi0[b]);
        let xi = [xi0[0] + uj[0] - ui[0], xi0[1] + uj[1] - ui[1]];
        let r = xi[0] * xi[0] + xi[1] * xi[1];
        let e = [xi[0] * r, xi[1] * r];
        let t = d.k[b] * (r * d.rest[b] - 1.0);
        let f = [w * t * e[0], w * t * e[1]];
        scale2 += f[0] * f[0] + f[1] * f[1];
        let di = d.dof[i] as usize;
        let dj = d.dof[j] as usize;
        grad[di] -= f[0];
        grad[di + 1] -= f[1];
        grad[dj] += f[0];
        grad[dj + 1] += f[1];
    }
    scale2
}

/// The point i's two gradient entries kept in registers over its run of bonds.
fn register_i(d: &Data, grad: &mut [f64], w: f64) -> f64 {
    grad.iter_mut().for_each(|g| *g = 0.0);
    let mut scale2 = 0.0;
    for p in 0..d.run.len() - 1 {
        let (b0, b1) = (d.run[p] as usize, d.run[p + 1] as usize);
        if b0 == b1 {
            continue;
        }
        let i = p;
        let di = d.dof[i] as usize;
        let ui = d.u[i];
        let mut g0 = grad[di];
        let mut g1 = grad[di + 1];
        for b in b0..b1 {
            if !d.intact[b] {
                continue;
            }
            let j = d.j[b] as usize;
            let (r, e) = bld(&d.xi0[b], &ui, &d.u[j]);
            let t = d.k[b] * (r / d.rest[b] - 1.0);
            let f = [w * t * e[0], w * t * e[1]];
            scale2 += f[0] * f[0] + f[1] * f[1];
            let dj = d.dof[j] as usize;
            g0 -= f[0];
            g1 -= f[1];
            grad[dj] += f[0];
            grad[dj + 1] += f[1];
        }
        grad[di] = g0;
        grad[di + 1] = g1;
    }
    scale2
}

/// Lengths of four bonds at a time with vector square roots and divisions (the same
/// correctly rounded operations), the rest per bond.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn chunk4(d: &Data, grad: &mut [f64], w: f64) -> f64 {
    use std::arch::x86_64::*;
    grad.iter_mut().for_each(|g| *g = 0.0);
    let mut scale2 = 0.0;
    let nb = d.i.len();
    let mut b = 0;
    while b < nb {
        let m = (nb - b).min(4);
        let mut xs = [0.0f64; 4];
        let mut ys = [0.0f64; 4];
        let mut ls = [1.0f64; 4];
        for q in 0..m {
            let (i, j) = (d.i[b + q] as usize, d.j[b + q] as usize);
            let (ui, uj, xi0) = (&d.u[i], &d.u[j], &d.xi0[b + q]);
            xs[q] = xi0[0] + uj[0] - ui[0];
            ys[q] = xi0[1] + uj[1] - ui[1];
            ls[q] = d.rest[b + q];
        }
        let x = _mm256_loadu_pd(xs.as_ptr());
        let y = _mm256_loadu_pd(ys.as_ptr());
        let r2 = _mm256_add_pd(_mm256_mul_pd(x, x), _mm256_mul_pd(y, y));
        let r = _mm256_sqrt_pd(r2);
        let ex = _mm256_div_pd(x, r);
        let ey = _mm256_div_pd(y, r);
        let rl = _mm256_div_pd(r, _mm256_loadu_pd(ls.as_ptr()));
        let mut a_ex = [0.0f64; 4];
        let mut a_ey = [0.0f64; 4];
        let mut a_rl = [0.0f64; 4];
        _mm256_storeu_pd(a_ex.as_mut_ptr(), ex);
        _mm256_storeu_pd(a_ey.as_mut_ptr(), ey);
        _mm256_storeu_pd(a_rl.as_mut_ptr(), rl);
        for q in 0..m {
            let bb = b + q;
            if !d.intact[bb] {
                continue;
            }
            let (i, j) = (d.i[bb] as usize, d.j[bb] as usize);
            let t = d.k[bb] * (a_rl[q] - 1.0);
            let f = [w * t * a_ex[q], w * t * a_ey[q]];
            scale2 += f[0] * f[0] + f[1] * f[1];
            let di = d.dof[i] as usize;
            let dj = d.dof[j] as usize;
            grad[di] -= f[0];
            grad[di + 1] -= f[1];
            grad[dj] += f[0];
            grad[dj + 1] += f[1];
        }
        b += m;
    }
    scale2
}

/// Point i's gradient in registers, and the lengths of four of its bonds per vector.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn register_chunk4(d: &Data, grad: &mut [f64], w: f64) -> f64 {
    use std::arch::x86_64::*;
    grad.iter_mut().for_each(|g| *g = 0.0);
    let mut scale2 = 0.0;
    for p in 0..d.run.len() - 1 {
        let (b0, b1) = (d.run[p] as usize, d.run[p + 1] as usize);
        if b0 == b1 {
            continue;
        }
        let i = p;
        let di = d.dof[i] as usize;
        let ui = d.u[i];
        let mut g0 = grad[di];
        let mut g1 = grad[di + 1];
        let mut b = b0;
        while b < b1 {
            let m = (b1 - b).min(4);
            let mut xs = [0.0f64; 4];
            let mut ys = [0.0f64; 4];
            let mut ls = [1.0f64; 4];
            for q in 0..m {
                let j = d.j[b + q] as usize;
                let (uj, xi0) = (&d.u[j], &d.xi0[b + q]);
                xs[q] = xi0[0] + uj[0] - ui[0];
                ys[q] = xi0[1] + uj[1] - ui[1];
                ls[q] = d.rest[b + q];
            }
            let x = _mm256_loadu_pd(xs.as_ptr());
            let y = _mm256_loadu_pd(ys.as_ptr());
            let r2 = _mm256_add_pd(_mm256_mul_pd(x, x), _mm256_mul_pd(y, y));
            let r = _mm256_sqrt_pd(r2);
            let ex = _mm256_div_pd(x, r);
            let ey = _mm256_div_pd(y, r);
            let rl = _mm256_div_pd(r, _mm256_loadu_pd(ls.as_ptr()));
            let mut a_ex = [0.0f64; 4];
            let mut a_ey = [0.0f64; 4];
            let mut a_rl = [0.0f64; 4];
            _mm256_storeu_pd(a_ex.as_mut_ptr(), ex);
            _mm256_storeu_pd(a_ey.as_mut_ptr(), ey);
            _mm256_storeu_pd(a_rl.as_mut_ptr(), rl);
            for q in 0..m {
                let bb = b + q;
                if !d.intact[bb] {
                    continue;
                }
                let j = d.j[bb] as usize;
                let t = d.k[bb] * (a_rl[q] - 1.0);
                let f = [w * t * a_ex[q], w * t * a_ey[q]];
                scale2 += f[0] * f[0] + f[1] * f[1];
                let dj = d.dof[j] as usize;
                g0 -= f[0];
                g1 -= f[1];
                grad[dj] += f[0];
                grad[dj + 1] += f[1];
            }
            b += m;
        }
        grad[di] = g0;
        grad[di + 1] = g1;
    }
    scale2
}

/// `register_i` over slices of the run (the per-bond arrays without bounds checks) and
/// unchecked gathers and scatters (indices valid by construction).
fn register_unchecked(d: &Data, grad: &mut [f64], w: f64) -> f64 {
    grad.iter_mut().for_each(|g| *g = 0.0);
    let mut scale2 = 0.0;
    for p in 0..d.run.len() - 1 {
        let (b0, b1) = (d.run[p] as usize, d.run[p + 1] as usize);
        if b0 == b1 {
            continue;
        }
        let i = p;
        let di = d.dof[i] as usize;
        let ui = d.u[i];
        let mut g0 = grad[di];
        let mut g1 = grad[di + 1];
        let per = d.j[b0..b1]
            .iter()
            .zip(&d.xi0[b0..b1])
            .zip(&d.intact[b0..b1])
            .zip(&d.k[b0..b1])
            .zip(&d.rest[b0..b1]);
        for ((((&j, xi0), &intact), &k), &l) in per {
            if !intact {
                continue;
            }
            let j = j as usize;
            let uj = unsafe { d.u.get_unchecked(j) };
            let (r, e) = bld(xi0, &ui, uj);
            let t = k * (r / l - 1.0);
            let f = [w * t * e[0], w * t * e[1]];
            scale2 += f[0] * f[0] + f[1] * f[1];
            let dj = unsafe { *d.dof.get_unchecked(j) } as usize;
            g0 -= f[0];
            g1 -= f[1];
            unsafe {
                *grad.get_unchecked_mut(dj) += f[0];
                *grad.get_unchecked_mut(dj + 1) += f[1];
            }
        }
        grad[di] = g0;
        grad[di + 1] = g1;
    }
    scale2
}

/// `register_i` over slices of the run (the per-bond arrays without bounds checks), the
/// gathers and scatters checked.
fn register_slices(d: &Data, grad: &mut [f64], w: f64) -> f64 {
    grad.iter_mut().for_each(|g| *g = 0.0);
    let mut scale2 = 0.0;
    for p in 0..d.run.len() - 1 {
        let (b0, b1) = (d.run[p] as usize, d.run[p + 1] as usize);
        if b0 == b1 {
            continue;
        }
        let i = p;
        let di = d.dof[i] as usize;
        let ui = d.u[i];
        let mut g0 = grad[di];
        let mut g1 = grad[di + 1];
        let per = d.j[b0..b1]
            .iter()
            .zip(&d.xi0[b0..b1])
            .zip(&d.intact[b0..b1])
            .zip(&d.k[b0..b1])
            .zip(&d.rest[b0..b1]);
        for ((((&j, xi0), &intact), &k), &l) in per {
            if !intact {
                continue;
            }
            let j = j as usize;
            let uj = &d.u[j];
            let (r, e) = bld(xi0, &ui, uj);
            let t = k * (r / l - 1.0);
            let f = [w * t * e[0], w * t * e[1]];
            scale2 += f[0] * f[0] + f[1] * f[1];
            let dj = d.dof[j] as usize;
            g0 -= f[0];
            g1 -= f[1];
            grad[dj] += f[0];
            grad[dj + 1] += f[1];
        }
        grad[di] = g0;
        grad[di + 1] = g1;
    }
    scale2
}

/// `register_unchecked` with the lengths, directions and r / L of four bonds per AVX2
/// instruction (the same correctly rounded operations).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn unchecked_chunk4(d: &Data, grad: &mut [f64], w: f64) -> f64 {
    use std::arch::x86_64::*;
    grad.iter_mut().for_each(|g| *g = 0.0);
    let mut scale2 = 0.0;
    for p in 0..d.run.len() - 1 {
        let (b0, b1) = (d.run[p] as usize, d.run[p + 1] as usize);
        if b0 == b1 {
            continue;
        }
        let di = d.dof[p] as usize;
        let ui = d.u[p];
        let mut g0 = grad[di];
        let mut g1 = grad[di + 1];
        let (js, xs0, ins, ks, ls) = (
            &d.j[b0..b1],
            &d.xi0[b0..b1],
            &d.intact[b0..b1],
            &d.k[b0..b1],
            &d.rest[b0..b1],
        );
        let m = b1 - b0;
        let mut q0 = 0;
        while q0 < m {
            let c = (m - q0).min(4);
            let mut xs = [0.0f64; 4];
            let mut ys = [0.0f64; 4];
            let mut rs = [1.0f64; 4];
            for q in 0..c {
                let j = *js.get_unchecked(q0 + q) as usize;
                let uj = d.u.get_unchecked(j);
                let xi0 = xs0.get_unchecked(q0 + q);
                xs[q] = xi0[0] + uj[0] - ui[0];
                ys[q] = xi0[1] + uj[1] - ui[1];
                rs[q] = *ls.get_unchecked(q0 + q);
            }
            let x = _mm256_loadu_pd(xs.as_ptr());
            let y = _mm256_loadu_pd(ys.as_ptr());
            let r = _mm256_sqrt_pd(_mm256_add_pd(_mm256_mul_pd(x, x), _mm256_mul_pd(y, y)));
            let mut ex = [0.0f64; 4];
            let mut ey = [0.0f64; 4];
            let mut rl = [0.0f64; 4];
            _mm256_storeu_pd(ex.as_mut_ptr(), _mm256_div_pd(x, r));
            _mm256_storeu_pd(ey.as_mut_ptr(), _mm256_div_pd(y, r));
            _mm256_storeu_pd(rl.as_mut_ptr(), _mm256_div_pd(r, _mm256_loadu_pd(rs.as_ptr())));
            for q in 0..c {
                if !*ins.get_unchecked(q0 + q) {
                    continue;
                }
                let t = *ks.get_unchecked(q0 + q) * (rl[q] - 1.0);
                let f = [w * t * ex[q], w * t * ey[q]];
                scale2 += f[0] * f[0] + f[1] * f[1];
                let dj = *d.dof.get_unchecked(*js.get_unchecked(q0 + q) as usize) as usize;
                g0 -= f[0];
                g1 -= f[1];
                *grad.get_unchecked_mut(dj) += f[0];
                *grad.get_unchecked_mut(dj + 1) += f[1];
            }
            q0 += c;
        }
        grad[di] = g0;
        grad[di + 1] = g1;
    }
    scale2
}

/// `unchecked_chunk4` with the vectors built in registers (no narrow stores followed
/// by a wide load, which cannot be store-forwarded).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn unchecked_chunk4_set(d: &Data, grad: &mut [f64], w: f64) -> f64 {
    use std::arch::x86_64::*;
    grad.iter_mut().for_each(|g| *g = 0.0);
    let mut scale2 = 0.0;
    for p in 0..d.run.len() - 1 {
        let (b0, b1) = (d.run[p] as usize, d.run[p + 1] as usize);
        if b0 == b1 {
            continue;
        }
        let di = d.dof[p] as usize;
        let ui = d.u[p];
        let mut g0 = grad[di];
        let mut g1 = grad[di + 1];
        let (js, xs0, ins, ks, ls) = (
            &d.j[b0..b1],
            &d.xi0[b0..b1],
            &d.intact[b0..b1],
            &d.k[b0..b1],
            &d.rest[b0..b1],
        );
        let m = b1 - b0;
        let mut q0 = 0;
        while q0 < m {
            let c = (m - q0).min(4);
            let comp = |q: usize| -> (f64, f64, f64) {
                if q < c {
                    let j = *js.get_unchecked(q0 + q) as usize;
                    let uj = d.u.get_unchecked(j);
                    let xi0 = xs0.get_unchecked(q0 + q);
                    (
                        xi0[0] + uj[0] - ui[0],
                        xi0[1] + uj[1] - ui[1],
                        *ls.get_unchecked(q0 + q),
                    )
                } else {
                    (1.0, 0.0, 1.0)
                }
            };
            let (x0, y0, l0) = comp(0);
            let (x1, y1, l1) = comp(1);
            let (x2, y2, l2) = comp(2);
            let (x3, y3, l3) = comp(3);
            let x = _mm256_set_pd(x3, x2, x1, x0);
            let y = _mm256_set_pd(y3, y2, y1, y0);
            let rsv = _mm256_set_pd(l3, l2, l1, l0);
            let r = _mm256_sqrt_pd(_mm256_add_pd(_mm256_mul_pd(x, x), _mm256_mul_pd(y, y)));
            let mut ex = [0.0f64; 4];
            let mut ey = [0.0f64; 4];
            let mut rl = [0.0f64; 4];
            _mm256_storeu_pd(ex.as_mut_ptr(), _mm256_div_pd(x, r));
            _mm256_storeu_pd(ey.as_mut_ptr(), _mm256_div_pd(y, r));
            _mm256_storeu_pd(rl.as_mut_ptr(), _mm256_div_pd(r, rsv));
            for q in 0..c {
                if !*ins.get_unchecked(q0 + q) {
                    continue;
                }
                let t = *ks.get_unchecked(q0 + q) * (rl[q] - 1.0);
                let f = [w * t * ex[q], w * t * ey[q]];
                scale2 += f[0] * f[0] + f[1] * f[1];
                let dj = *d.dof.get_unchecked(*js.get_unchecked(q0 + q) as usize) as usize;
                g0 -= f[0];
                g1 -= f[1];
                *grad.get_unchecked_mut(dj) += f[0];
                *grad.get_unchecked_mut(dj + 1) += f[1];
            }
            q0 += c;
        }
        grad[di] = g0;
        grad[di + 1] = g1;
    }
    scale2
}

/// Diagnostic: forces only, no scatter.
fn no_scatter(d: &Data, grad: &mut [f64], w: f64) -> f64 {
    grad.iter_mut().for_each(|g| *g = 0.0);
    let mut scale2 = 0.0;
    for b in 0..d.i.len() {
        if !d.intact[b] {
            continue;
        }
        let (i, j) = (d.i[b] as usize, d.j[b] as usize);
        let (r, e) = bld(&d.xi0[b], &d.u[i], &d.u[j]);
        let t = d.k[b] * (r / d.rest[b] - 1.0);
        let f = [w * t * e[0], w * t * e[1]];
        scale2 += f[0] * f[0] + f[1] * f[1];
    }
    scale2
}

/// Diagnostic: scatter of a constant force only.
fn scatter_only(d: &Data, grad: &mut [f64], w: f64) -> f64 {
    grad.iter_mut().for_each(|g| *g = 0.0);
    for b in 0..d.i.len() {
        if !d.intact[b] {
            continue;
        }
        let (i, j) = (d.i[b] as usize, d.j[b] as usize);
        let f = [w * d.xi0[b][0], w * d.xi0[b][1]];
        let di = d.dof[i] as usize;
        let dj = d.dof[j] as usize;
        grad[di] -= f[0];
        grad[di + 1] -= f[1];
        grad[dj] += f[0];
        grad[dj + 1] += f[1];
    }
    0.0
}

fn sum_only(d: &Data, _grad: &mut [f64], _w: f64) -> f64 {
    d.k.iter().sum()
}

fn main() {
    let calls: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().expect("CALLS"))
        .unwrap_or(2000);
    let spec: BodySpec = serde_json::from_str(r#"{"shape": {"kind": "rectangle", "min": [0, 0], "max": [4.0, 24.0]}, "spacing": 0.5, "neighbours": 20, "slits": []}"#).unwrap();
    let body = Body::build(&spec).unwrap();
    let n = body.n_points();
    let nb = body.bonds.len();
    let mut run = vec![0u32; n + 1];
    for b in 0..nb {
        run[body.bonds.i[b] as usize + 1] += 1;
    }
    for p in 0..n {
        run[p + 1] += run[p];
    }
    let u: Vec<P2> = (0..n)
        .map(|p| [1e-3 * ((p * 7 + 1) as f64).sin(), 1e-3 * ((p * 3 + 2) as f64).cos()])
        .collect();
    let d = Data {
        i: body.bonds.i.clone(),
        j: body.bonds.j.clone(),
        xi0: body.bonds.xi0.clone(),
        intact: (0..nb).map(|b| b % 97 != 5).collect(),
        k: (0..nb).map(|b| 100.0 + (b % 13) as f64).collect(),
        rest: body.bonds.len0.iter().map(|l| l * 0.999).collect(),
        dof: (0..n as u32).map(|p| 2 * p).collect(),
        u,
        run,
    };
    println!("{n} points, {nb} bonds");
    let names = [
        "plain",
        "no sqrt/div (diagnostic)",
        "i in registers",
        "4 lengths per vector",
        "no scatter",
        "scatter only",
        "sum of k",
        "registers + 4 per vector",
        "registers, unchecked",
        "registers, slices",
        "unchecked + 4 per vector",
        "unchecked + 4 per vector, set",
    ];
    let mut t: Vec<Vec<f64>> = vec![Vec::with_capacity(calls); names.len()];
    let mut out: Vec<(Vec<f64>, f64)> = vec![(vec![0.0; 2 * n], 0.0); names.len()];
    for _ in 0..calls {
        for k in 0..names.len() {
            let g = &mut out[k].0;
            let t0 = Instant::now();
            let s = match k {
                0 => plain(&d, g, 0.7),
                1 => no_chain(&d, g, 0.7),
                2 => register_i(&d, g, 0.7),
                3 => unsafe { chunk4(&d, g, 0.7) },
                4 => no_scatter(&d, g, 0.7),
                5 => scatter_only(&d, g, 0.7),
                6 => sum_only(&d, g, 0.7),
                7 => unsafe { register_chunk4(&d, g, 0.7) },
                8 => register_unchecked(&d, g, 0.7),
                9 => register_slices(&d, g, 0.7),
                10 => unsafe { unchecked_chunk4(&d, g, 0.7) },
                _ => unsafe { unchecked_chunk4_set(&d, g, 0.7) },
            };
            t[k].push(t0.elapsed().as_secs_f64());
            out[k].1 = s;
        }
    }
    let base = median(t[0].clone());
    for k in 0..names.len() {
        let m = median(t[k].clone());
        let same = out[k]
            .0
            .iter()
            .zip(out[0].0.iter())
            .all(|(a, b)| a.to_bits() == b.to_bits())
            && out[k].1.to_bits() == out[0].1.to_bits();
        println!(
            "{:28} {:8.1} us  {:5.1} ns/bond  plain/this {:.2}  same bits {}",
            names[k],
            m * 1e6,
            m * 1e9 / nb as f64,
            base / m,
            same
        );
    }
}
