"""Benchmark: cost of the column and of A4 against the lattice (issue "fast at fine lattices").

The column to failure at the nominal horizon (h = 0.892 cm) on the lattices of a
refinement study, N = 20, 44, 80 (and 120 with ``--with-120``) at s = 0.5, 1/3, 1/4,
1/5, and the A4 notched bending curve (N = 20) at s = 0.5, 1/3, 1/4, each with:

- the median wall time over ``--runs`` runs, with the work counts of the median run;
- the ratio of the measured time to a lower bound from the same run's flop and byte
  counts (`bench_column.lower_bound`: factorizations at the single-core dgemm rate, each
  solve pass reading the factor twice and each bond evaluation its bytes at the
  cache-resident copy bandwidth; for the larger factors, which do not stay in cache, the
  bound is looser, never wrong);
- the fitted exponent of the wall time against unknowns and against bonds (least squares
  on the logarithms), and a figure of both (``--plot``).

A4 is also run once per spacing without the load-step predictor
(``SolverOptions::load_step_predictor``), in the same process, for the ratio of the
new time to the baseline's (``--baseline``), with the peak force of both.

    python benchmarks/bench_fine_lattices.py [--runs 3] [--with-120] [--baseline] [--plot fig.png]
    python benchmarks/bench_fine_lattices.py --replot saved.json --plot fig.png
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # single-core peak, like the core's Par::Seq

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_column import cache_copy_bandwidth, dgemm_rate, lower_bound  # noqa: E402
from pericem.scenarios import column, notched_bending  # noqa: E402

COLUMN_LATTICES = ((20, 0.5), (44, 1.0 / 3.0), (80, 0.25), (120, 0.2))
A4_SPACINGS = (0.5, 1.0 / 3.0, 0.25)


def fit_exponent(x, y) -> float:
    """Slope of log y against log x (least squares)."""
    return float(np.polyfit(np.log(np.asarray(x, float)), np.log(np.asarray(y, float)), 1)[0])


def column_level(neighbours: int, spacing: float, runs: int, flops: float, bw: float) -> dict:
    res = [column.run(neighbours=neighbours, spacing=spacing) for _ in range(runs)]
    wall = [r.stats["wall_s"] for r in res]
    med = res[int(np.argsort(wall)[len(wall) // 2])]
    st = med.stats
    lb = lower_bound(st, flops, bw)
    return {
        "neighbours": neighbours,
        "spacing": spacing,
        "median_wall_s": float(np.median(wall)),
        "all_wall_s": wall,
        "t_f": med.t_f,
        "t_F": med.t_F,
        "criterion": med.criterion,
        "unknowns": st["unknowns"],
        "bonds": st["bonds"],
        "factor_nnz": st["factor_nnz"],
        "factorizations": st["factorizations"],
        "breakage_rounds": st["breakage_rounds"],
        "bonds_broken": st["bonds_broken"],
        "split_s": {k: st[k] for k in ("assembly_s", "factorization_s", "solve_s", "transport_s", "mechanics_s")},
        "lower_bound_s": lb["total_s"],
        "ratio_to_lower_bound": float(np.median(wall)) / lb["total_s"],
    }


def a4_counts(info: dict) -> dict:
    """The static run's counts in `bench_column.lower_bound`'s names."""
    return {
        "factor_nnz": info["factor_nnz"],
        "unknowns": info["n_unknowns"],
        "factorizations": info["n_factorizations"],
        "triangular_solves": info["triangular_solves"],
        "evaluations": info["evaluations"],
        "hessian_evaluations": info["hessian_evaluations"],
        "bonds": info["bonds"],
    }


def a4_level(spacing: float, runs: int, baseline: bool, flops: float, bw: float) -> dict:
    res = [notched_bending.run(spacing=spacing) for _ in range(runs)]
    wall = [r["wall_s"] for r in res]
    med = res[int(np.argsort(wall)[len(wall) // 2])]
    info = med["result"].info
    counts = a4_counts(info)
    lb = lower_bound(counts, flops, bw)
    out = {
        "spacing": spacing,
        "median_wall_s": float(np.median(wall)),
        "all_wall_s": wall,
        "passes": [(p["steps"], round(p["wall_s"], 3), p["final"]) for p in med["passes"]],
        "peak_force": med["peak_force"],
        "K_I": med["K_I"],
        "unknowns": counts["unknowns"],
        "bonds": counts["bonds"],
        "factor_nnz": counts["factor_nnz"],
        "last_pass_counts": counts,
        "last_pass_wall_s": med["wall_last_pass_s"],
        "last_pass_lower_bound_s": lb["total_s"],
        "last_pass_ratio_to_lower_bound": med["wall_last_pass_s"] / lb["total_s"],
    }
    if baseline:
        b = notched_bending.run(spacing=spacing, solver={"load_step_predictor": False})
        out["baseline_wall_s"] = b["wall_s"]
        out["baseline_peak_force"] = b["peak_force"]
        out["ratio_to_baseline"] = out["median_wall_s"] / b["wall_s"]
        out["peak_relative_change"] = med["peak_force"] / b["peak_force"] - 1.0
    return out


def plot(columns: list[dict], a4: list[dict], path: str) -> None:
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, key, label in ((axes[0], "unknowns", "unknowns"), (axes[1], "bonds", "bonds")):
        for rows, name in ((columns, "column to failure"), (a4, "A4 curve (all passes)")):
            if len(rows) < 2:
                continue
            x = [r[key] for r in rows]
            y = [r["median_wall_s"] for r in rows]
            ax.loglog(x, y, "o-", label=f"{name}: exponent {fit_exponent(x, y):.2f}")
        ax.set_xlabel(label)
        ax.set_ylabel("median wall time [s]")
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
    fig.suptitle("pericem cost against the lattice (2-core machine, one thread)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--with-120", action="store_true", help="also the column at N = 120, s = 0.2 (minutes)")
    ap.add_argument("--baseline", action="store_true", help="A4 also without the load-step predictor")
    ap.add_argument("--no-a4", action="store_true")
    ap.add_argument("--no-column", action="store_true")
    ap.add_argument("--plot", default=None, help="write the cost figure here (PNG)")
    ap.add_argument("--replot", default=None, help="only draw --plot from this run's saved JSON output")
    a = ap.parse_args()
    if a.replot:
        saved = json.loads(Path(a.replot).read_text())
        plot(saved["column"], saved["a4"], a.plot)
        return
    flops, bw = dgemm_rate(), cache_copy_bandwidth()
    lattices = [lv for lv in COLUMN_LATTICES if a.with_120 or lv[0] != 120]
    cols = [] if a.no_column else [column_level(n, s, a.runs, flops, bw) for n, s in lattices]
    a4 = [] if a.no_a4 else [a4_level(s, a.runs, a.baseline, flops, bw) for s in A4_SPACINGS]
    fits = {}
    for name, rows in (("column", cols), ("a4", a4)):
        if len(rows) >= 2:
            y = [r["median_wall_s"] for r in rows]
            fits[name] = {
                "exponent_vs_unknowns": fit_exponent([r["unknowns"] for r in rows], y),
                "exponent_vs_bonds": fit_exponent([r["bonds"] for r in rows], y),
            }
    res = {
        "column": cols,
        "a4": a4,
        "fits": fits,
        "measured_dgemm_gflops": flops / 1e9,
        "measured_cache_copy_gbs": bw / 1e9,
        "machine": f"{platform.machine()} {platform.system()}, {os.cpu_count()} cores",
        "date": time.strftime("%Y-%m-%d"),
    }
    print(json.dumps(res, indent=1, default=float))
    for r in cols:
        print(
            f"column N = {r['neighbours']}, s = {r['spacing']:.4g}: {r['median_wall_s']:.2f} s, "
            f"t_f {r['t_f']}, t_F {r['t_F']}, {r['unknowns']} unknowns, {r['bonds']} bonds, "
            f"measured / bound {r['ratio_to_lower_bound']:.1f}"
        )
    for r in a4:
        extra = (
            f", baseline {r['baseline_wall_s']:.2f} s (ratio {r['ratio_to_baseline']:.3f}, "
            f"peak {r['peak_relative_change']:+.1e})"
            if "baseline_wall_s" in r
            else ""
        )
        print(
            f"A4 s = {r['spacing']:.4g}: {r['median_wall_s']:.2f} s{extra}, passes {r['passes']}, "
            f"last pass measured / bound {r['last_pass_ratio_to_lower_bound']:.1f}"
        )
    for name, f in fits.items():
        print(f"{name}: wall ~ unknowns^{f['exponent_vs_unknowns']:.2f} ~ bonds^{f['exponent_vs_bonds']:.2f}")
    if a.plot:
        plot(cols, a4, a.plot)


if __name__ == "__main__":
    main()
