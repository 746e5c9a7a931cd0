"""Where a surrogate's Sobol' indices and the Monte-Carlo ones differ, and why.

S4 compares a PCE's analytic indices with Saltelli Monte-Carlo indices computed on a
design of the real model.  A gap between the two has three possible sources, and this
module separates them on the design's own rows (common random numbers):

* the Monte-Carlo estimator's sampling error: the same estimator applied to the PCE's
  predictions ``g`` on the same rows, against the PCE's analytic index;
* the part of the model that the PCE does not hold: the residual ``r = y - g`` row by row;
* their correlation on the design.

For the total index, Jansen's estimator is a quadratic form of the outputs:
``T(y) = mean((y_A - y_AB_i)^2) / (2 V)`` with ``V`` the variance of the ``A`` and ``B``
outputs (SALib's ``total_order``, which is invariant to SALib's standardisation of
``y``).  With ``y = g + r`` it splits exactly, on any sample,

    T(y) = T(g) + C(g, r) + T(r),     C = mean((g_A - g_AB_i)(r_A - r_AB_i)) / V,

all three with the same ``V = var(y_A, y_B)``.  ``T(g)`` against the PCE's analytic
``S_T`` is the estimator's error on a smooth function; ``T(r) + C`` is what the
Monte-Carlo index of the model contains that the surrogate cannot, input by input.
A residual that is independent noise run by run adds ``var(r) / V`` to *every* input's
``T``; a residual that is a non-smooth function of a few inputs adds to those only.

Decisions
---------
* The decomposition is for ``S_T`` (the index where S4 found its bias) and uses
  Jansen's estimator because it is what SALib reports for ``S_T``.
* The PCE is fitted on the first ``size`` runs of the training pool of
  :func:`~pericem.studies.surrogate.pool_from_study` (``pool="all"``), as the S4
  tables are, and evaluated on every row of the design;
  the training rows are a small part of the design (8,192 of 240,000 at N = 10,000), so
  the residual is mostly out of sample; the report gives the residual variance on the
  training and on the other rows separately.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
import pandas as pd

from .samplers import sobol_rows
from .surrogate import PCE, fit_pce_select, transform_values

__all__ = ["saltelli_parts", "jansen_total", "total_effect_split", "surrogate_gap"]


def saltelli_parts(y: np.ndarray, d: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``A, B, AB, BA`` of outputs in the order of a Saltelli design with second order
    (SALib's: per base point ``A, AB_1..AB_d, BA_1..BA_d, B``); ``AB``/``BA`` are N x d."""
    y = np.asarray(y, dtype=float)
    step = 2 * d + 2
    if y.ndim != 1 or y.size % step:
        raise ValueError(f"y: {y.size} values are not whole blocks of 2d + 2 = {step}")
    blocks = y.reshape(-1, step)
    return blocks[:, 0], blocks[:, -1], blocks[:, 1 : d + 1], blocks[:, d + 1 : 2 * d + 1]


def _variance(y: np.ndarray, d: int) -> float:
    a, b, _, _ = saltelli_parts(y, d)
    return float(np.var(np.r_[a, b]))


def jansen_total(y: np.ndarray, d: int, var: float | None = None) -> np.ndarray:
    """Jansen's ``S_T`` of every input from design-ordered outputs (``var``: the
    normaliser, by default the variance of the ``A`` and ``B`` outputs themselves)."""
    a, _, ab, _ = saltelli_parts(y, d)
    v = _variance(y, d) if var is None else var
    return 0.5 * np.mean((a[:, None] - ab) ** 2, axis=0) / v


def total_effect_split(g: np.ndarray, r: np.ndarray, d: int) -> dict[str, np.ndarray]:
    """The exact split ``T(g + r) = T(g) + C + T(r)`` (module docstring), every term
    normalised by the variance of ``y = g + r``."""
    g = np.asarray(g, dtype=float)
    r = np.asarray(r, dtype=float)
    y = g + r
    v = _variance(y, d)
    ga, _, gab, _ = saltelli_parts(g, d)
    ra, _, rab, _ = saltelli_parts(r, d)
    return {
        "T_y": jansen_total(y, d),
        "T_g": jansen_total(g, d, v),
        "cross": np.mean((ga[:, None] - gab) * (ra[:, None] - rab), axis=0) / v,
        "T_r": jansen_total(r, d, v),
        "var_y": np.float64(v),
    }


def _predict_chunked(pce: PCE, x: np.ndarray, chunk: int) -> np.ndarray:
    """The PCE of the transformed QoI on ``x``, a chunk at a time (the design matrix of
    240,000 rows and 700 terms would be 1.3 GB at once)."""
    return np.concatenate([pce.predict(x[k : k + chunk], transformed=True) for k in range(0, x.shape[0], chunk)])


def surrogate_gap(
    study: Any,
    qoi: str,
    *,
    transform: str | None = "log",
    q: float | Sequence[float] = 0.5,
    size: int = 8192,
    holdout: float = 0.25,
    n: int | None = None,
    degrees: Sequence[int] = range(1, 16),
    min_ratio: float = 1.5,
    factor: float = 1.0,
    chunk: int = 20_000,
) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Split the Monte-Carlo ``S_T`` of ``transform(qoi)`` on a Sobol' study (or its
    prefix of base size ``n``) into the part a PCE fitted on ``size`` runs holds and the
    part it does not (module docstring).

    Returns a frame with one row per input (``ST_mc``: Jansen on the model's outputs,
    equal to the S2 analysis; ``ST_pce``: the PCE's analytic index; ``ST_mc_of_pce``:
    Jansen on the PCE's predictions on the same rows; ``cross`` and ``residual``; and
    ``gap = ST_mc - ST_pce``; ``changed``: the fraction of base points whose ``AB_i``
    output differs at all from their ``A`` output, i.e. how often changing input ``i``
    changes the run's result), and a summary dict (the PCE's degree and terms, the
    residual variance over the variance of the QoI on the training rows and on the
    others, the design's size)."""
    from .analysis import _complete_frame, _require_sobol, _t_max, qoi_values
    from .surrogate import _base_size, _sobol_pool_rows

    _require_sobol(study)
    d = len(study.inputs)
    nb = _base_size(study, n)
    # one read of the store: the pool is rows of the same frame (pool_from_study's order)
    df = _complete_frame(study, sobol_rows(nb, d))
    x = df[study.inputs.names].to_numpy(float)
    y, cens = qoi_values(df, qoi, _t_max(study), factor)
    pool_rows, _ = _sobol_pool_rows(nb, d, "all", holdout)
    if not 2 <= size <= pool_rows.size:
        raise ValueError(f"size: must be in [2, {pool_rows.size}] (the training pool; got {size})")
    train_rows = pool_rows[:size]
    pce = fit_pce_select(
        x[train_rows], y[train_rows], study.inputs, degrees, min_ratio=min_ratio, transform=transform, q=q
    )
    yt = transform_values(y, transform)
    g = _predict_chunked(pce, x, chunk)
    r = yt - g
    split = total_effect_split(g, r, d)
    st_pce = pce.sobol()["ST"]
    ya, _, yab, _ = saltelli_parts(yt, d)
    frame = pd.DataFrame(
        {
            "input": list(study.inputs.names),
            "ST_mc": split["T_y"],
            "ST_pce": st_pce,
            "ST_mc_of_pce": split["T_g"],
            "cross": split["cross"],
            "residual": split["T_r"],
            "gap": split["T_y"] - st_pce,
            "changed": np.mean(yab != ya[:, None], axis=0),
        }
    )
    train_mask = np.zeros(x.shape[0], dtype=bool)
    train_mask[train_rows] = True
    var_y = float(np.var(yt))
    summary = {
        "qoi": qoi if transform is None else f"{transform}({qoi})",
        "n": nb,
        "runs": int(x.shape[0]),
        "censored_fraction": float(cens.mean()),
        "size": size,
        "degree": pce.degree,
        "q": pce.q,
        "terms": int(pce.alphas.shape[0]),
        "residual_var_train": float(np.mean(r[train_mask] ** 2) / var_y),
        "residual_var_other": float(np.mean(r[~train_mask] ** 2) / var_y),
        "sum_ST_mc": float(split["T_y"].sum()),
        "sum_ST_pce": float(st_pce.sum()),
    }
    return frame, summary
