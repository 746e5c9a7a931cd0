"""Benchmark: what a set of column options costs per run, on the rows of a study design.

Runs the first ``--rows`` samples of a column study's design (by default the S2 design of
``data/studies/s2_sobol``) with the column's default options and with the options given by
``--set KEY=VALUE`` (``pericem study create --set``'s parser and option check), interleaved
A, B, A, B, ... in one process, ``--repeats`` times. It prints, per setting, the median
over the repeats of the total time over the rows, and the ratio B / A from the same run,
so the figure does not depend on how fast this machine is today. It also prints the
number of rows whose t_F differs between the settings (a sanity check that the options
were applied).

    python benchmarks/bench_column_options.py --rows 48 --repeats 3 \\
        --set converged_prediction=true --set flaw_selection=area
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import platform
import statistics
import sys
import time

from pericem.scenarios import column
from pericem.studies.cli_common import UsageError, parse_set
from pericem.studies.models import get_model
from pericem.studies.study import Study


def _total(rows: list[dict], options: dict) -> tuple[float, list]:
    t = time.perf_counter()
    t_F = [column.run_qois(dict(r), dict(options))["t_F"] for r in rows]
    return time.perf_counter() - t, t_F


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--study", default="data/studies/s2_sobol", help="column study whose design rows are run")
    ap.add_argument("--rows", type=int, default=48)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="column option of setting B (repeatable)"
    )
    a = ap.parse_args(argv)
    if a.rows < 1 or a.repeats < 1:
        raise SystemExit("--rows and --repeats: must be >= 1")
    try:
        options_b = get_model("column").validate_options(parse_set(a.set))
    except (UsageError, ValueError) as exc:
        raise SystemExit(f"--set: {exc}") from None
    if not options_b:
        raise SystemExit("--set: give at least one option for setting B")
    study = Study.open(a.study)
    if study.definition.model != "column":
        raise SystemExit(f"--study: {a.study} is a {study.definition.model!r} study, not column")
    names = study.inputs.names
    rows = [dict(zip(names, map(float, x))) for x in study.samples()[: a.rows]]
    times_a, times_b = [], []
    for _ in range(a.repeats):
        ta, fa = _total(rows, {})
        tb, fb = _total(rows, options_b)
        times_a.append(ta)
        times_b.append(tb)
    ma, mb = statistics.median(times_a), statistics.median(times_b)
    changed = sum(1 for x, y in zip(fa, fb) if not (x == y or (x != x and y != y)))
    print(
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores; "
        f"{a.rows} rows of {a.study}, {a.repeats} repeats, interleaved"
    )
    print(f"  A (defaults):     median {ma:.2f} s, {ma / a.rows:.3f} s per run")
    print(f"  B {json.dumps(options_b)}: median {mb:.2f} s, {mb / a.rows:.3f} s per run")
    print(
        f"  ratio B / A: {mb / ma:.2f} (per repeat: "
        + ", ".join(f"{y / x:.2f}" for x, y in zip(times_a, times_b))
        + ")"
    )
    print(f"  t_F differs in {changed} of {a.rows} rows")
    print(
        json.dumps(
            {
                "rows": a.rows,
                "repeats": a.repeats,
                "options_b": options_b,
                "median_a_s": ma,
                "median_b_s": mb,
                "ratio": mb / ma,
                "t_F_changed": changed,
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
