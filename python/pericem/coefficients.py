"""The versioned calibration-coefficient file that the engine loads.

`pericem calibrate` writes ``data/coefficients.toml``: each coefficient with the
scenario that fixed it, its target, the achieved value and the residual, plus the code
version and date. Until a coefficient is calibrated its continuum starting value is used
(MODEL.md sections 4, 6) and marked ``calibrated = false``.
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


def load(path: Path | None = None) -> dict:
    """Full record: {name: {value, calibrated, scenario, target, achieved, residual}}."""
    path = Path(path or os.environ.get("PERICEM_COEFFICIENTS", DEFAULT_PATH))
    rec = {k: {"value": v, "calibrated": False} for k, v in CONTINUUM.items()}
    if path.exists():
        data = tomllib.loads(path.read_text())
        if data.get("format_version") != FORMAT_VERSION:
            raise ValueError(f"{path}: format_version must be {FORMAT_VERSION}")
        for k, v in data.get("coefficients", {}).items():
            if k not in CONTINUUM:
                raise ValueError(f"{path}: unknown coefficient {k!r}; allowed: {sorted(CONTINUUM)}")
            rec[k] = dict(v)
    return rec


def values(path: Path | None = None) -> dict[str, float]:
    """The coefficient values, as the core's Coefficients."""
    return {k: float(v["value"]) for k, v in load(path).items()}


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v))
    return '"' + str(v).replace('"', "'") + '"'


def save(records: dict, path: Path | None = None) -> Path:
    """Atomically writes the coefficient file."""
    path = Path(path or os.environ.get("PERICEM_COEFFICIENTS", DEFAULT_PATH))
    lines = [
        "# pericem calibration coefficients: written by `pericem calibrate`, do not edit by hand",
        f"format_version = {FORMAT_VERSION}",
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
