"""Benchmark: the two linear-solver backends on one assembled tangent.

- envelope: pericem's envelope factorization (`linalg/envelope.rs`) on the best band
  ordering;
- faer: faer's supernodal factorization and solve (`linalg/faer_llt.rs`) on the
  ordering with the fewest factor entries (AMD or a band ordering).

Problems: the nominal column (SCENARIOS.md C, s = 0.5; the envelope is its backend)
or a square plate in three-point bending (`--plate L`, side L cm, spacing `--spacing`;
no band ordering wins there and faer's is the backend). Both backends run on the same
matrix, alternating call by call so that the machine's drift hits them alike. Prints
the medians, the ratio faer / envelope, the flop-count bound of one envelope
factorization at the dgemm rate measured here (nnz^2 / n flops, exact for a uniform
band), and the rounding difference of the two solutions.

    python benchmarks/bench_linear_kernels.py [--repeats 41] [--plate 20 --spacing 0.5]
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
from pericem.scenarios import bending, column


def plate(side: float, spacing: float) -> dict:
    """A side x side plate on two slider pins at 0.1 and 0.9 side, loaded at the top
    centre (the bending scenario's supports on a square body)."""
    prob = bending.spec(spacing, displacement=1e-4)
    prob["body"]["shape"]["max"] = [side, side]
    for c, x in zip(prob["constraints"], ([0.1 * side, 0.0], [0.9 * side, 0.0], [0.5 * side, side])):
        c["region"]["centre"] = x
        c["centre"] = x
    return prob


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=41)
    ap.add_argument("--plate", type=float, help="side of a square plate [cm] instead of the column")
    ap.add_argument("--spacing", type=float, default=0.5)
    a = ap.parse_args()
    prob = plate(a.plate, a.spacing) if a.plate else column.spec()["problem"]
    d = _core.linear_kernel_timings(json.dumps(prob), 1.0, a.repeats)
    kinds = ("envelope", "faer")
    med = {f"{p}_{k}_s": statistics.median(d[f"{p}_{k}_s"]) for p in ("factorization", "solve") for k in kinds}
    flops = dgemm_rate()
    n = d["unknowns"]
    bound = (d["envelope_nnz"] ** 2 / n) / flops
    out = {
        "problem": f"plate {a.plate} cm, s = {a.spacing}" if a.plate else "nominal column, s = 0.5",
        "unknowns": n,
        "backend": d["backend"],
        "factor_nnz": {k: d[f"{k}_nnz"] for k in kinds},
        "median_s": med,
        "ratio_faer_over_envelope": {
            p: med[f"{p}_faer_s"] / med[f"{p}_envelope_s"] for p in ("factorization", "solve")
        },
        "envelope_factorization_flop_bound_s": bound,
        "envelope_factorization_over_bound": med["factorization_envelope_s"] / bound,
        "measured_dgemm_gflops": flops / 1e9,
        "solution_difference_relative": d["solution_difference"],
        "repeats": a.repeats,
        "machine": f"{platform.machine()} {platform.system()}, {os.cpu_count()} cores",
        "date": datetime.date.today().isoformat(),
    }
    print(json.dumps(out, indent=1))
    for p in ("factorization", "solve"):
        print(
            f"\n{p}: "
            + ", ".join(f"{k} {1e3 * med[f'{p}_{k}_s']:.3f} ms" for k in kinds)
            + f"; faer / envelope = {out['ratio_faer_over_envelope'][p]:.2f}"
        )
    print(
        f"backend of a run: {d['backend']}; flop bound of the envelope factorization {1e3 * bound:.3f} ms "
        f"(measured / bound {out['envelope_factorization_over_bound']:.1f}); the solutions differ by "
        f"{d['solution_difference']:.1e}"
    )


if __name__ == "__main__":
    main()
