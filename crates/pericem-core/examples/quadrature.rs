//! The bulk quadrature error of the horizon, point against partial-volume quadrature,
//! over the admissible neighbour counts (docs/CONVERGENCE.md, "Candidates"):
//!
//!     cargo run --release -p pericem-core --example quadrature
use pericem_core::discretization::horizon::admissible_horizons;
use pericem_core::physics::measures::horizon_moments;

fn main() {
    println!("| N | m = h/s | C1111 point | C1111 partial | C1122 point | C1122 partial | g point | g partial |");
    println!("|---|---|---|---|---|---|---|---|");
    for (n, m) in admissible_horizons(8.5).unwrap() {
        let p = horizon_moments(m, 1.0, false).unwrap();
        let q = horizon_moments(m, 1.0, true).unwrap();
        let e = |v: f64| format!("{:+.2} %", 100.0 * (v - 1.0));
        println!(
            "| {n} | {m:.3} | {} | {} | {} | {} | {} | {} |",
            e(p[0]),
            e(q[0]),
            e(p[1]),
            e(q[1]),
            e(p[2]),
            e(q[2])
        );
    }
}
