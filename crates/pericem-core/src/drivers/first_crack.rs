//! First cracking as a crack of stated physical lengths (the coupled run's QoI beside
//! t_f, the first broken bond): the time at which the equivalent crack length
//! (`measures::equivalent_crack_length`) first reaches each length.
//!
//! The length is read at the equilibrium of every coupling cycle, and each crossing is
//! located in time by linear interpolation between the equilibria before and after it,
//! not on the cycle grid: where the crack grows over several cycles the time then moves
//! continuously with the inputs, where t_f jumps by a cycle whenever its first bond
//! changes. A crossing at the first equilibrium observed (the preload) is that
//! equilibrium's time. The length is recomputed only when bonds broke since the last
//! equilibrium (a pass over the bonds); otherwise it is unchanged.

/// The detector's state: the requested lengths, the times found, and the last
/// equilibrium seen (time, length, broken bonds).
#[derive(Clone, Debug)]
pub struct FirstCrack {
    lengths: Vec<f64>,
    times: Vec<Option<f64>>,
    last: Option<(f64, f64, usize)>,
}

impl FirstCrack {
    pub fn new(lengths: &[f64]) -> Self {
        FirstCrack {
            lengths: lengths.to_vec(),
            times: vec![None; lengths.len()],
            last: None,
        }
    }

    /// An equilibrium at time `t` with `broken` bonds broken in all; `length()` computes
    /// its equivalent crack length, called only when `broken` changed. Returns the length.
    pub fn observe(&mut self, t: f64, broken: usize, length: impl FnOnce() -> f64) -> f64 {
        let now = match self.last {
            Some((_, l, b)) if b == broken => l,
            _ if broken == 0 => 0.0,
            _ => length(),
        };
        for (k, &target) in self.lengths.iter().enumerate() {
            if self.times[k].is_some() || now < target {
                continue;
            }
            self.times[k] = Some(match self.last {
                Some((t0, l0, _)) if now > l0 => t0 + (target - l0) / (now - l0) * (t - t0),
                _ => t,
            });
        }
        self.last = Some((t, now, broken));
        now
    }

    /// The time each requested length was first reached (None: not yet).
    pub fn times(&self) -> &[Option<f64>] {
        &self.times
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A length growing linearly in time, observed on a cycle grid: every crossing is
    /// found at its exact time, between the grid's points.
    #[test]
    fn crossings_of_a_linear_growth_are_exact() {
        let mut d = FirstCrack::new(&[0.25, 1.0, 2.0]);
        let rate = 0.7; // cm per unit time, from t = 0.3
        for k in 0..=40 {
            let t = 0.1 * k as f64;
            let l = (rate * (t - 0.3)).max(0.0);
            d.observe(t, (l * 1e6) as usize, || l);
        }
        for (&target, got) in [0.25, 1.0, 2.0].iter().zip(d.times()) {
            let exact = 0.3 + target / rate;
            assert!(
                (got.unwrap() - exact).abs() < 1e-12,
                "{target}: {got:?} against {exact}"
            );
        }
    }

    #[test]
    fn an_unchanged_break_count_is_not_measured_again_and_a_length_not_reached_stays_none() {
        let mut d = FirstCrack::new(&[0.5, 5.0]);
        assert_eq!(d.observe(0.0, 0, || panic!("no bond broken: nothing to measure")), 0.0);
        assert_eq!(d.observe(1.0, 3, || 0.4), 0.4);
        assert_eq!(d.observe(2.0, 3, || panic!("the same bonds: the same length")), 0.4);
        // reached between t = 2 (0.4, the last equilibrium) and t = 3 (0.6)
        d.observe(3.0, 7, || 0.6);
        assert!((d.times()[0].unwrap() - 2.5).abs() < 1e-12);
        assert_eq!(d.times()[1], None);
    }

    #[test]
    fn a_length_reached_at_the_first_equilibrium_is_its_time() {
        let mut d = FirstCrack::new(&[0.1]);
        d.observe(0.0, 10, || 0.3);
        assert_eq!(d.times()[0], Some(0.0));
    }
}
