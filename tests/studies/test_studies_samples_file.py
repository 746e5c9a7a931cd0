"""samples.npy is a cache of the design: a missing file is regenerated from the definition
(sampler, n, seed) bit for bit, checked against the recorded SHA-256, and a design that
does not match (another seed, a damaged file, no recorded hash) is refused by name."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pericem.studies.archive import archive_study, restore_study
from pericem.studies.study import DEFINITION_FILE, RESULTS_FILE, SAMPLES_FILE, Study, StudyError
from studies_inprocess import record_in_process as _run


@pytest.mark.parametrize("sampler,n", [("sobol", 16), ("lhs", 40), ("oat", None)])
def test_a_deleted_matrix_is_regenerated_bit_for_bit(tmp_path, sampler, n):
    study = Study.create(tmp_path / "s", model="ishigami", sampler=sampler, n=n, seed=3)
    before = study.samples().copy()
    (study.path / SAMPLES_FILE).unlink()
    again = Study.open(study.path).samples()
    assert again.shape == before.shape and again.tobytes() == before.tobytes()
    assert (study.path / SAMPLES_FILE).is_file()  # written back as the cache
    assert np.load(study.path / SAMPLES_FILE).tobytes() == before.tobytes()


def test_an_extended_design_is_regenerated_at_its_new_size(tmp_path):
    study = Study.create(tmp_path / "s", model="ishigami", sampler="sobol", n=8, seed=2)
    study.extend()
    full = study.samples().copy()
    assert full.shape[0] == study.definition.n_rows
    (study.path / SAMPLES_FILE).unlink()
    assert Study.open(study.path).samples().tobytes() == full.tobytes()


def _edit_definition(study, **changes):
    f = study.path / DEFINITION_FILE
    d = json.loads(f.read_text())
    d.update(changes)
    f.write_text(json.dumps(d))
    return Study.open(study.path)


def test_a_regenerated_design_that_differs_is_refused_and_nothing_is_written(tmp_path):
    study = Study.create(tmp_path / "s", model="ishigami", sampler="sobol", n=8, seed=2)
    (study.path / SAMPLES_FILE).unlink()
    other = _edit_definition(study, seed=5)  # as if another library drew another design
    with pytest.raises(StudyError, match="samples_sha256.*SALib"):
        other.samples()
    assert not (study.path / SAMPLES_FILE).exists()


def test_a_damaged_file_is_refused(tmp_path):
    study = Study.create(tmp_path / "s", model="ishigami", sampler="lhs", n=10, seed=2)
    m = study.samples().copy()
    m[3, 1] = np.nextafter(m[3, 1], np.inf)  # one ulp in one entry
    np.save(study.path / SAMPLES_FILE, m)
    with pytest.raises(StudyError, match="do not match the definition's samples_sha256"):
        Study.open(study.path).samples()


def test_without_a_recorded_hash_the_file_is_needed(tmp_path):
    study = Study.create(tmp_path / "s", model="ishigami", sampler="sobol", n=8, seed=2)
    f = study.path / DEFINITION_FILE
    d = json.loads(f.read_text())
    del d["samples_sha256"]
    f.write_text(json.dumps(d))
    old = Study.open(study.path)
    assert old.samples().shape[0] == old.definition.n_rows  # the file still serves
    (study.path / SAMPLES_FILE).unlink()
    with pytest.raises(StudyError, match="records no samples_sha256"):
        old.samples()


def test_a_clone_without_the_matrix_restores_its_store(tmp_path):
    """What a fresh git clone of a study holds: study.json and the archive only."""
    study = Study.create(tmp_path / "s", model="ishigami", sampler="sobol", n=8, seed=1)
    _run(study, range(study.definition.n_rows))
    archive_study(study)
    with study.store_readonly() as st:
        rows = st.raw_rows()
    (study.path / SAMPLES_FILE).unlink()
    (study.path / RESULTS_FILE).unlink()
    clone = Study.open(study.path)
    r = restore_study(clone)
    assert r.created and r.restored == study.definition.n_rows
    with clone.store_readonly() as st:
        assert st.raw_rows() == rows
