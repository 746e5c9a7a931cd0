"""Benchmark: the whole A4 notched-bending curve, and its cost growth with resolution.

1. The A4 curve at s = 0.5 through the peak and into the post-peak drop (the run ends
   at the drop below 30 % of the peak or at the classified failure of the crack-run
   step), as `notched_bending.run` does it: pass 0 on a 1e-4 cm grid, then two
   refinement passes resolving the peak to 1e-6 cm. Median wall and CPU time over
   `--repeats` runs, and the ratio against the published code's 29 CPU-minutes for
   this resolution (SCENARIOS.md A4). The single-pass cost (one curve on the 1e-4 grid)
   is reported beside it.
   In the same run, a NumPy/SciPy baseline: its cost per Newton iteration on the same
   system (NumPy assembly, SciPy LU, solve), times the curve's Newton iterations.
2. Cost growth over s = 1, 0.5 (and 1/3, 1/4 with `--finest 0.3333` / `--finest 0.25`): number of points,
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


def baseline_per_iteration(spacing: float, repeats: int = 5) -> dict:
    """One Newton iteration of the A4 beam at its first load step (1e-4 cm), core against
    a plain NumPy/SciPy path (vectorised NumPy bond assembly, COO -> CSC, and
    `scipy.sparse.linalg.splu` + solve on the core's assembled matrix), same run."""
    import os
    import sys

    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from pericem import _core
    from pericem.problem import build_body

    sys.path.insert(0, os.path.dirname(__file__))
    from bench_newton_iteration import numpy_bond_assembly

    spec = notched_bending.spec(spacing)
    d = _core.newton_iteration_timings(json.dumps(spec), 1e-4, repeats)
    n = len(d["col_ptr"]) - 1
    upper = sp.csc_matrix((d["values"], d["row_idx"], d["col_ptr"]), shape=(n, n))
    full = (upper + sp.triu(upper, 1).T).tocsc()
    bb = spec["body"]
    body = build_body(bb["shape"], bb["spacing"], bb["neighbours"], bb["slits"])
    X = body["points"]
    k = spec["coefficients"]["c_k"] * spec["material"]["youngs_modulus"]["pristine"] / body["horizon"]
    t_b = []
    for _ in range(repeats):
        t = time.perf_counter()
        numpy_bond_assembly(X, body["bonds"], np.zeros_like(X), k, body["dv"], body["vh"])
        lu = spla.splu(full)
        lu.solve(-d["residual"])
        t_b.append(time.perf_counter() - t)
    core = float(np.median(d["assembly_s"]) + np.median(d["factorization_s"]) + np.median(d["solve_s"]))
    return {"unknowns": n, "core_iteration_s": core, "baseline_iteration_s": float(np.median(t_b))}


def fit_exponent(n, t) -> float:
    return float(np.polyfit(np.log(np.asarray(n, float)), np.log(np.asarray(t, float)), 1)[0])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--growth-repeats", type=int, default=1)
    ap.add_argument(
        "--finest", type=float, default=0.5, help="finest spacing of the growth series (0.3333 adds s = 1/3)"
    )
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

    # NumPy/SciPy baseline: the curve's Newton iterations, each at the baseline's cost
    # per iteration measured now on the same system (the baseline has no factorization
    # reuse, so a Newton iteration costs it one assembly, one LU and one solve)
    # (compared on the single-pass curve: its Newton iterations and its wall time)
    b = baseline_per_iteration(0.5)
    iters = int(single[0]["run"]["newton_iterations"])
    wall1 = curve["single_pass_median_wall_s"]
    curve["baseline"] = dict(
        b,
        newton_iterations_single_pass=iters,
        projected_single_pass_s=iters * b["baseline_iteration_s"],
        ratio_projected_baseline_over_core=iters * b["baseline_iteration_s"] / wall1,
        ratio_per_iteration=b["baseline_iteration_s"] / b["core_iteration_s"],
    )

    spacings = [s for s in (1.0, 0.5, 1.0 / 3.0, 0.25) if s >= a.finest - 1e-9]
    growth = []
    for s in spacings:
        rs = runs if abs(s - 0.5) < 1e-12 else [timed_run(s, 2) for _ in range(a.growth_repeats)]
        growth.append(
            {
                "spacing": s,
                "n_points": rs[0]["run"]["n_points"],
                "median_wall_s": statistics.median(x["wall_s"] for x in rs),
                "median_cpu_s": statistics.median(x["cpu_s"] for x in rs),
                "K_I": rs[0]["run"]["K_I"],
                "published_cpu_s": PUBLISHED_CPU_MIN[min(PUBLISHED_CPU_MIN, key=lambda k: abs(k - s))] * 60.0,
            }
        )
    n = [g["n_points"] for g in growth]
    out = {
        "benchmark": "bench_fracture_curve",
        "machine": f"{platform.machine()} {platform.system()} ({platform.processor() or 'cpu'}), python {platform.python_version()}",
        "date": time.strftime("%Y-%m-%d"),
        "coefficients": coefficients.values(),
        "curve_s_0.5": curve,
        "growth": growth,
        "exponent_wall_vs_points": fit_exponent(n, [g["median_wall_s"] for g in growth]) if len(growth) > 1 else None,
        "exponent_published_vs_points": fit_exponent(n, [g["published_cpu_s"] for g in growth])
        if len(growth) > 1
        else None,
    }
    print(json.dumps(out, indent=1))
    print()
    print(
        f"A4 curve, s = 0.5 ({curve['n_points']} points, {curve['passes']} passes, peak to {curve['peak_resolution']:.0e} cm): "
        f"median {curve['median_wall_s']:.1f} s wall, {curve['median_cpu_s']:.1f} s CPU over {a.repeats} runs; "
        f"published 29 CPU-min -> {curve['speedup_vs_published']:.0f}x faster; one pass {curve['single_pass_median_wall_s']:.1f} s"
    )
    bl = curve["baseline"]
    print(
        f"NumPy/SciPy baseline: {bl['baseline_iteration_s'] * 1e3:.0f} ms per Newton iteration against the core's "
        f"{bl['core_iteration_s'] * 1e3:.1f} ms (x{bl['ratio_per_iteration']:.0f}); the single-pass curve's "
        f"{bl['newton_iterations_single_pass']} iterations would take it {bl['projected_single_pass_s']:.0f} s, "
        f"x{bl['ratio_projected_baseline_over_core']:.0f} the core's single pass"
    )
    print(
        f"{'s [cm]':>8} {'points':>8} {'wall [s]':>10} {'CPU [s]':>10} {'published [s]':>14} {'K_I [MPa cm^1/2]':>17}"
    )
    for g in growth:
        print(
            f"{g['spacing']:8.3g} {g['n_points']:8d} {g['median_wall_s']:10.1f} {g['median_cpu_s']:10.1f} {g['published_cpu_s']:14.0f} {g['K_I'] * 1e3:17.3f}"
        )
    if out["exponent_wall_vs_points"] is not None:
        print(
            f"fitted exponent: wall ~ n^{out['exponent_wall_vs_points']:.2f} (published: n^{out['exponent_published_vs_points']:.2f})"
        )


if __name__ == "__main__":
    main()
