"""Throughput of the studies execution layer against the ideal.

Runs an LHS study of the ``linear`` model whose every run sleeps ``--single-run-s``
seconds, on a LocalCluster of ``--workers`` single-threaded processes, and reports

* runs/s measured over ``run_study`` (cluster already started, so cluster start-up is
  excluded; it is reported separately),
* ideal runs/s = workers / single-run time,
* overhead % = 100 (1 - measured / ideal): the share of the ideal throughput lost to
  scheduling, serialisation, result commits and tail effects.

Usage::

    PYTHONPATH=python python3 benchmarks/bench_study_throughput.py --single-run-s 0.05 --n 400

Prints a table and one JSON line (``--json-only`` for just the JSON).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import tempfile
import time
from pathlib import Path


def _parse(argv):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--single-run-s", type=float, default=0.05, help="sleep per run [s]")
    p.add_argument("--n", type=int, default=400, help="number of runs (LHS samples)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--batch", type=int, default=None, help="samples per task (default adaptive)")
    p.add_argument("--json-only", action="store_true")
    a = p.parse_args(argv)
    if a.single_run_s < 0 or a.n < 2 or a.workers < 1:
        p.error("need --single-run-s >= 0, --n >= 2, --workers >= 1")
    return a


def main(argv=None) -> int:
    a = _parse(argv)
    from distributed import Client, LocalCluster

    from pericem.studies import Study, run_study

    with tempfile.TemporaryDirectory(prefix="pericem-bench-") as tmp:
        study = Study.create(
            Path(tmp) / "study", model="linear", sampler="lhs", n=a.n, seed=0, options={"sleep": a.single_run_s}
        )
        t0 = time.perf_counter()
        with (
            LocalCluster(
                n_workers=a.workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",
                silence_logs=logging.ERROR,
            ) as cluster,
            Client(cluster) as client,
        ):
            startup = time.perf_counter() - t0
            t1 = time.perf_counter()
            summary = run_study(study, client=client, batch_size=a.batch, progress=False)
            wall = time.perf_counter() - t1
        assert summary.complete, summary
        model_s = float(study.dataframe()["wall_s"].sum())
    measured = a.n / wall
    ideal = a.workers / a.single_run_s if a.single_run_s > 0 else float("inf")
    result = {
        "n": a.n,
        "workers": a.workers,
        "single_run_s": a.single_run_s,
        "batch": a.batch or "adaptive",
        "wall_s": round(wall, 4),
        "cluster_startup_s": round(startup, 3),
        "runs_per_s": round(measured, 3),
        "ideal_runs_per_s": round(ideal, 3) if ideal != float("inf") else None,
        "overhead_pct": round(100 * (1 - measured / ideal), 2) if ideal != float("inf") else None,
        "model_time_s": round(model_s, 3),
    }
    if not a.json_only:
        rows = [
            ("runs", a.n),
            ("workers", a.workers),
            ("single-run time [s]", a.single_run_s),
            ("batch", result["batch"]),
            ("wall time [s]", result["wall_s"]),
            ("cluster start-up [s] (excluded)", result["cluster_startup_s"]),
            ("measured runs/s", result["runs_per_s"]),
            ("ideal runs/s", result["ideal_runs_per_s"]),
            ("overhead %", result["overhead_pct"]),
        ]
        width = max(len(k) for k, _ in rows)
        for k, v in rows:
            print(f"{k:<{width}}  {v}")
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
