"""Paired comparison of two studies on the samples they share (``pericem study compare``).

Two studies made with the same sampler, seed and input table share their sample rows:
a Saltelli design of base size 512 is the first 12,288 rows of the same design at 16,384,
whatever the model options. Running a model variant (an option, a code change, another
rounding) on such a design and comparing row by row measures what the variant does to
each QoI on the same inputs, with none of the sampling noise that comparing two
distributions or two sets of indices carries. No run is made.

Decisions
---------
* Rows are paired by position and used only where the two sample matrices agree bit for
  bit: the longest common prefix of the two matrices. Designs that share no row (another
  seed or sampler) are refused; a study still running is compared on the rows done in
  both, so a variant can be judged while it runs.
* A QoI is compared where it is uncensored in both studies. Rows censored in one study
  only are counted apart (they are where the variant moves a run past or back inside
  ``t_max``), never given a substituted value in a difference.
* Positive QoIs get the ratio B/A (its quantiles, and the mean of log(B/A) with a normal
  95 % interval), every QoI the difference B - A. "Changed" means not equal as floats:
  a variant that only reorders rounding shows up as a few changed rows.
* The direction of the changes gets a two-sided sign test (binomial, p = 1/2, over the
  changed rows), since a variant that moves many rows a little but always the same way
  is a bias, not noise.
* String outputs (the column's failure ``criterion``) are compared as labels: the
  fraction of rows done in both that carry the same one.
* Where the change depends on the inputs, each input gets two numbers over the rows
  uncensored in both: Spearman's rho of the change (log(B/A), or B - A for a QoI that
  is not positive) with the input, for a monotone dependence, and the correlation ratio
  eta^2 = Var(E[change | input bin]) / Var(change) over ten equal-count bins of the
  input, which also catches a dependence that is not monotone. eta^2 is biased upwards
  by about (bins - 1) / rows for a change that does not depend on the input at all.
  Both are descriptive: the rows of a Saltelli design come in blocks that share most
  of their inputs, so they are not independent draws and no p-value is attached.
* For two Sobol' studies, ``paired_index_differences`` gives B - A of every S_1 and S_T
  with a paired bootstrap: both studies are resampled with the same base points, so
  the interval is that of the difference, much narrower than the two indices' own
  intervals when the studies' outputs are correlated row by row. The estimators are
  SALib's (Saltelli 2010 for S_1, Jansen for S_T, on outputs standardised over the
  rows used), so the point values are those of ``pericem study analyze``.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from .analysis import _complete_frame, _t_max, _transformed, qoi_values
from .samplers import sobol_base_size, sobol_rows
from .study import Study
from .surrogate_gap import saltelli_parts

__all__ = [
    "shared_prefix",
    "aligned_frames",
    "paired_values",
    "paired_comparison",
    "paired_panels",
    "paired_index_differences",
    "RATIO_QUANTILES",
]

RATIO_QUANTILES = (0.05, 0.5, 0.95)


def shared_prefix(a: Study, b: Study) -> int:
    """Number of leading sample rows that ``a`` and ``b`` have in common, bit for bit.

    Raises ``ValueError`` if their inputs differ or they share no row."""
    if tuple(a.inputs.names) != tuple(b.inputs.names):
        raise ValueError(f"the studies have different inputs: {list(a.inputs.names)} against {list(b.inputs.names)}")
    xa, xb = a.samples(), b.samples()
    k = min(len(xa), len(xb))
    same = np.all(xa[:k].view(np.uint64) == xb[:k].view(np.uint64), axis=1)
    first_diff = int(np.argmin(same)) if not same.all() else k
    if first_diff == 0:
        raise ValueError(
            f"{a.path} and {b.path} share no sample row (row 0 differs): "
            "a paired comparison needs one design (same sampler, seed and "
            "input table)"
        )
    return first_diff


def _frame(study: Study, rows: int):
    with study.store_readonly() as st:
        return st.to_dataframe(limit=rows)


def aligned_frames(a: Study, b: Study, n_rows: int | None = None):
    """``(fa, fb, k)``: the rows of the ``k`` shared ones (the first ``n_rows`` if given)
    that are done in both studies, as two frames in the same row order."""
    k = shared_prefix(a, b)
    if n_rows is not None:
        if n_rows < 1:
            raise ValueError(f"n_rows: must be >= 1 (got {n_rows})")
        k = min(k, n_rows)
    fa, fb = _frame(a, k), _frame(b, k)
    done = ((fa["status"] == "done") & (fb["status"] == "done")).to_numpy()
    return fa[done].reset_index(drop=True), fb[done].reset_index(drop=True), k


def paired_values(fa, fb, qoi: str, t_max_a: float | None, t_max_b: float | None):
    """``(x, y, both, ca, cb)``: ``qoi`` in A and B where it is uncensored in both, the
    mask of those rows, and each study's censored mask."""
    va, ca = qoi_values(fa, qoi, t_max_a)
    vb, cb = qoi_values(fb, qoi, t_max_b)
    both = ~ca & ~cb
    return va[both], vb[both], both, ca, cb


def _summary(v: np.ndarray) -> dict[str, float]:
    return {
        "mean": float(np.mean(v)),
        **{f"q{int(round(100 * p)):02d}": float(np.quantile(v, p)) for p in RATIO_QUANTILES},
    }


def correlation_ratio(change: np.ndarray, x: np.ndarray, bins: int = 10) -> float:
    """eta^2 of ``change`` on ``x``: the share of its variance explained by the means over
    ``bins`` equal-count bins of ``x`` (0 when ``change`` is constant)."""
    total = float(np.sum((change - change.mean()) ** 2))
    if total == 0.0 or len(change) < 2 * bins:
        return 0.0 if total == 0.0 else float("nan")
    order = np.argsort(x, kind="stable")
    parts = np.array_split(change[order], bins)
    between = sum(len(p) * (p.mean() - change.mean()) ** 2 for p in parts)
    return float(between / total)


def _input_dependence(change: np.ndarray, frame, names: Sequence[str]) -> list[dict[str, Any]]:
    from scipy.stats import spearmanr

    rows = []
    for name in names:
        x = frame[name].to_numpy(dtype=float)
        constant = np.ptp(change) == 0.0 or np.ptp(x) == 0.0
        rho = 0.0 if constant else float(spearmanr(change, x).statistic)
        rows.append({"input": name, "spearman": rho, "eta2": correlation_ratio(change, x)})
    return sorted(rows, key=lambda r: -np.nan_to_num(r["eta2"]))


def _change(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, bool]:
    """The per-row change B - A as log(B/A) where both are positive, else B - A."""
    positive = bool(np.all(x > 0) and np.all(y > 0))
    return (np.log(y / x) if positive else y - x), positive


def _qoi_comparison(
    fa, fb, qoi: str, t_max_a: float | None, t_max_b: float | None, names: Sequence[str]
) -> dict[str, Any]:
    from scipy.stats import binomtest

    x, y, both, ca, cb = paired_values(fa, fb, qoi, t_max_a, t_max_b)
    lower, higher = int(np.sum(y < x)), int(np.sum(y > x))
    changed = lower + higher
    out: dict[str, Any] = {
        "rows": int(len(both)),
        "uncensored_in_both": int(both.sum()),
        "censored_in_a_only": int(np.sum(ca & ~cb)),
        "censored_in_b_only": int(np.sum(cb & ~ca)),
        "censored_in_both": int(np.sum(ca & cb)),
        "identical": int(both.sum()) - changed,
        "changed": changed,
        "fraction_changed": changed / int(both.sum()) if both.any() else float("nan"),
        "b_lower": lower,
        "b_higher": higher,
        "sign_test_p": float(binomtest(lower, changed, 0.5).pvalue) if changed else 1.0,
    }
    if both.any():
        out["difference"] = _summary(y - x)
        out["median_a"], out["median_b"] = float(np.median(x)), float(np.median(y))
    change, positive = _change(x, y)
    if both.any() and positive:
        r = change
        half = 1.96 * float(np.std(r, ddof=1)) / np.sqrt(len(r)) if len(r) > 1 else float("nan")
        out["log_ratio"] = {
            "mean": float(np.mean(r)),
            "half_width_95": half,
            "sd": float(np.std(r, ddof=1)) if len(r) > 1 else float("nan"),
        }
        out["ratio"] = {k: float(np.exp(v)) for k, v in _summary(r).items() if k != "mean"}
    if both.sum() >= 2:
        out["change_vs_inputs"] = _input_dependence(change, fa[both], names)
    return out


def _common_qois(a: Study, b: Study, qois: Sequence[str] | None) -> list[str]:
    qa, qb = a.definition.model_spec.qois, b.definition.model_spec.qois
    if qois is None:
        return [q for q in qa if q in qb]
    for q in qois:
        if q not in qa or q not in qb:
            raise ValueError(f"QoI {q!r} is not a QoI of both models ({list(qa)} and {list(qb)})")
    return list(qois)


def paired_panels(
    a: Study, b: Study, qois: Sequence[str] | None = None, n_rows: int | None = None, frames=None
) -> dict[str, dict[str, Any]]:
    """Per QoI, the arrays of a comparison figure (``figures.paired``): A and B where
    both are uncensored, the change (log(B/A) or B - A) and the input it depends on most
    (largest eta^2) with its values."""
    qois = _common_qois(a, b, qois)
    fa, fb, _ = frames or aligned_frames(a, b, n_rows)
    panels = {}
    for q in qois:
        x, y, both, _, _ = paired_values(fa, fb, q, _t_max(a), _t_max(b))
        if len(x) < 2:
            continue
        change, positive = _change(x, y)
        dep = _input_dependence(change, fa[both], a.inputs.names)
        top = dep[0]["input"]
        panels[q] = {
            "a": x,
            "b": y,
            "positive": positive,
            "change": change,
            "change_label": f"log(B/A) of {q}" if positive else f"B - A of {q}",
            "input": top,
            "input_values": fa[both][top].to_numpy(dtype=float),
            "eta2": dep[0]["eta2"],
            "label_a": str(a.path),
            "label_b": str(b.path),
        }
    return panels


def paired_comparison(
    a: Study, b: Study, qois: Sequence[str] | None = None, n_rows: int | None = None, frames=None
) -> dict[str, Any]:
    """Row-by-row comparison of study ``b`` against study ``a`` on their shared rows
    (the first ``n_rows`` of them if given), for each QoI (default: the QoIs both
    models have). See the module docstring for what is compared. ``frames``: the
    result of ``aligned_frames(a, b, n_rows)``, if the caller has it already."""
    qois = _common_qois(a, b, qois)
    fa, fb, k = frames or aligned_frames(a, b, n_rows)
    qa, qb = a.definition.model_spec.qois, b.definition.model_spec.qois
    oa, ob = dict(a.definition.options), dict(b.definition.options)
    result: dict[str, Any] = {
        "a": str(a.path),
        "b": str(b.path),
        "model_a": a.definition.model,
        "model_b": b.definition.model,
        "options_differ": {
            key: [oa.get(key), ob.get(key)] for key in sorted(set(oa) | set(ob)) if oa.get(key) != ob.get(key)
        },
        "code_a": a.definition.code.get("git_commit"),
        "code_b": b.definition.code.get("git_commit"),
        "shared_rows": k,
        "done_in_both": int(len(fa)),
        "qois": {},
        "labels": {},
    }
    if not len(fa):
        return result
    for q in qois:
        result["qois"][q] = _qoi_comparison(fa, fb, q, _t_max(a), _t_max(b), a.inputs.names)
    floats = set(qa) | set(qb) | {"censored"}
    for name in a.definition.model_spec.outputs:
        if name in floats or name not in b.definition.model_spec.outputs:
            continue
        if name in fa.columns and name in fb.columns:
            same = (fa[name].astype(str) == fb[name].astype(str)).to_numpy()
            result["labels"][name] = {"same": int(same.sum()), "fraction_same": float(same.mean())}
    return result


def _saltelli_estimates(parts, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """S_1 (Saltelli 2010) and S_T (Jansen) of every input on the base points ``idx``
    (``parts``: ``surrogate_gap.saltelli_parts`` of the outputs)."""
    a, b, ab = parts[0][idx], parts[1][idx], parts[2][idx]
    v = np.var(np.r_[a, b])
    s1 = np.mean(b[:, None] * (ab - a[:, None]), axis=0) / v
    st = 0.5 * np.mean((a[:, None] - ab) ** 2, axis=0) / v
    return s1, st


def _design_outputs(study: Study, qoi: str, rows: int, transform: str) -> tuple[np.ndarray, str]:
    y, _ = qoi_values(_complete_frame(study, rows), qoi, _t_max(study))
    y, label = _transformed(y, qoi, transform)
    return (y - y.mean()) / y.std(), label


def paired_index_differences(
    a: Study,
    b: Study,
    qoi: str,
    *,
    n: int | None = None,
    transform: str = "none",
    resamples: int = 1000,
    conf_level: float = 0.95,
    seed: int = 0,
) -> dict[str, Any]:
    """B - A of every first-order and total Sobol' index of ``qoi`` (or log ``qoi``) on
    the first ``n`` base points, which both studies must have done (default: the largest
    base size inside the shared rows), with a paired percentile bootstrap."""
    for st in (a, b):
        if st.definition.sampler != "sobol":
            raise ValueError(f"{st.path} is a {st.definition.sampler} study: index differences need two Sobol' studies")
    d = len(a.inputs)
    k = shared_prefix(a, b)
    if n is None:
        n = sobol_base_size(k - k % (2 * d + 2), d) if k >= 2 * d + 2 else 0
    if n < 2 or sobol_rows(n, d) > k:
        raise ValueError(f"n: must be in [2, {k // (2 * d + 2)}] base points, the shared rows' (got {n})")
    if not 0 < conf_level < 1 or resamples < 10:
        raise ValueError("conf_level must be in (0, 1) and resamples >= 10")
    rows = sobol_rows(n, d)
    ya, label = _design_outputs(a, qoi, rows, transform)
    yb, _ = _design_outputs(b, qoi, rows, transform)
    pa, pb = saltelli_parts(ya, d), saltelli_parts(yb, d)
    every = np.arange(n)
    s1a, sta = _saltelli_estimates(pa, every)
    s1b, stb = _saltelli_estimates(pb, every)
    rng = np.random.default_rng(seed)
    d1, dt = np.empty((resamples, d)), np.empty((resamples, d))
    for r in range(resamples):
        idx = rng.integers(0, n, n)
        x1a, xta = _saltelli_estimates(pa, idx)
        x1b, xtb = _saltelli_estimates(pb, idx)
        d1[r], dt[r] = x1b - x1a, xtb - xta
    lo, hi = (1 - conf_level) / 2, 1 - (1 - conf_level) / 2
    q1, qt = np.quantile(d1, [lo, hi], axis=0), np.quantile(dt, [lo, hi], axis=0)
    return {
        "qoi": label,
        "N": n,
        "runs": rows,
        "resamples": resamples,
        "conf_level": conf_level,
        "inputs": [
            {
                "input": name,
                "S1_a": float(s1a[i]),
                "S1_b": float(s1b[i]),
                "dS1": float(s1b[i] - s1a[i]),
                "dS1_lo": float(q1[0, i]),
                "dS1_hi": float(q1[1, i]),
                "ST_a": float(sta[i]),
                "ST_b": float(stb[i]),
                "dST": float(stb[i] - sta[i]),
                "dST_lo": float(qt[0, i]),
                "dST_hi": float(qt[1, i]),
            }
            for i, name in enumerate(a.inputs.names)
        ],
    }
