"""Run the pending samples of a study on a Dask distributed cluster.

Decisions
---------
* Dask only (no home-made pool): by default a ``LocalCluster`` of worker *processes*
  sized to the CPUs dask sees, one thread each (the models are CPU-bound Python/Rust and
  not guaranteed thread-safe); ``scheduler=ADDRESS`` (or a scheduler-file path) connects
  to an existing cluster, e.g. one started by dask-jobqueue (see ``slurm_example.py``).
* Samples travel in **batches** so the per-task overhead (a few ms of scheduling and
  serialisation) is amortised.  With no explicit batch size the size adapts: the first
  wave is one sample per task; then batches aim at ``target_batch_s`` seconds of work
  (from the measured mean run time) while leaving at least four batches per worker
  thread for load balancing.  Batch composition never affects results.
* A bounded window of batches is in flight (``2 x threads + 2``) and refilled as batches
  finish (``distributed.as_completed``).  This keeps the scheduler's graph small for a
  240,000-run study and bounds the work lost if the coordinator is killed.
* Only the coordinator writes the store, one transaction per finished batch.  Workers
  return results; they never touch the study directory (which may not even be visible
  from a SLURM node).
* A sample that raises is returned as ``failed`` with its traceback; the study goes on.
  A batch whose task fails *in Dask* (e.g. ``KilledWorker`` after the scheduler's
  ``allowed-failures`` worker losses) marks its samples failed with that error, so they
  can be retried.  Lost workers are otherwise handled by Dask, which reruns their tasks
  elsewhere; ``retries`` is passed to ``Client.submit`` for task-level errors.
* Determinism: a sample's result depends only on its row of the sample matrix and the
  definition's options; it is computed by the same function whatever worker runs it, and
  a ``done`` row is never overwritten.  Worker id and wall time are metadata.
"""

from __future__ import annotations

import logging
import math
import os
import socket
import sys
import time
import traceback
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Iterator, Sequence, TextIO

import numpy as np

from .models import ModelUnavailableError, get_model
from .store import SampleResult

if TYPE_CHECKING:  # coordinator-only modules; workers import this file for run_batch
    from .store import ResultStore
    from .study import Study

__all__ = [
    "RunSummary",
    "ProgressLine",
    "run_batch",
    "run_study",
    "connect",
    "check_scheduler_argument",
    "SchedulerConnectError",
    "ClusterStartError",
]

MAX_ERROR_CHARS = 4000
MAX_AUTO_BATCH = 1024


# ---------------------------------------------------------------------------------------
# Worker side
# ---------------------------------------------------------------------------------------
def _worker_id() -> str:
    try:
        from distributed import get_worker

        return f"{get_worker().address}/pid{os.getpid()}"
    except (ImportError, ValueError):
        return f"{socket.gethostname()}/pid{os.getpid()}"


def _clean_outputs(raw: Any) -> dict[str, float | str | bool | None]:
    """Validate a model's return value; numbers become Python floats, bools stay bools."""
    if not isinstance(raw, dict):
        raise TypeError(f"model returned {type(raw).__name__}, expected a dict of outputs")
    out: dict[str, float | str | bool | None] = {}
    for key, value in raw.items():
        if not isinstance(key, str):
            raise TypeError(f"output name {key!r} is not a string")
        if value is None or isinstance(value, (bool, np.bool_)):
            out[key] = None if value is None else bool(value)
        elif isinstance(value, (int, float, np.integer, np.floating)):
            out[key] = float(value)
        elif isinstance(value, str):
            out[key] = value
        else:
            raise TypeError(f"output {key!r} has type {type(value).__name__}; allowed: float, str, bool, None")
    return out


def run_batch(
    model_name: str, options: dict[str, Any], names: Sequence[str], indices: np.ndarray, rows: np.ndarray
) -> list[SampleResult]:
    """Run one batch on a worker: each sample independently, exceptions captured.

    The batch travels as two arrays (sample indices and their rows of the sample matrix)
    rather than a list of dicts: Dask walks nested Python containers in task arguments
    looking for keys, which cost more than the cheap models themselves.
    """
    worker = _worker_id()
    try:
        fn = get_model(model_name).load()
    except Exception:  # the model cannot even be imported: every sample fails
        err = traceback.format_exc()[-MAX_ERROR_CHARS:]
        return [SampleResult(int(i), "failed", None, err, 0.0, worker) for i in indices]
    results = []
    for idx, row in zip(indices.tolist(), rows):
        inputs = {name: float(v) for name, v in zip(names, row)}
        t0 = time.perf_counter()
        try:
            outputs = _clean_outputs(fn(inputs, dict(options)))
            status, error = "done", None
        except Exception:
            outputs, status = None, "failed"
            error = traceback.format_exc()[-MAX_ERROR_CHARS:]
        results.append(SampleResult(idx, status, outputs, error, time.perf_counter() - t0, worker))
    return results


def _check_worker(model_name: str) -> str:
    """Run on every worker before submitting: can it import pericem and the model?"""
    get_model(model_name).check_available()
    return "ok"


# ---------------------------------------------------------------------------------------
# Coordinator side
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RunSummary:
    total: int
    done: int
    failed: int
    pending: int
    ran: int  # samples whose results this call committed
    elapsed_s: float

    @property
    def rate(self) -> float:
        return self.ran / self.elapsed_s if self.elapsed_s > 0 else 0.0

    @property
    def complete(self) -> bool:
        return self.pending == 0 and self.failed == 0


def format_duration(seconds: float) -> str:
    """h:mm:ss (the progress line's ETA, and `study status`)."""
    if not math.isfinite(seconds):
        return "--:--:--"
    s = int(round(seconds))
    return f"{s // 3600:d}:{s // 60 % 60:02d}:{s % 60:02d}"


class SchedulerConnectError(ConnectionError):
    """The scheduler given by address or scheduler file cannot be reached, or the
    scheduler file is not one."""


class ClusterStartError(RuntimeError):
    """pericem's own LocalCluster did not start (a worker process died while starting,
    no free port, too many processes): the message says what Dask reported."""


def check_scheduler_argument(scheduler: str | None) -> str | None:
    """The scheduler address that ``--scheduler`` names: itself, or the ``address`` of
    the scheduler file it names (as ``dask scheduler --scheduler-file F`` writes it).
    ``SchedulerConnectError`` for a folder or a file that is not a scheduler file, read
    here so the message says so instead of Dask's retry loop failing obscurely."""
    if not scheduler:
        return None
    if os.path.isdir(scheduler):
        raise SchedulerConnectError(f"{scheduler} is a folder, not a scheduler address or scheduler file")
    if not os.path.isfile(scheduler):
        return scheduler
    import json

    try:
        with open(scheduler, encoding="utf-8") as fh:
            address = json.load(fh).get("address")
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, AttributeError) as exc:
        raise SchedulerConnectError(
            f"{scheduler} is not a Dask scheduler file (a JSON object with an 'address'; {type(exc).__name__})"
        ) from None
    if not isinstance(address, str) or not address:
        raise SchedulerConnectError(f"{scheduler} is not a Dask scheduler file (no 'address' in it)")
    return address


class ProgressLine:
    """``done/total (pct) rate ETA failed`` on stderr, throttled.

    On a terminal the line is redrawn in place (``\\r``); otherwise (logs, CI) one line is
    written at most every ``log_interval`` seconds so the log stays readable.
    """

    def __init__(
        self,
        total: int,
        done: int,
        failed: int,
        stream: TextIO | None,
        tty_interval: float = 0.5,
        log_interval: float = 5.0,
    ) -> None:
        self.total, self.done, self.failed = total, done, failed
        self.stream = stream
        self.tty = bool(stream is not None and getattr(stream, "isatty", lambda: False)())
        self.interval = tty_interval if self.tty else log_interval
        self.t0 = time.monotonic()
        self.ran = 0
        self._last = -math.inf

    def update(self, n_done: int, n_failed: int, force: bool = False) -> None:
        self.done += n_done
        self.failed += n_failed
        self.ran += n_done + n_failed
        now = time.monotonic()
        if self.stream is None or (not force and now - self._last < self.interval):
            return
        self._last = now
        self.stream.write(("\r" if self.tty else "") + self.line() + ("" if self.tty else "\n"))
        self.stream.flush()

    def line(self) -> str:
        elapsed = time.monotonic() - self.t0
        rate = self.ran / elapsed if elapsed > 0 else 0.0
        left = self.total - self.done - self.failed
        eta = left / rate if rate > 0 else math.inf
        pct = 100.0 * self.done / self.total if self.total else 100.0
        return (
            f"[study] {self.done}/{self.total} done ({pct:.1f}%)  {rate:.2f} runs/s  "
            f"ETA {format_duration(eta)}  failed {self.failed}"
        )

    def finish(self) -> None:
        if self.stream is None:
            return
        self.update(0, 0, force=True)
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


#: Dask settings of pericem's own LocalCluster. Idle, a default 2-worker cluster kept
#: 8 % of a core busy in the coordinator and 10 % in the workers (event-loop health
#: ticks every 20 ms, the system monitor every 500 ms, the memory monitor every 100 ms,
#: the workers' statistical profiler every 10 ms, which also samples during runs);
#: with these, 1.2 % and 0.9 % (BENCHMARKS.md, study throughput). They only feed the
#: dashboard and diagnostics: heartbeats, hence lost-worker detection, are unchanged.
#: A cluster given by ``--scheduler`` keeps its own configuration.
QUIET_LOCAL_CLUSTER: dict[str, Any] = {
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "60s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.worker.profile.enabled": False,
}


def connect(
    stack: ExitStack, scheduler: str | None, workers: int | None, allowed_failures: int = 3, timeout_s: float = 60.0
) -> Any:
    """A ``distributed.Client``: to ``scheduler`` (address or scheduler-file path), or to
    a new LocalCluster of ``workers`` processes with one thread each.  Closed by ``stack``."""
    import dask
    from distributed import Client, LocalCluster

    from .study import default_worker_count

    if scheduler:
        address = check_scheduler_argument(scheduler)
        try:
            client = Client(address=address, timeout=timeout_s)
        except (OSError, TimeoutError, ValueError) as exc:
            raise SchedulerConnectError(f"cannot connect to Dask scheduler {scheduler!r}: {exc}") from exc
        return stack.enter_context(client)
    n = workers or default_worker_count()
    # The scheduler always serves HTTP (health, metrics; the dashboard if bokeh is
    # installed); ":0" takes a free port instead of clashing on 8787 with other studies.
    try:
        with dask.config.set({"distributed.scheduler.allowed-failures": allowed_failures, **QUIET_LOCAL_CLUSTER}):
            cluster = stack.enter_context(
                LocalCluster(
                    n_workers=n,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=":0",
                    silence_logs=logging.WARNING,
                )
            )
        return stack.enter_context(Client(cluster, timeout=timeout_s))
    except Exception as exc:  # noqa: BLE001 - any failure here means no cluster
        cause = f" ({exc.__cause__})" if exc.__cause__ is not None else ""
        raise ClusterStartError(
            f"the local Dask cluster of {n} worker process(es) did not start: {type(exc).__name__}: {exc}{cause}"
        ) from exc


def _chunks(seq: Sequence[int], size: int) -> Iterator[list[int]]:
    for k in range(0, len(seq), size):
        yield list(seq[k : k + size])


class _Batcher:
    """Hands out the next batch of sample indices; adaptive size unless fixed."""

    def __init__(self, todo: Sequence[int], fixed: int | None, threads: int, target_batch_s: float) -> None:
        self.todo = list(todo)
        self.pos = 0
        self.fixed = fixed
        self.threads = max(1, threads)
        self.target = target_batch_s
        self.wall_sum = 0.0
        self.wall_n = 0

    def observe(self, results: Iterable[SampleResult]) -> None:
        for r in results:
            self.wall_sum += r.wall_s
            self.wall_n += 1

    def size(self) -> int:
        if self.fixed:
            return self.fixed
        if self.wall_n == 0:
            return 1
        mean = max(self.wall_sum / self.wall_n, 1e-6)
        by_time = max(1, int(self.target / mean))
        remaining = len(self.todo) - self.pos
        by_balance = max(1, math.ceil(remaining / (4 * self.threads)))
        return min(by_time, by_balance, MAX_AUTO_BATCH)

    def next(self) -> list[int] | None:
        if self.pos >= len(self.todo):
            return None
        k = self.size()
        batch = self.todo[self.pos : self.pos + k]
        self.pos += len(batch)
        return batch


def run_study(
    study: "Study | str | os.PathLike[str]",
    *,
    client: Any = None,
    scheduler: str | None = None,
    workers: int | None = None,
    batch_size: int | None = None,
    retry_failed: bool = False,
    retries: int = 2,
    allowed_failures: int = 3,
    target_batch_s: float = 1.0,
    progress: bool | TextIO = True,
    connect_timeout_s: float = 60.0,
    shard: tuple[int, int] | None = None,
) -> RunSummary:
    """Run every sample of ``study`` not yet done (and the failed ones if ``retry_failed``).

    ``shard = (k, m)`` runs only the samples with index = k - 1 modulo m (1 <= k <= m):
    disjoint parts of one study for copies on machines that share no scheduler, merged
    back with ``pericem.studies.merge.merge_study``.

    ``client`` (an existing ``distributed.Client``) wins over ``scheduler`` and
    ``workers``.  Returns counts after the run; failures do not raise.
    """
    from .study import Study

    if shard is not None:
        k, m = shard
        if not (isinstance(k, int) and isinstance(m, int) and 1 <= k <= m <= 1_000_000):
            raise ValueError(f"shard: must be (k, m) with 1 <= k <= m <= 1000000, got {shard!r}")
    if not isinstance(study, Study):
        study = Study.open(Path(study))
    d = study.definition
    spec = d.model_spec
    spec.check_available()
    stream: TextIO | None
    if progress is True:
        stream = sys.stderr
    elif progress is False:
        stream = None
    else:
        stream = progress
    t0 = time.monotonic()
    with study.coordinator_lock(), study.store() as store, ExitStack() as stack:
        statuses = ["pending", "failed"] if retry_failed else ["pending"]
        todo = store.indices(statuses, limit=d.n_rows)
        if shard is not None:
            todo = [i for i in todo if i % shard[1] == shard[0] - 1]
        before = store.counts(limit=d.n_rows)
        if not todo:
            return RunSummary(before.total, before.done, before.failed, before.pending, 0, time.monotonic() - t0)
        if client is None:
            client = connect(stack, scheduler, workers, allowed_failures, connect_timeout_s)
        try:
            client.run(_check_worker, d.model)
        except Exception as exc:
            raise ModelUnavailableError(
                f"workers cannot run model {d.model!r} ({type(exc).__name__}: {exc}); "
                "do they have pericem importable (PYTHONPATH / installed package)?"
            ) from exc
        matrix = study.samples()
        # Failed samples being retried count as outstanding, not as failures, until rerun.
        bar = ProgressLine(d.n_rows, before.done, 0 if retry_failed else before.failed, stream)
        ran = _drive(client, store, study, matrix, todo, batch_size, retries, target_batch_s, bar)
        bar.finish()
        after = store.counts(limit=d.n_rows)
    return RunSummary(after.total, after.done, after.failed, after.pending, ran, time.monotonic() - t0)


def _threads(client: Any) -> int:
    try:
        return max(1, sum(client.nthreads().values()))
    except Exception:  # pragma: no cover - defensive: scheduler momentarily unreachable
        return 1


def _drive(
    client: Any,
    store: "ResultStore",
    study: "Study",
    matrix: np.ndarray,
    todo: Sequence[int],
    batch_size: int | None,
    retries: int,
    target_batch_s: float,
    bar: ProgressLine,
) -> int:
    """Submit batches through a refilled window and commit each result batch."""
    from distributed import as_completed

    d = study.definition
    table = study.inputs
    batcher = _Batcher(todo, batch_size, _threads(client), target_batch_s)
    members: dict[Any, list[int]] = {}
    ac = as_completed()
    ran = 0

    def submit_next() -> bool:
        batch = batcher.next()
        if batch is None:
            return False
        idx = np.asarray(batch, dtype=np.int64)
        fut = client.submit(
            run_batch,
            d.model,
            d.options,
            tuple(table.names),
            idx,
            np.ascontiguousarray(matrix[idx]),
            pure=False,
            retries=retries,
        )
        members[fut] = batch
        ac.add(fut)
        return True

    try:
        for _ in range(2 * _threads(client) + 2):
            if not submit_next():
                break
        for fut in ac:
            batch = members.pop(fut)
            try:
                results = fut.result()
            except Exception as exc:  # lost in Dask (e.g. KilledWorker): record, go on
                msg = f"batch lost in dask: {type(exc).__name__}: {exc}"[:MAX_ERROR_CHARS]
                results = [SampleResult(i, "failed", None, msg, 0.0, "") for i in batch]
            fut.release()
            store.record_batch(results)
            n_ok = sum(r.status == "done" for r in results)
            bar.update(n_ok, len(results) - n_ok)
            ran += len(results)
            batcher.observe(results)
            window = 2 * _threads(client) + 2
            while len(members) < window and submit_next():
                pass
    finally:
        if members:
            client.cancel(list(members))
    return ran
