"""TOML input decks, validated at the edge.

A deck names a scenario and overrides its parameters. Every field has a type and an
allowed range; an unknown key, a wrong type or an out-of-range value raises `DeckError`
naming the dotted field and the allowed range. Nothing is run or written before the
whole deck validates. Materials are given in table units (MPa, MPa cm^1/2) and
converted once, in `materials.py`.

Example (a verification scenario)::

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

Example (the attacked column of SCENARIOS.md C; every key is optional)::

    scenario = "column"
    [material]              # the eleven STUDIES.md inputs, table units
    D = 2.0
    [column]                # the column's options (`scenarios/column.py` DEFAULTS)
    flaw_radius = 0.5
    t_max = 2.0
    [output]
    directory = "out/column"
    snapshots = [0.40, 0.50]  # field times [yr]; first breakage and failure always kept
    cycles = true             # the per-cycle table (cycles.csv)

Decisions: the `[column]` table is accepted only for the column and `[solver]` only for
the verification scenarios, so a key never silently does nothing. The column's ranges
are the geometry's (the flaw and the no-fail disks must fit in the 4 x 24 column) and
the transport's (dt up to 0.05 yr, 50 times the published 0.001 yr, which the stable
sub-stepping still resolves); a snapshot time must lie in (0, t_max].
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .materials import MaterialInputs

ADMISSIBLE_N = (4, 8, 20, 36, 44, 56, 60, 68, 80, 88, 96, 108, 120)
SCENARIOS = ("tension", "bending", "shrinkage_cylinder", "column")
VERIFICATION_SCENARIOS = ("tension", "bending", "shrinkage_cylinder")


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


@dataclass(frozen=True)
class FloatList:
    """A list of numbers, each in [lo, hi] (checked again against t_max for snapshots)."""

    lo: float
    hi: float
    max_len: int = 1000

    def check(self, name: str, v):
        if not isinstance(v, list):
            raise DeckError(f"{name}: expected a list of numbers, got {type(v).__name__} {v!r}")
        if len(v) > self.max_len:
            raise DeckError(f"{name}: {len(v)} entries; allowed: at most {self.max_len}")
        return tuple(Field(float, self.lo, self.hi).check(f"{name}[{k}]", x) for k, x in enumerate(v))


MATERIAL_FIELDS = {
    "E": Field(float, 1.0, 100.0), "dE": Field(float, -99.0, 0.0),
    "K_Ic": Field(float, 0.1, 20.0), "dK_Ic": Field(float, -19.0, 0.0),
    "sigma_c": Field(float, 1.0, 200.0), "dsigma_c": Field(float, -199.0, 0.0),
    "D": Field(float, 1e-4, 100.0), "dD": Field(float, 0.0, 200.0),
    "K": Field(float, 0.0, 1000.0), "dK": Field(float, 0.0, 1000.0),
    "d_alpha": Field(float, 0.0, 0.05),
}

LATTICE_FIELDS = {"spacing": Field(float, 0.05, 2.0), "neighbours": Field(int, choices=ADMISSIBLE_N)}

#: The column's options (`pericem.scenarios.column.DEFAULTS` less the lattice's).
COLUMN_FIELDS = {
    "flaw_radius": Field(float, 0.05, 2.0), "flaw_selection": Field(str, choices=("radius", "area")),
    "no_fail_radius": Field(float, 0.0, 12.0),
    "dt": Field(float, 1e-5, 0.05), "half_steps": Field(int, 1, 1000),
    "t_max": Field(float, 1e-3, 1000.0), "load_scale": Field(float, 1e-3, 10.0),
    "slider_bound": Field(float, 1e-4, 10.0), "water_source": Field(bool),
    "subcycle": Field(bool), "linear_prediction": Field(bool),
    "converged_prediction": Field(bool),
}

SCHEMA = {
    "scenario": Field(str, choices=SCENARIOS),
    "lattice": LATTICE_FIELDS,
    "material": MATERIAL_FIELDS,
    "column": COLUMN_FIELDS,
    "solver": {"penalty_beta": Field(float, 1.0, 1e8), "rtol": Field(float, 1e-14, 1e-2)},
    "output": {"directory": Field(str), "vtu": Field(bool), "snapshots": FloatList(0.0, 1000.0),
               "snapshot_every_cycles": Field(int, 1, 1_000_000), "cycles": Field(bool)},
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
    #: the column's options (empty for the verification scenarios)
    column: dict = field(default_factory=dict)
    snapshots: tuple = ()
    snapshot_every_cycles: int | None = None
    cycles: bool = False

    def column_options(self) -> dict:
        """Options for `pericem.scenarios.column.spec`: the lattice and `[column]`."""
        return {"spacing": self.spacing, "neighbours": self.neighbours, **self.column}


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
    column_keys = ("snapshots", "snapshot_every_cycles", "cycles")
    if d["scenario"] == "column":
        if "solver" in d:
            raise DeckError(f"solver: applies to the scenarios {', '.join(VERIFICATION_SCENARIOS)}, not to the column")
        if out.get("vtu", True) is False:
            for k in ("snapshots", "snapshot_every_cycles"):
                if k in out:
                    raise DeckError(f"output.{k}: writes fields, but output.vtu = false")
        t_max = d.get("column", {}).get("t_max", 10.0)
        for k, t in enumerate(out.get("snapshots", ())):
            if not 0.0 < t <= t_max:
                raise DeckError(f"output.snapshots[{k}]: {t!r} out of range; allowed: (0, t_max = {t_max:g}]")
    else:
        if "column" in d:
            raise DeckError(f"column: applies to the scenario column only, not to {d['scenario']!r}")
        for k in column_keys:
            if k in out:
                raise DeckError(f"output.{k}: applies to the scenario column only, not to {d['scenario']!r}")
    return Deck(
        scenario=d["scenario"],
        spacing=lat.get("spacing", 0.5),
        neighbours=lat.get("neighbours", 20),
        material=MaterialInputs().with_(**d.get("material", {})),
        solver=d.get("solver", {}),
        output_directory=Path(out["directory"]) if "directory" in out else None,
        vtu=out.get("vtu", True),
        column=d.get("column", {}),
        snapshots=tuple(sorted(out.get("snapshots", ()))),
        snapshot_every_cycles=out.get("snapshot_every_cycles"),
        cycles=out.get("cycles", False),
    )


def load(path: str | Path) -> Deck:
    p = Path(path)
    if not p.is_file():
        raise DeckError(f"deck: file {str(p)!r} not found")
    return parse(p.read_text(), str(p))
