"""Benchmark: one Newton iteration of the un-notched 80 x 10 beam at s = 0.5.

Times assembly, numeric factorization and solve of the Rust core (the backend a run
picks, `linalg/factor.rs`: on the beam the envelope factorization of its band ordering;
symbolic analysis reused) and, in the same run, a plain NumPy/SciPy baseline
on the same problem: vectorised NumPy assembly of the bond tangent (COO -> CSC) and
`scipy.sparse.linalg.splu` on the core's assembled matrix. Prints JSON and a table of
medians over the repeats and the ratios baseline/core.

    python benchmarks/bench_newton_iteration.py [--spacing 0.5] [--repeats 15]
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from pericem import _core
from pericem.problem import build_body
from pericem.scenarios import bending


def numpy_bond_assembly(X, bonds, u, k, dv, vh):
    """Vectorised NumPy assembly of the bond part of the tangent (full symmetric)."""
    i, j = bonds[:, 0], bonds[:, 1]
    xi = X[j] - X[i] + u[j] - u[i]
    r = np.linalg.norm(xi, axis=1)
    L = np.linalg.norm(X[j] - X[i], axis=1)
    e = xi / r[:, None]
    w = dv * dv / vh
    t = k * (r / L - 1.0)
    a = w * k / L
    c = w * t / r
    K = a[:, None, None] * e[:, :, None] * e[:, None, :] + c[:, None, None] * (
        np.eye(2)[None] - e[:, :, None] * e[:, None, :]
    )
    rows, cols, vals = [], [], []
    for p, q, sgn in ((i, i, 1.0), (j, j, 1.0), (i, j, -1.0), (j, i, -1.0)):
        for a_ in range(2):
            for b_ in range(2):
                rows.append(2 * p + a_)
                cols.append(2 * q + b_)
                vals.append(sgn * K[:, a_, b_])
    n = 2 * len(X)
    return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsc()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--spacing", type=float, default=0.5)
    ap.add_argument("--repeats", type=int, default=15)
    a = ap.parse_args()
    spec = bending.spec(a.spacing, displacement=1e-4)
    d = _core.newton_iteration_timings(json.dumps(spec), 1.0, a.repeats)
    n = len(d["col_ptr"]) - 1
    upper = sp.csc_matrix((d["values"], d["row_idx"], d["col_ptr"]), shape=(n, n))
    full = (upper + sp.triu(upper, 1).T).tocsc()
    rhs = -d["residual"]
    body = build_body(spec["body"]["shape"], spec["body"]["spacing"])
    X = body["points"]
    u = np.zeros_like(X)
    k = spec["coefficients"]["c_k"] * spec["material"]["youngs_modulus"]["pristine"] / body["horizon"]
    t_asm, t_lu, t_sol = [], [], []
    for _ in range(a.repeats):
        t = time.perf_counter()
        numpy_bond_assembly(X, body["bonds"], u, k, body["dv"], body["vh"])
        t_asm.append(time.perf_counter() - t)
        t = time.perf_counter()
        lu = spla.splu(full)
        t_lu.append(time.perf_counter() - t)
        t = time.perf_counter()
        x = lu.solve(rhs)
        t_sol.append(time.perf_counter() - t)
    agree = float(np.abs(x - d["step"]).max() / np.abs(x).max())

    def med(v):
        return float(np.median(v))

    res = {
        "case": f"un-notched beam 80x10, s={a.spacing}, one Newton iteration",
        "unknowns": n,
        "bonds": int(d["n_bonds"]),
        "pattern_nnz_upper": int(len(d["values"])),
        "factor_nnz": int(d["factor_nnz"]),
        "repeats": a.repeats,
        "core": {
            "assembly_s": med(d["assembly_s"]),
            "factorization_s": med(d["factorization_s"]),
            "solve_s": med(d["solve_s"]),
        },
        "baseline": {"assembly_s": med(t_asm), "factorization_s": med(t_lu), "solve_s": med(t_sol)},
        "solutions_agree_rel": agree,
        "machine": f"{platform.machine()} {platform.processor() or ''} {platform.system()}".strip(),
        "date": time.strftime("%Y-%m-%d"),
    }
    res["ratio_baseline_over_core"] = {k: res["baseline"][k] / res["core"][k] for k in res["core"]}
    print(json.dumps(res, indent=1))
    print(f"\n{'part':<16}{'core [ms]':>12}{'numpy/scipy [ms]':>18}{'ratio':>8}")
    for k_ in ("assembly_s", "factorization_s", "solve_s"):
        print(
            f"{k_[:-2]:<16}{1e3 * res['core'][k_]:>12.3f}{1e3 * res['baseline'][k_]:>18.3f}{res['ratio_baseline_over_core'][k_]:>8.1f}"
        )


if __name__ == "__main__":
    main()
