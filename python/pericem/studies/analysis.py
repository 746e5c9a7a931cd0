"""Analyses of finished studies: S1 local, S2 Sobol' (with convergence), S3 uncertainty.

Decisions
---------
* **Sobol' indices** come from :func:`SALib.analyze.sobol.analyze` (Saltelli 2010
  estimators for S_i and S_Ti, Saltelli 2002 for S_ij) with bootstrap confidence
  intervals.  SALib reports a CI *half-width* ``Z * std(bootstrap)`` (normal
  approximation), so the interval is ``[S - conf, S + conf]``.  A first-order index whose
  interval contains zero (``|S_i| <= conf``) is flagged *not distinguishable from zero*
  instead of being read as a (possibly negative) physical sensitivity.
* SALib quirk: ``analyze(..., seed=0)`` is treated as "no seed" (it tests ``if seed:``)
  and then draws the bootstrap from NumPy's *global* RNG.  The bootstrap seed here is
  therefore always >= 1 (default: study seed + 1), which keeps CIs reproducible.
* **Convergence** uses prefixes of the one design: the first ``N (2d + 2)`` rows of a
  Saltelli design of base size ``N_total`` are the design of base size ``N``
  (samplers.py), so indices for ``N = 2^9, 2^10, ...`` need no extra runs.
* **Failed samples block** Sobol' (and every other) analysis with
  :class:`FailedSamplesError`: dropping rows of a Saltelli design biases every index, and
  silently imputing them would hide a solver problem.  Retry them
  (``pericem study run DIR --retry-failed``).  Pending rows raise
  :class:`IncompleteStudyError`.
* **Censoring rule**: a run flagged ``censored`` has not failed by ``t_max``; each of its
  QoIs that is missing, non-finite or ``>= t_max`` is replaced by ``factor * t_max``
  (default ``factor = 1``: the documented t_max substitution), and the censored fraction
  is reported with every result.  The substituted value is a lower bound, so means are
  biased low. The minimum warning time uses no substitution (:func:`minimum_warning_time`).
  :func:`censoring_effect` reruns the analysis with another factor (default 2) and reports
  how far the indices move: if they move more than their CIs, the censored fraction is
  too large for the indices to be trusted as such.  A non-censored run with a
  non-finite QoI is an error.
* **Log-normal fits** use ``scipy.stats.lognorm.fit(x, floc=0)`` (two parameters,
  ``sigma = s`` and ``mu = log(scale)``), on strictly positive values only; the number of
  values left out is reported.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any, Iterable, Sequence

import numpy as np
import pandas as pd
from scipy import stats

from .inputs import InputTable
from .models import get_model
from .qoi import (  # the loading and censoring rule, kept importable from here
    FailedSamplesError,
    IncompleteStudyError,
    _complete_frame,
    _t_max,
    qoi_values,
)
from .samplers import oat_labels, sobol_base_size, sobol_rows
from .study import Study

__all__ = [
    "FailedSamplesError",
    "IncompleteStudyError",
    "SobolIndices",
    "qoi_values",
    "sobol_from_outputs",
    "sobol_indices",
    "sobol_convergence",
    "finished_prefix",
    "censoring_effect",
    "local_sensitivities",
    "lognormal_fit",
    "uncertainty_summary",
    "analyze_study",
    "WARNING_TIME",
]

WARNING_TIME = "t_F - t_f"
DEFAULT_QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)


def _float_qois(study: Study) -> list[str]:
    return list(study.definition.model_spec.qois)


# ---------------------------------------------------------------------------------------
# S2: Sobol' indices
# ---------------------------------------------------------------------------------------
#: An index this close to zero is zero whatever its interval says: the estimators are
#: sums over the runs of products of standardised outputs, so an input that changes no
#: run's output leaves a remainder of a few ulps (2.2e-16 with a 1.7e-16 interval for
#: sigma_c-D of t_f at N = 10,000), far below any index that means something.
ZERO_FLOOR = 1e-12


@dataclass(frozen=True)
class SobolIndices:
    """First, total and second-order indices of one QoI with CI half-widths."""

    qoi: str
    names: tuple[str, ...]
    n: int
    S1: np.ndarray
    S1_conf: np.ndarray
    ST: np.ndarray
    ST_conf: np.ndarray
    S2: np.ndarray  # d x d, upper triangle filled, NaN elsewhere
    S2_conf: np.ndarray
    conf_level: float
    censored_fraction: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def S1_indistinguishable_from_zero(self) -> np.ndarray:
        """True where the CI of S_i contains zero (or S_i is within round-off of it:
        :data:`ZERO_FLOOR`)."""
        return np.abs(self.S1) <= np.maximum(self.S1_conf, ZERO_FLOOR)

    def frame(self) -> pd.DataFrame:
        """One row per input: S1, CI, zero flag, ST, CI."""
        return pd.DataFrame(
            {
                "input": list(self.names),
                "S1": self.S1,
                "S1_conf": self.S1_conf,
                "S1_lo": self.S1 - self.S1_conf,
                "S1_hi": self.S1 + self.S1_conf,
                "S1_not_distinguishable_from_zero": self.S1_indistinguishable_from_zero,
                "ST": self.ST,
                "ST_conf": self.ST_conf,
            }
        )

    def s2_frame(self) -> pd.DataFrame:
        d = len(self.names)
        rows = [
            {
                "input_i": self.names[i],
                "input_j": self.names[j],
                "S2": self.S2[i, j],
                "S2_conf": self.S2_conf[i, j],
                "S2_not_distinguishable_from_zero": bool(abs(self.S2[i, j]) <= max(self.S2_conf[i, j], ZERO_FLOOR)),
            }
            for i in range(d)
            for j in range(i + 1, d)
        ]
        return pd.DataFrame(rows)

    def to_json(self) -> dict[str, Any]:
        return {
            "qoi": self.qoi,
            "N": self.n,
            "runs": sobol_rows(self.n, len(self.names)),
            "conf_level": self.conf_level,
            "censored_fraction": self.censored_fraction,
            "first_order": self.frame().to_dict(orient="records"),
            "second_order": self.s2_frame().to_dict(orient="records"),
        }


def sobol_from_outputs(
    table: InputTable,
    y: np.ndarray,
    *,
    qoi: str = "y",
    num_resamples: int = 200,
    conf_level: float = 0.95,
    bootstrap_seed: int = 1,
    censored_fraction: float = 0.0,
) -> SobolIndices:
    """Indices from outputs ``y`` of a second-order Saltelli design (SALib row order)."""
    from SALib.analyze import sobol as salib_sobol

    if bootstrap_seed < 1:
        raise ValueError("bootstrap_seed must be >= 1 (SALib treats 0 as unseeded)")
    y = np.asarray(y, dtype=float)
    d = len(table)
    n = sobol_base_size(y.size, d)
    if n < 2:
        raise ValueError("Sobol' analysis needs a base size N >= 2")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = salib_sobol.analyze(
            table.salib_problem(),
            y,
            calc_second_order=True,
            num_resamples=num_resamples,
            conf_level=conf_level,
            seed=bootstrap_seed,
        )
    return SobolIndices(
        qoi=qoi,
        names=tuple(table.names),
        n=n,
        S1=np.asarray(res["S1"], float),
        S1_conf=np.asarray(res["S1_conf"], float),
        ST=np.asarray(res["ST"], float),
        ST_conf=np.asarray(res["ST_conf"], float),
        S2=np.asarray(res["S2"], float),
        S2_conf=np.asarray(res["S2_conf"], float),
        conf_level=conf_level,
        censored_fraction=censored_fraction,
    )


def _default_bootstrap_seed(study: Study) -> int:
    return int(study.definition.seed or 0) + 1


def _require_sobol(study: Study) -> None:
    if study.definition.sampler != "sobol":
        raise ValueError(f"Sobol' indices need a sobol study (this one is {study.definition.sampler})")


def _transformed(y: np.ndarray, qoi: str, transform: str) -> tuple[np.ndarray, str]:
    """``y`` (censoring rule applied) under ``transform`` ("none" or "log"), and the
    label of the transformed QoI."""
    if transform == "none":
        return y, qoi
    if transform != "log":
        raise ValueError(f"transform: must be none or log (got {transform!r})")
    if not np.all(y > 0):
        raise ValueError(f"transform log: {qoi} has values <= 0")
    return np.log(y), f"log {qoi}"


def sobol_indices(
    study: Study,
    qoi: str,
    *,
    n: int | None = None,
    factor: float = 1.0,
    num_resamples: int = 200,
    conf_level: float = 0.95,
    bootstrap_seed: int | None = None,
    transform: str = "none",
) -> SobolIndices:
    """S_i, S_Ti, S_ij of ``qoi`` (or of log ``qoi``) on the first ``n`` base points (all
    by default)."""
    _require_sobol(study)
    d = len(study.inputs)
    n = study.definition.n if n is None else n
    if not 2 <= n <= study.definition.n:
        raise ValueError(f"n: must be in [2, {study.definition.n}] (got {n})")
    df = _complete_frame(study, sobol_rows(n, d))
    y, cens = qoi_values(df, qoi, _t_max(study), factor)
    y, qoi = _transformed(y, qoi, transform)
    return sobol_from_outputs(
        study.inputs,
        y,
        qoi=qoi,
        num_resamples=num_resamples,
        conf_level=conf_level,
        bootstrap_seed=bootstrap_seed or _default_bootstrap_seed(study),
        censored_fraction=float(cens.mean()),
    )


def convergence_sizes(n_total: int, n_min: int = 512) -> list[int]:
    """``2^9, 2^10, ... <= n_total`` and ``n_total`` itself (or just ``n_total``)."""
    sizes = []
    k = n_min
    while k < n_total:
        sizes.append(k)
        k *= 2
    return sizes + [n_total]


def sobol_convergence(
    study: Study,
    qoi: str,
    *,
    n_min: int = 512,
    factor: float = 1.0,
    num_resamples: int = 100,
    n: int | None = None,
    transform: str = "none",
) -> pd.DataFrame:
    """S_i and S_Ti (with CIs) on prefixes N = n_min, 2 n_min, ..., N_total (long table);
    N_total is the study's N, or ``n`` (a prefix of it). ``transform="log"`` analyses
    log(QoI) (every value, censored ones substituted first, must be > 0). Each row also
    carries the prefix's run count and censored fraction."""
    _require_sobol(study)
    d = len(study.inputs)
    n_total = study.definition.n if n is None else n
    df = _complete_frame(study, sobol_rows(n_total, d))
    y, cens = qoi_values(df, qoi, _t_max(study), factor)
    y, label = _transformed(y, qoi, transform)
    rows = []
    for m in convergence_sizes(n_total, n_min):
        k = sobol_rows(m, d)
        si = sobol_from_outputs(
            study.inputs, y[:k], qoi=qoi, num_resamples=num_resamples, bootstrap_seed=_default_bootstrap_seed(study)
        )
        f = si.frame()
        f.insert(0, "N", m)
        f.insert(1, "qoi", label)
        f.insert(2, "runs", k)
        f.insert(3, "censored_fraction", float(cens[:k].mean()))
        rows.append(f)
    return pd.concat(rows, ignore_index=True)


def finished_prefix(study: Study) -> int | None:
    """The largest base size N' = N / 2^k of a Sobol' study whose rows are all done
    (the prefix a convergence table can use while the rest runs), or None."""
    _require_sobol(study)
    d = len(study.inputs)
    m = study.definition.n
    with study.store_readonly() as st:
        while m >= 2:
            c = st.counts(limit=sobol_rows(m, d))
            if c.done == sobol_rows(m, d):
                return m
            m //= 2
    return None


def censoring_effect(
    study: Study, qoi: str, factors: Sequence[float] = (1.0, 2.0), num_resamples: int = 100, n: int | None = None
) -> pd.DataFrame:
    """How much the censoring rule moves the indices of ``qoi``.

    One row per input with S1/ST under each substitution ``factor * t_max`` and the
    largest absolute change; ``censored_fraction`` is attached in ``.attrs``.
    """
    if len(factors) < 2:
        raise ValueError("need at least two substitution factors to compare")
    results = [sobol_indices(study, qoi, n=n, factor=f, num_resamples=num_resamples) for f in factors]
    out = pd.DataFrame({"input": list(study.inputs.names)})
    for f, r in zip(factors, results):
        out[f"S1@{f:g}tmax"] = r.S1
        out[f"ST@{f:g}tmax"] = r.ST
    s1 = np.vstack([r.S1 for r in results])
    st = np.vstack([r.ST for r in results])
    out["max_abs_dS1"] = s1.max(axis=0) - s1.min(axis=0)
    out["max_abs_dST"] = st.max(axis=0) - st.min(axis=0)
    out["S1_conf"] = results[0].S1_conf
    out.attrs["censored_fraction"] = results[0].censored_fraction
    out.attrs["qoi"] = qoi
    return out


# ---------------------------------------------------------------------------------------
# S1: local one-at-a-time sensitivities
# ---------------------------------------------------------------------------------------
def local_sensitivities(study: Study, qois: Iterable[str] | None = None, factor: float = 1.0) -> pd.DataFrame:
    """Change of each QoI when each input moves to its lower/upper bound (others mid).

    Columns: qoi, input, unit, lower, upper, y_mid, y_lower, y_upper, delta_lower,
    delta_upper, swing (``|y_upper - y_lower|``), censored (any of the three runs);
    QoIs in model order, inputs sorted by swing within each QoI (the tornado order).
    """
    if study.definition.sampler != "oat":
        raise ValueError(f"local sensitivities need an oat study (this one is {study.definition.sampler})")
    df = _complete_frame(study)
    labels = oat_labels(study.inputs)
    frames = []
    for qoi in list(qois) if qois is not None else _float_qois(study):
        y, cens = qoi_values(df, qoi, _t_max(study), factor)
        out = []
        for k, spec in enumerate(study.inputs):
            lo, hi = 1 + 2 * k, 2 + 2 * k
            assert labels[lo] == (spec.name, "lower") and labels[hi] == (spec.name, "upper")
            out.append(
                {
                    "qoi": qoi,
                    "input": spec.name,
                    "unit": spec.unit,
                    "lower": spec.lower,
                    "upper": spec.upper,
                    "y_mid": y[0],
                    "y_lower": y[lo],
                    "y_upper": y[hi],
                    "delta_lower": y[lo] - y[0],
                    "delta_upper": y[hi] - y[0],
                    "swing": abs(y[hi] - y[lo]),
                    "censored": bool(cens[0] or cens[lo] or cens[hi]),
                }
            )
        frames.append(pd.DataFrame(out).sort_values("swing", ascending=False, kind="stable"))
    return pd.concat(frames, ignore_index=True)


# ---------------------------------------------------------------------------------------
# S3: uncertainty
# ---------------------------------------------------------------------------------------
def lognormal_fit(x: np.ndarray) -> dict[str, Any] | None:
    """Two-parameter log-normal fit (``floc=0``) of the positive values of ``x``."""
    x = np.asarray(x, dtype=float)
    pos = x[x > 0]
    if pos.size < 2 or np.ptp(pos) == 0:
        return None
    s, loc, scale = stats.lognorm.fit(pos, floc=0)
    return {
        "s": float(s),
        "scale": float(scale),
        "mu": float(math.log(scale)),
        "sigma": float(s),
        "median": float(scale),
        "mean": float(scale * math.exp(s * s / 2)),
        "n_used": int(pos.size),
        "n_excluded_nonpositive": int(x.size - pos.size),
        # largest gap between the empirical and the fitted CDF: how well the fit describes
        # the runs (a p-value would only measure n, and the fit's parameters come from
        # the same data)
        "ks_distance": float(stats.kstest(pos, "lognorm", args=(s, 0, scale)).statistic),
    }


def _describe(x: np.ndarray, quantiles: Sequence[float]) -> dict[str, Any]:
    return {
        "n": int(x.size),
        "mean": float(np.mean(x)),
        "std": float(np.std(x, ddof=1)) if x.size > 1 else 0.0,
        "min": float(np.min(x)),
        "max": float(np.max(x)),
        "quantiles": {f"{q:g}": float(np.quantile(x, q)) for q in quantiles},
        "lognormal": lognormal_fit(x),
    }


def uncertainty_values(
    study: Study, factor: float = 1.0, n_rows: int | None = None
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{quantity: (values, censored mask)}`` for every QoI (+ ``t_F - t_f``), over the
    first ``n_rows`` samples (all by default)."""
    df = _complete_frame(study, n_rows)
    vals = {q: qoi_values(df, q, _t_max(study), factor) for q in _float_qois(study)}
    if "t_f" in vals and "t_F" in vals:
        (tf, cf), (tF, cF) = vals["t_f"], vals["t_F"]
        vals[WARNING_TIME] = (tF - tf, cf | cF)
    return vals


def minimum_warning_time(
    t_f: tuple[np.ndarray, np.ndarray], t_F: tuple[np.ndarray, np.ndarray], samples: np.ndarray, t_max: float | None
) -> dict[str, Any]:
    """The smallest t_F - t_f, with what censoring leaves known about it.

    ``t_f``, ``t_F``: (values, censored mask) from :func:`qoi_values`. Three kinds of run:

    * observed: both times below t_max; their warning time is exact;
    * failure censored: cracked (t_f observed) but not failed by t_max; the warning time
      is more than ``t_max - t_f``, not equal to the substituted ``t_max - t_f``;
    * not cracked by t_max: no warning time is observed at all (the t_max substitution
      gives 0, which is not a warning time), so these runs are counted, not used.

    ``value`` is the minimum over the observed runs. The minimum over every run that
    cracked lies in ``[lower, value]`` with ``lower = min(value, min(t_max - t_f))`` over
    the failure-censored runs; ``exact`` says whether ``lower == value``, i.e. no
    censored run can undercut it."""
    (tf, cf), (tF, cF) = t_f, t_F
    seen = ~cf & ~cF
    fail_cens = ~cf & cF
    out: dict[str, Any] = {
        "n_observed": int(seen.sum()),
        "n_failure_censored": int(fail_cens.sum()),
        "n_not_cracked": int(cf.sum()),
    }
    if not seen.any():
        out.update(value=None, sample=None, lower=None, exact=False)
        return out
    w = tF - tf
    k = int(np.flatnonzero(seen)[np.argmin(w[seen])])
    value = float(w[k])
    lower = value
    if fail_cens.any():
        assert t_max is not None
        lower = min(value, float(np.min(t_max - tf[fail_cens])))
    out.update(value=value, sample=int(samples[k]), lower=lower, exact=lower == value)
    return out


def uncertainty_summary(
    study: Study, quantiles: Sequence[float] = DEFAULT_QUANTILES, factor: float = 1.0, n_rows: int | None = None
) -> dict[str, Any]:
    """Means, quantiles, log-normal fits, correlation and minimum warning time (S3), over
    the first ``n_rows`` samples (all by default). Each quantity also gets the quantiles
    of its uncensored values alone, and a model with a ``criterion`` output the count of
    each criterion (``none`` for censored runs)."""
    df = _complete_frame(study, n_rows)
    vals = uncertainty_values(study, factor, n_rows)
    out: dict[str, Any] = {"n": len(df), "quantities": {}}
    for name, (x, cens) in vals.items():
        desc = _describe(x, quantiles)
        desc["censored_fraction"] = float(cens.mean())
        if cens.any() and (~cens).any():
            unc = x[~cens]
            desc["uncensored_quantiles"] = {f"{q:g}": float(np.quantile(unc, q)) for q in quantiles}
        out["quantities"][name] = desc
    if "criterion" in df.columns:
        crit = df["criterion"].astype(object).where(df["criterion"].notna(), "none")
        out["criteria"] = {str(k): int(v) for k, v in crit.value_counts().items()}
    qs = _float_qois(study)
    if len(qs) >= 2 and len(df) > 2:
        a, b = vals[qs[0]][0], vals[qs[1]][0]
        out["correlation"] = {
            "between": [qs[0], qs[1]],
            "pearson": float(stats.pearsonr(a, b)[0]),
            "spearman": float(stats.spearmanr(a, b)[0]),
        }
    if "t_f" in vals and "t_F" in vals:
        out["minimum_warning_time"] = minimum_warning_time(
            vals["t_f"], vals["t_F"], df["sample"].to_numpy(), _t_max(study)
        )
    out["censoring"] = {"t_max": _t_max(study), "substitution_factor": factor}
    return out


# ---------------------------------------------------------------------------------------
# One call per study kind (what `pericem study analyze` prints)
# ---------------------------------------------------------------------------------------
def analyze_study(
    study: Study, *, num_resamples: int = 200, convergence_n_min: int = 512, n: int | None = None
) -> dict[str, Any]:
    """The analysis that fits the study's sampler, as a JSON-able dict. For a Sobol'
    study, ``n`` restricts it to the first ``n`` base points (a finished prefix of a
    study still running or being extended: the design is prefix-extensible)."""
    d = study.definition
    if n is not None and d.sampler != "sobol":
        raise ValueError(f"n: only a Sobol' study has base-point prefixes (this one is {d.sampler})")
    result: dict[str, Any] = {"study": str(study.path), "model": d.model, "sampler": d.sampler}
    configuration = get_model(d.model).describe(d.options)
    if configuration is not None:
        result["model_configuration"] = configuration
    if n is not None:
        result["n"] = n
    if d.sampler == "oat":
        result["local_sensitivities"] = local_sensitivities(study).to_dict(orient="records")
    elif d.sampler == "sobol":
        result["sobol"] = {}
        for q in _float_qois(study):
            si = sobol_indices(study, q, n=n, num_resamples=num_resamples)
            entry = si.to_json()
            conv = sobol_convergence(study, q, n_min=convergence_n_min, num_resamples=min(num_resamples, 100), n=n)
            entry["convergence"] = conv.to_dict(orient="records")
            if si.censored_fraction > 0:
                ce = censoring_effect(study, q, num_resamples=min(num_resamples, 100), n=n)
                entry["censoring_effect"] = {
                    "max_abs_dS1": float(ce["max_abs_dS1"].max()),
                    "max_abs_dST": float(ce["max_abs_dST"].max()),
                    "table": ce.to_dict(orient="records"),
                }
            result["sobol"][q] = entry
        # every row of a Saltelli design has the inputs' distribution (each column comes
        # from A or B), so the outputs' quantiles over the design estimate theirs
        result["uncertainty"] = uncertainty_summary(study, n_rows=sobol_rows(n or d.n, len(study.inputs)))
    elif d.sampler == "lhs":
        result["uncertainty"] = uncertainty_summary(study)
    if d.sampler in ("sobol", "lhs"):
        from .failure_probability import study_failure_probability

        fp = study_failure_probability(study, _float_qois(study), n=n)
        result["failure_probability"] = {
            "interval": fp["interval"],
            "conf_level": fp["conf_level"],
            "quantiles": {q: e["quantiles"] for q, e in fp["qois"].items()},
        }
    return result
