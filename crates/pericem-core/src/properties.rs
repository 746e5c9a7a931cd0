//! Degradation-dependent material properties (MODEL.md section 3) and the calibration
//! coefficients of the property-to-parameter maps (P4)-(P6), (P10).
//!
//! Units inside the engine: cm, yr, GPa. Toughness in GPa cm^1/2, strength in GPa.

use serde::{Deserialize, Serialize};

/// A property linear in degradation: p(c) = pristine + change (1 - c).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Linear {
    pub pristine: f64,
    #[serde(default)]
    pub change: f64,
}

impl Linear {
    #[inline]
    pub fn at(&self, c: f64) -> f64 {
        self.pristine + self.change * (1.0 - c)
    }
    pub const fn constant(v: f64) -> Linear {
        Linear { pristine: v, change: 0.0 }
    }
}

/// The property set of MODEL.md section 3, engine units.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Young's modulus E [GPa].
    pub youngs_modulus: Linear,
    /// Fracture toughness K_Ic [GPa cm^1/2].
    pub toughness: Linear,
    /// Compressive strength sigma_c [GPa].
    pub compressive_strength: Linear,
    /// Water diffusivity D [cm^2/yr].
    pub diffusivity: Linear,
    /// Reaction rate K [1/yr].
    pub reaction_rate: Linear,
    /// Radial shrinkage strain on full degradation d_alpha (> 0 shrinks):
    /// alpha(c) = -d_alpha (1 - c).
    pub shrinkage: f64,
}

impl Material {
    /// Nominal properties of MODEL.md section 3 (pristine nominal, mid-range changes).
    pub fn nominal() -> Material {
        Material {
            youngs_modulus: Linear { pristine: 30.0, change: -19.0 },
            toughness: Linear { pristine: 2.8e-3, change: -0.75e-3 },
            compressive_strength: Linear { pristine: 35.0e-3, change: -8.5e-3 },
            diffusivity: Linear { pristine: 1.4, change: 15.3 },
            reaction_rate: Linear { pristine: 22.0, change: 31.0 },
            shrinkage: 0.002,
        }
    }

    #[inline]
    pub fn alpha(&self, c: f64) -> f64 {
        -self.shrinkage * (1.0 - c)
    }
}

/// Dimensionless coefficients of the maps (P4)-(P6), (P10), from pericem's calibration.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Coefficients {
    /// k_b = C_k E / h.
    pub c_k: f64,
    /// lambda_max = C_t K_Ic / (E sqrt(h)).
    pub c_t: f64,
    /// lambda_min = -C_c sigma_c / E.
    pub c_c: f64,
    /// kappa = C_d D / h.
    pub c_d: f64,
}

impl Coefficients {
    /// Continuum starting points before lattice corrections (MODEL.md sections 4, 6):
    /// C_k = 6 * 1.6 (plane-strain bulk match), C_d = 6, C_t = C_c = 1.
    pub fn continuum() -> Coefficients {
        Coefficients { c_k: 9.6, c_t: 1.0, c_c: 1.0, c_d: 6.0 }
    }
}
