//! Benchmark: the envelope factor's triangular passes, pipelined against plain.
//!
//!     cargo run --release -p pericem-core --example envelope_passes [-- CALLS]
//!
//! A band system of the column's size: a 9 x 91 node grid, 2 unknowns per node,
//! couplings to every node within 2 cells (1,638 unknowns; the column has 1,639),
//! random diagonally dominant SPD values (`test_systems::grid_system`), ordered row
//! by row. Each timed call runs
//! one pass on a fresh copy of the same right-hand side; the variants alternate call
//! by call so that the machine's drift hits them alike. Prints medians and the ratios
//! plain / pipelined, measured in this run, and checks that the variants give the
//! same bits.

use pericem_core::profile_cholesky::ProfileCholesky;
use pericem_core::test_systems::grid_system;
use std::time::Instant;

fn median(mut t: Vec<f64>) -> f64 {
    t.sort_by(|a, b| a.partial_cmp(b).unwrap());
    t[t.len() / 2]
}

fn main() {
    let calls: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().expect("CALLS: a positive integer"))
        .unwrap_or(2000);
    let (nx, ny) = (9, 91);
    let (p, v) = grid_system(nx, ny, 2, 7);
    let n = p.n();
    let fwd: Vec<usize> = (0..n).collect(); // nodes are numbered row by row: a band order
    let mut pc = ProfileCholesky::new(&p, &fwd, 2);
    pc.factorize(&v).expect("SPD by construction");
    let x0: Vec<f64> = (0..2 * n).map(|i| ((i * 7 + 3) as f64).sin()).collect();
    let mut x = x0.clone();
    let names = [
        "forward, plain",
        "forward, pipelined",
        "forward, 2 columns",
        "backward, plain",
        "backward, pipelined",
    ];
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
    println!(
        "envelope passes: {n} unknowns, {} stored entries, {calls} alternated calls each",
        pc.nnz()
    );
    for (name, mk) in names.iter().zip(&m) {
        println!("  {name:<22} median {mk:7.1} us");
    }
    println!(
        "  forward: plain / pipelined = {:.2}; two columns per call / one pipelined column = {:.2}",
        m[0] / m[1],
        m[2] / m[1]
    );
    println!("  backward: plain / pipelined = {:.2}", m[3] / m[4]);
    println!("  same bits: forward {same_fwd}, backward {same_bwd}");
    if !(same_fwd && same_bwd) {
        std::process::exit(1);
    }
}
