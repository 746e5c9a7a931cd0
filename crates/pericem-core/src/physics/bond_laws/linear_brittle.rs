//! The linear elastic, brittle bond of MODEL.md (P2)-(P6).

use super::{BondLaw, BondLawInputs, FromInputs};
use crate::discretization::body::Bonds;
use crate::physics::fields::PointFields;
use crate::physics::properties::{Coefficients, Material};

/// The per-bond parameters of `LinearBrittle`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LinearBond {
    /// Stiffness k [GPa/cm].
    pub k: f64,
    /// Rest length L [cm].
    pub rest: f64,
    /// k / L, formed once per property update (the same value `force` would divide out
    /// per bond and evaluation).
    pub k_over_rest: f64,
    /// Tension limit lambda_max (infinite when off) and compression limit lambda_min
    /// (negative; minus infinity when off).
    pub lam_max: f64,
    pub lam_min: f64,
}

/// Linear elastic, brittle bond (P2)-(P6): t = k (r/L - 1), L = (1 + alpha_b)|Xi0|.
#[derive(Clone, Debug)]
pub struct LinearBrittle {
    pub material: Material,
    pub coefficients: Coefficients,
    /// Whether tension / compression limits are active.
    pub tension_limit: bool,
    pub compression_limit: bool,
    /// Per-bond parameters (set only by `update`).
    params: Vec<LinearBond>,
    scale: f64,
}

impl LinearBrittle {
    /// A law with both limits active; see `with_limits`.
    pub fn new(material: Material, coefficients: Coefficients, bonds: &Bonds, horizon: f64, c: &[f64]) -> Self {
        Self::with_limits(material, coefficients, bonds, horizon, c, true, true)
    }

    /// A law whose tension / compression limits are switched on or off. Panics where
    /// [`LinearBrittle::try_with_limits`] returns `OutOfMemory`.
    pub fn with_limits(
        material: Material,
        coefficients: Coefficients,
        bonds: &Bonds,
        horizon: f64,
        c: &[f64],
        tension_limit: bool,
        compression_limit: bool,
    ) -> Self {
        Self::try_with_limits(
            material,
            coefficients,
            bonds,
            horizon,
            c,
            tension_limit,
            compression_limit,
        )
        .expect("bond parameter allocation")
    }

    /// [`LinearBrittle::with_limits`] with the per-bond parameters allocated fallibly
    /// (`memory.rs`).
    pub fn try_with_limits(
        material: Material,
        coefficients: Coefficients,
        bonds: &Bonds,
        horizon: f64,
        c: &[f64],
        tension_limit: bool,
        compression_limit: bool,
    ) -> crate::error::Result<Self> {
        let n = bonds.len();
        let mut law = LinearBrittle {
            material,
            coefficients,
            tension_limit,
            compression_limit,
            params: crate::memory::filled("the bond parameters", n, LinearBond::default())?,
            scale: coefficients.c_k * material.youngs_modulus.pristine / horizon,
        };
        law.update(bonds, horizon, &PointFields::solid(c));
        Ok(law)
    }
}

impl BondLaw for LinearBrittle {
    type Bond = LinearBond;

    fn update(&mut self, bonds: &Bonds, horizon: f64, fields: &PointFields) {
        let c = fields.c;
        let m = &self.material;
        let cf = &self.coefficients;
        let sh = horizon.sqrt();
        self.params.resize(bonds.len(), LinearBond::default());
        for b in 0..bonds.len() {
            let cb = 0.5 * (c[bonds.i[b] as usize] + c[bonds.j[b] as usize]);
            let e = m.youngs_modulus.at(cb);
            // the bond's quadrature fraction scales its force (1 for point quadrature)
            let k = cf.c_k * e / horizon * bonds.fraction[b];
            let rest = (1.0 + m.alpha(cb)) * bonds.len0[b];
            self.params[b] = LinearBond {
                k,
                rest,
                k_over_rest: k / rest,
                lam_max: if self.tension_limit {
                    cf.c_t * m.toughness.at(cb) / (e * sh)
                } else {
                    f64::INFINITY
                },
                lam_min: if self.compression_limit {
                    -cf.c_c * m.compressive_strength.at(cb) / e
                } else {
                    f64::NEG_INFINITY
                },
            };
        }
    }

    fn bonds(&self) -> &[LinearBond] {
        &self.params
    }

    #[inline]
    fn force(&self, p: &LinearBond, r: f64) -> (f64, f64) {
        (p.k * (r / p.rest - 1.0), p.k_over_rest)
    }

    #[inline]
    fn stretch(&self, p: &LinearBond, r: f64) -> f64 {
        r / p.rest - 1.0
    }

    #[inline]
    fn overstrain(&self, p: &LinearBond, r: f64) -> f64 {
        let s = self.stretch(p, r);
        if s >= 0.0 {
            s / p.lam_max
        } else {
            s / p.lam_min
        }
    }

    fn stiffness_scale(&self) -> f64 {
        self.scale
    }
}

impl FromInputs for LinearBrittle {
    fn from_inputs(inputs: &BondLawInputs) -> crate::error::Result<Self> {
        LinearBrittle::try_with_limits(
            *inputs.material,
            *inputs.coefficients,
            inputs.bonds,
            inputs.horizon,
            inputs.fields.c,
            inputs.tension_limit,
            inputs.compression_limit,
        )
    }
}
