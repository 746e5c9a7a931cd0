"""Transactional results store: one SQLite row per sample, WAL mode.

Decisions
---------
* SQLite in WAL mode: a single writer (the coordinating process) and any number of
  readers (``pericem study status`` while a study runs) without blocking each other.
  ``synchronous=FULL`` because commits happen once per finished *batch*, so the fsync is
  cheap relative to the runs, and a committed batch then survives even a power loss, not
  only a ``kill -9`` of the coordinator.
* Rows are created ``pending`` for the whole sample matrix when the study is created, so
  "exactly one result per sample" is enforced by the primary key, and resuming is a query
  for rows not ``done``.
* A result never overwrites a ``done`` row (``WHERE status != 'done'``): a duplicate
  delivery after a worker loss or a resume is a no-op, and the first committed result
  wins (all deliveries are identical anyway, since models are deterministic).
* Inputs and outputs are stored as JSON text.  Python's ``json`` writes floats with
  ``repr`` (shortest round-trip form) and reads them back exactly, so results stay bit
  identical through the store; NaN/inf are written as ``NaN``/``Infinity``.
* Only the coordinator writes; :meth:`ResultStore.open_readonly` is for inspection.
* :meth:`ResultStore.check` is what opening a study runs: SQLite's ``quick_check``
  (0.2-0.3 s on S2's 214 MB store of 393,216 rows with the file in the page cache, 1.9 s
  from a cold disk; 20 ms at 20,000 rows), the schema, the input names and the row
  count. The count uses the status index and the rowid bounds (milliseconds), not a
  scan. Only :meth:`create` writes the schema: opening an existing file never turns an
  empty or foreign file into an empty store.
"""

from __future__ import annotations

import json
import math
import os
import sqlite3
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Iterator, Sequence
from urllib.parse import quote

import numpy as np

if TYPE_CHECKING:  # pandas is imported lazily: workers import this module for SampleResult
    import pandas as pd

__all__ = [
    "STATUSES",
    "SampleResult",
    "StoreCounts",
    "ResultStore",
    "META_COLUMNS",
    "StoreError",
    "read_export",
]

STATUSES = ("pending", "done", "failed")
SCHEMA_VERSION = 1
META_COLUMNS = ("sample", "status", "error", "wall_s", "worker", "attempts", "finished_at")

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS samples (
    idx         INTEGER PRIMARY KEY,
    inputs      TEXT    NOT NULL,
    status      TEXT    NOT NULL DEFAULT 'pending'
                CHECK (status IN ('pending', 'done', 'failed')),
    outputs     TEXT,
    error       TEXT,
    wall_s      REAL,
    worker      TEXT,
    attempts    INTEGER NOT NULL DEFAULT 0,
    finished_at REAL
);
CREATE INDEX IF NOT EXISTS samples_status ON samples(status);
"""


SAMPLE_COLUMNS = ("idx", "inputs", "status", "outputs", "error", "wall_s", "worker", "attempts", "finished_at")
SQLITE_HEADER = b"SQLite format 3\x00"


class StoreError(RuntimeError):
    """The file is not a readable results store of the expected study (empty, truncated,
    corrupted, another schema or another study's); the message says which."""


@dataclass(frozen=True)
class SampleResult:
    """What a worker sends back for one sample."""

    idx: int
    status: str  # "done" or "failed"
    outputs: dict[str, Any] | None
    error: str | None
    wall_s: float
    worker: str

    def __post_init__(self) -> None:
        if self.status not in ("done", "failed"):
            raise ValueError(f"result status must be done or failed, not {self.status!r}")


@dataclass(frozen=True)
class StoreCounts:
    total: int
    pending: int
    done: int
    failed: int

    @property
    def finished(self) -> bool:
        return self.pending == 0 and self.failed == 0


def _dumps(obj: Any) -> str:
    return json.dumps(obj, allow_nan=True, separators=(",", ":"))


class ResultStore:
    """The ``results.sqlite`` of a study (use as a context manager to close it)."""

    def __init__(self, conn: sqlite3.Connection, path: Path, readonly: bool) -> None:
        self._conn = conn
        self.path = path
        self.readonly = readonly

    # -- opening -------------------------------------------------------------------------
    @classmethod
    def create(cls, path: str | os.PathLike[str], input_names: Sequence[str], matrix: np.ndarray) -> "ResultStore":
        """Create the store with one pending row per matrix row (one transaction)."""
        path = Path(path)
        if path.exists():
            raise FileExistsError(f"{path} already exists")
        store = cls.open(path, _create=True)
        with store.transaction() as cur:
            cur.execute("INSERT INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
            cur.execute("INSERT INTO meta VALUES ('input_names', ?)", (_dumps(list(input_names)),))
        store.add_samples(0, matrix, input_names)
        return store

    @classmethod
    def open(cls, path: str | os.PathLike[str], _create: bool = False) -> "ResultStore":
        """Open for writing (coordinator only)."""
        path = Path(path)
        if not _create and not path.exists():
            raise FileNotFoundError(f"no results store at {path}")
        conn = sqlite3.connect(path, isolation_level=None, timeout=30.0)
        conn.execute("PRAGMA journal_mode=WAL")
        conn.execute("PRAGMA synchronous=FULL")
        if _create:
            conn.executescript(_SCHEMA)
        return cls(conn, path, readonly=False)

    @classmethod
    def open_readonly(cls, path: str | os.PathLike[str]) -> "ResultStore":
        """Open for reading while a coordinator may be writing (WAL readers don't block).

        With no write-ahead log beside the file, or an empty one, every committed result
        is in the file itself, and it is opened ``immutable``: SQLite then creates no
        ``-wal``/``-shm`` files, so reading writes nothing into the study folder and
        works in a read-only one. Otherwise (a coordinator connected, or one killed with
        frames in its log) it is opened as a WAL reader, which sees those frames."""
        path = Path(path)
        if not path.exists():
            raise FileNotFoundError(f"no results store at {path}")
        wal = Path(f"{path}-wal")
        quiet = not wal.exists() or wal.stat().st_size == 0
        uri = f"file:{quote(str(path))}?mode=ro" + ("&immutable=1" if quiet else "")
        conn = sqlite3.connect(uri, uri=True, isolation_level=None, timeout=30.0)
        return cls(conn, path, readonly=True)

    def close(self) -> None:
        self._conn.close()

    def __enter__(self) -> "ResultStore":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @contextmanager
    def transaction(self) -> Iterator[sqlite3.Cursor]:
        """``BEGIN IMMEDIATE`` ... ``COMMIT`` (rolled back on any exception)."""
        if self.readonly:
            raise PermissionError("store opened read-only")
        cur = self._conn.cursor()
        cur.execute("BEGIN IMMEDIATE")
        try:
            yield cur
        except BaseException:
            cur.execute("ROLLBACK")
            raise
        else:
            cur.execute("COMMIT")

    # -- checking ------------------------------------------------------------------------
    @classmethod
    def check_file(cls, path: str | os.PathLike[str], input_names: Sequence[str], rows: Sequence[int]) -> None:
        """Raise ``StoreError`` unless ``path`` is a sound store with these input names
        and one of ``rows`` sample rows (``check``); the file is only read. SQLite's
        operational errors (cannot open, locked, I/O) pass through as they are: they
        say nothing about the file's contents."""
        path = Path(path)
        _check_header(path)
        try:
            with cls.open_readonly(path) as st:
                st.check(input_names, rows)
        except sqlite3.OperationalError:
            raise
        except sqlite3.DatabaseError as exc:
            raise StoreError(f"unreadable by SQLite ({exc})") from None

    def check(self, input_names: Sequence[str], rows: Sequence[int]) -> None:
        """Raise ``StoreError`` unless the store passes SQLite's ``quick_check``, has
        this schema and these input names, and holds the samples ``0 .. r - 1`` for one
        ``r`` of ``rows`` (the study's rows; a Sobol' study also accepts the rows of its
        next extension, which an interrupted ``extend`` leaves)."""
        self._check_integrity()
        self._check_schema()
        names = self.input_names()
        if names != list(input_names):
            raise StoreError(f"its inputs are {names}, the study's are {list(input_names)} (a store of another study)")
        self._check_rows(rows)

    def _check_integrity(self) -> None:
        """SQLite's ``quick_check``: every page and b-tree readable (not the index
        contents, which ``integrity_check`` would add at about 1.3 x the time)."""
        found = [r[0] for r in self._conn.execute("PRAGMA quick_check(3)")]
        if found != ["ok"]:
            detail = "; ".join(" ".join(str(f).split()) for f in found)[:300]
            raise StoreError(f"fails SQLite's quick_check (corrupted: {detail})")

    def _check_schema(self) -> None:
        tables = {r[0] for r in self._conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        if not tables:
            raise StoreError("holds no tables (an empty database, not a results store)")
        if not {"meta", "samples"} <= tables:
            raise StoreError(f"has tables {sorted(tables)}, not a results store's meta and samples")
        columns = {r[1] for r in self._conn.execute("PRAGMA table_info(samples)")}
        missing = [c for c in SAMPLE_COLUMNS if c not in columns]
        if missing:
            raise StoreError(f"its samples table lacks the columns {missing}")
        row = self._conn.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone()
        if row is None or row[0] != str(SCHEMA_VERSION):
            raise StoreError(
                f"schema version {None if row is None else row[0]!r}; this pericem reads version {SCHEMA_VERSION}"
            )

    def _check_rows(self, rows: Sequence[int]) -> None:
        """The sample rows are exactly 0 .. r - 1 with r in ``rows``: the count from the
        status index, the ends from the rowid b-tree (no table scan)."""
        n = self.n_samples()
        lo = self._conn.execute("SELECT MIN(idx) FROM samples").fetchone()[0]
        hi = self._conn.execute("SELECT MAX(idx) FROM samples").fetchone()[0]
        if n == 0:
            raise StoreError(f"holds no sample rows; the study has {rows[0]}")
        if lo != 0 or hi != n - 1:
            raise StoreError(f"its {n} sample rows are numbered {lo} .. {hi}, not 0 .. {n - 1} (rows are missing)")
        if n not in rows:
            raise StoreError(f"has {n} sample rows, the study has {rows[0]} (truncated, or the store of another study)")

    # -- writing -------------------------------------------------------------------------
    def add_samples(self, start: int, matrix: np.ndarray, input_names: Sequence[str]) -> int:
        """Add pending rows ``start, start+1, ...`` for ``matrix``; existing rows are kept.

        Idempotent (``INSERT OR IGNORE``), so an interrupted ``extend`` can simply be rerun.
        Returns the number of rows inserted.
        """
        names = list(input_names)
        rows = (
            (start + k, _dumps(dict(zip(names, map(float, row)))))
            for k, row in enumerate(np.asarray(matrix, dtype=np.float64))
        )
        with self.transaction() as cur:
            before = self._conn.total_changes
            cur.executemany("INSERT OR IGNORE INTO samples (idx, inputs) VALUES (?, ?)", rows)
            return self._conn.total_changes - before

    def record_batch(self, results: Iterable[SampleResult]) -> int:
        """Commit a finished batch in one transaction; returns rows actually updated."""
        now = time.time()
        params = [
            (
                r.status,
                None if r.outputs is None else _dumps(r.outputs),
                r.error,
                float(r.wall_s),
                r.worker,
                now,
                int(r.idx),
            )
            for r in results
        ]
        with self.transaction() as cur:
            before = self._conn.total_changes
            cur.executemany(
                "UPDATE samples SET status=?, outputs=?, error=?, wall_s=?, worker=?, "
                "attempts=attempts+1, finished_at=? WHERE idx=? AND status != 'done'",
                params,
            )
            return self._conn.total_changes - before

    def put_done(self, rows: Iterable[tuple[int, str, Any, str, int, Any]]) -> int:
        """Mark runs done elsewhere as done here, in one transaction: rows of
        ``(idx, outputs JSON text, wall_s, worker, attempts, finished_at)``. The outputs
        text is stored unchanged (the same bits), the attempts are added to this store's,
        and a row already done is left as it is. Returns the rows updated."""
        params = [(out, wall, worker, int(att), fin, int(idx)) for idx, out, wall, worker, att, fin in rows]
        with self.transaction() as cur:
            before = self._conn.total_changes
            cur.executemany(
                "UPDATE samples SET status='done', outputs=?, error=NULL, wall_s=?, "
                "worker=?, attempts=attempts+?, finished_at=? "
                "WHERE idx=? AND status != 'done'",
                params,
            )
            return self._conn.total_changes - before

    # -- reading -------------------------------------------------------------------------
    def input_names(self) -> list[str]:
        row = self._conn.execute("SELECT value FROM meta WHERE key='input_names'").fetchone()
        return json.loads(row[0]) if row else []

    def inputs_of(self, indices: Sequence[int]) -> dict[int, dict[str, float]]:
        """The stored inputs of the samples ``indices`` (those present), by index."""
        marks = ",".join("?" * len(indices))
        return {
            int(i): json.loads(text)
            for i, text in self._conn.execute(
                f"SELECT idx, inputs FROM samples WHERE idx IN ({marks})", [int(i) for i in indices]
            )
        }

    def n_samples(self) -> int:
        return int(self._conn.execute("SELECT COUNT(*) FROM samples").fetchone()[0])

    def counts(self, limit: int | None = None) -> StoreCounts:
        """Counts by status, over sample indices ``< limit`` when given."""
        where, args = ("WHERE idx < ?", (limit,)) if limit is not None else ("", ())
        got = dict.fromkeys(STATUSES, 0)
        for status, n in self._conn.execute(f"SELECT status, COUNT(*) FROM samples {where} GROUP BY status", args):
            got[status] = int(n)
        return StoreCounts(sum(got.values()), got["pending"], got["done"], got["failed"])

    def indices(self, statuses: Sequence[str], limit: int | None = None) -> list[int]:
        """Sample indices with one of ``statuses`` (ascending), below ``limit`` if given."""
        marks = ",".join("?" * len(statuses))
        sql = f"SELECT idx FROM samples WHERE status IN ({marks})"
        args: list[Any] = list(statuses)
        if limit is not None:
            sql += " AND idx < ?"
            args.append(limit)
        return [int(r[0]) for r in self._conn.execute(sql + " ORDER BY idx", args)]

    def latest_finish_times(self, k: int) -> list[float]:
        """The ``k`` latest ``finished_at`` of done or failed runs, oldest first."""
        rows = self._conn.execute(
            "SELECT finished_at FROM samples WHERE finished_at IS NOT NULL ORDER BY finished_at DESC LIMIT ?", (int(k),)
        ).fetchall()
        return [float(r[0]) for r in reversed(rows)]

    def errors(self, limit: int = 20) -> list[tuple[int, str]]:
        return [
            (int(i), str(e))
            for i, e in self._conn.execute(
                "SELECT idx, error FROM samples WHERE status='failed' ORDER BY idx LIMIT ?",
                (limit,),
            )
        ]

    def raw_rows(self, limit: int | None = None) -> list[tuple[Any, ...]]:
        sql = "SELECT idx, status, error, wall_s, worker, attempts, finished_at, inputs, outputs FROM samples"
        args: tuple[Any, ...] = ()
        if limit is not None:
            sql += " WHERE idx < ?"
            args = (limit,)
        return self._conn.execute(sql + " ORDER BY idx", args).fetchall()

    def to_dataframe(self, limit: int | None = None) -> "pd.DataFrame":
        """All samples as a DataFrame: meta columns, then inputs, then outputs.

        Output columns are the union of output keys over done rows (missing -> NA).
        Raises ``ValueError`` if an output name collides with an input or meta column.
        """
        import pandas as pd

        rows = self.raw_rows(limit)
        names = self.input_names()
        meta = {c: [] for c in META_COLUMNS}
        inputs = {n: [] for n in names}
        outs: list[dict[str, Any]] = []
        for idx, status, error, wall_s, worker, attempts, fin, inp, out in rows:
            for c, v in zip(META_COLUMNS, (idx, status, error, wall_s, worker, attempts, fin)):
                meta[c].append(v)
            d = json.loads(inp)
            for n in names:
                inputs[n].append(d[n])
            outs.append(json.loads(out) if out else {})
        out_names: list[str] = []
        for o in outs:
            for k in o:
                if k not in out_names:
                    out_names.append(k)
        clash = set(out_names) & (set(names) | set(META_COLUMNS))
        if clash:
            raise ValueError(f"output names {sorted(clash)} collide with input/meta columns")
        frame: dict[str, Any] = {}
        frame["sample"] = np.asarray(meta["sample"], dtype=np.int64)
        frame["status"] = pd.Series(meta["status"], dtype=object)
        frame["error"] = pd.Series(meta["error"], dtype=object)
        frame["wall_s"] = np.asarray([math.nan if v is None else v for v in meta["wall_s"]], dtype=float)
        frame["worker"] = pd.Series(meta["worker"], dtype=object)
        frame["attempts"] = np.asarray(meta["attempts"], dtype=np.int64)
        frame["finished_at"] = np.asarray([math.nan if v is None else v for v in meta["finished_at"]], dtype=float)
        for n in names:
            frame[n] = np.asarray(inputs[n], dtype=np.float64)
        for k in out_names:
            frame[k] = _output_column([o.get(k) for o in outs])
        return pd.DataFrame(frame)

    def export(self, out: str | os.PathLike[str], fmt: str, provenance: dict | None = None) -> Path:
        """Write the table to Parquet or CSV atomically (temp file, then rename). A
        `provenance` record (`pericem.provenance.study_output_record`) goes into a
        Parquet file's schema metadata and, for either format, into
        ``OUT.provenance.json`` beside it (`pericem.provenance.write_sidecar`)."""
        from .. import provenance as _provenance

        out = Path(out)
        if fmt not in ("parquet", "csv"):
            raise ValueError(f"format: must be parquet or csv (got {fmt!r})")
        df = self.to_dataframe()
        tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}")
        try:
            if fmt == "parquet" and provenance is not None:
                _provenance.write_parquet(df, tmp, provenance)
            elif fmt == "parquet":
                df.to_parquet(tmp, engine="pyarrow", index=False)
            else:
                df.to_csv(tmp, index=False)
            os.replace(tmp, out)
        finally:
            if tmp.exists():
                tmp.unlink()
        if provenance is not None:
            _provenance.write_sidecar(out, provenance)
        return out


def _check_header(path: Path) -> None:
    """``StoreError`` for a file that is empty or does not start as an SQLite database
    (SQLite itself would open an empty file as a new, empty database)."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(len(SQLITE_HEADER))
    except FileNotFoundError:
        raise StoreError("missing") from None
    if not head:
        raise StoreError("empty (0 bytes)")
    if head != SQLITE_HEADER:
        raise StoreError("not an SQLite database (it does not begin with SQLite's header)")


def _output_column(values: list[Any]) -> "pd.Series":
    """A typed column: float64 when every present value is a number, else object.

    Booleans stay booleans (``bool`` is a subclass of ``int`` in Python, so it is checked
    first); missing values of a float column become NaN.
    """
    import pandas as pd

    present = [v for v in values if v is not None]
    if present and all(isinstance(v, bool) for v in present):
        if len(present) == len(values):
            return pd.Series(values, dtype=bool)
        return pd.Series(values, dtype="boolean")
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        return pd.Series([math.nan if v is None else float(v) for v in values], dtype=np.float64)
    return pd.Series(values, dtype=object)


def read_export(path: str | os.PathLike[str]) -> "pd.DataFrame":
    """Load a Parquet or CSV export back (CSV floats parsed with round-trip precision).

    pandas writes floats with ``repr`` (round-trip); pandas < 3 must be told to parse them
    with ``float_precision="round_trip"``, pandas 3 does so by default and deprecates it.
    """
    import pandas as pd

    path = Path(path)
    if path.suffix == ".parquet":
        return pd.read_parquet(path)
    if int(pd.__version__.split(".")[0]) >= 3:
        return pd.read_csv(path)  # pandas 3 parses round-trip by default (option deprecated)
    return pd.read_csv(path, float_precision="round_trip")


def to_xarray(df: "pd.DataFrame", input_names: Sequence[str] | None = None) -> Any:
    """A results table (``Study.dataframe()``, ``ResultStore.to_dataframe()`` or
    ``read_export``) as an ``xarray.Dataset`` on the ``sample`` dimension.

    Inputs and outputs become data variables; with ``input_names`` the inputs are also
    listed in the dataset's ``inputs`` attribute, so a user can tell them apart
    (``ds[ds.attrs["inputs"]]``). Object columns (criterion, error) stay object arrays.
    """
    import xarray as xr

    if "sample" not in df.columns:
        raise ValueError("results table: needs a 'sample' column")
    ds = xr.Dataset.from_dataframe(df.set_index("sample"))
    if input_names is not None:
        missing = [n for n in input_names if n not in ds]
        if missing:
            raise ValueError(f"results table: inputs {missing} are not columns")
        ds.attrs["inputs"] = list(input_names)
    return ds
