"""Probability of failure by time t, and service-life quantiles, from a study's runs.

The engineering question behind S3 is "how likely is the column to have cracked, or
failed, by year t?". Its estimate is the empirical distribution function of t_f and of
t_F over the study's runs:

    P(T <= t)  ~  #{runs with T <= t} / n,   0 <= t < t_max.

Decisions
---------
* **No censoring rule is needed, and none is used.** A run censored at t_max has
  T > t_max, so for every t < t_max it is counted exactly (as "not yet"); the curve is
  the same for any substitution factor (a test checks it) and stops at t_max, where the
  estimate of P(T <= t_max) is 1 - (censored fraction). The t_max substitution of the
  indices (analysis.py) is not involved.
* **Pointwise intervals** are Wilson score intervals of a binomial proportion: the
  estimate k/n of k runs with T <= t out of n, and a sample size m for its variance.
  With m = n this is the binomial Wilson interval (SciPy's
  ``binomtest(k, n).proportion_ci(method="wilson")``, a test checks both agree); the
  estimate is always in [0, 1] and so is the interval, all runs failed or none. For a
  Latin hypercube of n runs m is n - 1: Owen (1997, "Monte Carlo
  variance of scrambled net quadrature"; for LHS: Owen 1997, Statistics & Probability
  Letters 33) shows Var_LHS <= n / (n - 1) Var_MC for every square-integrable function,
  the indicator 1{T <= t} included, so the interval is at least as wide as the iid one
  would need. For the rows of a Saltelli (scrambled Sobol') design, which have the
  inputs' distribution row by row but are not independent, the interval is the iid
  one and labelled so (``interval: "iid"``): no such bound is claimed.
* **Quantiles** (the time by which a fraction p has failed: a service life at
  reliability 1 - p) get the distribution-free order-statistic interval: ranks l, u
  with P(l <= Binomial(n, p) < u) >= conf, so [T_(l), T_(u)] covers the p-quantile with at
  least conf for iid runs. A quantile or upper bound beyond the uncensored runs (or
  beyond the largest run) is None, never extrapolated; with too few runs for a lower
  rank, the lower bound is 0.
* A one-at-a-time design is not a sample of the inputs' distribution and is refused.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
import pandas as pd
from scipy import stats

from .qoi import _t_max, distribution_rows, qoi_values
from .study import Study

__all__ = ["failure_curve", "quantile_interval", "study_failure_probability", "DEFAULT_PROBABILITIES"]

DEFAULT_PROBABILITIES = (0.01, 0.05, 0.1, 0.5)


def wilson_interval(
    k: np.ndarray, n: int, conf_level: float = 0.95, *, n_eff: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Wilson score interval of the proportion k/n of k successes in n trials, with the
    variance of a sample of ``n_eff`` (default n; an LHS's n - 1, module doc). The
    proportion is k/n whatever ``n_eff`` is, so it and the interval stay in [0, 1]."""
    if n < 1 or (n_eff is not None and not n_eff > 0):
        raise ValueError(f"n: must be >= 1 and n_eff > 0 (got n = {n}, n_eff = {n_eff})")
    m = float(n if n_eff is None else n_eff)
    z = stats.norm.ppf(0.5 + conf_level / 2)
    p = np.asarray(k, dtype=float) / n
    if np.any((p < 0) | (p > 1)):
        raise ValueError(f"k: must be in [0, n = {n}]")
    centre = (p + z * z / (2 * m)) / (1 + z * z / m)
    half = z * np.sqrt(p * (1 - p) / m + z * z / (4 * m * m)) / (1 + z * z / m)
    return np.clip(centre - half, 0.0, 1.0), np.clip(centre + half, 0.0, 1.0)


def failure_curve(
    values: np.ndarray,
    censored: np.ndarray,
    times: Sequence[float],
    *,
    t_max: float | None,
    n_eff: float | None = None,
    conf_level: float = 0.95,
) -> pd.DataFrame:
    """P(T <= t) at each time with its pointwise interval. Censored runs count as
    T > t_max; times at or beyond t_max are refused when any run is censored."""
    values = np.asarray(values, dtype=float)
    censored = np.asarray(censored, dtype=bool)
    times = np.asarray(times, dtype=float)
    if values.shape != censored.shape or values.ndim != 1 or values.size < 2:
        raise ValueError("values and censored: two 1-D arrays of the same length >= 2")
    if censored.any() and (t_max is None or np.any(times >= t_max)):
        raise ValueError(f"times: must be < t_max = {t_max} when runs are censored (beyond it nothing is known)")
    if np.any(~censored & ~np.isfinite(values)):
        raise ValueError("values: an uncensored run has no finite time")
    event = np.sort(values[~censored])
    k = np.searchsorted(event, times, side="right")
    n = values.size
    lo, hi = wilson_interval(k, n, conf_level, n_eff=n_eff)
    return pd.DataFrame({"t": times, "P": k / n, "P_lo": lo, "P_hi": hi, "failed": k})


def quantile_interval(values: np.ndarray, censored: np.ndarray, p: float, conf_level: float = 0.95) -> dict[str, Any]:
    """The p-quantile of T with a distribution-free interval from order statistics.
    Entries beyond the uncensored runs are None (the quantity exceeds t_max)."""
    if not 0.0 < p < 1.0:
        raise ValueError(f"p: must be in (0, 1), got {p!r}")
    values = np.asarray(values, dtype=float)
    censored = np.asarray(censored, dtype=bool)
    n = values.size
    # censored runs sort last (they are beyond every event)
    ordered = np.sort(np.where(censored, np.inf, values))
    alpha = 1.0 - conf_level
    # ranks (1-based): l = largest with P(B < l) <= alpha/2, u = smallest with P(B >= u) <= alpha/2
    l = int(stats.binom.ppf(alpha / 2, n, p))  # P(B <= l - 1) <= alpha/2
    u = int(stats.binom.ppf(1 - alpha / 2, n, p)) + 1  # P(B >= u) <= alpha/2
    coverage = float(stats.binom.cdf(u - 1, n, p) - stats.binom.cdf(l - 1, n, p))

    def at(rank: int) -> float | None:
        if rank < 1 or rank > n or not np.isfinite(ordered[rank - 1]):
            return None
        return float(ordered[rank - 1])

    est = at(int(np.ceil(n * p)))
    # no lower rank at this n: times are >= 0, so 0 is the bound
    return {"p": p, "value": est, "lo": at(l) if l >= 1 else 0.0, "hi": at(u), "ranks": [l, u], "coverage": coverage}


def _rows_and_interval(study: Study, n: int | None) -> tuple[pd.DataFrame, float, str]:
    df = distribution_rows(study, n)
    if study.definition.sampler == "sobol":
        return df, float(len(df)), "iid formula (Saltelli rows: no bound claimed)"
    return df, float(len(df) - 1), "lhs (n - 1, Owen's bound)"


def study_failure_probability(
    study: Study,
    qois: Sequence[str] = ("t_f", "t_F"),
    *,
    times: Sequence[float] | None = None,
    probabilities: Sequence[float] = DEFAULT_PROBABILITIES,
    n: int | None = None,
    conf_level: float = 0.95,
    n_times: int = 201,
) -> dict[str, Any]:
    """Failure-probability curves and quantiles of each QoI over the study's runs (all
    rows of an LHS; the first ``n`` base points' rows of a Sobol' design)."""
    df, n_eff, interval = _rows_and_interval(study, n)
    t_max = _t_max(study)
    out: dict[str, Any] = {
        "n_runs": len(df),
        "t_max": t_max,
        "interval": interval,
        "conf_level": conf_level,
        "qois": {},
    }
    for q in qois:
        values, cens = qoi_values(df, q, t_max, 1.0)
        if times is None:
            # geometric from the earliest event to t_max (or the last event): the
            # failure times of a study spread over decades
            event = values[~cens]
            top = t_max if t_max is not None and cens.any() else float(values.max())
            low = float(event.min()) if event.size and event.min() > 0 else 1e-3 * top
            grid = np.geomspace(low, top, n_times)
            if cens.any():
                grid[-1] = np.nextafter(top, 0.0)  # just below t_max, where P is still known
        else:
            grid = np.asarray(times, dtype=float)
        curve = failure_curve(values, cens, grid, t_max=t_max, n_eff=n_eff, conf_level=conf_level)
        out["qois"][q] = {
            "censored_fraction": float(cens.mean()),
            "curve": curve,
            "quantiles": [quantile_interval(values, cens, p, conf_level) for p in probabilities],
        }
    return out


def to_json(result: dict[str, Any]) -> dict[str, Any]:
    """The result with each curve as lists (for ``--json``)."""
    out = dict(result, qois={})
    for q, entry in result["qois"].items():
        out["qois"][q] = dict(entry, curve=entry["curve"].to_dict(orient="list"))
    return out
