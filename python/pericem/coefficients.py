"""The versioned calibration-coefficient files that the engine loads.

`pericem calibrate` writes ``data/coefficients.toml``: each coefficient with the
scenario that fixed it, its target, the achieved value and the residual, plus the code
version and date. Until a coefficient is calibrated its continuum starting value is used
(MODEL.md sections 4, 6) and marked ``calibrated = false``.

The coefficients correct the bond constants for the discrete lattice, so they belong to
one neighbour count N. Each file records its N (``neighbours``; a file without the field
is from before it existed, when only N = 20 was calibrated). The packaged file of N = 20
is ``data/coefficients.toml``, that of another N ``data/coefficients_n{N}.toml``
(`pericem calibrate --neighbours N`). `values(neighbours=N)` takes the packaged file of
that N unless PERICEM_COEFFICIENTS or `path` names one, and refuses a file calibrated at
another N, or a missing file for N != 20, naming the command that makes it.
"""

from __future__ import annotations

import datetime as _dt
import os
import tempfile
import tomllib
from pathlib import Path

from . import __version__
from .file_modes import as_if_created

DEFAULT_PATH = Path(__file__).with_name("data") / "coefficients.toml"
CONTINUUM = {"c_k": 9.6, "c_t": 1.0, "c_c": 1.0, "c_d": 6.0}
FORMAT_VERSION = 1
DEFAULT_NEIGHBOURS = 20


def packaged_path(neighbours: int | None = None) -> Path:
    """The packaged coefficient file of `neighbours` (None: N = 20's)."""
    if neighbours is None or int(neighbours) == DEFAULT_NEIGHBOURS:
        return DEFAULT_PATH
    return DEFAULT_PATH.with_name(f"coefficients_n{int(neighbours)}.toml")


def resolve(path=None, neighbours: int | None = None) -> Path:
    """`path`, else $PERICEM_COEFFICIENTS, else the packaged file of `neighbours`."""
    return Path(path or os.environ.get("PERICEM_COEFFICIENTS") or packaged_path(neighbours))


def _read(path: Path) -> dict:
    data = tomllib.loads(path.read_text())
    if data.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{path}: format_version must be {FORMAT_VERSION}")
    return data


def neighbours_of(path=None, neighbours: int | None = None) -> int | None:
    """The neighbour count the file was calibrated at (20 for a file without the field;
    None for a missing file: the continuum values belong to no lattice)."""
    path = resolve(path, neighbours)
    if not path.exists():
        return None
    return int(_read(path).get("neighbours", DEFAULT_NEIGHBOURS))


def load(path=None, neighbours: int | None = None) -> dict:
    """Full record: {name: {value, calibrated, scenario, target, achieved, residual}}."""
    path = resolve(path, neighbours)
    rec = {k: {"value": v, "calibrated": False} for k, v in CONTINUUM.items()}
    if path.exists():
        data = _read(path)
        for k, v in data.get("coefficients", {}).items():
            if k not in CONTINUUM:
                raise ValueError(f"{path}: unknown coefficient {k!r}; allowed: {sorted(CONTINUUM)}")
            rec[k] = dict(v)
    return rec


def values(path=None, neighbours: int | None = None) -> dict[str, float]:
    """The coefficient values, as the core's Coefficients. With `neighbours`, the file
    must have been calibrated at that neighbour count (module docstring)."""
    p = resolve(path, neighbours)
    if neighbours is not None:
        have = neighbours_of(p)
        make = f"`pericem calibrate --neighbours {neighbours}` (or `--file F`, with PERICEM_COEFFICIENTS=F)"
        if have is None and int(neighbours) != DEFAULT_NEIGHBOURS:
            raise ValueError(f"neighbours: {neighbours} has no coefficient file ({p} does not exist); make it with {make}")
        if have is not None and have != int(neighbours):
            raise ValueError(f"neighbours: {neighbours}, but the coefficient file {p} was calibrated at N = {have}; "
                             f"make one for N = {neighbours} with {make}")
    return values_of(load(p))


def values_of(records: dict) -> dict[str, float]:
    """The values of a full record (as `load` returns it)."""
    return {k: float(v["value"]) for k, v in records.items()}


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v))
    return '"' + str(v).replace('"', "'") + '"'


def save(records: dict, path=None, neighbours: int = DEFAULT_NEIGHBOURS) -> Path:
    """Atomically writes the coefficient file calibrated at `neighbours` (default: its
    packaged file, module docstring)."""
    path = resolve(path, neighbours)
    lines = [
        "# pericem calibration coefficients: written by `pericem calibrate`, do not edit by hand",
        f"format_version = {FORMAT_VERSION}",
        f"neighbours = {int(neighbours)}",
        f'code_version = "{__version__}"',
        f'written = "{_dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")}"',
        "",
    ]
    for name, rec in records.items():
        lines.append(f"[coefficients.{name}]")
        for k, v in rec.items():
            lines.append(f"{k} = {_fmt(v)}")
        lines.append("")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".coeff")
    as_if_created(tmp)
    with os.fdopen(fd, "w") as f:
        f.write("\n".join(lines))
    os.replace(tmp, path)
    return path
