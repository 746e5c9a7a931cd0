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
  the ``A`` rows of a Saltelli design, or all rows of its first base points in a fixed
  order, see :func:`pool_from_study`, or an LHS whose rows are in random order) and
  report the smallest size at which every ``S_i`` and ``S_Ti`` is within ``tol`` of the
  reference (``n_first``) and the smallest size from which that holds for every larger
  size tried (``n_stable``, the honest number).
* **Transformed QoI** (``transform="log"``): the expansion is fitted to ``log y``, so
  its mean, variance and analytic Sobol' indices are those of ``log y``, *not* of ``y``
  (compare them with Monte-Carlo indices of ``log y``: :func:`sobol_reference`).  Reason:
  the column's times scale like ``1 / D`` over a uniform ``D`` whose lower bound is close
  to 0, a near-pole that no low-degree polynomial in ``D``'s uniform coordinate follows,
  while ``log t ~ -log D`` is much closer to one.  Inputs ``y`` are always in the QoI's
  units (censored runs carry the ``t_max`` substitution of
  :func:`~pericem.studies.analysis.qoi_values`, then are transformed: ``log t_max`` is a
  lower bound just as ``t_max`` is); ``predict`` back-transforms, ``validate`` reports
  the fit on the fitted (log) scale and, under ``*_qoi`` keys, in the QoI's units.  The
  default ``transform=None`` is the untransformed expansion.
* **Hyperbolic truncation** (``q < 1``, Blatman & Sudret 2011): the basis
  ``{alpha : (sum_i alpha_i^q)^(1/q) <= p}`` keeps high univariate degrees and drops
  high-order interactions.  With 11 inputs the total-degree basis (``q = 1``, the
  default) jumps 12, 78, 364, 1365 terms for p = 1..4, so with ``min_ratio = 1.5`` fewer
  than 546 runs allow at most degree 2, far too little for one input with a strongly
  curved effect; ``q = 0.5`` gives 12, 23, 34, 100, 111, 232 terms for p = 1..6
  (every univariate degree up to p; a pair ``(a, b)`` needs
  ``(sqrt(a) + sqrt(b))^2 <= p``, so ``(1, 1)`` enters at p = 4; no triple before p = 9).
  ``fit_pce_select`` accepts several ``q`` and keeps the (degree, q) with the smallest
  LOO error.
* LOO error: a run whose leverage ``h_ii`` is 1 (to 1e-10) cannot be predicted when left
  out, so its LOO error is infinite; a non-finite LOO error never wins the selection.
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
    "hyperbolic_indices",
    "legendre_design_matrix",
    "TRANSFORMS",
    "transform_values",
    "PCE",
    "fit_pce",
    "fit_pce_select",
    "validate",
    "RunsNeeded",
    "runs_needed",
    "pool_from_study",
    "sobol_reference",
    "study_runs_needed",
]

#: Transforms of the QoI the expansion can be fitted to: ``name -> (forward, inverse)``.
TRANSFORMS = {"log": (np.log, np.exp)}


def transform_values(y: np.ndarray, transform: str | None) -> np.ndarray:
    """``y`` on the scale the expansion is fitted to (``None``: unchanged)."""
    y = np.asarray(y, dtype=float)
    if transform is None:
        return y
    if transform not in TRANSFORMS:
        raise ValueError(f"transform: {transform!r} is not one of None, {', '.join(map(repr, TRANSFORMS))}")
    if transform == "log" and not np.all(y > 0):
        raise ValueError(f"transform='log' needs positive values ({int(np.sum(~(y > 0)))} of {y.size} are not)")
    return TRANSFORMS[transform][0](y)


def _inverse(v: np.ndarray, transform: str | None) -> np.ndarray:
    return v if transform is None else TRANSFORMS[transform][1](v)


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


def hyperbolic_indices(d: int, p: int, q: float = 1.0) -> np.ndarray:
    """Multi-indices with ``(sum_i alpha_i^q)^(1/q) <= p``, graded, constant first.

    ``q = 1`` is :func:`total_degree_indices` (same rows, same order); ``0 < q < 1``
    keeps every univariate degree up to ``p`` and fewer interactions.
    """
    if not 0.0 < q <= 1.0:
        raise ValueError(f"q must be in (0, 1] (got {q})")
    if q == 1.0:
        return total_degree_indices(d, p)
    if d < 1 or p < 0:
        raise ValueError("need d >= 1 and p >= 0")
    budget = p**q * (1.0 + 1e-10)
    out: list[tuple[int, ...]] = []

    def rec(prefix: tuple[int, ...], left: float) -> None:
        if len(prefix) == d:
            out.append(prefix)
            return
        k = 0
        while k <= p and k**q <= left:
            rec(prefix + (k,), left - k**q)
            k += 1

    rec((), budget)
    a = np.array(out, dtype=np.int64).reshape(-1, d)
    return a[np.argsort(a.sum(axis=1), kind="stable")]


def _n_terms(d: int, p: int, q: float) -> int:
    return math.comb(d + p, p) if q == 1.0 else int(hyperbolic_indices(d, p, q).shape[0])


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
    """A fitted expansion ``g(y) ~ sum_alpha c_alpha psi_alpha(xi(x))``.

    ``g`` is the identity (``transform=None``) or ``log``; :attr:`mean`,
    :attr:`variance` and :meth:`sobol` are those of ``g(y)``.
    """

    table: InputTable
    alphas: np.ndarray
    coef: np.ndarray
    degree: int
    n_train: int
    loo_error: float  # relative: mean LOO residual^2 / var(g(y_train))
    ridge: float = 0.0
    transform: str | None = None
    q: float = 1.0

    def xi(self, x: np.ndarray) -> np.ndarray:
        return 2.0 * self.table.to_unit(x) - 1.0

    def predict(self, x: np.ndarray, *, transformed: bool = False) -> np.ndarray:
        """The QoI at ``x`` (back-transformed), or ``g(y)`` if ``transformed``."""
        v = legendre_design_matrix(self.xi(x), self.alphas) @ self.coef
        return v if transformed else _inverse(v, self.transform)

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


def fit_pce(
    x: np.ndarray,
    y: np.ndarray,
    table: InputTable,
    degree: int,
    ridge: float = 0.0,
    *,
    transform: str | None = None,
    q: float = 1.0,
) -> PCE:
    """Least-squares (or ridge) fit of a Legendre PCE of ``transform(y)``.

    ``y`` is in the QoI's units; the basis is the total-degree one (``q = 1``) or its
    hyperbolic truncation (:func:`hyperbolic_indices`).
    """
    x = np.asarray(x, dtype=float)
    y = transform_values(y, transform)
    alphas = hyperbolic_indices(len(table), degree, q)
    if ridge == 0.0 and x.shape[0] <= alphas.shape[0]:
        raise ValueError(
            f"degree {degree} has {alphas.shape[0]} terms; least squares needs "
            f"more than that many runs (got {x.shape[0]})"
        )
    psi = legendre_design_matrix(2.0 * table.to_unit(x) - 1.0, alphas)
    if ridge == 0.0:
        q_, r = np.linalg.qr(psi)
        coef = scipy.linalg.solve_triangular(r, q_.T @ y)
        h = np.sum(q_ * q_, axis=1)
    else:
        pen = np.full(alphas.shape[0], ridge)
        pen[0] = 0.0
        a = psi.T @ psi + np.diag(pen)
        coef = scipy.linalg.solve(a, psi.T @ y, assume_a="pos")
        h = np.sum(psi * scipy.linalg.solve(a, psi.T, assume_a="pos").T, axis=1)
    resid = y - psi @ coef
    if np.any(1.0 - h < 1e-10):
        loo = math.inf  # a run the fit cannot predict without it
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            loo = float(np.mean((resid / (1.0 - h)) ** 2) / np.var(y))
    return PCE(table, alphas, coef, degree, x.shape[0], float(loo), ridge, transform, q)


def fit_pce_select(
    x: np.ndarray,
    y: np.ndarray,
    table: InputTable,
    degrees: Sequence[int] = range(1, 16),
    ridge: float = 0.0,
    min_ratio: float = 1.5,
    *,
    transform: str | None = None,
    q: float | Sequence[float] = 1.0,
) -> PCE:
    """Fit every admissible (degree, q) and keep the one with the smallest LOO error.

    A degree is admissible when its basis has at most ``n / min_ratio`` terms.  A
    non-finite LOO error never wins (a plain `<` would keep a NaN that came first); if no
    admissible fit has a finite one (e.g. constant ``y``), the first admissible fit is
    returned.
    """
    n = np.asarray(x).shape[0]
    qs = [float(q)] if np.isscalar(q) else [float(v) for v in q]
    best: PCE | None = None
    first: PCE | None = None
    for qv in qs:
        for p in degrees:
            if _n_terms(len(table), p, qv) * min_ratio > n:
                continue
            fit = fit_pce(x, y, table, p, ridge, transform=transform, q=qv)
            first = first or fit
            if math.isfinite(fit.loo_error) and (best is None or fit.loo_error < best.loo_error):
                best = fit
    if first is None:
        raise ValueError(f"{n} runs are too few for even degree {min(degrees)} (needs {min_ratio} x terms)")
    return best or first


def validate(pce: PCE, x_test: np.ndarray, y_test: np.ndarray) -> dict[str, float]:
    """Held-out ``r2`` and ``rel_rmse`` (RMSE / std of the test outputs).

    ``y_test`` is in the QoI's units.  ``r2`` and ``rel_rmse`` are on the scale the
    expansion was fitted to (``transform(y)``, the scale of its Sobol' indices); for a
    transformed fit, ``r2_qoi`` and ``rel_rmse_qoi`` repeat them in the QoI's units after
    back-transforming the prediction.
    """

    def scores(obs: np.ndarray, pred: np.ndarray) -> tuple[float, float]:
        sse = float(np.sum((obs - pred) ** 2))
        sst = float(np.sum((obs - obs.mean()) ** 2))
        return 1.0 - sse / sst, math.sqrt(sse / obs.size) / float(np.std(obs))

    y_test = np.asarray(y_test, dtype=float)
    g_pred = pce.predict(x_test, transformed=True)
    r2, rel = scores(transform_values(y_test, pce.transform), g_pred)
    out = {"r2": r2, "rel_rmse": rel, "n_test": int(y_test.size)}
    if pce.transform is not None:
        r2_q, rel_q = scores(y_test, _inverse(g_pred, pce.transform))
        out.update({"r2_qoi": r2_q, "rel_rmse_qoi": rel_q})
    return out


@dataclass(frozen=True)
class RunsNeeded:
    n_first: int | None
    n_stable: int | None
    tol: float
    table: pd.DataFrame  # one row per size: n, degree, max errors, validation
    reference: pd.DataFrame | None = None  # the reference indices (study_runs_needed)

    def to_json(self) -> dict[str, Any]:
        out = {
            "n_first": self.n_first,
            "n_stable": self.n_stable,
            "tol": self.tol,
            "by_size": self.table.to_dict(orient="records"),
        }
        if self.reference is not None:
            out["reference"] = self.reference.to_dict(orient="records")
        return out


def default_sizes(n_pool: int, start: int = 50) -> list[int]:
    sizes, n = [], start
    while n < n_pool:
        sizes.append(n)
        n = int(round(n * math.sqrt(2)))
    return sizes + [n_pool]


def runs_needed(
    x_pool: np.ndarray,
    y_pool: np.ndarray,
    table: InputTable,
    ref_S1: np.ndarray,
    ref_ST: np.ndarray,
    *,
    tol: float = 0.02,
    x_test: np.ndarray | None = None,
    y_test: np.ndarray | None = None,
    sizes: Sequence[int] | None = None,
    degrees: Sequence[int] = range(1, 16),
    min_ratio: float = 1.5,
    transform: str | None = None,
    q: float | Sequence[float] = 1.0,
) -> RunsNeeded:
    """Smallest prefix of the pool whose PCE puts every S_i and S_Ti within ``tol``.

    ``y_pool`` / ``y_test`` are in the QoI's units; with ``transform`` the expansion (and
    so its indices) is of ``transform(y)``, and ``ref_S1`` / ``ref_ST`` must be indices
    of that same transformed QoI.  Each row also names the input with the largest error
    (``worst_S1``, ``worst_ST``).
    """
    x_pool = np.asarray(x_pool, float)
    y_pool = np.asarray(y_pool, float)
    ref_S1 = np.asarray(ref_S1, float)
    ref_ST = np.asarray(ref_ST, float)
    sizes = list(sizes) if sizes is not None else default_sizes(x_pool.shape[0])
    names = table.names
    rows = []
    for n in sizes:
        try:
            pce = fit_pce_select(x_pool[:n], y_pool[:n], table, degrees, min_ratio=min_ratio, transform=transform, q=q)
        except ValueError:
            continue
        s = pce.sobol()
        e1 = np.abs(s["S1"] - ref_S1)
        eT = np.abs(s["ST"] - ref_ST)
        row = {
            "n": n,
            "degree": pce.degree,
            "q": pce.q,
            "terms": int(pce.alphas.shape[0]),
            "loo_error": pce.loo_error,
            "max_err_S1": float(e1.max()),
            "worst_S1": names[int(e1.argmax())],
            "max_err_ST": float(eT.max()),
            "worst_ST": names[int(eT.argmax())],
        }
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


def _sobol_pool_rows(n_base: int, d: int, pool: str, holdout: float) -> tuple[np.ndarray, np.ndarray]:
    """Row numbers (training pool in order, held out) of a Saltelli design."""
    step = 2 * d + 2
    rows = np.arange(sobol_rows(n_base, d))
    base, pos = rows // step, rows % step
    if pool == "A":
        return rows[pos == 0], rows[pos == step - 1]
    if pool != "all":
        raise ValueError(f"pool: must be 'A' or 'all' (got {pool!r})")
    n_test = int(round(holdout * n_base))
    if not 1 <= n_test < n_base:
        raise ValueError(f"holdout={holdout} leaves no training or no test base point (N = {n_base})")
    train = base < n_base - n_test
    order = np.r_[rows[train & (pos == 0)], rows[train & (pos == step - 1)], rows[train & (pos > 0) & (pos < step - 1)]]
    return order, rows[~train]


def _base_size(study: Any, n: int | None) -> int:
    """The base size S4 uses: the study's N, or a prefix ``n`` of a Sobol' study (the
    first N' (2d + 2) rows of a Saltelli design are the design of base size N')."""
    if n is None:
        return int(study.definition.n)
    if study.definition.sampler != "sobol":
        raise ValueError(f"n: only a Sobol' study has prefixes (this one is {study.definition.sampler})")
    if not 2 <= n <= study.definition.n:
        raise ValueError(f"n: must be in [2, {study.definition.n}] (got {n})")
    return int(n)


def pool_from_study(
    study: Any, qoi: str, factor: float = 1.0, *, pool: str = "A", holdout: float = 0.25, n: int | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Training pool and held-out set from a finished study (or, with ``n``, from the
    finished prefix of base size ``n`` of a Sobol' study): ``x, y, x_test, y_test``.

    ``y`` values are in the QoI's units with the censoring rule applied (transforms
    belong to the fit: ``fit_pce(..., transform=...)``).

    * sobol study, ``pool="A"`` (default): the ``A`` rows (a nested scrambled Sobol'
      sequence) train, the ``B`` rows (the other half of the same 2d-dimensional points)
      are held out;
    * sobol study, ``pool="all"``: every row of the last ``holdout`` fraction of base
      points is held out (a held-out row shares no coordinate with a training row: the
      ``AB``/``BA`` rows of a base point copy coordinates of its ``A`` and ``B`` rows, so
      holding out only ``B`` while training on ``BA`` or ``AB_D`` rows would leak); the
      pool is, in this order, the ``A`` rows, the ``B`` rows, then the ``AB_k1..AB_kd,
      BA_k1..BA_kd`` rows base point by base point, of the other base points;
    * lhs study: the first 80 % of rows (random order, so a uniform random sample) train,
      the last 20 % are held out.
    """
    from .analysis import _complete_frame, _t_max, qoi_values

    nb = _base_size(study, n)
    sobol = study.definition.sampler == "sobol"
    df = _complete_frame(study, sobol_rows(nb, len(study.inputs)) if sobol else None)
    x = df[study.inputs.names].to_numpy(float)
    y, _ = qoi_values(df, qoi, _t_max(study), factor)
    if sobol:
        assert x.shape[0] == sobol_rows(nb, len(study.inputs))
        tr, te = _sobol_pool_rows(nb, len(study.inputs), pool, holdout)
        return x[tr], y[tr], x[te], y[te]
    cut = int(0.8 * x.shape[0])
    return x[:cut], y[:cut], x[cut:], y[cut:]


def sobol_reference(
    study: Any,
    qoi: str,
    *,
    transform: str | None = None,
    factor: float = 1.0,
    num_resamples: int = 200,
    bootstrap_seed: int | None = None,
    n: int | None = None,
) -> Any:
    """Saltelli Monte-Carlo indices (:class:`~pericem.studies.analysis.SobolIndices`) of
    ``transform(qoi)`` on every run of a sobol study (or of its prefix of base size
    ``n``): the reference for S4.

    The same rows, censoring rule and bootstrap seed as
    :func:`~pericem.studies.analysis.sobol_indices` (which it equals for
    ``transform=None``); the outputs are transformed run by run before the estimators.
    """
    from .analysis import (
        _complete_frame,
        _default_bootstrap_seed,
        _require_sobol,
        _t_max,
        qoi_values,
        sobol_from_outputs,
    )

    _require_sobol(study)
    df = _complete_frame(study, sobol_rows(_base_size(study, n), len(study.inputs)))
    y, cens = qoi_values(df, qoi, _t_max(study), factor)
    label = qoi if transform is None else f"{transform}({qoi})"
    return sobol_from_outputs(
        study.inputs,
        transform_values(y, transform),
        qoi=label,
        num_resamples=num_resamples,
        bootstrap_seed=bootstrap_seed or _default_bootstrap_seed(study),
        censored_fraction=float(cens.mean()),
    )


def study_runs_needed(
    study: Any,
    qoi: str,
    *,
    transform: str | None = None,
    q: float | Sequence[float] = 1.0,
    tol: float = 0.02,
    sizes: Sequence[int] | None = None,
    pool: str = "all",
    holdout: float = 0.25,
    factor: float = 1.0,
    degrees: Sequence[int] = range(1, 16),
    min_ratio: float = 1.5,
    num_resamples: int = 200,
    n: int | None = None,
) -> RunsNeeded:
    """S4 on a finished sobol study (or on its finished prefix of base size ``n``):
    PCEs of ``transform(qoi)`` on growing prefixes of :func:`pool_from_study` against
    :func:`sobol_reference` of the same transformed QoI, validated on the held-out runs.
    ``.reference`` holds the reference with its CI half-widths (``S1_conf``,
    ``ST_conf``)."""
    x, y, xt, yt = pool_from_study(study, qoi, factor, pool=pool, holdout=holdout, n=n)
    ref = sobol_reference(study, qoi, transform=transform, factor=factor, num_resamples=num_resamples, n=n)
    r = runs_needed(
        x,
        y,
        study.inputs,
        ref.S1,
        ref.ST,
        tol=tol,
        x_test=xt,
        y_test=yt,
        sizes=sizes,
        degrees=degrees,
        min_ratio=min_ratio,
        transform=transform,
        q=q,
    )
    f = ref.frame()[["input", "S1", "S1_conf", "ST", "ST_conf"]]
    return RunsNeeded(r.n_first, r.n_stable, r.tol, r.table, f)
