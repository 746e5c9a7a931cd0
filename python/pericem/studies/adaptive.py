"""Adaptive Sobol' studies: double N until every index is known to a target accuracy.

``adapt_study`` runs a Sobol' study, computes the indices of the chosen QoIs, and while
the widest confidence half-width (over S_1 and S_T of every input and QoI, and S_ij with
``second_order``) is above ``target`` it doubles N with ``Study.extend`` (every finished
run is reused: the design is prefix-extensible) and runs the new samples. It stops when
the target is met, or when doubling would pass ``max_n`` (reported as not reached).

Decisions:

* **Half-widths** are SALib's bootstrap ``Z * std`` at ``conf_level`` (95 % by default),
  with the study's fixed bootstrap seed, so a rerun of the analysis gives the same
  decision.
* **Transform.** ``transform="log"`` analyses log(QoI). For the column the time QoIs are
  heavy-tailed (t ~ 1/D over two decades of D): the Saltelli estimators of t itself
  wander for N of order 10^3-10^4 while those of log t settle (docs/STUDIES.md).
* **Censoring** follows ``analysis.qoi_values`` (t_max substitution, fraction
  reported); a failed sample stops the loop with the analysis's clear error, since the
  estimators need complete blocks.
* Every step (N, runs, widest half-width and which index it was) is returned and written
  to ``adaptive.json`` in the study directory, so a stopped loop can be inspected and
  simply restarted (running a study is resumable; nothing finished is recomputed).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from typing import Any, Callable, Sequence

import numpy as np

from .analysis import (
    _complete_frame,
    _default_bootstrap_seed,
    _float_qois,
    _require_sobol,
    _t_max,
    qoi_values,
    sobol_from_outputs,
)
from .samplers import MAX_SOBOL_N, sobol_rows
from .study import Study

TRANSFORMS = ("none", "log")


@dataclass(frozen=True)
class AdaptiveStep:
    n: int
    runs: int
    widest_half_width: float
    widest: str  # e.g. "ST(D) of log t_F"


@dataclass(frozen=True)
class AdaptiveResult:
    reached: bool
    target: float
    steps: tuple[AdaptiveStep, ...]
    reason: str

    @property
    def n(self) -> int:
        return self.steps[-1].n


def widest_half_width(
    study: Study,
    qois: Sequence[str],
    *,
    transform: str = "none",
    second_order: bool = False,
    num_resamples: int = 200,
    conf_level: float = 0.95,
) -> tuple[float, str]:
    """The widest CI half-width over the indices of ``qois`` on the whole design, and
    a label naming that index."""
    _require_sobol(study)
    if transform not in TRANSFORMS:
        raise ValueError(f"transform: must be one of {TRANSFORMS} (got {transform!r})")
    d = len(study.inputs)
    df = _complete_frame(study, sobol_rows(study.definition.n, d))
    names = study.inputs.names
    worst, label = -1.0, ""
    for qoi in qois:
        y, _ = qoi_values(df, qoi, _t_max(study), 1.0)
        if transform == "log":
            if not np.all(y > 0):
                raise ValueError(f"transform log: {qoi} has values <= 0")
            y = np.log(y)
        si = sobol_from_outputs(
            study.inputs,
            y,
            qoi=qoi,
            num_resamples=num_resamples,
            conf_level=conf_level,
            bootstrap_seed=_default_bootstrap_seed(study),
        )
        tag = f"log {qoi}" if transform == "log" else qoi
        for kind, conf in (("S1", si.S1_conf), ("ST", si.ST_conf)):
            i = int(np.nanargmax(conf))
            if conf[i] > worst:
                worst, label = float(conf[i]), f"{kind}({names[i]}) of {tag}"
        if second_order:
            c = np.where(np.isfinite(si.S2_conf), si.S2_conf, -np.inf)
            i, j = np.unravel_index(int(np.argmax(c)), c.shape)
            if c[i, j] > worst:
                worst, label = float(c[i, j]), f"S2({names[i]},{names[j]}) of {tag}"
    return worst, label


def adapt_study(
    study: Study,
    target: float,
    *,
    qois: Sequence[str] | None = None,
    max_n: int = 16384,
    transform: str = "none",
    second_order: bool = False,
    num_resamples: int = 200,
    conf_level: float = 0.95,
    run: Callable[..., Any] | None = None,
    **run_kwargs: Any,
) -> AdaptiveResult:
    """Run ``study``, then double N until the widest half-width is <= ``target``.

    ``run`` (default ``execution.run_study``) is called as ``run(study, **run_kwargs)``.
    """
    _require_sobol(study)
    if not (isinstance(target, (int, float)) and 0 < target < 1 and math.isfinite(target)):
        raise ValueError(f"target: must be in (0, 1) (got {target!r})")
    if not (isinstance(max_n, int) and study.definition.n <= max_n <= MAX_SOBOL_N):
        raise ValueError(
            f"max_n: must be an integer in [{study.definition.n}, "
            f"{MAX_SOBOL_N}] (the study's N up to the largest design; "
            f"got {max_n!r})"
        )
    if transform not in TRANSFORMS:
        raise ValueError(f"transform: must be one of {TRANSFORMS} (got {transform!r})")
    qois = list(qois) if qois else _float_qois(study)
    unknown = [q for q in qois if q not in _float_qois(study)]
    if unknown:
        raise ValueError(
            f"qois: {unknown} are not outputs of model {study.definition.model!r} (outputs: {_float_qois(study)})"
        )
    if run is None:
        from .execution import run_study as run
    steps: list[AdaptiveStep] = []

    def finish(reached: bool, reason: str) -> AdaptiveResult:
        res = AdaptiveResult(reached, float(target), tuple(steps), reason)
        (study.path / "adaptive.json").write_text(
            json.dumps(
                {
                    "reached": reached,
                    "target": target,
                    "reason": reason,
                    "qois": qois,
                    "transform": transform,
                    "second_order": second_order,
                    "steps": [asdict(s) for s in steps],
                },
                indent=1,
            )
        )
        return res

    while True:
        run(study, **run_kwargs)
        width, label = widest_half_width(
            study,
            qois,
            transform=transform,
            second_order=second_order,
            num_resamples=num_resamples,
            conf_level=conf_level,
        )
        n = study.definition.n
        steps.append(AdaptiveStep(n, study.definition.n_rows, width, label))
        if width <= target:
            return finish(True, f"widest half-width {width:.4g} <= {target} at N = {n}")
        if 2 * n > max_n:
            return finish(
                False,
                f"widest half-width {width:.4g} ({label}) > {target} at N = {n}; doubling would pass max_n = {max_n}",
            )
        study.extend()
