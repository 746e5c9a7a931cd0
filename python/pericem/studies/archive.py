"""An append-only archive of a study's finished runs, for version control and transfer.

A study's store of record is ``results.sqlite``. A database file is a poor thing to keep
in git: every commit of it adds a whole new compressed copy (6.5 MB at 62,000 rows of
S2, ~40 MB at N = 16,384), although finished rows never change. The archive keeps the
same results as immutable chunks::

    DIR/archive/manifest.json        chunk list: file, rows, first and last index, sha256
    DIR/archive/chunk-00000.jsonl.gz the done rows not in an earlier chunk, by index

``pericem study archive DIR`` appends one chunk with the rows done since the last one
(nothing when there are none), so git stores each result once. ``pericem study restore
DIR`` rebuilds ``results.sqlite`` from the definition, the sample matrix (regenerated
from the definition's sampler and seed when ``samples.npy`` is absent) and the archive
(or fills an existing store's missing rows), and is the first step on a fresh clone.

Decisions
---------
* Only ``done`` rows are archived. A done row is final (the store never overwrites it);
  a failed row may still be retried and become done, so it stays in the store until it
  is done. A study's failures are therefore not in its archive: ``status`` reports them.
* A line is ``[idx, wall_s, worker, attempts, finished_at, outputs]`` with ``outputs``
  the store's JSON text unchanged, so restored results are the same bits.
* A chunk's bytes depend only on its rows (gzip with no name and mtime 0), and chunks are
  written to a temporary name, flushed and renamed before the manifest that lists them,
  so an interrupted ``archive`` leaves at most an unlisted file that the next run
  replaces.
* ``restore`` checks every listed chunk's sha256 first and refuses (naming the file) on
  a mismatch or a missing chunk. Rows go in under the coordinator lock in one
  transaction (``ResultStore.put_done``, as ``merge``: archived attempts are added to
  the store's); a row done in both with other outputs is refused with nothing written
  (the runs are deterministic, so a difference means another code or machine).
* Reading the store for ``archive`` is a WAL reader, so a running study need not stop.
  Two ``archive`` calls at once would both write the next chunk: the archive has its own
  lock (``archive/.lock``, flock), and the second call is refused.
"""

from __future__ import annotations

import fcntl
import gzip
import hashlib
import io
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .store import ResultStore
from .study import ARCHIVE_DIR, RESULTS_FILE, Study, StudyBusyError, StudyError

__all__ = [
    "ARCHIVE_DIR",
    "ArchiveError",
    "ArchiveSummary",
    "RestoreSummary",
    "archive_study",
    "restore_study",
    "archived_rows",
]

MANIFEST_FILE = "manifest.json"
LOCK_FILE = ".lock"
FORMAT_VERSION = 1


class ArchiveError(StudyError):
    """The archive is damaged or disagrees with the study (the message names the file)."""


@dataclass(frozen=True)
class ArchiveSummary:
    """What one ``archive`` call did: the chunk written (None if nothing was new), its
    rows, and the rows archived in all."""

    chunk: str | None
    rows: int
    total_rows: int


@dataclass(frozen=True)
class RestoreSummary:
    """Rows of the archive: taken into the store, already there with the same outputs;
    and whether the store was created."""

    restored: int
    identical: int
    created: bool


def _dir(study: Study) -> Path:
    return study.path / ARCHIVE_DIR


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _read_manifest(study: Study) -> dict[str, Any]:
    path = _dir(study) / MANIFEST_FILE
    if not path.is_file():
        return {"format_version": FORMAT_VERSION, "chunks": []}
    with open(path) as fh:
        manifest = json.load(fh)
    if manifest.get("format_version") != FORMAT_VERSION:
        raise ArchiveError(f"{path}: format_version {manifest.get('format_version')!r} is not {FORMAT_VERSION}")
    return manifest


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _chunk_bytes(rows: list[tuple[Any, ...]]) -> bytes:
    text = "".join(json.dumps(r, allow_nan=True, separators=(",", ":")) + "\n" for r in rows)
    buf = io.BytesIO()
    # no file name and mtime 0: the bytes depend only on the rows
    with gzip.GzipFile(filename="", mode="wb", fileobj=buf, mtime=0, compresslevel=9) as gz:
        gz.write(text.encode())
    return buf.getvalue()


def _load_chunk(path: Path) -> list[list[Any]]:
    with gzip.open(path, "rt") as fh:
        return [json.loads(line) for line in fh]


def _verified_chunks(study: Study) -> list[tuple[Path, dict[str, Any]]]:
    """The manifest's chunks in order, each checked against its sha256 and row count."""
    out = []
    for entry in _read_manifest(study)["chunks"]:
        path = _dir(study) / entry["file"]
        if not path.is_file():
            raise ArchiveError(f"{path}: listed in {MANIFEST_FILE} but missing")
        if _sha256(path) != entry["sha256"]:
            raise ArchiveError(f"{path}: sha256 differs from {MANIFEST_FILE} (damaged or edited); nothing was restored")
        out.append((path, entry))
    return out


def archived_rows(study: Study) -> dict[int, list[Any]]:
    """Every archived row by sample index (chunks verified first)."""
    rows: dict[int, list[Any]] = {}
    for path, entry in _verified_chunks(study):
        chunk = _load_chunk(path)
        if len(chunk) != entry["rows"]:
            raise ArchiveError(f"{path}: {len(chunk)} rows, {MANIFEST_FILE} says {entry['rows']}")
        for r in chunk:
            if int(r[0]) in rows:
                raise ArchiveError(f"{path}: sample {r[0]} is also in an earlier chunk")
            rows[int(r[0])] = r
    return rows


def archive_study(study: Study) -> ArchiveSummary:
    """Append the rows done since the last archive as one new chunk (under the
    archive's own lock, not the coordinator's, so it runs beside a running study)."""
    _dir(study).mkdir(exist_ok=True)
    fd = os.open(_dir(study) / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise StudyBusyError(f"{_dir(study)} is being written by another archive") from None
        return _archive_locked(study)
    finally:
        os.close(fd)


def _archive_locked(study: Study) -> ArchiveSummary:
    have = archived_rows(study)
    with study.store_readonly() as st:
        # raw row: idx, status, error, wall_s, worker, attempts, finished_at, inputs, outputs
        new = [
            (int(r[0]), r[3], r[4], int(r[5]), r[6], r[8])
            for r in st.raw_rows(limit=study.definition.n_rows)
            if r[1] == "done" and int(r[0]) not in have
        ]
    if not new:
        return ArchiveSummary(None, 0, len(have))
    d = _dir(study)
    manifest = _read_manifest(study)
    name = f"chunk-{len(manifest['chunks']):05d}.jsonl.gz"
    data = _chunk_bytes(new)
    _write_atomic(d / name, data)
    manifest["chunks"].append(
        {
            "file": name,
            "rows": len(new),
            "first": new[0][0],
            "last": new[-1][0],
            "sha256": hashlib.sha256(data).hexdigest(),
        }
    )
    _write_atomic(d / MANIFEST_FILE, (json.dumps(manifest, indent=1) + "\n").encode())
    return ArchiveSummary(name, len(new), len(have) + len(new))


def _create_store(study: Study) -> None:
    """An all-pending store for the study's sample matrix, written under a temporary
    name and renamed, so a failed restore leaves no partial store."""
    tmp = study.path / f".{RESULTS_FILE}.restoring-{os.getpid()}"
    leftovers = (tmp, Path(f"{tmp}-wal"), Path(f"{tmp}-shm"))

    def clean() -> None:
        for p in leftovers:
            p.unlink(missing_ok=True)

    clean()
    try:
        # closing the last connection checkpoints the WAL into the file
        with ResultStore.create(tmp, study.inputs.names, study.samples()):
            pass
        os.replace(tmp, study.results_path)
    finally:
        clean()


def restore_study(study: Study, *, dry_run: bool = False) -> RestoreSummary:
    """Put every archived row into the study's store (creating the store if absent)."""
    rows = archived_rows(study)
    n = study.definition.n_rows
    beyond = [i for i in rows if i >= n]
    if beyond:
        raise ArchiveError(
            f"{_dir(study)}: sample {min(beyond)} is beyond the study's "
            f"{n} rows (an archive of an extended copy? extend first)"
        )
    created = not study.results_path.exists()
    if created and dry_run:
        return RestoreSummary(len(rows), 0, True)
    with study.coordinator_lock():
        if created:
            _create_store(study)
        with study.store() as st:
            mine = {int(r[0]): r for r in st.raw_rows(limit=n)}
            take, identical, conflicts = [], 0, []
            for idx, r in sorted(rows.items()):
                here = mine.get(idx)
                if here is None:
                    raise ArchiveError(f"sample {idx} is archived but not in {study.results_path}")
                if here[1] == "done":
                    if here[8] == r[5]:
                        identical += 1
                    else:
                        conflicts.append(idx)
                    continue
                take.append(r)
            if conflicts:
                raise ArchiveError(
                    f"{len(conflicts)} sample(s) done in the store have other "
                    f"outputs than the archive (first: {conflicts[:5]}); the "
                    f"runs are deterministic, so the code or the machine "
                    f"differs; nothing was restored"
                )
            if take and not dry_run:
                # archived line: idx, wall_s, worker, attempts, finished_at, outputs
                st.put_done((r[0], r[5], r[1], r[2], r[3], r[4]) for r in take)
    return RestoreSummary(len(take), identical, created)
