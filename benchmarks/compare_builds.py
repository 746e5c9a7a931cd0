"""Benchmark: the nominal column on two builds of the core, alternated in one process.

A shared VM's speed drifts by up to 1.6x within minutes, so two builds timed one after
the other compare the drift as much as the code. Here both `_core` extension modules are
loaded into one process (each under its own package name) and called alternately, in
alternating order, and the ratio is taken per pair: the median of the paired new / old
ratios is the figure, since both members of a pair see the same machine speed.

    python benchmarks/compare_builds.py --old OLD/_core.abi3.so [--new NEW/_core.abi3.so] [--runs 40]

An old build: `git worktree add /tmp/old REV && cd /tmp/old && maturin build --release
-o /tmp/oldwheel`, then unzip the wheel; its `pericem/_core*.so` is `--old`.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import statistics
import sys
import time
import types
from pathlib import Path

from pericem.scenarios import column


def load(name: str, path: str):
    """The extension module at `path`, imported as `<name>._core`."""
    package = types.ModuleType(name)
    package.__path__ = []
    sys.modules[name] = package
    spec = importlib.util.spec_from_file_location(f"{name}._core", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main() -> None:
    import pericem

    here = next(Path(pericem.__file__).parent.glob("_core*.so"))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", required=True, help="the baseline build's _core extension module")
    ap.add_argument("--new", default=str(here), help="the build to measure (default: the installed one)")
    ap.add_argument("--runs", type=int, default=40, help="runs of each build")
    a = ap.parse_args()
    old, new = load("pericem_old_build", a.old), load("pericem_new_build", a.new)
    spec = json.dumps(column.spec())
    results = [m.run_coupled(spec) for m in (old, new)]
    # the raw dict is internal and builds name t_F differently (`t_failure` or `t_F`)
    qois = [(r["t_f"], r.get("t_failure", r.get("t_F")), r["criterion"]) for r in results]
    same = qois[0] == qois[1]
    times = {"old": [], "new": []}
    for k in range(a.runs):
        for name in ("old", "new") if k % 2 == 0 else ("new", "old"):
            module = old if name == "old" else new
            t = time.perf_counter()
            module.run_coupled(spec)
            times[name].append(time.perf_counter() - t)
    ratios = [n / o for o, n in zip(times["old"], times["new"])]
    print(
        json.dumps(
            {
                "runs": a.runs,
                "old_median_s": statistics.median(times["old"]),
                "new_median_s": statistics.median(times["new"]),
                "paired_new_over_old_median": statistics.median(ratios),
                "same_t_f_t_F_criterion": same,
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
