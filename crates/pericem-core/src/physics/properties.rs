//! Degradation-dependent material properties (MODEL.md section 3) and the calibration
//! coefficients of the property-to-parameter maps (P4)-(P6), (P10).
//!
//! Units inside the engine: cm, yr, GPa. Toughness in GPa cm^1/2, strength in GPa.

use serde::{Deserialize, Serialize};

use crate::error::{input_err, Result};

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
        Linear {
            pristine: v,
            change: 0.0,
        }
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
            youngs_modulus: Linear {
                pristine: 30.0,
                change: -19.0,
            },
            toughness: Linear {
                pristine: 2.8e-3,
                change: -0.75e-3,
            },
            compressive_strength: Linear {
                pristine: 35.0e-3,
                change: -8.5e-3,
            },
            diffusivity: Linear {
                pristine: 1.4,
                change: 15.3,
            },
            reaction_rate: Linear {
                pristine: 22.0,
                change: 31.0,
            },
            shrinkage: 0.002,
        }
    }

    #[inline]
    pub fn alpha(&self, c: f64) -> f64 {
        -self.shrinkage * (1.0 - c)
    }

    /// Checks the properties a mechanical problem needs: every `pristine` and `change`
    /// finite; E, K_Ic and sigma_c > 0 at both ends of c in [0, 1] (they are linear in
    /// c, so everywhere between); the shrinkage in (-0.5, 0.5). Fields are named
    /// `material.<property>`. D and K are checked where transport and reaction use them
    /// (`Transport::new`, `Reaction::advance`): only their finiteness here.
    pub fn validate(&self) -> Result<()> {
        for (name, p) in [
            ("material.youngs_modulus", self.youngs_modulus),
            ("material.toughness", self.toughness),
            ("material.compressive_strength", self.compressive_strength),
        ] {
            if !(p.pristine.is_finite() && p.change.is_finite() && p.pristine > 0.0 && p.at(0.0) > 0.0) {
                return input_err(
                    name,
                    format!(
                        "must be finite and stay > 0 for c in [0, 1]; got pristine {} and degraded {}",
                        p.pristine,
                        p.at(0.0)
                    ),
                );
            }
        }
        for (name, p) in [
            ("material.diffusivity", self.diffusivity),
            ("material.reaction_rate", self.reaction_rate),
        ] {
            if !(p.pristine.is_finite() && p.change.is_finite()) {
                return input_err(
                    name,
                    format!("must be finite; got pristine {} and change {}", p.pristine, p.change),
                );
            }
        }
        if !(self.shrinkage > -0.5 && self.shrinkage < 0.5) {
            return input_err(
                "material.shrinkage",
                format!("must be in (-0.5, 0.5), got {}", self.shrinkage),
            );
        }
        Ok(())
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
        Coefficients {
            c_k: 9.6,
            c_t: 1.0,
            c_c: 1.0,
            c_d: 6.0,
        }
    }

    /// Checks that every coefficient is finite and > 0 (fields `coefficients.c_*`).
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("coefficients.c_k", self.c_k),
            ("coefficients.c_t", self.c_t),
            ("coefficients.c_c", self.c_c),
            ("coefficients.c_d", self.c_d),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return input_err(name, format!("must be finite and > 0, got {v}"));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(r: Result<()>) -> String {
        r.unwrap_err().to_string()
    }

    #[test]
    fn the_nominal_material_and_the_continuum_coefficients_are_valid() {
        assert!(Material::nominal().validate().is_ok());
        assert!(Coefficients::continuum().validate().is_ok());
    }

    #[test]
    fn non_finite_or_non_positive_properties_are_refused_by_name() {
        let mut m = Material::nominal();
        m.youngs_modulus.pristine = f64::INFINITY;
        assert!(
            message(m.validate()).starts_with("invalid input: material.youngs_modulus: must be finite and stay > 0")
        );
        let mut m = Material::nominal();
        m.toughness.change = -1.0; // degraded K_Ic < 0
        assert!(message(m.validate()).starts_with("invalid input: material.toughness: must be finite and stay > 0"));
        let mut m = Material::nominal();
        m.compressive_strength.pristine = f64::NAN;
        assert!(message(m.validate()).starts_with("invalid input: material.compressive_strength"));
        let mut m = Material::nominal();
        m.diffusivity.change = f64::NAN;
        assert!(message(m.validate()).starts_with("invalid input: material.diffusivity: must be finite"));
        let mut m = Material::nominal();
        m.reaction_rate.pristine = f64::NEG_INFINITY;
        assert!(message(m.validate()).starts_with("invalid input: material.reaction_rate: must be finite"));
        let mut m = Material::nominal();
        m.shrinkage = f64::NAN;
        assert!(message(m.validate()).starts_with("invalid input: material.shrinkage: must be in (-0.5, 0.5)"));
        for v in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let c = Coefficients {
                c_t: v,
                ..Coefficients::continuum()
            };
            assert!(message(c.validate()).starts_with("invalid input: coefficients.c_t: must be finite and > 0"));
        }
    }
}
