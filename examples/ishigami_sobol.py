"""The study machinery on a function with known Sobol' indices (Ishigami).

    python examples/ishigami_sobol.py [--n 1024] [--workers 2]

Creates a Saltelli design in a temporary study directory, runs it on a Dask
LocalCluster, and compares the estimated first-order and total indices (95 % bootstrap
half-widths) with the closed form, f = sin x1 + a sin^2 x2 + b x3^4 sin x1 on
[-pi, pi]^3, a = 7, b = 0.1. The same commands run the column: `model="column"`."""

import argparse
import math
import tempfile

import numpy as np

from pericem.studies.analysis import sobol_indices
from pericem.studies.execution import run_study
from pericem.studies.study import Study

A, B = 7.0, 0.1


def closed_form(a: float = A, b: float = B) -> tuple[np.ndarray, np.ndarray]:
    pi = math.pi
    v1 = 0.5 * (1 + b * pi**4 / 5) ** 2
    v2 = a**2 / 8
    v13 = b**2 * pi**8 * (1 / 18 - 1 / 50)
    v = v1 + v2 + v13
    return np.array([v1, v2, 0.0]) / v, np.array([v1 + v13, v2, v13]) / v


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=1024, help="Sobol' base size (a power of two)")
    ap.add_argument("--workers", type=int, default=1)
    a = ap.parse_args()
    S1_ref, ST_ref = closed_form()
    with tempfile.TemporaryDirectory() as d:
        study = Study.create(f"{d}/ishigami", model="ishigami", sampler="sobol", n=a.n, seed=1)
        summary = run_study(study, workers=a.workers, progress=False)
        print(f"{summary.done} of {summary.total} runs done, {summary.failed} failed, {summary.elapsed_s:.1f} s")
        si = sobol_indices(study, "y")
    inside = 0
    for k, name in enumerate(si.names):
        ok1 = abs(si.S1[k] - S1_ref[k]) <= si.S1_conf[k]
        okT = abs(si.ST[k] - ST_ref[k]) <= si.ST_conf[k]
        inside += int(ok1) + int(okT)
        print(
            f"{name}: S1 = {si.S1[k]:.3f} +- {si.S1_conf[k]:.3f} (exact {S1_ref[k]:.3f})   "
            f"ST = {si.ST[k]:.3f} +- {si.ST_conf[k]:.3f} (exact {ST_ref[k]:.3f})"
        )
    print(f"{inside} of {2 * len(si.names)} exact indices inside the 95 % intervals")


if __name__ == "__main__":
    main()
