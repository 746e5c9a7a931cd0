//! Small SPD test systems shared by the unit and integration tests; not part of the
//! solver.

use crate::solvers::linalg::pattern::Pattern;

/// A 2-unknown-per-node grid with couplings to every node within `reach` cells, and
/// random SPD values (diagonally dominant): supernodes of several columns with
/// patterns below them, as in a peridynamic tangent.
pub fn grid_system(nx: usize, ny: usize, reach: i64, seed: u64) -> (Pattern, Vec<f64>) {
    let node = |x: usize, y: usize| y * nx + x;
    let n = 2 * nx * ny;
    let mut e = Vec::new();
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
                            }
                        }
                    }
                }
            }
        }
    }
    let p = Pattern::from_entries(n, &mut e);
    let mut state = seed;
    let mut rnd = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64) / ((1u64 << 53) as f64) - 0.5
    };
    let mut v = vec![0.0; p.nnz()];
    let mut rowsum = vec![0.0f64; n];
    for (c, col) in p.col_ptr.windows(2).enumerate() {
        for (&r, vk) in p.row_idx[col[0]..col[1]].iter().zip(&mut v[col[0]..col[1]]) {
            if r != c {
                *vk = rnd();
                rowsum[r] += vk.abs();
                rowsum[c] += vk.abs();
            }
        }
    }
    for c in 0..n {
        v[p.position(c, c)] = rowsum[c] + 0.1 + rnd().abs();
    }
    (p, v)
}
