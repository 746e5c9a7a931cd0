"""Uncertainty-quantification studies of pericem (STUDIES.md S1-S4).

A study is a directory holding its definition, the full sample matrix and a transactional
SQLite results store; it is run through Dask distributed, resumably and
deterministically.  Inputs inside studies are in the table units of STUDIES.md (GPa,
MPa cm^1/2, MPa, cm^2/yr, 1/yr, -); the column model converts them.

Typical use::

    from pericem.studies import Study, run_study, sobol_indices
    s = Study.create("col-s2", model="column", sampler="sobol", n=1024, seed=1)
    run_study(s)                         # LocalCluster sized to the machine
    print(sobol_indices(s, "t_f").frame())

or the CLI ``pericem study create/run/status/extend/analyze/export/plot``.

Names are re-exported lazily (PEP 562 ``__getattr__``): ``import pericem.studies.models``
on a Dask worker must not pay for pandas/scipy.stats/SALib/matplotlib (about 2 s per
worker process), and nothing here is mutable state.
"""

from __future__ import annotations

import importlib
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

_EXPORTS = MappingProxyType(
    {
        "inputs": ("COLUMN_INPUTS", "InputSpec", "InputTable"),
        "models": (
            "MODELS",
            "ModelSpec",
            "ModelUnavailableError",
            "OptionSpec",
            "get_model",
            "load_model",
            "model_names",
        ),
        "samplers": (
            "SAMPLERS",
            "extend_sobol_design",
            "lhs_design",
            "make_design",
            "oat_design",
            "oat_labels",
            "sobol_design",
            "sobol_rows",
        ),
        "store": ("ResultStore", "SampleResult", "read_export", "to_xarray"),
        "study": ("Study", "StudyBusyError", "StudyDefinition", "StudyError"),
        "execution": ("RunSummary", "run_batch", "run_study"),
        "adaptive": ("AdaptiveResult", "AdaptiveStep", "adapt_study", "widest_half_width"),
        "analysis": (
            "FailedSamplesError",
            "IncompleteStudyError",
            "SobolIndices",
            "analyze_study",
            "censoring_effect",
            "local_sensitivities",
            "lognormal_fit",
            "qoi_values",
            "sobol_convergence",
            "sobol_from_outputs",
            "sobol_indices",
            "uncertainty_summary",
        ),
        "surrogate": (
            "PCE",
            "fit_pce",
            "fit_pce_select",
            "pool_from_study",
            "runs_needed",
            "sobol_reference",
            "study_runs_needed",
            "validate",
        ),
        "figures": (
            "FIGURE_KINDS",
            "convergence",
            "histograms",
            "joint",
            "plot_study",
            "s2_heatmap",
            "sobol_bars",
            "tornado",
        ),
    }
)
_WHERE = MappingProxyType({name: mod for mod, names in _EXPORTS.items() for name in names})

__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    """Import the submodule that defines ``name`` on first access."""
    mod = _WHERE.get(name)
    if mod is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{mod}"), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_WHERE))


if TYPE_CHECKING:  # static analysers see the eager form
    from .analysis import (
        FailedSamplesError,
        IncompleteStudyError,
        SobolIndices,
        analyze_study,
        censoring_effect,
        local_sensitivities,
        lognormal_fit,
        qoi_values,
        sobol_convergence,
        sobol_from_outputs,
        sobol_indices,
        uncertainty_summary,
    )
    from .execution import RunSummary, run_batch, run_study
    from .figures import FIGURE_KINDS, convergence, histograms, joint, plot_study, s2_heatmap, sobol_bars, tornado
    from .inputs import COLUMN_INPUTS, InputSpec, InputTable
    from .models import MODELS, ModelSpec, ModelUnavailableError, OptionSpec, get_model, load_model, model_names
    from .samplers import (
        SAMPLERS,
        extend_sobol_design,
        lhs_design,
        make_design,
        oat_design,
        oat_labels,
        sobol_design,
        sobol_rows,
    )
    from .store import ResultStore, SampleResult, read_export
    from .study import Study, StudyBusyError, StudyDefinition, StudyError
    from .surrogate import PCE, fit_pce, fit_pce_select, pool_from_study, runs_needed, validate
