"""A QoI against its dominant input as a power law, log q = log a + b log x, over a study.

When one input carries nearly all of a QoI's variance (D for the column's t_f and t_F:
S_T ~ 0.98), the study's runs give an engineering formula q ~ a x^b and how much of
the QoI it explains. `pericem study fit DIR --qoi t_F --input D`.

Decisions
---------
* Least squares in log-log; R^2 and the residual standard deviation in log units (a
  factor exp(sd) of scatter around the law). The exponent's interval is a pairs
  bootstrap (seeded), which makes no assumption on the residuals' distribution.
* Censored runs have no value: they are left out and counted (``censored_excluded``).
  The fit is then conditional on failure by t_max; for the column, the censored runs are
  the slowest-diffusing pastes, so the law is not to be extrapolated below their D.
* Rows: all of an LHS, the first ``n`` base points' rows of a Sobol' design (each row has
  the inputs' distribution); a one-at-a-time design is refused.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .qoi import _t_max, distribution_rows, qoi_values
from .study import Study

__all__ = ["power_law_fit", "study_power_law"]


def power_law_fit(
    x: np.ndarray, y: np.ndarray, *, num_resamples: int = 200, seed: int = 1, conf_level: float = 0.95
) -> dict[str, Any]:
    """Fit y = a x^b to positive data; the exponent with a pairs-bootstrap interval."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if x.shape != y.shape or x.size < 3:
        raise ValueError("x and y: equal-length arrays of at least 3 values")
    if np.any(x <= 0) or np.any(y <= 0) or not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("x and y: a power law needs finite positive values")
    lx, ly = np.log(x), np.log(y)
    b, la = np.polyfit(lx, ly, 1)
    resid = ly - (la + b * lx)
    rng = np.random.default_rng(seed)
    boot = np.empty(num_resamples)
    for k in range(num_resamples):
        i = rng.integers(0, x.size, x.size)
        boot[k] = np.polyfit(lx[i], ly[i], 1)[0]
    lo, hi = np.quantile(boot, [(1 - conf_level) / 2, (1 + conf_level) / 2])
    return {
        "prefactor": float(np.exp(la)),
        "exponent": float(b),
        "exponent_lo": float(lo),
        "exponent_hi": float(hi),
        "r2": float(1 - resid.var() / ly.var()),
        "log_residual_sd": float(resid.std(ddof=2)),
        "n": int(x.size),
        "x_range": [float(x.min()), float(x.max())],
        "conf_level": conf_level,
        "resamples": num_resamples,
    }


def study_power_law(
    study: Study, qoi: str, input_name: str, *, n: int | None = None, num_resamples: int = 200
) -> dict[str, Any]:
    if input_name not in study.inputs.names:
        raise ValueError(f"input: {input_name!r} is not an input of the study (one of {list(study.inputs.names)})")
    df = distribution_rows(study, n)
    y, cens = qoi_values(df, qoi, _t_max(study), 1.0)
    x = df[input_name].to_numpy(dtype=float)
    fit = power_law_fit(x[~cens], y[~cens], num_resamples=num_resamples, seed=int(study.definition.seed or 0) + 1)
    return {"qoi": qoi, "input": input_name, "rows": len(df), "censored_excluded": int(cens.sum()), **fit}
