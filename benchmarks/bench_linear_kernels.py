"""Benchmark: pericem's two Cholesky kernels against faer's on the nominal column's
tangent (SCENARIOS.md C, s = 0.5).

- envelope: `profile_cholesky.rs`, on the band ordering (the column's default);
- supernodal: `supernodal_factor.rs` and `supernodal_solve.rs` on faer's symbolic
  analysis (same ordering, structure and layout as faer's);
- faer: faer's numeric supernodal factorization and solve (the reference).

All three run on the same assembled matrix, alternating call by call so that the
machine's drift hits them alike. Prints the medians, the ratios faer / kernel, the
flop-count bound of one factorization at the dgemm rate measured here
(nnz^2 / n flops, exact for a uniform band), and the rounding difference of each
solution from faer's.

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

from bench_column import dgemm_rate
from pericem import _core
from pericem.scenarios import column


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=41)
    a = ap.parse_args()
    prob = column.spec()["problem"]
    d = _core.linear_kernel_timings(json.dumps(prob), 1.0, a.repeats)
    kinds = ("profile", "own", "faer")
    med = {f"{p}_{k}_s": statistics.median(d[f"{p}_{k}_s"]) for p in ("factorization", "solve") for k in kinds}
    flops = dgemm_rate()
    n = d["unknowns"]
    bound = {k: (d[nk] ** 2 / n) / flops for k, nk in (("profile", "profile_nnz"), ("own", "factor_nnz"))}
    out = {
        "unknowns": n,
        "factor_nnz": {"envelope": d["profile_nnz"], "supernodal": d["factor_nnz"]},
        "supernodes": d["supernodes"],
        "median_s": med,
        "ratio_faer_over": {
            f"{p}_{k}": med[f"{p}_faer_s"] / med[f"{p}_{k}_s"]
            for p in ("factorization", "solve")
            for k in ("profile", "own")
        },
        "factorization_flop_bound_s": bound,
        "factorization_over_bound": {k: med[f"factorization_{k}_s"] / bound[k] for k in bound},
        "measured_dgemm_gflops": flops / 1e9,
        "solution_difference_relative": {
            "envelope": d["solution_difference_profile"],
            "supernodal": d["solution_difference"],
        },
        "repeats": a.repeats,
        "machine": f"{platform.machine()} {platform.system()}, {os.cpu_count()} cores",
        "date": datetime.date.today().isoformat(),
    }
    print(json.dumps(out, indent=1))
    names = {"profile": "envelope", "own": "supernodal", "faer": "faer"}
    for p, unit in (("factorization", 1e3), ("solve", 1e3)):
        print(
            f"\n{p}: "
            + ", ".join(f"{names[k]} {unit * med[f'{p}_{k}_s']:.3f} ms" for k in kinds)
            + "; faer / envelope = "
            + f"{out['ratio_faer_over'][p + '_profile']:.2f}"
            + ", faer / supernodal = "
            + f"{out['ratio_faer_over'][p + '_own']:.2f}"
        )
    print(
        f"flop bound of the envelope factorization {1e3 * bound['profile']:.3f} ms (measured / bound "
        f"{out['factorization_over_bound']['profile']:.1f}); solutions differ from faer's by "
        f"{d['solution_difference_profile']:.1e} (envelope), {d['solution_difference']:.1e} (supernodal)"
    )


if __name__ == "__main__":
    main()
