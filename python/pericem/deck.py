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
the verification scenarios, and a verification scenario refuses the `[material]` and
`[solver]` keys it does not read (`USED_KEYS`: they check the lattice against a closed
form for the nominal material), so a key never silently does nothing. A relative
`[output].directory` is taken against the deck's folder; `--out` wins over it
(`output_directory.py`). The column's ranges
are the geometry's (the flaw and the no-fail disks must fit in the 4 x 24 column) and
the transport's (dt up to 0.05 yr, 50 times the published 0.001 yr, which the stable
sub-stepping still resolves); a snapshot time must lie in (0, t_max].

The fields here are the one check of every input, wherever it comes from: the deck,
`pericem run column --set`, `pericem study create --set` (the column model's options,
`studies/models.py`) and `scenarios/column.spec`. A `--set` value is text, read by
`Field.parse` (strings quoted or not: `area` and `"area"`; true/false; numbers). The
material is checked in table units together with its degradation (E + dE > 0 and so
on, `check_material`). A spacing must divide the body (`check_spacing_divides`: the
lattice is anchored at the body's centre, so any other spacing ends it short of the
edges), and a lattice must fit the machine (`resources.py`).
"""

from __future__ import annotations

import codecs
import math
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from . import _core
from .materials import NOMINAL, UNITS, MaterialInputs, degradation_bound
from .scenarios import geometry

#: the neighbour counts with an admissible horizon (MODEL.md section 2) up to h/s = 6,
#: from the core's shell table: 4, 8, 20, ..., 120, 128, ..., 220
ADMISSIBLE_N = tuple(n for n, _ in _core.horizon_table(6.0))
SCENARIOS = ("tension", "bending", "shrinkage_cylinder", "column")
VERIFICATION_SCENARIOS = ("tension", "bending", "shrinkage_cylinder")


class DeckError(ValueError):
    """Invalid deck: the message names the field and the allowed values."""


_KIND_NAMES = {float: "float", int: "int", str: "str", bool: "bool"}


@dataclass(frozen=True)
class Field:
    """One input: its type, allowed range or choices, unit (for the messages) and, for
    the column's options, its default. The one check of a value wherever it comes
    from (deck, `pericem run column --set`, `pericem study create --set`, the Python
    API): `check` for a typed value, `parse` for the text of a `--set`."""

    kind: type
    lo: float | None = None
    hi: float | None = None
    choices: tuple | None = None
    unit: str = ""
    default: Any = None

    def allowed(self) -> str:
        """The allowed values as the messages print them."""
        if self.choices is not None:
            return ", ".join(map(str, self.choices))
        if self.kind is bool:
            return "true or false"
        if self.lo is not None:
            return f"[{self.lo:g}, {self.hi:g}]" + (f" {self.unit}" if self.unit else "")
        return f"any {_KIND_NAMES[self.kind]}"

    def check(self, name: str, v):
        """`v` of this field's type (an int is taken for a float) inside its range, or
        `DeckError` naming `name` and the allowed values."""
        if self.kind is float and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        if self.kind is bool and not isinstance(v, bool):
            raise DeckError(f"{name}: must be true or false, got {type(v).__name__} {v!r}")
        if not isinstance(v, self.kind) or isinstance(v, bool) and self.kind is not bool:
            raise DeckError(f"{name}: expected {self.kind.__name__}, got {type(v).__name__} {v!r}")
        if self.choices is not None and v not in self.choices:
            raise DeckError(f"{name}: {v!r} not allowed; allowed: {self.allowed()}")
        if self.lo is not None and not (self.lo <= v <= self.hi):
            raise DeckError(f"{name}: {v!r} out of range; allowed: {self.allowed()}")
        return v

    def parse(self, name: str, raw: str):
        """The value of `--set name=raw` (type only; `check` does the range): the one
        syntax of `--set` everywhere. A string may be quoted or not (`area` or
        `"area"`); a bool is true or false (any case); numbers as Python reads them
        (an int field takes no fraction, `2.5` or `2.0`)."""
        text = raw.strip()
        if self.kind is str:
            quoted = len(text) >= 2 and text[0] == text[-1] and text[0] in "\"'"
            return text[1:-1] if quoted else text
        if self.kind is bool:
            if text.lower() not in ("true", "false"):
                raise DeckError(f"{name}: must be true or false, got {raw!r}")
            return text.lower() == "true"
        try:
            return self.kind(text)
        except ValueError:
            raise DeckError(f"{name}: expected {self.kind.__name__}, got {raw!r}") from None


def parse_set_value(field: Field, name: str, raw: str):
    """The checked value of `--set name=raw` (`Field.parse`, then `Field.check`)."""
    return field.check(name, field.parse(name, raw))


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
    name: Field(float, lo, hi, unit=UNITS[name])
    for name, (lo, hi) in {
        "E": (1.0, 100.0),
        "dE": (-99.0, 0.0),
        "K_Ic": (0.1, 20.0),
        "dK_Ic": (-19.0, 0.0),
        "sigma_c": (1.0, 200.0),
        "dsigma_c": (-199.0, 0.0),
        "D": (1e-4, 100.0),
        "dD": (0.0, 200.0),
        "K": (0.0, 1000.0),
        "dK": (0.0, 1000.0),
        "d_alpha": (0.0, 0.05),
    }.items()
}

LATTICE_FIELDS = {
    "spacing": Field(float, 0.05, 2.0, unit="cm", default=0.5),
    "neighbours": Field(int, choices=ADMISSIBLE_N, default=20),
}

#: The column's options and their defaults (`COLUMN_DEFAULTS`, which
#: `pericem.scenarios.column.DEFAULTS` is, adds the lattice's).
COLUMN_FIELDS = {
    "flaw_radius": Field(float, 0.05, 2.0, unit="cm", default=0.5),
    "flaw_selection": Field(str, choices=("radius", "area"), default="radius"),
    "no_fail_radius": Field(float, 0.0, 12.0, unit="cm", default=3.0),
    "dt": Field(float, 1e-5, 0.05, unit="yr", default=0.001),
    "half_steps": Field(int, 1, 1000, default=2),
    "t_max": Field(float, 1e-3, 1000.0, unit="yr", default=10.0),
    "load_scale": Field(float, 1e-3, 10.0, unit="times the nominal force", default=1.0),
    "slider_bound": Field(float, 1e-4, 10.0, unit="cm", default=0.1),
    "water_source": Field(bool, default=True),
    "subcycle": Field(bool, default=False),
    "linear_prediction": Field(bool, default=True),
    "converged_prediction": Field(bool, default=False),
    # the horizon sums: "points" (the published) or "partial_volumes" (docs/CONVERGENCE.md)
    "quadrature": Field(str, choices=("points", "partial_volumes"), default="points"),
    # no bond crosses the flaw's disk (its physical radius): the flaw is a hole
    "flaw_void": Field(bool, default=False),
    # the flaw as water: "points" (the published: its lattice points held at w = 1, their
    # bonds conducting) or "region" (its physical disk, clipped by the body, gives each
    # paste point the water of the part inside its horizon; docs/CONVERGENCE.md) or
    # "cut_cells" (the region, and the paste points beside it own the paste up to its
    # edge, `cut_cells.rs`)
    "flaw_source": Field(str, choices=("points", "region", "cut_cells"), default="points"),
    # fracture-driven infiltration holds a point at w = 1 from this damage on (published
    # 1/2; below 1/2 a clean crack exposes a band of material width, docs/CONVERGENCE.md)
    "infiltration_damage": Field(float, 0.01, 1.0, default=0.5),
    # the flaw's centre moved along the surface by the least distance that puts a paste
    # point on its edge (1e-6 s outside), the same on every lattice (docs/CONVERGENCE.md)
    "flaw_alignment": Field(bool, default=False),
    # the reaction trigger: "point" (the published step H(w - 1/2) at each point) or
    # "cell" (the wet share of each point's cell, `cell_trigger.rs`; docs/CONVERGENCE.md)
    "reaction_trigger": Field(str, choices=("point", "cell"), default="point"),
    # probe points on the flaw's edge (evenly in angle): each takes water from the field
    # by the model's sum and gives none; the run records when each reaches w = 1/2
    "edge_probes": Field(int, 0, 3600, default=0),
    # the horizon as a length [cm], the same on every lattice of a refinement study (0:
    # N's tuned horizon, the published); partial volumes only
    "horizon": Field(float, 0.0, 10.0, unit="cm", default=0.0),
}

#: every option of the column, the lattice's and `COLUMN_FIELDS`, with its default
COLUMN_DEFAULTS = {name: f.default for name, f in {**LATTICE_FIELDS, **COLUMN_FIELDS}.items()}


def check_material(values: dict, prefix: str = "material.") -> dict:
    """`values` (table units; the others nominal), each checked by its field, then the
    degrading properties together (E + dE > 0, K_Ic + dK_Ic > 0, sigma_c + dsigma_c > 0,
    what the engine enforces, `MaterialInputs.check_degradation`). Every message names
    the user's field (`prefix` + name) in table units, and a range message adds the
    bound the degradation puts on the field where that bound is the tighter one.
    Returns the checked values."""
    out = {}
    for name, v in values.items():
        f = MATERIAL_FIELDS.get(name)
        if f is None:
            raise DeckError(f"{prefix}{name}: unknown key; allowed here: {', '.join(sorted(MATERIAL_FIELDS))}")
        try:
            out[name] = f.check(prefix + name, v)
        except DeckError as e:
            bound = degradation_bound(name, {**asdict(NOMINAL), **values}, lo=f.lo)
            tail = f" and {bound}" if bound and "out of range" in str(e) else ""
            raise DeckError(f"{e}{tail}") from None
    try:
        NOMINAL.with_(**out).check_degradation(given=set(out), prefix=prefix)
    except ValueError as e:
        raise DeckError(str(e)) from None
    return out


class _MaterialTable:
    """The deck's [material] table, checked by `check_material`."""

    def check(self, name: str, v) -> dict:
        if not isinstance(v, dict):
            raise DeckError(f"{name}: expected a table [{name}]")
        return check_material(v, prefix=name + ".")


# --- a spacing must divide the body (the lattice is anchored at its centre) ----------------

_RTOL = 1e-9


def _whole(x: float) -> bool:
    return abs(x - round(x)) <= _RTOL * max(1.0, abs(x)) and round(x) >= 1


def spacing_divides(spacing: float, lengths) -> bool:
    """Whether every length (cm) is a whole number of spacings, to a relative 1e-9 (so
    s = 1/3 = 0.3333333333333333 divides 4 and 24)."""
    return all(_whole(L / spacing) for L in lengths)


def admissible_spacings_near(spacing: float, lengths, lo: float, hi: float) -> list[float]:
    """The admissible spacings (min(lengths) / k for whole k that divide every length)
    next above and next below `spacing`, those within [lo, hi]."""
    base = min(lengths)
    k0 = base / spacing

    def fits(k: int) -> bool:
        return spacing_divides(base / k, lengths)

    above = next((base / k for k in range(max(1, math.floor(k0)), 0, -1) if fits(k)), None)
    below = next((base / k for k in range(max(1, math.ceil(k0)), math.ceil(k0) + 1000) if fits(k)), None)
    near = {s for s in (above, below) if s is not None and lo <= s <= hi and s != spacing}
    return sorted(near, reverse=True)


def check_spacing_divides(
    name: str, spacing: float, lengths, what: str, why: str = "so the lattice would stop short of its edges"
) -> None:
    """Refuse a spacing that does not divide `lengths` (`what`, the body in words): the
    lattice, anchored at the body's centre, would stop short of the edges and quietly
    change the body (s = 0.7 makes the 4 x 24 column 3.5 x 23.8 and moves t_f tenfold).
    The message gives the nearest admissible spacings."""
    if spacing_divides(spacing, lengths):
        return
    bad = next(L for L in lengths if not _whole(L / spacing))
    f = LATTICE_FIELDS["spacing"]
    near = admissible_spacings_near(spacing, lengths, f.lo, f.hi)
    base = min(lengths)
    hint = " or ".join(f"{s!r} (= {base:g}/{round(base / s)})" for s in near) or "none in range"
    raise DeckError(
        f"{name}: {spacing!r} cm does not divide {what} ({bad:g}/{spacing:g} = {bad / spacing:.6g} "
        f"is not a whole number), {why}; "
        f"nearest admissible spacings: {hint}"
    )


SCHEMA = {
    "scenario": Field(str, choices=SCENARIOS),
    "lattice": LATTICE_FIELDS,
    "material": _MaterialTable(),
    "column": COLUMN_FIELDS,
    "solver": {"penalty_beta": Field(float, 1.0, 1e8)},
    "output": {
        "directory": Field(str),
        "vtu": Field(bool),
        "snapshots": FloatList(0.0, 1000.0),
        "snapshot_every_cycles": Field(int, 1, 1_000_000),
        "cycles": Field(bool),
    },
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


def _body(scenario: str) -> tuple[tuple[float, ...], str, str]:
    """The lengths a spacing must divide for `scenario`'s lattice to fit its body, the
    body in words, and what goes wrong otherwise (the lattice is anchored at the body's
    centre, discretization/lattice.rs)."""
    short = "so the lattice would stop short of its edges"
    if scenario == "column":
        WIDTH, HEIGHT = geometry.COLUMN_WIDTH, geometry.COLUMN_HEIGHT
        return (WIDTH, HEIGHT), f"the {WIDTH:g} x {HEIGHT:g} cm column", short
    if scenario == "tension":
        WIDTH, HEIGHT = geometry.TENSION_WIDTH, geometry.TENSION_HEIGHT
        return (WIDTH, HEIGHT), f"the {WIDTH:g} x {HEIGHT:g} cm tension specimen", short
    if scenario == "bending":
        LENGTH, HEIGHT = geometry.BEAM_LENGTH, geometry.BEAM_HEIGHT
        return (LENGTH, HEIGHT), f"the {LENGTH:g} x {HEIGHT:g} cm beam", short
    # the disk takes any spacing, but the rotation roller 2 cm from the centre
    # (shrinkage_cylinder.py) selects a point only where 2 cm is a whole number of spacings
    return (2.0,), "the 2 cm from the cylinder's centre to its rotation roller", "so the roller would hold no point"


#: the keys of [material] and [solver] each verification scenario reads: it checks the
#: lattice against a closed-form solution for the spec's nominal material, so a key it
#: would not read is refused rather than silently ignored
USED_KEYS = {
    "tension": {"material": (), "solver": ("penalty_beta",)},
    "bending": {"material": (), "solver": ("penalty_beta",)},
    "shrinkage_cylinder": {"material": ("d_alpha",), "solver": ()},
}


def _check_used(d: dict) -> None:
    """Refuse a [material] or [solver] key that the verification scenario does not read."""
    used = USED_KEYS[d["scenario"]]
    for table, keys in used.items():
        for k in d.get(table, {}):
            if k not in keys:
                reads = ", ".join(f"{table}.{u}" for u in keys) or "none of its keys"
                raise DeckError(
                    f"{table}.{k}: the {d['scenario']} scenario does not use it (it runs the spec's "
                    f"nominal material); it reads {reads}"
                )


def _check_lattice(scenario: str, spacing: float, neighbours: int) -> None:
    """The lattice of a deck fits its body (`check_spacing_divides`) and, for the
    verification scenarios (static solves: a few factorizations), fits the machine
    (`resources`; the column's run is estimated by `column.spec`)."""
    lengths, what, why = _body(scenario)
    check_spacing_divides("lattice.spacing", spacing, lengths, what, why)
    if scenario in VERIFICATION_SCENARIOS:
        from . import resources

        try:
            resources.check(resources.verification_estimate(scenario, spacing, neighbours), f"the {scenario} run")
        except resources.ResourceError as e:
            raise DeckError(f"lattice: {e}") from None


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
        t_max = d.get("column", {}).get("t_max", COLUMN_FIELDS["t_max"].default)
        for k, t in enumerate(out.get("snapshots", ())):
            if not 0.0 < t <= t_max:
                raise DeckError(f"output.snapshots[{k}]: {t!r} out of range; allowed: (0, t_max = {t_max:g}]")
    else:
        if "column" in d:
            raise DeckError(f"column: applies to the scenario column only, not to {d['scenario']!r}")
        for k in column_keys:
            if k in out:
                raise DeckError(f"output.{k}: applies to the scenario column only, not to {d['scenario']!r}")
        _check_used(d)
    spacing = lat.get("spacing", LATTICE_FIELDS["spacing"].default)
    neighbours = lat.get("neighbours", LATTICE_FIELDS["neighbours"].default)
    _check_lattice(d["scenario"], spacing, neighbours)
    return Deck(
        scenario=d["scenario"],
        spacing=spacing,
        neighbours=neighbours,
        material=MaterialInputs().with_(**d.get("material", {})),
        solver=d.get("solver", {}),
        output_directory=Path(out["directory"]) if "directory" in out else None,
        vtu=out.get("vtu", True),
        column=d.get("column", {}),
        snapshots=tuple(sorted(out.get("snapshots", ()))),
        snapshot_every_cycles=out.get("snapshot_every_cycles"),
        cycles=out.get("cycles", False),
    )


#: a deck is a small text file; anything larger is not one
MAX_DECK_BYTES = 1 << 20
#: the byte-order marks of the Unicode encodings other than UTF-8 (longest first)
_UNICODE_BOMS = (
    (codecs.BOM_UTF32_LE, "UTF-32"),
    (codecs.BOM_UTF32_BE, "UTF-32"),
    (codecs.BOM_UTF16_LE, "UTF-16"),
    (codecs.BOM_UTF16_BE, "UTF-16"),
)


def load(path: str | Path) -> Deck:
    """The deck in the file `path`. A missing path, a directory, a file that is not a
    regular one, too large, unreadable, UTF-16/32, binary (a NUL byte) or not UTF-8
    text is a one-line `DeckError` naming the file, before any parsing (a UTF-8
    byte-order mark is dropped)."""
    p = Path(path)
    name = f"deck {str(p)!r}"
    if p.is_dir():
        raise DeckError(f"{name}: is a directory; give the deck's TOML file")
    if not p.exists():
        raise DeckError(f"{name}: file not found")
    if not p.is_file():
        raise DeckError(f"{name}: not a regular file; give the deck's TOML file")
    try:
        size = p.stat().st_size
        if size > MAX_DECK_BYTES:
            raise DeckError(f"{name}: {size:,} bytes; a deck is a TOML text file of at most {MAX_DECK_BYTES:,} bytes")
        data = p.read_bytes()
    except OSError as e:
        raise DeckError(f"{name}: cannot be read ({e.strerror or e})") from None
    for bom, encoding in _UNICODE_BOMS:
        if data.startswith(bom):
            raise DeckError(f"{name}: {encoding} text, not UTF-8; save the deck as UTF-8")
    data = data.removeprefix(codecs.BOM_UTF8)  # an editor's UTF-8 mark is still UTF-8
    if b"\0" in data:
        raise DeckError(f"{name}: binary data (a NUL byte at offset {data.index(0)}); a deck is a TOML text file")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise DeckError(
            f"{name}: not UTF-8 text (byte 0x{data[e.start]:02x} at offset {e.start}); save the deck as UTF-8"
        ) from None
    return parse(text, str(p))
