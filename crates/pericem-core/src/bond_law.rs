//! Bond laws. A bond law maps a bond's current length to its scalar force and tangent,
//! and states its failure limits; the solver core only sees this trait, so a new law
//! (softening, rate-dependent, ...) is a new type here, not a change to the solver.

use crate::body::Bonds;
use crate::properties::{Coefficients, Material};

/// A bond's force acts along the current bond direction e: f = t(r) e. Its tangent is
/// dt/dr e e^T + t/r (I - e e^T) (MODEL.md (P7) for the linear law).
pub trait BondLaw: Send + Sync {
    /// Recompute the per-bond parameters from the point states `c` (bond state = mean of
    /// its end points). Never changes the bond pattern.
    fn update(&mut self, bonds: &Bonds, horizon: f64, c: &[f64]);
    /// Scalar force t and its derivative dt/dr at current length `r`.
    fn force(&self, b: usize, r: f64) -> (f64, f64);
    /// Stretch of bond `b` at current length `r` relative to its rest length.
    fn stretch(&self, b: usize, r: f64) -> f64;
    /// Ratio of the stretch to the limit on its side (tension or compression): a value
    /// above 1 means the bond is beyond its true limit.
    fn overstrain(&self, b: usize, r: f64) -> f64;
    /// Typical bond stiffness k [GPa/cm], used to scale penalties and tolerances.
    fn stiffness_scale(&self) -> f64;
}

/// Linear elastic, brittle bond (P2)-(P6): t = k (r/L - 1), L = (1 + alpha_b)|Xi0|.
#[derive(Clone, Debug)]
pub struct LinearBrittle {
    pub material: Material,
    pub coefficients: Coefficients,
    /// Whether tension / compression limits are active.
    pub tension_limit: bool,
    pub compression_limit: bool,
    pub k: Vec<f64>,
    pub rest: Vec<f64>,
    /// k / rest, formed once per property update (the same value `force` would divide
    /// out per bond and evaluation; set only by `update`).
    k_over_rest: Vec<f64>,
    pub lam_max: Vec<f64>,
    pub lam_min: Vec<f64>,
    scale: f64,
}

impl LinearBrittle {
    /// A law with both limits active; see `with_limits`.
    pub fn new(material: Material, coefficients: Coefficients, bonds: &Bonds, horizon: f64, c: &[f64]) -> Self {
        Self::with_limits(material, coefficients, bonds, horizon, c, true, true)
    }

    /// A law whose tension / compression limits are switched on or off.
    pub fn with_limits(
        material: Material,
        coefficients: Coefficients,
        bonds: &Bonds,
        horizon: f64,
        c: &[f64],
        tension_limit: bool,
        compression_limit: bool,
    ) -> Self {
        let n = bonds.len();
        let mut law = LinearBrittle {
            material,
            coefficients,
            tension_limit,
            compression_limit,
            k: vec![0.0; n],
            rest: vec![0.0; n],
            k_over_rest: vec![0.0; n],
            lam_max: vec![0.0; n],
            lam_min: vec![0.0; n],
            scale: coefficients.c_k * material.youngs_modulus.pristine / horizon,
        };
        law.update(bonds, horizon, c);
        law
    }
}

impl BondLaw for LinearBrittle {
    fn update(&mut self, bonds: &Bonds, horizon: f64, c: &[f64]) {
        let m = &self.material;
        let cf = &self.coefficients;
        let sh = horizon.sqrt();
        for b in 0..bonds.len() {
            let cb = 0.5 * (c[bonds.i[b] as usize] + c[bonds.j[b] as usize]);
            let e = m.youngs_modulus.at(cb);
            self.k[b] = cf.c_k * e / horizon;
            self.rest[b] = (1.0 + m.alpha(cb)) * bonds.len0[b];
            self.k_over_rest[b] = self.k[b] / self.rest[b];
            self.lam_max[b] = if self.tension_limit { cf.c_t * m.toughness.at(cb) / (e * sh) } else { f64::INFINITY };
            self.lam_min[b] = if self.compression_limit { -cf.c_c * m.compressive_strength.at(cb) / e } else { f64::NEG_INFINITY };
        }
    }

    #[inline]
    fn force(&self, b: usize, r: f64) -> (f64, f64) {
        let k = self.k[b];
        let l = self.rest[b];
        (k * (r / l - 1.0), self.k_over_rest[b])
    }

    #[inline]
    fn stretch(&self, b: usize, r: f64) -> f64 {
        r / self.rest[b] - 1.0
    }

    #[inline]
    fn overstrain(&self, b: usize, r: f64) -> f64 {
        let s = self.stretch(b, r);
        if s >= 0.0 {
            s / self.lam_max[b]
        } else {
            s / self.lam_min[b]
        }
    }

    fn stiffness_scale(&self) -> f64 {
        self.scale
    }
}
