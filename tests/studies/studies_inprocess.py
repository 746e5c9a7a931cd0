"""Filling a study's store in-process (the coordinator's record step, without Dask), for
tests of what reads the store: archive, restore, analyses."""

from __future__ import annotations

from pericem.studies.models import get_model
from pericem.studies.store import SampleResult


def record_in_process(study, indices, worker: str = "w0") -> None:
    """Run the listed samples with the study's model and record them as done."""
    fn = get_model(study.definition.model).load()
    x = study.samples()
    names = study.inputs.names
    options = dict(study.definition.options)
    res = [
        SampleResult(
            int(i), "done", fn(dict(zip(names, map(float, x[i]))), dict(options)), None, 0.001 * (i + 1), worker
        )
        for i in indices
    ]
    with study.store() as st:
        st.record_batch(res)
