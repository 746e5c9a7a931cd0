"""Benchmark: the whole A4 notched-bending curve, and its cost growth with resolution.

1. The A4 curve at s = 0.5 through the peak and into the post-peak drop (the run ends
   at the drop below 30 % of the peak or at the classified failure of the crack-run
   step), as `notched_bending.run` does it: pass 0 on a 1e-4 cm grid, then two
   refinement passes resolving the peak to 1e-6 cm. Median wall and CPU time over
   `--repeats` runs, and the ratio against the published code's 29 CPU-minutes for
   this resolution (SCENARIOS.md A4). The single-pass cost (one curve on the 1e-4 grid)
   is reported beside it.
2. Cost growth over s = 1, 0.5 (and 1/3 with `--finest 0.3333`): number of points,
   median wall time of the same production run, and the exponent p of wall ~ n^p fitted
   by least squares in log-log; the published times (3, 29, 155 CPU-minutes) give
   their own exponent for comparison.

The core is single-threaded here (CPU time ~ wall time). Prints JSON, then a table.

    python benchmarks/bench_fracture_curve.py [--repeats 3] [--finest 0.5] [--growth-repeats 1]
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time

import numpy as np

from pericem import coefficients
from pericem.scenarios import notched_bending

PUBLISHED_CPU_MIN = {1.0: 3.0, 0.5: 29.0, 1.0 / 3.0: 155.0, 0.25: 462.0}


def timed_run(spacing: float, refine: int) -> dict:
    w0, c0 = time.perf_counter(), time.process_time()
    r = notched_bending.run(spacing, refine=refine)
    return {"wall_s": time.perf_counter() - w0, "cpu_s": time.process_time() - c0, "run": r}


def fit_exponent(n, t) -> float:
    return float(np.polyfit(np.log(np.asarray(n, float)), np.log(np.asarray(t, float)), 1)[0])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--growth-repeats", type=int, default=1)
    ap.add_argument("--finest", type=float, default=0.5, help="finest spacing of the growth series (0.3333 adds s = 1/3)")
    a = ap.parse_args()

    runs = [timed_run(0.5, 2) for _ in range(a.repeats)]
    single = [timed_run(0.5, 0) for _ in range(a.repeats)]
    r = runs[0]["run"]
    wall = statistics.median(x["wall_s"] for x in runs)
    cpu = statistics.median(x["cpu_s"] for x in runs)
    curve = {
        "spacing": 0.5,
        "c_t": r["c_t"],
        "n_points": r["n_points"],
        "steps_last_pass": int(r["passes"][-1]["steps"]),
        "passes": len(r["passes"]),
        "peak_force": r["peak_force"],
        "peak_displacement": r["peak_displacement"],
        "peak_resolution": r["peak_resolution"],
        "end": r["failure"] or "stop rule (drop below 30 % of the peak)",
        "force_after_peak_over_peak": float(r["force"][-1] / r["peak_force"]) if r["failure"] is None else None,
        "median_wall_s": wall,
        "median_cpu_s": cpu,
        "walls_s": [x["wall_s"] for x in runs],
        "published_cpu_s": PUBLISHED_CPU_MIN[0.5] * 60.0,
        "speedup_vs_published": PUBLISHED_CPU_MIN[0.5] * 60.0 / cpu,
        "single_pass_median_wall_s": statistics.median(x["wall_s"] for x in single),
        "single_pass_peak_force": single[0]["run"]["peak_force"],
    }

    spacings = [s for s in (1.0, 0.5, 1.0 / 3.0) if s >= a.finest - 1e-9]
    growth = []
    for s in spacings:
        rs = runs if abs(s - 0.5) < 1e-12 else [timed_run(s, 2) for _ in range(a.growth_repeats)]
        growth.append({"spacing": s, "n_points": rs[0]["run"]["n_points"], "median_wall_s": statistics.median(x["wall_s"] for x in rs),
                       "median_cpu_s": statistics.median(x["cpu_s"] for x in rs), "K_I": rs[0]["run"]["K_I"],
                       "published_cpu_s": PUBLISHED_CPU_MIN[min(PUBLISHED_CPU_MIN, key=lambda k: abs(k - s))] * 60.0})
    n = [g["n_points"] for g in growth]
    out = {
        "benchmark": "bench_fracture_curve",
        "machine": f"{platform.machine()} {platform.system()} ({platform.processor() or 'cpu'}), python {platform.python_version()}",
        "date": time.strftime("%Y-%m-%d"),
        "coefficients": coefficients.values(),
        "curve_s_0.5": curve,
        "growth": growth,
        "exponent_wall_vs_points": fit_exponent(n, [g["median_wall_s"] for g in growth]) if len(growth) > 1 else None,
        "exponent_published_vs_points": fit_exponent(n, [g["published_cpu_s"] for g in growth]) if len(growth) > 1 else None,
    }
    print(json.dumps(out, indent=1))
    print()
    print(f"A4 curve, s = 0.5 ({curve['n_points']} points, {curve['passes']} passes, peak to {curve['peak_resolution']:.0e} cm): "
          f"median {curve['median_wall_s']:.1f} s wall, {curve['median_cpu_s']:.1f} s CPU over {a.repeats} runs; "
          f"published 29 CPU-min -> {curve['speedup_vs_published']:.0f}x faster; one pass {curve['single_pass_median_wall_s']:.1f} s")
    print(f"{'s [cm]':>8} {'points':>8} {'wall [s]':>10} {'CPU [s]':>10} {'published [s]':>14} {'K_I [MPa cm^1/2]':>17}")
    for g in growth:
        print(f"{g['spacing']:8.3g} {g['n_points']:8d} {g['median_wall_s']:10.1f} {g['median_cpu_s']:10.1f} {g['published_cpu_s']:14.0f} {g['K_I'] * 1e3:17.3f}")
    if out["exponent_wall_vs_points"] is not None:
        print(f"fitted exponent: wall ~ n^{out['exponent_wall_vs_points']:.2f} (published: n^{out['exponent_published_vs_points']:.2f})")


if __name__ == "__main__":
    main()
