"""Benchmark: one nominal column run to failure at s = 0.5 (SCENARIOS.md C).

Median wall time over several runs, the split into transport and mechanics (assembly +
factorization + solves + breakage bookkeeping), solver counts, and the projected wall
time of the 240,000-run Sobol study on this machine's cores from the median.

    python benchmarks/bench_column.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np

from pericem.scenarios import column


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    runs = [column.run() for _ in range(a.repeats)]
    wall = [r.stats["wall_s"] for r in runs]
    k = int(np.argsort(wall)[len(wall) // 2])
    med = runs[k]
    cores = os.cpu_count() or 1
    res = {
        "case": "nominal column 4 x 24, s = 0.5, dt = 0.001 yr, m = 2",
        "t_f": med.t_f, "t_F": med.t_F, "criterion": med.criterion,
        "median_wall_s": float(np.median(wall)),
        "all_wall_s": wall,
        "transport_s": med.stats["transport_s"],
        "mechanics_s": med.stats["mechanics_s"],
        "other_s": med.stats["wall_s"] - med.stats["transport_s"] - med.stats["mechanics_s"],
        "stats": med.stats,
        "target_s": 0.3,
        "ratio_to_target": float(np.median(wall)) / 0.3,
        "projected_240k_study_h": 240000 * float(np.median(wall)) / cores / 3600,
        "machine": f"{platform.machine()} {platform.system()}, {cores} cores",
        "date": time.strftime("%Y-%m-%d"),
    }
    print(json.dumps(res, indent=1))
    print(f"\nmedian {res['median_wall_s']:.3f} s (target 0.3 s, ratio {res['ratio_to_target']:.2f}); "
          f"transport {res['transport_s']:.3f} s, mechanics {res['mechanics_s']:.3f} s; "
          f"240k-run study ~{res['projected_240k_study_h']:.1f} h on {cores} cores")


if __name__ == "__main__":
    main()
