"""Material property sets in table units and their conversion to the engine's.

The eleven inputs of STUDIES.md are named here exactly as there: E, dE [GPa]; K_Ic,
dK_Ic [MPa cm^1/2]; sigma_c, dsigma_c [MPa]; D, dD [cm^2/yr]; K, dK [1/yr]; d_alpha [-].
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

from .units import mpa_to_gpa


@dataclass(frozen=True)
class MaterialInputs:
    """Pristine values and changes on full degradation, table units."""

    E: float = 30.0
    dE: float = -19.0
    K_Ic: float = 2.8
    dK_Ic: float = -0.75
    sigma_c: float = 35.0
    dsigma_c: float = -8.5
    D: float = 1.4
    dD: float = 15.3
    K: float = 22.0
    dK: float = 31.0
    d_alpha: float = 0.002

    def with_(self, **changes: float) -> "MaterialInputs":
        unknown = set(changes) - set(asdict(self))
        if unknown:
            raise ValueError(f"unknown material input(s) {sorted(unknown)}; allowed: {sorted(asdict(self))}")
        return replace(self, **changes)

    def engine(self) -> dict:
        """The core's Material (engine units: GPa, GPa cm^1/2)."""
        return {
            "youngs_modulus": {"pristine": self.E, "change": self.dE},
            "toughness": {"pristine": mpa_to_gpa(self.K_Ic), "change": mpa_to_gpa(self.dK_Ic)},
            "compressive_strength": {"pristine": mpa_to_gpa(self.sigma_c), "change": mpa_to_gpa(self.dsigma_c)},
            "diffusivity": {"pristine": self.D, "change": self.dD},
            "reaction_rate": {"pristine": self.K, "change": self.dK},
            "shrinkage": self.d_alpha,
        }


NOMINAL = MaterialInputs()


def pristine_only(m: MaterialInputs = NOMINAL, keep_shrinkage: bool = False) -> MaterialInputs:
    """Properties that do not change with degradation (optionally keeping shrinkage)."""
    return m.with_(dE=0.0, dK_Ic=0.0, dsigma_c=0.0, dD=0.0, dK=0.0, d_alpha=m.d_alpha if keep_shrinkage else 0.0)
