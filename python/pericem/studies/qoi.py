"""The outputs of a finished study as values of its quantities of interest (QoIs).

The complete-runs frame (failed or pending samples are refused), the censoring rule
(``analysis``'s module docstring: a censored run's missing, non-finite or ``>= t_max``
QoI becomes ``factor * t_max``), and the rows that sample the inputs' distribution. Every
analysis reads its values through these functions (``analysis`` re-exports them), so
this module imports no analysis.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .samplers import sobol_rows
from .study import Study

__all__ = ["FailedSamplesError", "IncompleteStudyError", "qoi_values", "distribution_rows"]


class FailedSamplesError(RuntimeError):
    """Some samples failed; analysis refuses to run on a design with holes."""


class IncompleteStudyError(RuntimeError):
    """Some samples have not run yet."""


def _complete_frame(study: Study, n_rows: int | None = None) -> pd.DataFrame:
    """The first ``n_rows`` samples, all done, or a clear error."""
    df = study.dataframe()
    if n_rows is not None:
        df = df.iloc[:n_rows]
    failed = df.index[df["status"] == "failed"]
    if len(failed):
        first = ", ".join(str(int(df.at[i, "sample"])) for i in failed[:10])
        raise FailedSamplesError(
            f"{len(failed)} of {len(df)} samples failed (first: {first}); analysis needs "
            f"every sample. Inspect errors with `pericem study status {study.path}` and "
            f"rerun them with `pericem study run {study.path} --retry-failed`."
        )
    pending = int((df["status"] == "pending").sum())
    if pending:
        raise IncompleteStudyError(
            f"{pending} of {len(df)} samples have not run yet; run `pericem study run {study.path}` first"
        )
    return df


def qoi_values(df: pd.DataFrame, qoi: str, t_max: float | None, factor: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Values of ``qoi`` with the censoring rule applied, and the censored mask.

    See the module docstring for the rule.  ``t_max`` may be None for models without
    censoring, in which case every value must be finite.
    """
    if qoi not in df.columns:
        raise KeyError(f"no output {qoi!r}; outputs are {[c for c in df.columns if c not in ('sample', 'status')]}")
    raw = pd.to_numeric(df[qoi], errors="coerce").to_numpy(dtype=float)
    if "censored" in df.columns:
        flag = df["censored"].astype("boolean").fillna(False).to_numpy(dtype=bool)
    else:
        flag = np.zeros(len(df), dtype=bool)
    censored = np.zeros(len(df), dtype=bool)
    if flag.any():
        if t_max is None:
            raise ValueError("censored runs present but no t_max given")
        censored = flag & (~np.isfinite(raw) | (raw >= t_max))
    values = raw.copy()
    if censored.any():
        values[censored] = factor * float(t_max)
    bad = ~np.isfinite(values)
    if bad.any():
        first = df["sample"].to_numpy()[bad][:5].tolist()
        raise ValueError(f"{qoi}: {int(bad.sum())} non-censored samples have no finite value (first samples: {first})")
    return values, censored


def distribution_rows(study: Study, n: int | None = None) -> pd.DataFrame:
    """The done rows that sample the inputs' distribution: all of an LHS, the first ``n``
    base points' rows of a Sobol' design (each row has the inputs' distribution); a
    one-at-a-time design is refused."""
    d = study.definition
    if d.sampler == "oat":
        raise ValueError("a one-at-a-time design is not a sample of the inputs' distribution")
    if d.sampler == "sobol":
        if n is not None and not 2 <= n <= d.n:
            raise ValueError(f"n: must be in [2, {d.n}] (got {n})")
        return _complete_frame(study, sobol_rows(n or d.n, len(study.inputs)))
    if n is not None:
        raise ValueError(f"n: only a Sobol' study has base-point prefixes (this one is {d.sampler})")
    return _complete_frame(study)


def _t_max(study: Study) -> float | None:
    return study.definition.t_max if study.definition.model_spec.censoring else None
