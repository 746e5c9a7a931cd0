//! Horizon selection for the two-points-per-cell lattice (MODEL.md section 2).
//!
//! The lattice is `{(a s/2, b s/2) : a + b even}`, a square lattice of spacing `s/sqrt(2)`
//! rotated by 45 degrees; every point carries `dV = s^2/2`. A horizon `h` is admissible
//! for `N` neighbours when the zeroth-order quadrature error vanishes, `pi h^2 = N dV`,
//! and `h` lies between the N-th neighbour shell and the next one. The table is computed
//! here from the shell structure, never typed in.

use crate::error::{input_err, Result};

/// Largest `h/s` of the horizon table and of the quadrature error (64: about 26,000
/// neighbours, far beyond any lattice this model runs). The shell enumeration visits
/// `(4 h/s + 3)^2` lattice sites, so an unbounded argument (`1e9`) would never return.
pub const MAX_H_OVER_S: f64 = 64.0;

/// Largest `h/s` that [`horizon_over_s`] searches: the neighbour counts a body accepts
/// are the admissible ones up to this horizon (N up to 884).
pub const BODY_MAX_H_OVER_S: f64 = 12.0;

/// Checks that `v` (named `field`) is a finite ratio in `[lo, MAX_H_OVER_S + slack]`.
fn check_ratio(field: &str, v: f64, lo: f64, slack: f64) -> Result<()> {
    let hi = MAX_H_OVER_S + slack;
    if !(v.is_finite() && v >= lo && v <= hi) {
        return input_err(field, format!("must be a finite ratio in [{lo}, {hi}], got {v}"));
    }
    Ok(())
}

/// One neighbour shell: squared radius in units of `s^2` (exact, as `(a^2+b^2)/4`) and
/// the number of lattice points on it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shell {
    /// Radius divided by the cell size `s`.
    pub radius_over_s: f64,
    /// Points on the shell.
    pub count: usize,
    /// Points within the shell, cumulative.
    pub cumulative: usize,
}

/// Neighbour shells of a lattice point out to `max_radius_over_s`, which must be finite
/// and in `[0, MAX_H_OVER_S + 2]` (an error naming `max_radius_over_s` otherwise).
pub fn shells(max_radius_over_s: f64) -> Result<Vec<Shell>> {
    check_ratio("max_radius_over_s", max_radius_over_s, 0.0, 2.0)?;
    let m = (2.0 * max_radius_over_s).ceil() as i64 + 1;
    // key: a^2 + b^2 (integer), radius^2 = key/4 * s^2
    let mut keys: Vec<i64> = Vec::new();
    for a in -m..=m {
        for b in -m..=m {
            if (a + b).rem_euclid(2) != 0 || (a == 0 && b == 0) {
                continue;
            }
            let k = a * a + b * b;
            if (k as f64) / 4.0 <= max_radius_over_s * max_radius_over_s {
                keys.push(k);
            }
        }
    }
    keys.sort_unstable();
    let mut out: Vec<Shell> = Vec::new();
    let mut cum = 0;
    let mut i = 0;
    while i < keys.len() {
        let k = keys[i];
        let mut j = i;
        while j < keys.len() && keys[j] == k {
            j += 1;
        }
        cum += j - i;
        out.push(Shell {
            radius_over_s: (k as f64 / 4.0).sqrt(),
            count: j - i,
            cumulative: cum,
        });
        i = j;
    }
    Ok(out)
}

/// Admissible `(N, h/s)` pairs with `h/s <= max_h_over_s`, in increasing order;
/// `max_h_over_s` must be finite and in `[0, MAX_H_OVER_S]`.
pub fn admissible_horizons(max_h_over_s: f64) -> Result<Vec<(usize, f64)>> {
    check_ratio("max_h_over_s", max_h_over_s, 0.0, 0.0)?;
    let sh = shells(max_h_over_s + 2.0)?;
    let mut out = Vec::new();
    for w in sh.windows(2) {
        let n = w[0].cumulative;
        // pi h^2 = N s^2 / 2
        let h = (n as f64 / (2.0 * std::f64::consts::PI)).sqrt();
        if h >= w[0].radius_over_s && h < w[1].radius_over_s && h <= max_h_over_s {
            out.push((n, h));
        }
    }
    Ok(out)
}

/// The horizon `h/s` that makes the quadrature exact for `n` neighbours, or an error
/// naming the admissible values (those up to `h/s = BODY_MAX_H_OVER_S`).
pub fn horizon_over_s(neighbours: usize) -> Result<f64> {
    let table = admissible_horizons(BODY_MAX_H_OVER_S)?;
    match table.iter().find(|(n, _)| *n == neighbours) {
        Some((_, h)) => Ok(*h),
        None => {
            let allowed: Vec<String> = table.iter().take(14).map(|(n, _)| n.to_string()).collect();
            let largest = table.last().map_or(0, |(n, _)| *n);
            input_err(
                "neighbours",
                format!(
                    "{neighbours} admits no horizon; allowed: {} ... (the admissible counts up to {largest}, h/s <= {BODY_MAX_H_OVER_S})",
                    allowed.join(", ")
                ),
            )
        }
    }
}

/// Relative zeroth-order quadrature error `(N(h) dV - pi h^2)/(pi h^2)` at `h/s`, which
/// must be finite and in `(0, MAX_H_OVER_S]` (at 0 the error is 0/0).
pub fn quadrature_error(h_over_s: f64) -> Result<f64> {
    if !(h_over_s.is_finite() && h_over_s > 0.0 && h_over_s <= MAX_H_OVER_S) {
        return input_err(
            "h_over_s",
            format!("must be a finite ratio in (0, {MAX_H_OVER_S}], got {h_over_s}"),
        );
    }
    let sh = shells(h_over_s + 1.0)?;
    let n = sh
        .iter()
        .filter(|s| s.radius_over_s <= h_over_s * (1.0 + 1e-12))
        .map(|s| s.count)
        .sum::<usize>() as f64;
    let area = std::f64::consts::PI * h_over_s * h_over_s;
    Ok((n * 0.5 - area) / area)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_shells_have_the_rotated_square_lattice_structure() {
        let s = shells(2.0).unwrap();
        // nearest neighbours at s/sqrt(2): 4 of them; then 4 at s; 4 at sqrt(2)s; 8 at sqrt(10)/2 s
        assert_eq!(s[0].count, 4);
        assert!((s[0].radius_over_s - 0.5f64.sqrt()).abs() < 1e-15);
        assert_eq!(s[1].count, 4);
        assert!((s[1].radius_over_s - 1.0).abs() < 1e-15);
        assert_eq!(s[3].count, 8);
        assert_eq!(s[3].cumulative, 20);
    }

    #[test]
    fn admissible_pairs_satisfy_their_definition() {
        let t = admissible_horizons(4.5).unwrap();
        // by hand from the shells (cumulative 4, 8, 12, 20, 24, 28, 36 at r/s = 1/sqrt2, 1,
        // sqrt2, sqrt(10)/2, 2, 3/sqrt2, sqrt5, then 44 at sqrt(26)/2): h/s = sqrt(N / 2 pi)
        // lies in its shell window for N = 4, 8, 20, 36 only (N = 12: 1.382 < sqrt2;
        // 24: 1.954 < 2; 28: 2.111 < 3/sqrt2)
        let first: Vec<usize> = t.iter().take(4).map(|(n, _)| *n).collect();
        assert_eq!(first, vec![4, 8, 20, 36]);
        for (n, h) in &t {
            // zero quadrature error at h, and N(h) = n
            assert!(quadrature_error(*h).unwrap().abs() < 1e-12, "N={n} h={h}");
        }
        // N = 20 gives pi h^2 = 10 s^2
        let h20 = horizon_over_s(20).unwrap();
        assert!((std::f64::consts::PI * h20 * h20 - 10.0).abs() < 1e-12);
        assert!(horizon_over_s(21).is_err());
    }

    fn field_of(e: crate::error::PericemError) -> String {
        match e {
            crate::error::PericemError::Input { field, message } => format!("{field}: {message}"),
            other => panic!("not an input error: {other}"),
        }
    }

    #[test]
    fn the_table_refuses_nan_negative_and_unbounded_ratios_at_once() {
        // 1e9 would enumerate 1.6e19 lattice sites: refused before any work
        for v in [f64::NAN, f64::INFINITY, -1.0, 1e9, MAX_H_OVER_S + 1e-9] {
            let m = field_of(admissible_horizons(v).unwrap_err());
            assert!(m.starts_with("max_h_over_s: must be a finite ratio in [0, 64]"), "{m}");
        }
        assert!(admissible_horizons(MAX_H_OVER_S).unwrap().last().unwrap().0 > 20_000);
        assert!(admissible_horizons(0.0).unwrap().is_empty());
        assert!(shells(1e9).is_err() && shells(f64::NAN).is_err());
    }

    #[test]
    fn the_quadrature_error_refuses_non_positive_and_unbounded_ratios() {
        for v in [0.0, -0.5, f64::NAN, f64::NEG_INFINITY, 1e9] {
            let m = field_of(quadrature_error(v).unwrap_err());
            assert!(m.starts_with("h_over_s: must be a finite ratio in (0, 64]"), "{m}");
        }
        // at the largest ratio: the lattice sites (a, b) s/2, a + b even, within 64 s,
        // counted here with integers (a^2 + b^2 <= 128^2), not through the shells
        let n = (-128i64..=128)
            .flat_map(|a| (-128i64..=128).map(move |b| (a, b)))
            .filter(|&(a, b)| (a + b).rem_euclid(2) == 0 && (a, b) != (0, 0) && a * a + b * b <= 128 * 128)
            .count() as f64;
        let area = std::f64::consts::PI * MAX_H_OVER_S * MAX_H_OVER_S;
        let want = (0.5 * n - area) / area;
        assert!((quadrature_error(MAX_H_OVER_S).unwrap() - want).abs() < 1e-15, "{want}");
    }

    #[test]
    fn an_absurd_neighbour_count_names_the_admissible_range() {
        let m = field_of(horizon_over_s(1_000_000_000).unwrap_err());
        assert!(
            m.starts_with("neighbours: 1000000000 admits no horizon; allowed: 4, 8, 20"),
            "{m}"
        );
        assert!(m.contains("up to 884"), "{m}");
    }
}
