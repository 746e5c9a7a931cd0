//! Benchmark: the envelope factor's triangular passes, pipelined against plain.
//!
//!     cargo run --release -p pericem-core --example envelope_passes [-- CALLS]
//!
//! A band system of the column's size: a 9 x 91 node grid, 2 unknowns per node,
//! couplings to every node within 2 cells (1,638 unknowns; the column has 1,639),
//! random diagonally dominant SPD values, ordered row by row. Each timed call runs
//! one pass on a fresh copy of the same right-hand side; the variants alternate call
//! by call so that the machine's drift hits them alike. Prints medians and the ratios
//! plain / pipelined, measured in this run, and checks that the variants give the
//! same bits.

use pericem_core::linear_solver::Pattern;
use pericem_core::profile_cholesky::ProfileCholesky;
use std::time::Instant;

fn band_system(nx: usize, ny: usize, reach: i64) -> (Pattern, Vec<f64>) {
    let node = |x: usize, y: usize| y * nx + x;
    let n = 2 * nx * ny;
    let mut e = Vec::new();
    let mut pairs = Vec::new();
    for y in 0..ny {
        for x in 0..nx {
            for dy in -reach..=reach {
                for dx in -reach..=reach {
                    let (xx, yy) = (x as i64 + dx, y as i64 + dy);
                    if xx < 0 || yy < 0 || xx >= nx as i64 || yy >= ny as i64 {
                        continue;
                    }
                    let (a, b) = (node(x, y), node(xx as usize, yy as usize));
                    for ca in 0..2 {
                        for cb in 0..2 {
                            let (r, c) = (2 * a + ca, 2 * b + cb);
                            if r <= c {
                                e.push((r, c));
                                pairs.push((r, c));
                            }
                        }
                    }
                }
            }
        }
    }
    let p = Pattern::from_entries(n, &mut e);
    pairs.sort_unstable();
    pairs.dedup();
    let mut state = 7u64;
    let mut rnd = move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((state >> 11) as f64) / ((1u64 << 53) as f64) - 0.5
    };
    let mut v = vec![0.0; p.nnz()];
    let mut rowsum = vec![0.0f64; n];
    for &(r, c) in &pairs {
        if r != c {
            let a = rnd();
            v[p.position(r, c)] = a;
            rowsum[r] += a.abs();
            rowsum[c] += a.abs();
        }
    }
    for i in 0..n {
        v[p.position(i, i)] = rowsum[i] + 1.0;
    }
    (p, v)
}

fn median(mut t: Vec<f64>) -> f64 {
    t.sort_by(|a, b| a.partial_cmp(b).unwrap());
    t[t.len() / 2]
}

fn main() {
    let calls: usize = std::env::args().nth(1).map(|s| s.parse().expect("CALLS: a positive integer")).unwrap_or(2000);
    let (nx, ny) = (9, 91);
    let (p, v) = band_system(nx, ny, 2);
    let n = p.n();
    let fwd: Vec<usize> = (0..n).collect(); // nodes are numbered row by row: a band order
    let mut pc = ProfileCholesky::new(&p, &fwd, 2);
    pc.factorize(&v).expect("SPD by construction");
    let x0: Vec<f64> = (0..2 * n).map(|i| ((i * 7 + 3) as f64).sin()).collect();
    let mut x = x0.clone();
    let names = ["forward, plain", "forward, pipelined", "forward, 2 columns", "backward, plain", "backward, pipelined"];
    let mut t: Vec<Vec<f64>> = vec![Vec::with_capacity(calls); names.len()];
    let mut out: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    for _ in 0..calls {
        for (k, tk) in t.iter_mut().enumerate() {
            x.copy_from_slice(&x0);
            let t0 = Instant::now();
            match k {
                0 => pc.forward_plain(&mut x[..n], 0),
                1 => pc.forward(&mut x[..n], 1, None),
                2 => pc.forward(&mut x, 2, None),
                3 => pc.backward_plain(&mut x[..n]),
                _ => pc.backward(&mut x[..n], 1),
            }
            tk.push(t0.elapsed().as_secs_f64() * 1e6);
            out[k] = x[..n].to_vec();
        }
    }
    let bits = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(p, q)| p.to_bits() == q.to_bits());
    let same_fwd = bits(&out[0], &out[1]) && bits(&out[0], &out[2]);
    let same_bwd = bits(&out[3], &out[4]);
    let m: Vec<f64> = t.into_iter().map(median).collect();
    println!("envelope passes: {n} unknowns, {} stored entries, {calls} alternated calls each", pc.nnz());
    for (name, mk) in names.iter().zip(&m) {
        println!("  {name:<22} median {mk:7.1} us");
    }
    println!("  forward: plain / pipelined = {:.2}; two columns per call / one pipelined column = {:.2}", m[0] / m[1], m[2] / m[1]);
    println!("  backward: plain / pipelined = {:.2}", m[3] / m[4]);
    println!("  same bits: forward {same_fwd}, backward {same_bwd}");
    if !(same_fwd && same_bwd) {
        std::process::exit(1);
    }
}
