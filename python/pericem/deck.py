"""TOML input decks, validated at the edge.

A deck names a scenario and overrides its parameters. Every field has a type and an
allowed range; an unknown key, a wrong type or an out-of-range value raises `DeckError`
naming the dotted field and the allowed range. Nothing is run or written before the
whole deck validates. Materials are given in table units (MPa, MPa cm^1/2) and
converted once, in `materials.py`.

Example::

    scenario = "bending"
    [lattice]
    spacing = 0.5
    neighbours = 20
    [material]
    E = 30.0
    [solver]
    penalty_beta = 1000.0
    [output]
    directory = "out/bending"
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

from .materials import MaterialInputs

ADMISSIBLE_N = (4, 8, 20, 36, 44, 56, 60, 68, 80, 88, 96, 108, 120)
SCENARIOS = ("tension", "bending", "shrinkage_cylinder")


class DeckError(ValueError):
    """Invalid deck: the message names the field and the allowed values."""


@dataclass(frozen=True)
class Field:
    kind: type
    lo: float | None = None
    hi: float | None = None
    choices: tuple | None = None

    def check(self, name: str, v):
        if self.kind is float and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        if not isinstance(v, self.kind) or isinstance(v, bool) and self.kind is not bool:
            raise DeckError(f"{name}: expected {self.kind.__name__}, got {type(v).__name__} {v!r}")
        if self.choices is not None and v not in self.choices:
            raise DeckError(f"{name}: {v!r} not allowed; allowed: {', '.join(map(str, self.choices))}")
        if self.lo is not None and not (self.lo <= v <= self.hi):
            raise DeckError(f"{name}: {v!r} out of range; allowed: [{self.lo:g}, {self.hi:g}]")
        return v


MATERIAL_FIELDS = {
    "E": Field(float, 1.0, 100.0), "dE": Field(float, -99.0, 0.0),
    "K_Ic": Field(float, 0.1, 20.0), "dK_Ic": Field(float, -19.0, 0.0),
    "sigma_c": Field(float, 1.0, 200.0), "dsigma_c": Field(float, -199.0, 0.0),
    "D": Field(float, 1e-4, 100.0), "dD": Field(float, 0.0, 200.0),
    "K": Field(float, 0.0, 1000.0), "dK": Field(float, 0.0, 1000.0),
    "d_alpha": Field(float, 0.0, 0.05),
}

SCHEMA = {
    "scenario": Field(str, choices=SCENARIOS),
    "lattice": {"spacing": Field(float, 0.05, 2.0), "neighbours": Field(int, choices=ADMISSIBLE_N)},
    "material": MATERIAL_FIELDS,
    "solver": {"penalty_beta": Field(float, 1.0, 1e8), "rtol": Field(float, 1e-14, 1e-2)},
    "output": {"directory": Field(str), "vtu": Field(bool)},
}


def _validate(data: dict, schema: dict, prefix: str = "") -> dict:
    out = {}
    for key, v in data.items():
        name = f"{prefix}{key}"
        if key not in schema:
            raise DeckError(f"{name}: unknown key; allowed here: {', '.join(sorted(schema))}")
        spec = schema[key]
        if isinstance(spec, dict):
            if not isinstance(v, dict):
                raise DeckError(f"{name}: expected a table [{name}]")
            out[key] = _validate(v, spec, name + ".")
        else:
            out[key] = spec.check(name, v)
    return out


@dataclass(frozen=True)
class Deck:
    scenario: str
    spacing: float
    neighbours: int
    material: MaterialInputs
    solver: dict
    output_directory: Path | None
    vtu: bool


def parse(text: str, source: str = "<deck>") -> Deck:
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise DeckError(f"{source}: not valid TOML: {e}") from None
    d = _validate(raw, SCHEMA)
    if "scenario" not in d:
        raise DeckError(f"scenario: required; allowed: {', '.join(SCENARIOS)}")
    lat = d.get("lattice", {})
    out = d.get("output", {})
    return Deck(
        scenario=d["scenario"],
        spacing=lat.get("spacing", 0.5),
        neighbours=lat.get("neighbours", 20),
        material=MaterialInputs().with_(**d.get("material", {})),
        solver=d.get("solver", {}),
        output_directory=Path(out["directory"]) if "directory" in out else None,
        vtu=out.get("vtu", True),
    )


def load(path: str | Path) -> Deck:
    p = Path(path)
    if not p.is_file():
        raise DeckError(f"deck: file {str(p)!r} not found")
    return parse(p.read_text(), str(p))
