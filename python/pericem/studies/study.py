"""A study is a directory: definition, sample matrix, results store.

Layout::

    DIR/study.json      definition: model + options (deck), inputs, sampler, seed, n,
                        number of rows, code and library versions, creation time
    DIR/samples.npy     the full float64 sample matrix, written before any run; it can
                        be deleted (and is not kept in git): ``samples()`` regenerates
                        it from sampler, n and seed and checks it against the
                        definition's ``samples_sha256``
    DIR/results.sqlite  the results store (see store.py), WAL mode
    DIR/.lock           flock held by the coordinator while it runs the study

Decisions
---------
* JSON, not TOML, for the definition: the standard library reads and writes it (TOML
  writing would need an extra package) and it round-trips floats exactly.
* Creation is all-or-nothing: everything is written into a hidden sibling directory
  which is renamed onto ``DIR`` at the end, so a failed or interrupted ``create`` leaves
  no partial study behind.
* The definition's ``n_rows`` is the source of truth for how many samples belong to the
  study.  ``extend`` (Sobol' only, doubles N) writes, in order: the new ``samples.npy``
  (whose first rows are the old ones, bit for bit), the new pending rows in the store
  (idempotent), and last the definition.  Interrupted anywhere, the study is still the old
  one and ``extend`` can be rerun.
* The sample matrix is a pure function of (inputs, sampler, n, seed, SALib/scipy
  version), so the definition records its SHA-256 (``samples_sha256``, of the float64
  bytes of the first ``n_rows`` rows, C order) and the file itself is a cache. At
  N = 8,192 the S2 matrix is 17 MB, and git would keep a new copy at each doubling.
  A regenerated matrix that does not match the hash is refused with both library
  versions named (the runs already done belong to the recorded design, not to a new
  one), and a definition without a hash needs the file.
* A study may be run by one coordinator at a time (``flock`` on ``.lock``, released by
  the kernel even on ``kill -9``).
* Opening a study checks its store (``check_store``): SQLite's quick_check, the schema,
  the input names, one row per sample of the definition, and three stored rows against
  ``samples.npy`` where it exists. An empty, truncated, corrupted or foreign store is
  ``StoreDamagedError``, whose message names the command that rebuilds it (``pericem
  study restore DIR``: the damaged file is kept beside the new store). The matrix's
  SHA-256 is checked where the whole matrix is read (``samples``), not on every open:
  S2's is 34 MB. The check costs about 0.3 s on S2's 393,216-row store in the page
  cache (store.py).
"""

from __future__ import annotations

import fcntl
import hashlib
import importlib.metadata
import json
import os
import platform
import shutil
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, Mapping

import numpy as np

from .. import output_directory
from .inputs import InputTable
from .models import ModelSpec, get_model
from .samplers import (
    extend_sobol_design,
    make_design,
    sobol_base_size,
    sobol_rows,
)
from .store import ResultStore, StoreCounts, StoreError

__all__ = [
    "DEFINITION_FILE",
    "SAMPLES_FILE",
    "RESULTS_FILE",
    "StudyDefinition",
    "Study",
    "StudyError",
    "StudyBusyError",
    "StoreDamagedError",
    "code_version",
]

DEFINITION_FILE = "study.json"
SAMPLES_FILE = "samples.npy"
RESULTS_FILE = "results.sqlite"
#: the folder of a study's archive (archive.py), named here so the store's rebuild hint
#: can look for it without importing the archive, which imports this module
ARCHIVE_DIR = "archive"
LOCK_FILE = ".lock"
FORMAT_VERSION = 1


class StudyError(RuntimeError):
    """A study directory is missing, inconsistent, or the operation does not apply."""


class StudyBusyError(StudyError):
    """Another coordinator is running this study."""


class StoreDamagedError(StudyError):
    """The study's results store (or its sample matrix) is empty, truncated, corrupted
    or another study's; the message names the file and the command that rebuilds it,
    ``problem`` says only what is wrong."""

    def __init__(self, message: str, problem: str | None = None) -> None:
        super().__init__(message)
        self.problem = problem or message


def _version_of(dist: str) -> str | None:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return None


def code_version() -> dict[str, Any]:
    """Versions that determine the results: pericem's code identity (version, git commit,
    git_dirty, build id of the compiled core: `pericem.provenance.code_identity`) and
    the libraries."""
    from ..provenance import code_identity

    return {
        **code_identity(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": _version_of("scipy"),
        "SALib": _version_of("SALib"),
        "dask": _version_of("dask"),
        "distributed": _version_of("distributed"),
    }


@dataclass(frozen=True)
class StudyDefinition:
    """Everything needed to regenerate the sample matrix and rerun every sample."""

    model: str
    options: dict[str, Any]
    inputs: InputTable
    sampler: str
    n: int  # Sobol' base size, LHS size, or 2d+1 for OAT
    seed: int | None
    n_rows: int
    code: dict[str, Any] = field(default_factory=dict)
    created: float = 0.0
    history: tuple[dict[str, Any], ...] = ()
    samples_sha256: str | None = None
    #: what ``options`` make of the run, for the record only (never read back into a
    #: run): the code, every effective option, coefficients, lattice and units
    #: (`pericem.provenance.study_record`); empty for a study made before it existed
    provenance: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        out = {
            "format_version": FORMAT_VERSION,
            "model": self.model,
            "options": self.options,
            "inputs": self.inputs.to_list(),
            "sampler": self.sampler,
            "n": self.n,
            "seed": self.seed,
            "n_rows": self.n_rows,
            "code": self.code,
            "created": self.created,
            "history": list(self.history),
        }
        if self.samples_sha256 is not None:
            out["samples_sha256"] = self.samples_sha256
        if self.provenance:
            out["provenance"] = self.provenance
        return out

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> "StudyDefinition":
        if data.get("format_version") != FORMAT_VERSION:
            raise StudyError(f"unsupported study format {data.get('format_version')!r}")
        return cls(
            model=str(data["model"]),
            options=dict(data["options"]),
            inputs=InputTable.from_list(data["inputs"]),
            sampler=str(data["sampler"]),
            n=int(data["n"]),
            seed=None if data["seed"] is None else int(data["seed"]),
            n_rows=int(data["n_rows"]),
            code=dict(data.get("code", {})),
            created=float(data.get("created", 0.0)),
            history=tuple(data.get("history", ())),
            samples_sha256=data.get("samples_sha256"),
            provenance=dict(data.get("provenance", {})),
        )

    @property
    def model_spec(self) -> ModelSpec:
        return get_model(self.model)

    @property
    def t_max(self) -> float:
        """Censoring time of the model (years), from the options or the model default."""
        spec = self.model_spec.option("t_max")
        default = spec.default if spec is not None else 10.0
        return float(self.options.get("t_max", default))


def _provenance(model: str, options: Mapping[str, Any]) -> dict[str, Any]:
    """The definition's provenance block (`pericem.provenance.study_record`)."""
    from ..provenance import study_record

    return study_record(model, options)


def _write_json_atomic(path: Path, data: Mapping[str, Any]) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "w") as fh:
        json.dump(data, fh, indent=2, sort_keys=False)
        fh.write("\n")
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _write_npy_atomic(path: Path, matrix: np.ndarray) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}.npy")
    with open(tmp, "wb") as fh:
        np.save(fh, np.ascontiguousarray(matrix, dtype=np.float64))
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def samples_sha256(matrix: np.ndarray) -> str:
    """SHA-256 of a sample matrix's float64 bytes in C order (the definition's pin)."""
    return hashlib.sha256(np.ascontiguousarray(matrix, dtype=np.float64).tobytes()).hexdigest()


def _read_definition(path: Path) -> StudyDefinition:
    """The definition in ``path/study.json``; ``StudyError`` naming the file when it is
    missing, not JSON (or not text), or not a study definition."""
    deffile = path / DEFINITION_FILE
    if not deffile.is_file():
        what = "a folder" if path.is_dir() else ("a file" if path.exists() else "missing")
        raise StudyError(f"{path} is not a study directory ({what}, no {DEFINITION_FILE})")
    try:
        with open(deffile, encoding="utf-8") as fh:
            data = json.load(fh)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise StudyError(
            f"{deffile} is not valid JSON ({exc}): damaged; restore it from where the study came from (git, a copy)"
        ) from None
    try:
        return StudyDefinition.from_json(data)
    except StudyError as exc:
        raise StudyError(f"{deffile}: {exc}") from None
    except (AttributeError, KeyError, TypeError, ValueError) as exc:
        raise StudyError(
            f"{deffile} is not a study definition ({type(exc).__name__}: "
            f"{exc}); restore it from where the study came from"
        ) from None


@dataclass
class Study:
    """Handle on a study directory (cheap to open; the store is opened on demand)."""

    path: Path
    definition: StudyDefinition

    # -- lifecycle -----------------------------------------------------------------------
    @classmethod
    def create(
        cls,
        path: str | os.PathLike[str],
        *,
        model: str,
        sampler: str,
        n: int | None = None,
        seed: int | None = 0,
        options: Mapping[str, Any] | None = None,
    ) -> "Study":
        """Validate, build the full sample matrix, and write the study atomically.

        Raises ``ValueError`` (bad argument, message names the field) or ``StudyError``
        (directory exists) before anything is written. The study is written into a
        hidden sibling ``.NAME.creating-<pid>-*`` (marked as pericem's until it is
        complete) and renamed into place; such siblings left by a killed ``create``
        whose process is gone are removed first (``output_directory.remove_stale``).
        """
        path = Path(path)
        if path.exists():
            raise StudyError(f"{path} already exists; choose a new directory")
        spec = get_model(model)
        opts = spec.validate_options(dict(options or {}))
        table = spec.inputs
        design = make_design(sampler, table, n, None if sampler == "oat" else seed)
        definition = StudyDefinition(
            model=model,
            options=opts,
            inputs=table,
            sampler=sampler,
            n=design.n,
            seed=design.seed,
            n_rows=design.n_rows,
            code=code_version(),
            created=time.time(),
            samples_sha256=samples_sha256(design.matrix),
            provenance=_provenance(model, opts),
        )
        path.parent.mkdir(parents=True, exist_ok=True)
        creating = f".{path.name}.creating-"
        output_directory.remove_stale(path.parent, creating)
        tmpdir = output_directory.make_temporary(path.parent, creating, "pericem study create")
        try:
            _write_npy_atomic(tmpdir / SAMPLES_FILE, design.matrix)
            with ResultStore.create(tmpdir / RESULTS_FILE, table.names, design.matrix):
                pass
            _write_json_atomic(tmpdir / DEFINITION_FILE, definition.to_json())
            (tmpdir / output_directory.MARKER).unlink()  # it marks the unfinished study only
            os.rename(tmpdir, path)
        except BaseException:
            shutil.rmtree(tmpdir, ignore_errors=True)
            raise
        return cls(path, definition)

    @classmethod
    def open(cls, path: str | os.PathLike[str], *, check_store: bool = True) -> "Study":
        """The study at ``path``: its definition read and, when ``results.sqlite`` exists
        and ``check_store``, the store checked against it (``check_store``; a study
        without a store yet, e.g. a fresh clone before ``restore``, opens unchecked).
        ``StudyError`` names the file for a missing or unreadable definition."""
        path = Path(path)
        study = cls(path, _read_definition(path))
        if check_store and study.results_path.exists():
            study.check_store()
        return study

    def check_store(self) -> None:
        """``StoreDamagedError`` unless ``results.sqlite`` is a sound store of this
        study: SQLite's quick_check, the schema, the input names, one row per sample of
        the definition (``ResultStore.check``), and, where ``samples.npy`` exists, its
        shape and the inputs of three stored rows against it. The file's SHA-256 against
        the definition is checked where the whole matrix is read (``samples``), so an
        open never hashes or regenerates a large design."""
        d = self.definition
        rows = [d.n_rows]
        if d.sampler == "sobol":  # an interrupted extend leaves the next size's rows
            rows.append(sobol_rows(2 * d.n, len(self.inputs)))
        try:
            ResultStore.check_file(self.results_path, self.inputs.names, rows)
        except StoreError as exc:
            raise StoreDamagedError(f"{self.results_path}: {exc}; {self.rebuild_hint()}", str(exc)) from None
        self._spot_check_samples()

    def rebuild_hint(self) -> str:
        """How to rebuild a damaged store: ``restore`` keeps the damaged file beside the
        new one and fills the new one from the archive, if there is one."""
        cmd = f"`pericem study restore {self.path}`"
        if (self.path / ARCHIVE_DIR).is_dir():
            return (
                f"rebuild it from the archive ({ARCHIVE_DIR}/) with {cmd} (it keeps the "
                f"damaged file as {RESULTS_FILE}.damaged-*)"
            )
        return (
            f"{cmd} makes a new store with every sample pending (there is no "
            f"{ARCHIVE_DIR}/ to fill it from, so `study run` reruns them; the damaged "
            f"file is kept as {RESULTS_FILE}.damaged-*)"
        )

    def _spot_check_samples(self) -> None:
        """The first, middle and last stored rows' inputs against ``samples.npy``
        (memory-mapped: a few pages read), so a store of another design is caught on
        open; nothing when the file is absent. A matrix that cannot be read, has the
        wrong shape or (on a mismatch) fails its hash is the matrix's fault
        (``StudyError``: delete it to regenerate it); otherwise the store's
        (``StoreDamagedError``)."""
        f = self.path / SAMPLES_FILE
        if not f.is_file():
            return
        d = self.definition
        regenerate = f"delete it to regenerate it from {DEFINITION_FILE}"
        try:
            m = np.load(f, mmap_mode="r")
        except (OSError, ValueError) as exc:
            raise StudyError(f"{f}: unreadable ({exc}); {regenerate}") from None
        if m.ndim != 2 or m.shape[0] < d.n_rows or m.shape[1] != len(self.inputs):
            raise StudyError(
                f"{f} has shape {m.shape}, the definition needs ({d.n_rows}, {len(self.inputs)}); {regenerate}"
            )
        picks = sorted({0, d.n_rows // 2, d.n_rows - 1})
        with self.store_readonly() as st:
            stored = st.inputs_of(picks)
        for i in picks:
            row = stored.get(i, {})
            if [row.get(n) for n in self.inputs.names] != [float(v) for v in m[i]]:
                self.samples()  # the matrix's own hash: StudyError if it is the wrong one
                problem = (
                    f"the inputs of sample {i} differ from the study's design (a store of another study or design)"
                )
                raise StoreDamagedError(f"{self.results_path}: {problem}; {self.rebuild_hint()}", problem)

    # -- parts ---------------------------------------------------------------------------
    @property
    def inputs(self) -> InputTable:
        return self.definition.inputs

    @property
    def results_path(self) -> Path:
        return self.path / RESULTS_FILE

    def samples(self) -> np.ndarray:
        """The study's sample matrix (``n_rows`` rows; a longer file after an interrupted
        extend is cut to the definition). A missing file is regenerated from the
        definition and checked against its ``samples_sha256`` (module doc)."""
        d = self.definition
        f = self.path / SAMPLES_FILE
        if not f.is_file():
            return self._regenerate_samples()
        m = np.load(f, mmap_mode=None)
        if m.shape[0] < d.n_rows or m.shape[1] != len(self.inputs):
            raise StudyError(f"{SAMPLES_FILE} has shape {m.shape}, definition needs ({d.n_rows}, {len(self.inputs)})")
        m = m[: d.n_rows]
        if d.samples_sha256 is not None and samples_sha256(m) != d.samples_sha256:
            raise StudyError(
                f"{f}: its first {d.n_rows} rows do not match the definition's "
                f"samples_sha256 (damaged or from another study); delete it "
                f"to regenerate it from the definition"
            )
        return m

    def _regenerate_samples(self) -> np.ndarray:
        d = self.definition
        f = self.path / SAMPLES_FILE
        if d.samples_sha256 is None:
            raise StudyError(
                f"{f} is missing and {DEFINITION_FILE} records no "
                f"samples_sha256 to check a regenerated design against; "
                f"restore the file"
            )
        design = make_design(
            d.sampler, self.inputs, None if d.sampler == "oat" else d.n, None if d.sampler == "oat" else d.seed
        )
        m = design.matrix[: d.n_rows]
        if m.shape[0] != d.n_rows or samples_sha256(m) != d.samples_sha256:
            now = code_version()
            libs = ", ".join(f"{k} {d.code.get(k)} -> {now.get(k)}" for k in ("SALib", "scipy", "numpy"))
            raise StudyError(
                f"{f} is missing and the design regenerated from the definition "
                f"({d.sampler}, n = {d.n}, seed = {d.seed}) does not match its "
                f"samples_sha256 ({libs}); the finished runs belong to the "
                f"recorded design: restore {SAMPLES_FILE} from where it was made"
            )
        _write_npy_atomic(f, m)
        return m

    def store(self) -> ResultStore:
        """The results store opened for writing (coordinator only)."""
        return ResultStore.open(self.results_path)

    def store_readonly(self) -> ResultStore:
        return ResultStore.open_readonly(self.results_path)

    @contextmanager
    def coordinator_lock(self) -> Iterator[None]:
        """Exclusive right to write the store; ``StudyBusyError`` if already held."""
        fd = os.open(self.path / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise StudyBusyError(f"{self.path} is being run by another coordinator") from None
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
            yield
        finally:
            os.close(fd)

    # -- queries -------------------------------------------------------------------------
    def counts(self) -> StoreCounts:
        with self.store_readonly() as st:
            return st.counts(limit=self.definition.n_rows)

    def status(self, recent_runs: int = 2000) -> dict[str, Any]:
        """A JSON-able summary: definition essentials, counts, first errors, and the rate
        of the latest ``recent_runs`` finished runs with the time the pending ones would
        take at it (``recent``; None before two runs have finished). The rate is what
        the store's timestamps say, pauses included: read it with ``last_finished``."""
        d = self.definition
        with self.store_readonly() as st:
            c = st.counts(limit=d.n_rows)
            errors = st.errors(limit=5)
            times = st.latest_finish_times(recent_runs)
        recent = None
        if len(times) >= 2 and times[-1] > times[0]:
            rate = (len(times) - 1) / (times[-1] - times[0])
            recent = {
                "runs": len(times),
                "first_finished": times[0],
                "last_finished": times[-1],
                "runs_per_s": rate,
                "pending_s_at_rate": c.pending / rate,
            }
        return {
            "path": str(self.path),
            "model": d.model,
            "sampler": d.sampler,
            "n": d.n,
            "seed": d.seed,
            "rows": d.n_rows,
            "done": c.done,
            "failed": c.failed,
            "pending": c.pending,
            "complete": c.finished,
            "first_errors": [{"sample": i, "error": e.strip().splitlines()[-1]} for i, e in errors],
            "recent": recent,
        }

    def dataframe(self):  # -> pandas.DataFrame
        """All samples of the study (inputs, outputs, status, ...) as a DataFrame."""
        with self.store_readonly() as st:
            return st.to_dataframe(limit=self.definition.n_rows)

    def dataset(self):  # -> xarray.Dataset
        """All samples as an ``xarray.Dataset`` on the ``sample`` dimension, with the
        input names in ``attrs["inputs"]`` (``store.to_xarray``)."""
        from .store import to_xarray

        return to_xarray(self.dataframe(), list(self.inputs.names))

    # -- extension -----------------------------------------------------------------------
    def extend(self) -> "Study":
        """Double the Sobol' base size, reusing every existing sample (see module doc)."""
        d = self.definition
        if d.sampler != "sobol":
            raise StudyError(f"extend: only Sobol' studies can be extended (this one is {d.sampler})")
        assert d.seed is not None
        n_new = 2 * d.n
        existing = self.samples()
        if sobol_base_size(existing.shape[0], len(self.inputs)) != d.n:
            raise StudyError("sample matrix does not match the definition's base size")
        with self.coordinator_lock():
            new = extend_sobol_design(self.inputs, existing, n_new, d.seed)
            _write_npy_atomic(self.path / SAMPLES_FILE, new)
            with self.store() as st:
                st.add_samples(existing.shape[0], new[existing.shape[0] :], self.inputs.names)
            new_def = StudyDefinition(
                model=d.model,
                options=d.options,
                inputs=d.inputs,
                sampler=d.sampler,
                n=n_new,
                seed=d.seed,
                n_rows=sobol_rows(n_new, len(self.inputs)),
                code=d.code,
                created=d.created,
                history=d.history + ({"extended": time.time(), "from_n": d.n, "to_n": n_new, "code": code_version()},),
                samples_sha256=samples_sha256(new),
                provenance=d.provenance,
            )
            _write_json_atomic(self.path / DEFINITION_FILE, new_def.to_json())
        self.definition = new_def
        return self

    def check_code_version(self) -> list[str]:
        """Differences between the creating and the current code (warn before running)."""
        now = code_version()
        then = self.definition.code
        keys = ("pericem", "git_commit", "numpy", "scipy", "SALib")
        return [f"{k}: {then.get(k)} -> {now.get(k)}" for k in keys if then.get(k) != now.get(k)]


def default_worker_count() -> int:
    """CPUs available to this process (dask's count honours cgroup quotas/affinity)."""
    try:
        from dask.system import CPU_COUNT

        return max(1, int(CPU_COUNT))
    except ImportError:  # pragma: no cover - dask is a dependency
        return max(1, os.cpu_count() or 1)
