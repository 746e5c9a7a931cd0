"""Field and table writers: VTU/PVD for ParaView (via meshio), CSV and Parquet tables.

Decisions
---------
* Point clouds are written as VTK unstructured grids with one ``vertex`` cell per point,
  so ParaView shows them directly (Points representation or the Point Gaussian filter).
  Points are 2D (cm) and padded to z = 0.
* Point data: shape (n,) -> scalar; (n, 2) -> 3-component vector with zero z; (n, 2, 2)
  -> 9-component 3x3 tensor, row-major, the 2x2 block in the upper-left and zeros
  elsewhere (ParaView recognises 9 components as a tensor). Also accepted unchanged:
  (n, 3) vectors, (n, 3, 3) tensors (flattened) and (n, k) generic arrays. Everything is
  written as float64 (integers and booleans are converted, so e.g. bond counts or the
  intact flag also appear as float arrays).
* Every write is atomic: data go to a temporary file in the destination directory
  (same file system), which is then renamed over the target with ``os.replace``. A
  failing write removes its temporary file and leaves any previous version of the target
  untouched, so a reader (or a crashed run) never sees a partial file.
* All arrays are validated before anything is written; an empty point set is refused
  (meshio would write a compressed VTU that neither it nor VTK reads back).
* A PVD ``timestep`` is whatever number the caller chooses (physical time, imposed
  displacement, or a step index). ParaView orders the collection by it, so it should be
  increasing; duplicates are not rejected but ParaView shows only one of them.
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Callable, Iterator, Mapping, Sequence, Tuple, Union

import numpy as np
from numpy.typing import ArrayLike

from .file_modes import as_if_created

__all__ = [
    "write_vtu",
    "write_pvd",
    "SeriesWriter",
    "write_table_csv",
    "write_table_parquet",
    "prepare_point_data",
]

PathLike = Union[str, os.PathLike]


# ---------------------------------------------------------------------------------------
# atomic write helper
# ---------------------------------------------------------------------------------------


@contextlib.contextmanager
def _atomic_target(path: PathLike, suffix: str) -> Iterator[str]:
    """Yield a temporary file name next to ``path``; on success rename it to ``path``.

    The temporary file has the given suffix (some writers infer the format from it) and a
    hidden, unique name. On any exception it is removed and the exception propagates.
    """
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    directory.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{suffix}", dir=directory)
    os.close(fd)
    as_if_created(tmp)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.remove(tmp)
        raise


def _atomic_write_text(path: PathLike, text: str) -> None:
    with _atomic_target(path, ".txt") as tmp:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())


# ---------------------------------------------------------------------------------------
# VTU
# ---------------------------------------------------------------------------------------


def prepare_point_data(n: int, point_data: Mapping[str, ArrayLike]) -> dict[str, np.ndarray]:
    """Validate and convert point data to the float64 layouts written to VTU.

    Raises ValueError on a wrong length, an unsupported shape, non-numeric data, or a
    name that is empty or not a string.
    """
    out: dict[str, np.ndarray] = {}
    for name, value in point_data.items():
        if not isinstance(name, str) or not name or name.strip() != name:
            raise ValueError(f"invalid point-data name {name!r}")
        try:
            arr = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"point data {name!r} is not numeric: {exc}") from exc
        if arr.ndim == 0 or arr.shape[0] != n:
            raise ValueError(f"point data {name!r} has shape {arr.shape}, expected leading dimension {n}")
        if arr.ndim == 1:
            conv = arr
        elif arr.ndim == 2 and arr.shape[1] == 2:
            conv = np.zeros((n, 3))
            conv[:, :2] = arr
        elif arr.ndim == 2 and arr.shape[1] >= 1:
            conv = arr
        elif arr.ndim == 3 and arr.shape[1:] == (2, 2):
            t = np.zeros((n, 3, 3))
            t[:, :2, :2] = arr
            conv = t.reshape(n, 9)
        elif arr.ndim == 3 and arr.shape[1:] == (3, 3):
            conv = arr.reshape(n, 9)
        else:
            raise ValueError(f"point data {name!r} has unsupported shape {arr.shape}")
        out[name] = np.ascontiguousarray(conv, dtype=np.float64)
    return out


def _prepare_points(points: ArrayLike) -> np.ndarray:
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise ValueError(f"points must have shape (n, 2) or (n, 3), got {pts.shape}")
    if pts.shape[0] == 0:
        # meshio writes an empty VTU that it (and VTK) cannot read back: refuse it
        raise ValueError("cannot write a VTU with no points")
    if not np.all(np.isfinite(pts)):
        raise ValueError("points contain non-finite values")
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(pts.shape[0])])
    return np.ascontiguousarray(pts)


def write_vtu(
    path: PathLike,
    points: ArrayLike,
    point_data: Mapping[str, ArrayLike] | None = None,
    *,
    binary: bool = True,
) -> Path:
    """Write a point cloud with point data to a VTU file, atomically.

    Parameters
    ----------
    path : target file (``.vtu``); parent directories are created.
    points : (n, 2) reference or current coordinates in cm (padded to z = 0).
    point_data : name -> array of shape (n,), (n, 2) or (n, 2, 2) (see module docs).
    binary : zlib-compressed binary (default) or ASCII (debugging only).

    Returns the path written.
    """
    import meshio

    pts = _prepare_points(points)
    n = pts.shape[0]
    data = prepare_point_data(n, point_data or {})
    cells = [("vertex", np.arange(n, dtype=np.int64).reshape(-1, 1))]
    mesh = meshio.Mesh(pts, cells, point_data=data)
    with _atomic_target(path, ".vtu") as tmp:
        if binary:
            meshio.write(tmp, mesh, file_format="vtu")
        else:
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                meshio.write(tmp, mesh, file_format="vtu", binary=False)
    return Path(path)


# ---------------------------------------------------------------------------------------
# PVD
# ---------------------------------------------------------------------------------------


def _pvd_text(entries: Sequence[Tuple[float, str]]) -> str:
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    coll = ET.SubElement(root, "Collection")
    for time, file in entries:
        time = float(time)
        if not math.isfinite(time):
            raise ValueError(f"non-finite PVD time {time!r}")
        file = Path(file).as_posix()
        if Path(file).is_absolute():
            raise ValueError(f"PVD entries must be relative paths, got {file!r}")
        ET.SubElement(coll, "DataSet", timestep=repr(time), group="", part="0", file=file)
    ET.indent(root, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def write_pvd(path: PathLike, entries: Sequence[Tuple[float, PathLike]]) -> Path:
    """Write a ParaView PVD collection listing (time, file) pairs, atomically.

    ``file`` paths must be relative to the PVD's directory (as ParaView resolves them);
    they are written with forward slashes. Times are written with full float precision.
    """
    text = _pvd_text([(t, os.fspath(f)) for t, f in entries])
    _atomic_write_text(path, text)
    return Path(path)


class SeriesWriter:
    """Numbered VTU snapshots plus a PVD collection kept current after every step.

    Files: ``directory/basename_00000.vtu``, ``..._00001.vtu``, ... and
    ``directory/basename.pvd``. The PVD is rewritten (atomically) after each snapshot, so
    an interrupted run leaves a valid collection of all completed snapshots.

    A new writer starts a new series: an existing PVD of the same name is replaced on the
    first write (old VTUs are overwritten as their numbers come up, never deleted).

    Example::

        with SeriesWriter("out", "beam") as sw:
            for t, state in run():
                sw.write(t, state.points, {"w": state.w, "u": state.u})
    """

    def __init__(self, directory: PathLike, basename: str, digits: int = 5) -> None:
        if not basename or os.sep in basename or (os.altsep and os.altsep in basename):
            raise ValueError(f"invalid basename {basename!r}")
        self.directory = Path(directory)
        self.basename = basename
        self.digits = digits
        self.entries: list[tuple[float, str]] = []

    @property
    def pvd_path(self) -> Path:
        return self.directory / f"{self.basename}.pvd"

    def write(
        self,
        time: float,
        points: ArrayLike,
        point_data: Mapping[str, ArrayLike] | None = None,
    ) -> Path:
        """Write the next snapshot at ``time`` and update the PVD; return the VTU path."""
        time = float(time)
        if not math.isfinite(time):
            raise ValueError(f"non-finite time {time!r}")
        name = f"{self.basename}_{len(self.entries):0{self.digits}d}.vtu"
        vtu = write_vtu(self.directory / name, points, point_data)
        self.entries.append((time, name))
        write_pvd(self.pvd_path, self.entries)
        return vtu

    def close(self) -> None:
        """Nothing to flush (the PVD is always current); kept for symmetry."""

    def __enter__(self) -> "SeriesWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ---------------------------------------------------------------------------------------
# tables
# ---------------------------------------------------------------------------------------


def _frame(columns: Mapping[str, ArrayLike]):
    import pandas as pd

    lengths = {}
    data = {}
    for name, col in columns.items():
        arr = np.asarray(col)
        if arr.ndim != 1:
            raise ValueError(f"column {name!r} must be one-dimensional, got shape {arr.shape}")
        lengths[name] = arr.shape[0]
        data[str(name)] = arr
    if len(set(lengths.values())) > 1:
        raise ValueError(f"columns have different lengths: {lengths}")
    return pd.DataFrame(data)


def _write_table(
    path: PathLike, columns: Mapping[str, ArrayLike], suffix: str, writer: Callable[[object, str], None]
) -> Path:
    df = _frame(columns)
    with _atomic_target(path, suffix) as tmp:
        writer(df, tmp)
    return Path(path)


def write_table_csv(path: PathLike, columns: Mapping[str, ArrayLike]) -> Path:
    """Write equal-length 1D columns to CSV (header row, no index), atomically.

    Floats are written with 17 significant digits (``%.17g``), enough to round-trip
    float64 exactly.
    """
    return _write_table(path, columns, ".csv", lambda df, tmp: df.to_csv(tmp, index=False, float_format="%.17g"))


def write_table_parquet(path: PathLike, columns: Mapping[str, ArrayLike]) -> Path:
    """Write equal-length 1D columns to Parquet (pyarrow engine, no index), atomically."""
    try:
        import pyarrow  # noqa: F401
    except ImportError as exc:  # pragma: no cover - pyarrow is a dependency
        raise ImportError("write_table_parquet needs pyarrow (pip install pyarrow)") from exc
    return _write_table(path, columns, ".parquet", lambda df, tmp: df.to_parquet(tmp, engine="pyarrow", index=False))
