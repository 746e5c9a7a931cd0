"""Benchmark: one nominal column run to failure at s = 0.5 (SCENARIOS.md C).

Median wall time over several runs, the split into transport, bond-loop assembly,
numeric factorization, triangular solves and the rest (PCG vector work, Woodbury dense
products, breakage bookkeeping), solver counts, the projected wall time of the
240,000-run Sobol study on this machine's cores, and the ratio of the measured time to a
lower bound from the same run's work counts:

- factorization: flops >= nnz(L)^2 / n per factorization (Cauchy-Schwarz on the column
  counts: sum c_j^2 >= (sum c_j)^2 / n), at the single-core dgemm rate measured here;
- triangular solves: each counted pass reads the factor twice (forward and backward),
  8 bytes per entry, at the cache-resident copy bandwidth measured here (the factor,
  0.9 MB, stays in cache). A Woodbury push is one forward pass shared by its new
  columns and a right-hand side (which reads the whole factor) plus one backward pass:
  counted once, it reads the factor exactly twice; its extra columns are not charged;
- bond loop: 40 bytes read per bond and evaluation (ends, reference vector, limits),
  plus 128 bytes of tangent blocks written per bond and tangent evaluation.

It also splits the run by phase, from runs stopped early (a run is deterministic, so a
run to t_max repeats the full run's first cycles exactly): the cycles before the one
that breaks the first bond (t_f), those from it up to the failure cycle, and the failure
cycle itself (its final breakage cascade and failing solves). Work counts are exact
differences; times are differences of medians over the same repeats.

    python benchmarks/bench_column.py [--repeats 7]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # single-core peak, like the core's Par::Seq

import argparse
import json
import platform
import time

import numpy as np

from pericem.scenarios import column


def dgemm_rate(n: int = 768, repeats: int = 5) -> float:
    a = np.random.default_rng(0).standard_normal((n, n))
    b = a.T.copy()
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        a @ b
        best = min(best, time.perf_counter() - t)
    return 2.0 * n**3 / best


def cache_copy_bandwidth(nbytes: int = 1 << 20, repeats: int = 100, batches: int = 7) -> float:
    """Read + write bytes per second of a copy whose working set stays in cache: the
    best of several batches (the fastest observed rate keeps the bound a bound)."""
    src = np.ones(nbytes // 8)
    dst = np.empty_like(src)
    np.copyto(dst, src)
    best = float("inf")
    for _ in range(batches):
        t = time.perf_counter()
        for _ in range(repeats):
            np.copyto(dst, src)
        best = min(best, time.perf_counter() - t)
    return 2.0 * nbytes * repeats / best


def lower_bound(st: dict, flops: float, bw: float) -> dict:
    nnz, n = st["factor_nnz"], st["unknowns"]
    fact = st["factorizations"] * (nnz**2 / n) / flops
    solve = st["triangular_solves"] * 2 * nnz * 8 / bw
    bonds = (st["evaluations"] * 40 + st["hessian_evaluations"] * 128) * st["bonds"] / bw
    return {"factorization_s": fact, "solves_s": solve, "bond_loop_s": bonds, "total_s": fact + solve + bonds}


PHASE_KEYS = (
    "wall_s",
    "mechanics_s",
    "assembly_s",
    "factorization_s",
    "solve_s",
    "cycles",
    "newton_iterations",
    "breakage_rounds",
    "factorizations",
    "triangular_solves",
    "evaluations",
    "hessian_evaluations",
    "bonds_broken",
)


def phase_split(t_f: float, t_F: float, full: list[dict], repeats: int) -> dict:
    """Work and median time of the three phases (before t_f's cycle, up to the failure
    cycle, the failure cycle), from runs stopped before the t_f and t_F cycles."""
    dt = column.spec()["transport"]["dt"]
    # a run stops before a cycle whose solve (after its first transport step) would
    # come after t_max: t_max = t - dt ends just before the cycle that solves at t
    before_f = [column.run(t_max=t_f - dt).stats for _ in range(repeats)]
    before_F = [column.run(t_max=t_F - dt).stats for _ in range(repeats)]

    def med(runs, k):
        return float(np.median([r[k] for r in runs]))

    out = {}
    for name, hi, lo in (
        ("before_t_f", before_f, None),
        ("t_f_to_failure_cycle", before_F, before_f),
        ("failure_cycle", full, before_F),
    ):
        out[name] = {k: med(hi, k) - (med(lo, k) if lo is not None else 0.0) for k in PHASE_KEYS}
    total = med(full, "wall_s")
    for v in out.values():
        v["share_of_wall"] = v["wall_s"] / total
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=7)
    a = ap.parse_args()
    runs = [column.run() for _ in range(a.repeats)]
    wall = [r.stats["wall_s"] for r in runs]
    k = int(np.argsort(wall)[len(wall) // 2])
    med = runs[k]
    st = med.stats
    flops = dgemm_rate()
    bw = cache_copy_bandwidth()
    lb = lower_bound(st, flops, bw)
    cores = os.cpu_count() or 1
    median = float(np.median(wall))
    split = {
        "transport_s": st["transport_s"],
        "assembly_s": st["assembly_s"],
        "factorization_s": st["factorization_s"],
        "triangular_solves_s": st["solve_s"],
        "rest_of_mechanics_s": st["mechanics_s"] - st["assembly_s"] - st["factorization_s"] - st["solve_s"],
        "outside_mechanics_and_transport_s": st["wall_s"] - st["transport_s"] - st["mechanics_s"],
    }
    res = {
        "case": "nominal column 4 x 24, s = 0.5, dt = 0.001 yr, m = 2",
        "t_f": med.t_f,
        "t_F": med.t_F,
        "criterion": med.criterion,
        "median_wall_s": median,
        "all_wall_s": wall,
        "split_of_median_run": split,
        "stats": st,
        "phases": (
            phase_split(med.t_f, med.t_F, [r.stats for r in runs], a.repeats)
            if med.t_f is not None and med.t_F is not None
            else None
        ),
        "measured_dgemm_gflops": flops / 1e9,
        "measured_cache_copy_gbs": bw / 1e9,
        "lower_bound": lb,
        "ratio_to_lower_bound": median / lb["total_s"],
        "target_s": 0.3,
        "ratio_to_target": median / 0.3,
        "projected_240k_study_h": 240000 * median / cores / 3600,
        "machine": f"{platform.machine()} {platform.system()}, {cores} cores",
        "date": time.strftime("%Y-%m-%d"),
    }
    print(json.dumps(res, indent=1))
    print(
        f"\nmedian {median:.3f} s (target 0.3 s, ratio {res['ratio_to_target']:.2f}); "
        + ", ".join(f"{k[:-2]} {v:.3f} s" for k, v in split.items())
        + f"\nlower bound {lb['total_s']:.3f} s (factorization {lb['factorization_s']:.3f}, solves {lb['solves_s']:.3f}, "
        f"bond loop {lb['bond_loop_s']:.3f}) at {flops / 1e9:.1f} GFLOP/s and {bw / 1e9:.1f} GB/s: measured / bound = "
        f"{res['ratio_to_lower_bound']:.1f}"
        + "".join(
            f"\n  {name}: {v['share_of_wall']:.0%} of the wall ({v['wall_s']:.3f} s), {v['cycles']:.0f} cycles, "
            f"{v['newton_iterations']:.0f} Newton iterations, {v['breakage_rounds']:.0f} breakage rounds, "
            f"{v['factorizations']:.0f} factorizations, {v['triangular_solves']:.0f} solve passes, "
            f"{v['bonds_broken']:.0f} bonds broken"
            for name, v in (res["phases"] or {}).items()
        )
        + f"\n240k-run study ~{res['projected_240k_study_h']:.1f} h on {cores} cores"
    )


if __name__ == "__main__":
    main()
