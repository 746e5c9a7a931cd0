"""Benchmark: pericem's numeric supernodal Cholesky and triangular solves against faer's,
on the nominal column's tangent (SCENARIOS.md C, s = 0.5).

Both run on the same assembled matrix, the same fill-reducing ordering, the same
supernodal structure and the same factor layout (faer's symbolic analysis), alternating
call by call so that the machine's drift hits both alike. Prints the medians, their
ratio faer / pericem, the flop-count bound of one factorization at the dgemm rate
measured here, and the rounding difference of the two solutions.

    python benchmarks/bench_linear_kernels.py [--repeats 41]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import datetime
import json
import platform
import statistics

from pericem import _core
from pericem.scenarios import column

from bench_column import dgemm_rate


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=41)
    a = ap.parse_args()
    prob = column.spec()["problem"]
    d = _core.linear_kernel_timings(json.dumps(prob), 1.0, a.repeats)
    med = {k: statistics.median(d[k]) for k in ("factorization_own_s", "factorization_faer_s", "solve_own_s", "solve_faer_s")}
    flops = dgemm_rate()
    nnz, n = d["factor_nnz"], d["unknowns"]
    bound = (nnz**2 / n) / flops
    out = {
        "unknowns": n,
        "factor_nnz": nnz,
        "supernodes": d["supernodes"],
        "median_s": med,
        "ratio_factorization_faer_over_own": med["factorization_faer_s"] / med["factorization_own_s"],
        "ratio_solve_faer_over_own": med["solve_faer_s"] / med["solve_own_s"],
        "factorization_flop_bound_s": bound,
        "own_factorization_over_bound": med["factorization_own_s"] / bound,
        "measured_dgemm_gflops": flops / 1e9,
        "solution_difference_relative": d["solution_difference"],
        "repeats": a.repeats,
        "machine": f"{platform.machine()} {platform.system()}, {os.cpu_count()} cores",
        "date": datetime.date.today().isoformat(),
    }
    print(json.dumps(out, indent=1))
    print(f"\nfactorization: pericem {1e3 * med['factorization_own_s']:.2f} ms, faer {1e3 * med['factorization_faer_s']:.2f} ms "
          f"(faer / pericem = {out['ratio_factorization_faer_over_own']:.2f}); flop bound {1e3 * bound:.2f} ms")
    print(f"solve: pericem {1e3 * med['solve_own_s']:.3f} ms, faer {1e3 * med['solve_faer_s']:.3f} ms "
          f"(faer / pericem = {out['ratio_solve_faer_over_own']:.2f}); solutions differ by {d['solution_difference']:.1e} (relative)")


if __name__ == "__main__":
    main()
