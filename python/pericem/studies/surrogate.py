"""S4: polynomial-chaos surrogate with analytic Sobol' indices.

Decisions
---------
* Inputs are independent uniforms, so the orthonormal family is Legendre: on
  ``xi = 2 (x - lower) / (upper - lower) - 1`` in ``[-1, 1]`` with density 1/2,
  ``psi_n(xi) = sqrt(2 n + 1) P_n(xi)`` has ``E[psi_m psi_n] = delta_mn``.
* Total-degree basis ``{alpha : |alpha| <= p}`` (``C(d + p, p)`` terms).
* Fit by ordinary least squares through a QR factorisation (stable, and the hat-matrix
  diagonal comes for free); optional ridge (``ridge > 0``, constant term unpenalised) via
  the regularised normal equations.  No LARS/sparse selection: the point is a simple,
  auditable surrogate.
* Degree selection by the analytic leave-one-out error ``e_i = r_i / (1 - h_ii)``
  (Blatman & Sudret), among degrees whose basis is at most ``n / min_ratio`` terms, so the
  choice needs no extra runs and no random split.
* Because the basis is orthonormal, ``Var Y = sum_{alpha != 0} c_alpha^2``, and
  ``S_i`` sums the terms that depend on ``x_i`` only, ``S_Ti`` those that involve
  ``x_i``, ``S_ij`` those that involve exactly ``x_i`` and ``x_j`` (the interaction part,
  the quantity SALib's second-order estimator targets).
* Validation on held-out runs: ``R^2 = 1 - SSE/SST`` and relative RMSE
  ``RMSE / std(y_test)``.
* Runs needed (S4 report): fit on growing prefixes of a pool of runs (a nested design:
  the ``A`` rows of a Saltelli design, or an LHS whose rows are in random order) and
  report the smallest size at which every ``S_i`` and ``S_Ti`` is within ``tol`` of the
  reference (``n_first``) and the smallest size from which that holds for every larger
  size tried (``n_stable``, the honest number).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
import pandas as pd
import scipy.linalg

from .inputs import InputTable
from .samplers import sobol_rows

__all__ = [
    "total_degree_indices",
    "legendre_design_matrix",
    "PCE",
    "fit_pce",
    "fit_pce_select",
    "validate",
    "RunsNeeded",
    "runs_needed",
    "pool_from_study",
]


def _total_degree(d: int, p: int) -> tuple[tuple[int, ...], ...]:
    out: list[tuple[int, ...]] = []

    def rec(prefix: tuple[int, ...], left: int, total: int) -> None:
        if len(prefix) == d - 1:
            out.append(prefix + (total - sum(prefix),))
            return
        for k in range(left, -1, -1):
            rec(prefix + (k,), left - k, total)

    for total in range(p + 1):
        rec((), total, total) if d > 1 else out.append((total,))
    return tuple(out)


def total_degree_indices(d: int, p: int) -> np.ndarray:
    """Multi-indices with ``|alpha| <= p`` (graded order, constant first), ``(P, d)``."""
    if d < 1 or p < 0:
        raise ValueError("need d >= 1 and p >= 0")
    return np.array(_total_degree(d, p), dtype=np.int64).reshape(-1, d)


def _legendre_1d(xi: np.ndarray, p: int) -> np.ndarray:
    """Orthonormal Legendre values ``psi_0..psi_p`` at ``xi``: shape ``(p + 1, n)``."""
    v = np.empty((p + 1, xi.size))
    v[0] = 1.0
    if p >= 1:
        v[1] = xi
    for n in range(1, p):
        v[n + 1] = ((2 * n + 1) * xi * v[n] - n * v[n - 1]) / (n + 1)
    return v * np.sqrt(2 * np.arange(p + 1) + 1)[:, None]


def legendre_design_matrix(xi: np.ndarray, alphas: np.ndarray) -> np.ndarray:
    """``Psi[k, m] = prod_j psi_{alpha_mj}(xi_kj)`` for points ``xi`` in ``[-1, 1]^d``."""
    xi = np.atleast_2d(np.asarray(xi, dtype=float))
    p = int(alphas.max()) if alphas.size else 0
    psi = np.ones((xi.shape[0], alphas.shape[0]))
    for j in range(xi.shape[1]):
        v = _legendre_1d(xi[:, j], p)  # (p+1, n)
        psi *= v[alphas[:, j]].T
    return psi


@dataclass(frozen=True)
class PCE:
    """A fitted expansion ``y ~ sum_alpha c_alpha psi_alpha(xi(x))``."""

    table: InputTable
    alphas: np.ndarray
    coef: np.ndarray
    degree: int
    n_train: int
    loo_error: float  # relative: mean LOO residual^2 / var(y_train)
    ridge: float = 0.0

    def xi(self, x: np.ndarray) -> np.ndarray:
        return 2.0 * self.table.to_unit(x) - 1.0

    def predict(self, x: np.ndarray) -> np.ndarray:
        return legendre_design_matrix(self.xi(x), self.alphas) @ self.coef

    @property
    def mean(self) -> float:
        return float(self.coef[0])

    @property
    def variance(self) -> float:
        return float(np.sum(self.coef[1:] ** 2))

    def sobol(self) -> dict[str, np.ndarray]:
        """Analytic ``S1`` (d), ``ST`` (d), ``S2`` (d x d, upper triangle, NaN elsewhere)."""
        d = len(self.table)
        c2 = self.coef**2
        var = float(c2[1:].sum())
        active = self.alphas > 0
        n_active = active.sum(axis=1)
        s1 = np.array([c2[(n_active == 1) & active[:, i]].sum() for i in range(d)]) / var
        st = np.array([c2[active[:, i]].sum() for i in range(d)]) / var
        s2 = np.full((d, d), np.nan)
        for i in range(d):
            for j in range(i + 1, d):
                sel = (n_active == 2) & active[:, i] & active[:, j]
                s2[i, j] = c2[sel].sum() / var
        return {"S1": s1, "ST": st, "S2": s2}


def fit_pce(x: np.ndarray, y: np.ndarray, table: InputTable, degree: int,
            ridge: float = 0.0) -> PCE:
    """Least-squares (or ridge) fit of a total-degree Legendre PCE."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    alphas = total_degree_indices(len(table), degree)
    if ridge == 0.0 and x.shape[0] <= alphas.shape[0]:
        raise ValueError(f"degree {degree} has {alphas.shape[0]} terms; least squares needs "
                         f"more than that many runs (got {x.shape[0]})")
    psi = legendre_design_matrix(2.0 * table.to_unit(x) - 1.0, alphas)
    if ridge == 0.0:
        q, r = np.linalg.qr(psi)
        coef = scipy.linalg.solve_triangular(r, q.T @ y)
        h = np.sum(q * q, axis=1)
    else:
        pen = np.full(alphas.shape[0], ridge)
        pen[0] = 0.0
        a = psi.T @ psi + np.diag(pen)
        coef = scipy.linalg.solve(a, psi.T @ y, assume_a="pos")
        h = np.sum(psi * scipy.linalg.solve(a, psi.T, assume_a="pos").T, axis=1)
    resid = y - psi @ coef
    with np.errstate(divide="ignore", invalid="ignore"):
        loo = np.mean((resid / (1.0 - h)) ** 2) / np.var(y)
    return PCE(table, alphas, coef, degree, x.shape[0], float(loo), ridge)


def fit_pce_select(x: np.ndarray, y: np.ndarray, table: InputTable,
                   degrees: Sequence[int] = range(1, 16), ridge: float = 0.0,
                   min_ratio: float = 1.5) -> PCE:
    """Fit every admissible degree and keep the one with the smallest LOO error."""
    n = np.asarray(x).shape[0]
    best: PCE | None = None
    for p in degrees:
        terms = math.comb(len(table) + p, p)
        if terms * min_ratio > n:
            break
        fit = fit_pce(x, y, table, p, ridge)
        if best is None or (math.isfinite(fit.loo_error) and fit.loo_error < best.loo_error):
            best = fit
    if best is None:
        raise ValueError(f"{n} runs are too few for even degree {min(degrees)} "
                         f"(needs {min_ratio} x terms)")
    return best


def validate(pce: PCE, x_test: np.ndarray, y_test: np.ndarray) -> dict[str, float]:
    """Held-out ``r2`` and ``rel_rmse`` (RMSE / std of the test outputs)."""
    y_test = np.asarray(y_test, dtype=float)
    pred = pce.predict(x_test)
    sse = float(np.sum((y_test - pred) ** 2))
    sst = float(np.sum((y_test - y_test.mean()) ** 2))
    return {"r2": 1.0 - sse / sst, "rel_rmse": math.sqrt(sse / y_test.size) / float(np.std(y_test)),
            "n_test": int(y_test.size)}


@dataclass(frozen=True)
class RunsNeeded:
    n_first: int | None
    n_stable: int | None
    tol: float
    table: pd.DataFrame  # one row per size: n, degree, max errors, validation

    def to_json(self) -> dict[str, Any]:
        return {"n_first": self.n_first, "n_stable": self.n_stable, "tol": self.tol,
                "by_size": self.table.to_dict(orient="records")}


def default_sizes(n_pool: int, start: int = 50) -> list[int]:
    sizes, n = [], start
    while n < n_pool:
        sizes.append(n)
        n = int(round(n * math.sqrt(2)))
    return sizes + [n_pool]


def runs_needed(x_pool: np.ndarray, y_pool: np.ndarray, table: InputTable,
                ref_S1: np.ndarray, ref_ST: np.ndarray, *, tol: float = 0.02,
                x_test: np.ndarray | None = None, y_test: np.ndarray | None = None,
                sizes: Sequence[int] | None = None, degrees: Sequence[int] = range(1, 16),
                min_ratio: float = 1.5) -> RunsNeeded:
    """Smallest prefix of the pool whose PCE puts every S_i and S_Ti within ``tol``."""
    x_pool = np.asarray(x_pool, float)
    y_pool = np.asarray(y_pool, float)
    sizes = list(sizes) if sizes is not None else default_sizes(x_pool.shape[0])
    rows = []
    for n in sizes:
        try:
            pce = fit_pce_select(x_pool[:n], y_pool[:n], table, degrees, min_ratio=min_ratio)
        except ValueError:
            continue
        s = pce.sobol()
        row = {"n": n, "degree": pce.degree, "terms": int(pce.alphas.shape[0]),
               "loo_error": pce.loo_error,
               "max_err_S1": float(np.max(np.abs(s["S1"] - ref_S1))),
               "max_err_ST": float(np.max(np.abs(s["ST"] - ref_ST)))}
        if x_test is not None and y_test is not None:
            row.update({f"test_{k}": v for k, v in validate(pce, x_test, y_test).items()})
        row["within_tol"] = row["max_err_S1"] <= tol and row["max_err_ST"] <= tol
        rows.append(row)
    table_ = pd.DataFrame(rows)
    ok = table_["within_tol"].to_numpy(bool) if rows else np.zeros(0, bool)
    n_first = int(table_["n"][ok.argmax()]) if ok.any() else None
    n_stable = None
    for k in range(len(ok)):
        if ok[k:].all():
            n_stable = int(table_["n"].iloc[k])
            break
    return RunsNeeded(n_first, n_stable, tol, table_)


def pool_from_study(study: Any, qoi: str, factor: float = 1.0
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Training pool and held-out set from a finished study: ``x, y, x_test, y_test``.

    * sobol study: the ``A`` rows (a nested scrambled Sobol' sequence) train, the ``B``
      rows (the other half of the same 2d-dimensional points) are held out;
    * lhs study: the first 80 % of rows (random order, so a uniform random sample) train,
      the last 20 % are held out.
    """
    from .analysis import _complete_frame, _t_max, qoi_values

    df = _complete_frame(study)
    x = df[study.inputs.names].to_numpy(float)
    y, _ = qoi_values(df, qoi, _t_max(study), factor)
    if study.definition.sampler == "sobol":
        step = 2 * len(study.inputs) + 2
        assert x.shape[0] == sobol_rows(study.definition.n, len(study.inputs))
        return x[0::step], y[0::step], x[step - 1::step], y[step - 1::step]
    cut = int(0.8 * x.shape[0])
    return x[:cut], y[:cut], x[cut:], y[cut:]
