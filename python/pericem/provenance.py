"""Provenance of every output: which code, which coefficients, which options, which
lattice, and the unit of every quantity.

Every output pericem writes carries a record built here: a column run's and a
verification deck's ``summary.json`` (key ``provenance``), a study's ``study.json``
(key ``provenance``), a study export (a ``<file>.provenance.json`` beside it, and inside
a Parquet file's schema metadata as well) and every figure (PNG text chunks
``Software`` and ``Description``, the latter the record as JSON; `savefig`). A record
holds:

- ``code`` (`code_identity`): the pericem version, the git commit and whether tracked
  files differ from it, and the build id of the compiled core;
- ``coefficients``: the calibration file used, with the SHA-256 of its contents
  (`pericem.coefficients.provenance`);
- ``options``: the effective value of every option, the defaults included, and the full
  material in table units;
- ``lattice`` (`lattice`): neighbour count N, spacing s, horizon h, points and bonds;
- ``units``: the unit of every quantity in the output, keyed by its dotted path there
  (``"material.E": "GPa"``, ``"stats.wall_s": "s"``; ``options.*``, ``material.*`` and
  ``lattice.*`` name those of the record as well; a study's keys are ``inputs.*``,
  ``outputs.*`` and ``options.*``, an export's the table's column names). ``"1"``
  marks a dimensionless number (counts, ratios, fractions), ``"-"`` a label, flag or
  file name.

Decisions:

* The git commit is reported only when the package's own ``__init__.py`` is tracked by
  the repository around it, so a wheel installed into a virtual environment inside some
  other repository does not report that repository's commit. Every git call is
  read-only: ``rev-parse``, ``ls-files`` and ``--no-optional-locks status --porcelain
  --untracked-files=no`` (a plain ``git status`` may take the index lock and write
  refreshed stat data back into ``.git/index``; the option turns that off, which is
  what it exists for). ``git_dirty`` counts modified tracked files only, as ``git
  describe --dirty`` does; it is None when git cannot say (no checkout, no git, a
  repository git refuses to read).
* The build id is the SHA-256 of the compiled core (``pericem/_core*.so``) the package
  would load, always recorded. It identifies the binary exactly: it is the code's
  identity when pericem is installed from a wheel (no checkout), and in a checkout it
  tells apart builds of a dirty tree. It is computed from the installed file rather
  than embedded at build time, so the Rust crates need no build script; two builds of
  one commit for different CPUs (the core is compiled for the building machine's CPU)
  get two ids, which is right: they are two binaries. None when no core is built.
* Nothing here needs the compiled core except the lattice (a body build); without the
  core the lattice is None, so a coordinator without the solver can still create a
  study.
"""

from __future__ import annotations

import contextlib
import contextvars
import hashlib
import importlib.util
import json
import subprocess
from dataclasses import asdict
from pathlib import Path
from typing import Any, Iterator, Mapping

from . import __version__
from .materials import UNITS as _MATERIAL_TABLE_UNITS

PACKAGE_DIR = Path(__file__).resolve().parent

#: the material inputs (MaterialInputs, STUDIES.md table units: materials.UNITS, whose
#: blank for the dimensionless d_alpha is "1" here)
MATERIAL_UNITS = {k: u or "1" for k, u in _MATERIAL_TABLE_UNITS.items()}

#: the core's Material (engine units, `MaterialInputs.engine`)
ENGINE_MATERIAL_UNITS = {
    "youngs_modulus": "GPa",
    "toughness": "GPa cm^1/2",
    "compressive_strength": "GPa",
    "diffusivity": "cm^2/yr",
    "reaction_rate": "1/yr",
    "shrinkage": "1",
}

#: the column's options (`pericem.scenarios.column.DEFAULTS`)
COLUMN_OPTION_UNITS = {
    "spacing": "cm",
    "neighbours": "1",
    "flaw_radius": "cm",
    "flaw_selection": "-",
    "no_fail_radius": "cm",
    "dt": "yr",
    "half_steps": "1",
    "t_max": "yr",
    "load_scale": "1",
    "slider_bound": "cm",
    "water_source": "-",
    "subcycle": "-",
    "linear_prediction": "-",
    "converged_prediction": "-",
    "quadrature": "-",
    "flaw_void": "-",
    "flaw_source": "-",
    "infiltration_damage": "1",
    "flaw_alignment": "-",
    "reaction_trigger": "-",
    "edge_probes": "1",
    "horizon": "cm",
}

#: the lattice record (`lattice`)
LATTICE_UNITS = {
    "neighbours": "1",
    "spacing": "cm",
    "horizon": "cm",
    "h_over_s": "1",
    "points": "1",
    "bonds": "1",
    "point_area": "cm^2",
}

#: the column's QoIs and the rest of its summary (scenarios/column_output.py)
COLUMN_RESULT_UNITS = {
    "scenario": "-",
    "pericem_version": "-",
    "t_f": "yr",
    "t_F": "yr",
    "criterion": "-",
    "censored": "-",
    "preload_broken": "1",
    # probe points on the flaw's edge (option edge_probes): their angles from the
    # innermost point, the first time each reached w = 1/2, the earliest
    "edge_probes.angles": "deg",
    "edge_probes.wetting": "yr",
    "edge_probes.t_edge_wet": "yr",
    "flaw.selection": "-",
    "flaw.radius": "cm",
    "flaw.points": "1",
    "flaw.area": "cm^2",
    "flaw.nominal_area": "cm^2",
    "coefficients.neighbours": "1",
    # the lowest tangent mode: eigenvalue relative to the point stiffness, effective
    # number of points, centre, index of its largest point, share of the slider
    "failure_mode.eigenvalue": "1",
    "failure_mode.participation": "1",
    "failure_mode.centre": "cm",
    "failure_mode.peak_point": "1",
    "failure_mode.slider_share": "1",
    "failure_mode.iterations": "1",
    "failure_mode.converged": "-",
    "snapshots.index": "1",
    "snapshots.label": "-",
    "snapshots.time": "yr",
    "snapshots.file": "-",
    # fields/column.pvd point data and cycles.csv columns
    "fields.u": "cm",
    "fields.w": "1",
    "fields.c": "1",
    "fields.damage": "1",
    "fields.soft_mode": "1",
    "cycles.cycle_end": "yr",
    "cycles.bonds_broken": "1",
    "cycles.rounds": "1",
    "cycles.predictions": "1",
    "cycles.solves": "1",
    "cycles.newton_iterations": "1",
    "cycles.slider_<k>": "cm",
}

#: the study model outputs whose unit the model knows (others: "1")
QOI_UNITS = {"t_f": "yr", "t_F": "yr", "criterion": "-", "censored": "-", "y": "1"}

#: the meta columns of a study export (store.py)
EXPORT_META_UNITS = {
    "sample": "1",
    "status": "-",
    "error": "-",
    "wall_s": "s",
    "worker": "-",
    "attempts": "1",
    "finished_at": "s since 1970-01-01 UTC",
}


# -- code -------------------------------------------------------------------------------


def _git(*args: str) -> str | None:
    """stdout of a read-only git command run in the package folder, or None."""
    try:
        out = subprocess.run(
            ["git", "--no-optional-locks", *args], cwd=PACKAGE_DIR, capture_output=True, text=True, timeout=10
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout if out.returncode == 0 else None


def git_commit() -> str | None:
    """HEAD of the checkout the package was imported from, or None (no checkout, or the
    package's files are not tracked by the repository around it: module docstring)."""
    if _git("ls-files", "--error-unmatch", "__init__.py") is None:
        return None
    head = _git("rev-parse", "HEAD")
    if head is None:
        return None
    return head.strip() or None


def git_dirty() -> bool | None:
    """Whether tracked files differ from HEAD (untracked ones do not count); None when
    git cannot say. Read-only (module docstring)."""
    out = _git("status", "--porcelain", "--untracked-files=no")
    if out is None:
        return None
    return bool(out.strip())


def core_path() -> Path | None:
    """The compiled core the package would import, found without importing it."""
    try:
        found = importlib.util.find_spec("pericem._core")
    except (ImportError, ValueError):
        return None
    if found is None or not found.origin:
        return None
    return Path(found.origin)


def build_id() -> str | None:
    """SHA-256 of the compiled core's file (module docstring), or None without one."""
    p = core_path()
    if p is None or not p.is_file():
        return None
    h = hashlib.sha256()
    with open(p, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def code_identity() -> dict[str, Any]:
    """{"pericem": version, "git_commit", "git_dirty", "build_id", "core": the core's
    file name}: git fields None without a checkout (module docstring)."""
    commit = git_commit()
    core = core_path()
    return {
        "pericem": __version__,
        "git_commit": commit,
        "git_dirty": git_dirty() if commit is not None else None,
        "build_id": build_id(),
        "core": None if core is None else core.name,
    }


def software_line(code: Mapping[str, Any] | None = None) -> str:
    """One line naming the code: 'pericem 0.1.0 (git abc123..., dirty)' or
    'pericem 0.1.0 (build sha256:...)'."""
    code = code or code_identity()
    if code.get("git_commit"):
        dirty = {True: ", dirty", False: "", None: ""}[code.get("git_dirty")]
        return f"pericem {code['pericem']} (git {code['git_commit']}{dirty})"
    if code.get("build_id"):
        return f"pericem {code['pericem']} (build sha256:{code['build_id']})"
    return f"pericem {code['pericem']}"


# -- lattice and coefficients -------------------------------------------------------------


def lattice(shape: dict, spacing: float, neighbours: int, slits: list | None = None) -> dict | None:
    """The lattice of a body: N, s, the horizon h (the core's, from its horizon table),
    h/s, the number of points and of bonds, and the area of one point. None when the
    compiled core is not available."""
    try:
        from .problem import build_body
    except ImportError:
        return None
    body = build_body(shape, spacing, neighbours, slits)
    return {
        "neighbours": int(neighbours),
        "spacing": float(spacing),
        "horizon": float(body["horizon"]),
        "h_over_s": float(body["horizon"]) / float(spacing),
        "points": int(len(body["points"])),
        "bonds": int(len(body["bonds"])),
        "point_area": float(body["dv"]),
    }


def coefficients_record(neighbours: int | None = None) -> dict:
    """The coefficient file a run at `neighbours` uses, with its SHA-256
    (`pericem.coefficients.provenance`)."""
    from . import coefficients

    return coefficients.provenance(neighbours)


# -- units --------------------------------------------------------------------------------


def _unit_of_stat(name: str) -> str:
    """The solver statistics: times end in _s (seconds of wall time), the rest count."""
    return "s" if name.endswith("_s") else "1"


def column_units(stats: Mapping[str, Any] = ()) -> dict[str, str]:
    """Every quantity of a column run's outputs (summary.json, fields, cycles.csv) with
    its unit, by dotted path; `stats` names the solver statistics present."""
    out = {f"material.{k}": u for k, u in MATERIAL_UNITS.items()}
    out |= {f"options.{k}": u for k, u in COLUMN_OPTION_UNITS.items()}
    out |= COLUMN_RESULT_UNITS
    out |= {f"stats.{k}": _unit_of_stat(k) for k in stats}
    out |= {f"lattice.{k}": u for k, u in LATTICE_UNITS.items()}
    return out


# -- records -------------------------------------------------------------------------------


def effective_column_options(options: Mapping[str, Any]) -> dict[str, Any]:
    """The column's DEFAULTS with `options` over them: every option the run used."""
    from .deck import COLUMN_DEFAULTS

    return {**COLUMN_DEFAULTS, **dict(options)}


def column_lattice(options: Mapping[str, Any]) -> dict | None:
    """The lattice of a column under `options` (the 4 x 24 rectangle at s and N)."""
    from .problem import rectangle
    from .scenarios.geometry import COLUMN_HEIGHT, COLUMN_WIDTH

    o = effective_column_options(options)
    return lattice(rectangle(0, 0, COLUMN_WIDTH, COLUMN_HEIGHT), o["spacing"], o["neighbours"])


def column_record(material, options: Mapping[str, Any], stats: Mapping[str, Any] = ()) -> dict:
    """The provenance block of a column run's summary: code, coefficients, effective
    options, the full material (table units), lattice and units."""
    o = effective_column_options(options)
    return {
        "code": code_identity(),
        "coefficients": coefficients_record(o["neighbours"]),
        "options": o,
        "material": asdict(material),
        "lattice": column_lattice(o),
        "units": column_units(stats),
    }


def _leaf_units(prefix: str, value: Any, units: dict[str, str], known: Mapping[str, str]) -> None:
    """Give each leaf of `value` (a deck summary) its unit from `known` by its last name
    ("-" for a label or flag); a number `known` lacks gets none (a test catches it)."""
    if isinstance(value, Mapping):
        for k, v in value.items():
            _leaf_units(f"{prefix}{k}.", v, units, known)
        return
    key = prefix[:-1]
    unit = known.get(key.rsplit(".", 1)[-1])
    if unit is None and (isinstance(value, (str, bool)) or value is None):
        unit = "-"
    if unit is not None:
        units[key] = unit


#: the quantities of the verification decks' summaries (cli.py _run_deck)
DECK_RESULT_UNITS = {
    # A3 bending (forces per unit thickness of the 2D body)
    "spacing": "cm",
    "force": "GPa cm",
    "deflection": "cm",
    "slope": "GPa",
    "slope_timoshenko": "GPa",
    "slope_bending_only": "GPa",
    # A2 tension, with the lattice tensor's moduli
    "E_interior": "GPa",
    "nu_interior": "1",
    "E_from_reaction": "GPa",
    "C1111": "GPa",
    "C1122": "GPa",
    "ratio": "1",
    "E_axis": "GPa",
    "nu_axis": "1",
    "E_45": "GPa",
    "nu_45": "1",
    # A6 shrinkage cylinder: inner radius, horizon, error of u_r
    "r_i": "cm",
    "h": "cm",
    "max_rel_error": "1",
}


def deck_record(summary: Mapping[str, Any], spec: Mapping[str, Any]) -> dict:
    """The provenance block of a verification deck's summary, from the core spec the
    scenario ran (`spec`): the effective options are the spec's lattice, solver,
    breakage and fracture switches and its supports and loads (`constraints`), every
    setting that reached the core, defaults included; the material is the one the
    scenario used, in engine units."""
    b = spec["body"]
    options = {"spacing": b["spacing"], "neighbours": b["neighbours"]}
    options |= {k: spec[k] for k in ("solver", "breakage", "tension_limit", "compression_limit", "constraints")}
    units = {f"engine_material.{k}": u for k, u in ENGINE_MATERIAL_UNITS.items()}
    _leaf_units("", {k: v for k, v in summary.items() if k != "provenance"}, units, DECK_RESULT_UNITS)
    units |= {f"lattice.{k}": u for k, u in LATTICE_UNITS.items()}
    units |= {
        "options.spacing": "cm",
        "options.neighbours": "1",
        "options.solver.penalty_beta": "1",
        "options.constraints": "cm (displacements), GPa cm (forces)",
    }
    return {
        "code": code_identity(),
        "coefficients": coefficients_record(b["neighbours"]),
        "options": options,
        "engine_material": dict(spec["material"]),
        "lattice": lattice(b["shape"], b["spacing"], b["neighbours"], b.get("slits")),
        "units": units,
    }


def effective_model_options(model: str, options: Mapping[str, Any]) -> dict[str, Any]:
    """Every option of a study model: its schema's defaults (models.py), for the column
    the column's DEFAULTS as well (`deck.COLUMN_DEFAULTS`), with the study's `options`
    over them."""
    from .studies.models import get_model

    spec = get_model(model)
    out = {o.name: o.default for o in spec.options}
    if model == "column":
        out |= effective_column_options({})
    return {**out, **dict(options)}


def study_record(model: str, options: Mapping[str, Any]) -> dict:
    """The provenance block of a study definition: code, the model's effective options
    and, for the column, its coefficients and lattice, and the units of the inputs and
    outputs (the inputs' from the model's input table)."""
    from .studies.models import get_model

    spec = get_model(model)
    eff = effective_model_options(model, options)
    units = {f"inputs.{s.name}": s.unit for s in spec.inputs.specs}
    units |= {f"outputs.{q}": QOI_UNITS.get(q, "1") for q in spec.outputs}
    record: dict[str, Any] = {"code": code_identity(), "options": eff, "coefficients": None, "lattice": None}
    if model == "column":
        record["coefficients"] = coefficients_record(eff.get("neighbours"))
        with contextlib.suppress(ImportError):
            record["lattice"] = column_lattice(eff)
        units |= {f"options.{k}": u for k, u in COLUMN_OPTION_UNITS.items()}
        units |= {f"lattice.{k}": u for k, u in LATTICE_UNITS.items()}
    elif "t_max" in eff:
        units["options.t_max"] = "yr"
    record["units"] = units
    return record


def study_output_record(study) -> dict:
    """The provenance of an output made from `study` (an export, a figure): the code
    that wrote it, the study's definition essentials and its own provenance, and the
    unit of every column of the exported table. For a study whose study.json predates
    the provenance block, the block is recomputed with the code and coefficient files
    of today and ``study_provenance_recomputed`` says so."""
    d = study.definition
    recorded = dict(getattr(d, "provenance", None) or {})
    made = recorded or study_record(d.model, d.options)
    units = dict(EXPORT_META_UNITS)
    units |= {s.name: s.unit for s in d.inputs.specs}
    units |= {q: QOI_UNITS.get(q, "1") for q in d.model_spec.outputs}
    return {
        "code": code_identity(),
        "study": {
            "path": str(Path(study.path).absolute()),
            "model": d.model,
            "sampler": d.sampler,
            "n": d.n,
            "seed": d.seed,
            "n_rows": d.n_rows,
            "options": d.options,
        },
        "study_provenance": made,
        "study_provenance_recomputed": not recorded,
        "units": units,
    }


#: the Parquet schema-metadata key of an export's record
PARQUET_KEY = b"pericem.provenance"


def sidecar_path(out) -> Path:
    """Where an export's record is written beside it: ``OUT.provenance.json``."""
    out = Path(out)
    return out.with_name(out.name + ".provenance.json")


def write_parquet(df, path, record: Mapping[str, Any]) -> None:
    """`df.to_parquet(path, engine="pyarrow", index=False)` with `record` (JSON) in the
    file's schema metadata under PARQUET_KEY, beside pandas' own."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(df, preserve_index=False)
    meta = dict(table.schema.metadata or {})
    meta[PARQUET_KEY] = json.dumps(record, sort_keys=True, default=str).encode()
    pq.write_table(table.replace_schema_metadata(meta), path)


def write_sidecar(out, record: Mapping[str, Any]) -> Path:
    """Write `record` atomically to `sidecar_path(out)`; readable by any JSON reader,
    whatever the export's format (a CSV has no place for it)."""
    import os

    side = sidecar_path(out)
    tmp = side.with_name(f".{side.name}.tmp-{os.getpid()}")
    try:
        tmp.write_text(json.dumps(record, indent=1, sort_keys=True, default=str) + "\n")
        os.replace(tmp, side)
    finally:
        tmp.unlink(missing_ok=True)
    return side


def read_parquet_record(path) -> dict:
    """The record in a Parquet export's schema metadata (`write_parquet`)."""
    import pyarrow.parquet as pq

    return json.loads(pq.read_schema(path).metadata[PARQUET_KEY])


# -- figures -------------------------------------------------------------------------------

_FIGURE_SUBJECT: contextvars.ContextVar[dict | None] = contextvars.ContextVar("pericem_figure_subject", default=None)


@contextlib.contextmanager
def figure_subject(record: Mapping[str, Any]) -> Iterator[None]:
    """Within the block, every figure saved through `savefig` records `record` (what it
    shows: a study's or a run's provenance) in its metadata."""
    token = _FIGURE_SUBJECT.set(dict(record))
    try:
        yield
    finally:
        _FIGURE_SUBJECT.reset(token)


def figure_record() -> dict:
    """What a figure saved now records: the code, and the current `figure_subject`, or
    the default coefficient file (N = 20's, the one the verification figures use)."""
    subject = _FIGURE_SUBJECT.get()
    if subject is None:
        subject = {"coefficients": coefficients_record(None)}
    return {"code": code_identity(), **{k: v for k, v in subject.items() if k != "code"}}


def figure_metadata(fmt: str, record: Mapping[str, Any] | None = None) -> dict[str, str] | None:
    """matplotlib `savefig(metadata=...)` for `fmt`: PNG tEXt chunks ``Software`` and
    ``Description`` (the record as JSON), PDF ``Creator`` and ``Subject``, SVG
    ``Creator`` and ``Description``; None for a format that takes no metadata."""
    record = dict(record or figure_record())
    software = software_line(record.get("code"))
    text = json.dumps(record, sort_keys=True, default=str)
    fmt = fmt.lower()
    if fmt == "png":
        return {"Software": software, "Description": text}
    if fmt == "pdf":
        return {"Creator": software, "Subject": text}
    if fmt == "svg":
        return {"Creator": software, "Description": text}
    return None


def savefig(fig, path, **kwargs):
    """`fig.savefig(path, **kwargs)` with the provenance in the file's metadata
    (`figure_metadata`; the format from ``format=`` or the file name, PNG by default)."""
    fmt = kwargs.get("format") or (Path(path).suffix.lstrip(".") if isinstance(path, (str, Path)) else "") or "png"
    meta = figure_metadata(fmt)
    if meta is not None:
        kwargs["metadata"] = {**meta, **kwargs.get("metadata", {})}
    return fig.savefig(path, **kwargs)


def read_png_metadata(path) -> dict:
    """The provenance record of a PNG written by `savefig` (its Description chunk)."""
    from PIL import Image

    with Image.open(path) as im:
        return json.loads(im.text["Description"])
