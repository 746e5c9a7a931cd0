"""The versioned calibration-coefficient files that the engine loads, where they live
and which one a run uses.

A file holds each coefficient with the scenario that fixed it, its target, the achieved
value and the residual, plus the code version and date. A coefficient that could not be
calibrated (target not reachable, optimum at the bracket edge, residual above its
tolerance) is marked ``calibrated = false``, usually with ``why_uncalibrated``; one the
file lacks keeps its continuum starting value (MODEL.md sections 4, 6), also uncalibrated.

The coefficients correct the bond constants for the discrete lattice, so they belong to
one neighbour count N. Each file records its N (``neighbours``; a file without the field
is N = 20's, the only N calibrated before the field existed). File names are the same
in every folder: ``coefficients.toml`` for N = 20, ``coefficients_n{N}.toml`` otherwise
(`file_name`).

Where files live:

- the packaged files, ``pericem/data/``: the published, reproducible calibration. pericem
  only reads them; `save` and `pericem calibrate` refuse any path inside the package.
- the per-user data folder (`user_dir`): ``$PERICEM_DATA_DIR`` if set, else
  ``$XDG_DATA_HOME/pericem`` if that is an absolute path, else
  ``~/.local/share/pericem``. `pericem calibrate` without ``--file`` writes there.

Search order of a run at neighbour count N (`locate`), first match wins:

1. an explicit ``path`` argument (used even if missing: see below);
2. ``$PERICEM_COEFFICIENTS`` (likewise);
3. the per-user data folder's file for N, if it exists;
4. the packaged file for N.

A missing file at levels 1, 2 or 4 means the continuum values, which only N = 20 accepts;
`values(neighbours=N)` refuses a missing file for N != 20, and a file calibrated at
another N, naming the command that makes the right one. `provenance` says which file a
run used (path, SHA-256, level, packaged or not) and which coefficients in it are
uncalibrated: run summaries record it, and the command line prints a note when the file
is not the packaged one or holds an uncalibrated coefficient.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import os
import tempfile
import tomllib
from pathlib import Path

from . import __version__
from .file_modes import as_if_created

PACKAGE_DIR = Path(__file__).resolve().parent
DEFAULT_PATH = PACKAGE_DIR / "data" / "coefficients.toml"
CONTINUUM = {"c_k": 9.6, "c_t": 1.0, "c_c": 1.0, "c_d": 6.0}
FORMAT_VERSION = 1
DEFAULT_NEIGHBOURS = 20

#: the levels of the search order, as `locate` and `provenance` name them
SOURCES = ("argument", "PERICEM_COEFFICIENTS", "user data folder", "package")


def file_name(neighbours: int | None = None) -> str:
    """The file name of `neighbours`' coefficients, in every folder (None: N = 20)."""
    if neighbours is None or int(neighbours) == DEFAULT_NEIGHBOURS:
        return "coefficients.toml"
    return f"coefficients_n{int(neighbours)}.toml"


def packaged_path(neighbours: int | None = None) -> Path:
    """The packaged coefficient file of `neighbours` (None: N = 20's)."""
    return DEFAULT_PATH.with_name(file_name(neighbours))


def user_dir() -> Path:
    """The per-user data folder: $PERICEM_DATA_DIR, else $XDG_DATA_HOME/pericem (an
    absolute XDG_DATA_HOME only, as the XDG spec asks), else ~/.local/share/pericem."""
    own = os.environ.get("PERICEM_DATA_DIR")
    if own:
        return Path(own).expanduser().absolute()
    xdg = os.environ.get("XDG_DATA_HOME")
    if xdg and Path(xdg).is_absolute():
        return Path(xdg) / "pericem"
    return Path.home() / ".local" / "share" / "pericem"


def user_path(neighbours: int | None = None) -> Path:
    """The per-user data folder's file of `neighbours` (where `pericem calibrate` writes
    without --file)."""
    return user_dir() / file_name(neighbours)


def locate(path=None, neighbours: int | None = None) -> tuple[Path, str]:
    """The file a run at `neighbours` uses and its level in the search order (one of
    SOURCES; module docstring)."""
    if path:
        return Path(path), SOURCES[0]
    env = os.environ.get("PERICEM_COEFFICIENTS")
    if env:
        return Path(env), SOURCES[1]
    mine = user_path(neighbours)
    if mine.is_file():
        return mine, SOURCES[2]
    return packaged_path(neighbours), SOURCES[3]


def resolve(path=None, neighbours: int | None = None) -> Path:
    """The file of `locate` without its level."""
    return locate(path, neighbours)[0]


def is_packaged(path) -> bool:
    """Whether `path` lies inside the installed pericem package."""
    return Path(path).resolve().is_relative_to(PACKAGE_DIR)


def _read(path: Path) -> dict:
    """The parsed file; a file that cannot be read or is not a coefficient file is a
    ValueError naming it (a bad $PERICEM_COEFFICIENTS must not end in a traceback)."""
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise ValueError(
            f"coefficient file {path}: cannot be read as TOML ({getattr(e, 'strerror', None) or e})"
        ) from None
    if data.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"coefficient file {path}: format_version must be {FORMAT_VERSION}")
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
    p, source = locate(path, neighbours)
    if neighbours is not None:
        have = neighbours_of(p)
        make = (
            f"`pericem calibrate --neighbours {neighbours}` (writes {user_path(neighbours)}, which runs then find; "
            f"or `--file F`, with PERICEM_COEFFICIENTS=F)"
        )
        if have is None and int(neighbours) != DEFAULT_NEIGHBOURS:
            where = f"{p} does not exist" if source != SOURCES[3] else f"neither {user_path(neighbours)} nor {p} exists"
            raise ValueError(f"neighbours: {neighbours} has no coefficient file ({where}); make it with {make}")
        if have is not None and have != int(neighbours):
            raise ValueError(
                f"neighbours: {neighbours}, but the coefficient file {p} was calibrated at N = {have}; "
                f"make one for N = {neighbours} with {make}"
            )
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


def why_uncalibrated(record: dict) -> str | None:
    """Why a coefficient record is not calibrated (None if it is): its own
    ``why_uncalibrated``, else what its fields say (files written before that field)."""
    if record.get("calibrated"):
        return None
    if record.get("why_uncalibrated"):
        return str(record["why_uncalibrated"])
    if record.get("reachable") is False:
        said = str(record.get("scenario", "")).partition("NOT REACHABLE: ")[2].split(";")[0]
        return f"not reachable: {said}" if said else "target not reachable"
    if record.get("bracket_edge"):
        return "optimum at the edge of the search bracket"
    if "residual" in record:
        return f"residual {float(record['residual']):.3g} outside its tolerance"
    return "no calibration in the file: continuum starting value"


def uncalibrated(records: dict) -> dict[str, str]:
    """{name: why} of every coefficient of `records` (as `load` returns them) that is not
    calibrated, in the records' order."""
    return {k: why for k, v in records.items() if (why := why_uncalibrated(v)) is not None}


def provenance(neighbours: int | None = None, *, path=None) -> dict:
    """Which coefficient file a run at `neighbours` uses and what it holds, for run
    summaries and study metadata (JSON-ready):

    ``path`` (absolute), ``source`` (its level in the search order, one of SOURCES),
    ``packaged`` (inside the installed package), ``exists``, ``sha256`` of its bytes
    (None when missing: the continuum values), ``neighbours`` (the N it was calibrated
    at, None when missing), ``uncalibrated`` (names of the coefficients not calibrated)
    and ``why_uncalibrated`` ({name: reason})."""
    p, source = locate(path, neighbours)
    exists = p.is_file()
    missing = uncalibrated(load(p))
    return {
        "path": str(p.absolute()),
        "source": source,
        "packaged": is_packaged(p),
        "exists": exists,
        "sha256": hashlib.sha256(p.read_bytes()).hexdigest() if exists else None,
        "neighbours": neighbours_of(p) if exists else None,
        "uncalibrated": list(missing),
        "why_uncalibrated": missing,
    }


def notes(prov: dict) -> list[str]:
    """The line a command prints (to stderr, before the run) about a run's coefficient
    file, from its `provenance`: which file, when it is not the packaged one. Empty for
    the packaged file. Uncalibrated coefficients are part of the run's summary instead
    (`uncalibrated_line`), so they sit beside the results they qualify."""
    if prov["packaged"]:
        return []
    what = "" if prov["exists"] else " (missing: continuum values)"
    via = {
        "argument": "the path given",
        "PERICEM_COEFFICIENTS": "$PERICEM_COEFFICIENTS",
        "user data folder": "the per-user data folder",
    }.get(prov["source"], prov["source"])
    return [f"coefficients from {prov['path']}{what} (via {via}), not the packaged calibration"]


def uncalibrated_line(prov: dict) -> str | None:
    """The summary's line on the uncalibrated coefficients a run used, each with its
    reason, or None when every coefficient is calibrated."""
    if not prov["uncalibrated"]:
        return None
    return "; ".join(f"{k} ({v})" for k, v in prov["why_uncalibrated"].items())


def check_target(path, neighbours: int | None = None, what: str = "--file") -> Path:
    """The absolute path a calibration may write, checked before any work: not empty,
    not inside the installed package, not a folder, not an existing file other than a
    coefficient file, and in a folder that exists or can be made and is writable.
    Refusals are ValueErrors naming `what` and the path."""
    if str(path) == "":
        raise ValueError(f"{what}: empty path; give a file such as {file_name(neighbours)}")
    p = Path(path).expanduser().absolute()
    if is_packaged(p):
        raise ValueError(
            f"{what} {p}: inside the installed pericem package, whose files are the published calibration "
            f"and are never written; give a path outside it, or no --file for the per-user data folder {user_dir()}"
        )
    if p.is_dir():
        raise ValueError(f"{what} {p}: is a folder; give a file path such as {p / file_name(neighbours)}")
    if p.exists() or p.is_symlink():
        if not p.is_file():
            raise ValueError(f"{what} {p}: exists and is not a regular file")
        try:
            _read(p)
        except ValueError:
            raise ValueError(
                f"{what} {p}: exists and is not a pericem coefficient file; pericem does not overwrite it "
                f"(give another path, or remove the file)"
            ) from None
    folder = p.parent
    while not folder.exists():
        folder = folder.parent
    if not folder.is_dir():
        raise ValueError(f"{what} {p}: {folder} is not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ValueError(f"{what} {p}: the folder {folder} is not writable")
    return p


def save(records: dict, path=None, neighbours: int = DEFAULT_NEIGHBOURS) -> Path:
    """Atomically writes the coefficient file calibrated at `neighbours` to `path`
    (default: the per-user data folder's file of `neighbours`, `user_path`). A path
    inside the installed package is refused: the packaged files are only replaced by
    hand, as a reviewed change to the published calibration."""
    path = Path(path) if path else user_path(neighbours)
    if is_packaged(path):
        raise ValueError(f"{path}: inside the installed pericem package; pericem never writes there")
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
    try:
        as_if_created(tmp)
        with os.fdopen(fd, "w") as f:
            f.write("\n".join(lines))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
