"""Material property sets in table units and their conversion to the engine's.

The eleven inputs of STUDIES.md are named here exactly as there: E, dE [GPa]; K_Ic,
dK_Ic [MPa cm^1/2]; sigma_c, dsigma_c [MPa]; D, dD [cm^2/yr]; K, dK [1/yr]; d_alpha [-].

A property p degrades linearly to p + dp on full decalcification, so the engine needs
p + dp > 0 for the stiffness, the toughness and the strength. That is checked here, in
the user's fields and units (`MaterialInputs.check_degradation`), before the engine's
own check could speak of `material.toughness` in GPa cm^1/2.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

from .units import mpa_to_gpa

#: the table unit of every input (the messages print them)
UNITS = {
    "E": "GPa",
    "dE": "GPa",
    "K_Ic": "MPa cm^1/2",
    "dK_Ic": "MPa cm^1/2",
    "sigma_c": "MPa",
    "dsigma_c": "MPa",
    "D": "cm^2/yr",
    "dD": "cm^2/yr",
    "K": "1/yr",
    "dK": "1/yr",
    "d_alpha": "",
}

#: the properties that must stay positive when fully degraded: (pristine, change)
DEGRADING = (("E", "dE"), ("K_Ic", "dK_Ic"), ("sigma_c", "dsigma_c"))


def _pair(name: str) -> tuple[str, str] | None:
    return next((p for p in DEGRADING if name in p), None)


def degradation_bound(name: str, values: dict, lo: float | None = None) -> str | None:
    """The bound that keeping the degraded property positive puts on `name` given the
    other value of its pair in `values` ("dE > -E = -30", "E > -dE = 19"), or None when
    `name` degrades nothing, the other value is not a number, or the bound is not
    tighter than the field's own lower bound `lo`."""
    pair = _pair(name)
    if pair is None:
        return None
    other = pair[1] if name == pair[0] else pair[0]
    ov = values.get(other)
    if isinstance(ov, bool) or not isinstance(ov, (int, float)) or ov != ov:
        return None
    if lo is not None and -ov < lo:
        return None
    return f"{name} > -{other} = {-ov:g}"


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

    def check_degradation(self, given=None, prefix: str = "material.") -> None:
        """Raise ValueError unless E + dE, K_Ic + dK_Ic and sigma_c + dsigma_c are all
        > 0 (the engine's condition, here in table units). The message blames the field
        the user gave (`given`; by default the ones that differ from the nominal),
        the change where both were given, e.g. ``material.dE: -35 with E = 30 gives a
        degraded E of -5 GPa; allowed: dE > -E = -30``."""
        values = asdict(self)
        if given is None:
            given = {k for k, v in values.items() if v != getattr(NOMINAL, k)}
        for p, d in DEGRADING:
            degraded = values[p] + values[d]
            if degraded > 0:
                continue
            blamed, other = (p, d) if p in given and d not in given else (d, p)
            raise ValueError(
                f"{prefix}{blamed}: {values[blamed]:g} with {other} = {values[other]:g} gives a degraded "
                f"{p} of {degraded:g} {UNITS[p]}; allowed: {degradation_bound(blamed, values)}"
            )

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
