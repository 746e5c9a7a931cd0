"""A stand-in for a finished Sobol' study over three U(-1, 1) inputs: what
``pool_from_study``, ``sobol_reference`` and ``surrogate_gap`` read from one, without a
store or a model."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pandas as pd

from pericem.studies.inputs import InputSpec, InputTable
from pericem.studies.samplers import sobol_design

UVW = InputTable((InputSpec("u", -1, 1, "-"), InputSpec("v", -1, 1, "-"), InputSpec("w", -1, 1, "-")))


def stub_sobol_study(n, seed, f):
    """A Saltelli design of base size ``n`` over UVW, every row done with ``y = f(x)``;
    returns ``(study, x)``."""
    x = sobol_design(UVW, n, seed)
    df = pd.DataFrame(x, columns=UVW.names)
    df.insert(0, "sample", np.arange(len(df)))
    df["status"] = "done"
    df["y"] = f(x)
    definition = SimpleNamespace(
        sampler="sobol", n=n, seed=seed, t_max=None, model_spec=SimpleNamespace(censoring=False, qois=("y",))
    )
    return SimpleNamespace(inputs=UVW, definition=definition, path="stub", dataframe=lambda: df.copy()), x
