"""Opening a study checks its store (quick_check, schema, input names, one row per
sample, three rows against the sample matrix) and reads it without writing into the
folder; `restore` rebuilds a damaged store from the archive, bit for bit, and keeps the
damaged file; every study command turns file-system and store errors into one line and
an exit code; a cluster that does not start is one line too; the failure-probability
intervals are SciPy's Wilson intervals and stay in [0, 1]."""

from __future__ import annotations

import errno
import os
import shutil
import sqlite3
import subprocess
import sys
from contextlib import closing

import numpy as np
import pytest
from scipy.stats import binomtest

from pericem.studies.archive import archive_study
from pericem.studies.cli import main as study_main
from pericem.studies.execution import SchedulerConnectError, check_scheduler_argument
from pericem.studies.failure_probability import wilson_interval
from pericem.studies.samplers import sobol_rows
from pericem.studies.store import ResultStore, StoreError
from pericem.studies.study import StoreDamagedError, Study, StudyError
from studies_inprocess import record_in_process


def _files(folder):
    """Every file under `folder` with its size and mtime (what a read must not change)."""
    return {p.name: (p.stat().st_size, p.stat().st_mtime_ns) for p in sorted(folder.iterdir())}


@pytest.fixture
def study(tmp_path):
    return Study.create(tmp_path / "s", model="linear", sampler="lhs", n=40, seed=1)


def _check(study):
    ResultStore.check_file(study.results_path, study.inputs.names, [study.definition.n_rows])


def _sql(study, *statements):
    with closing(sqlite3.connect(study.results_path)) as c:
        for s in statements:
            c.execute(s)
        c.commit()


# -- what the check finds ----------------------------------------------------------------
@pytest.mark.parametrize(
    "damage, words",
    [
        (lambda f: f.write_bytes(b""), "empty"),
        (lambda f: f.write_bytes(b"PK\x03\x04" + bytes(4000)), "not an SQLite database"),
        (lambda f: os.truncate(f, 2048), "unreadable by SQLite"),
    ],
)
def test_empty_foreign_and_truncated_files_are_named(study, damage, words):
    damage(study.results_path)
    with pytest.raises(StoreError, match=words):
        _check(study)


def test_a_page_overwritten_inside_the_file_fails_quick_check(tmp_path):
    st = Study.create(tmp_path / "big", model="linear", sampler="lhs", n=3000, seed=1)
    record_in_process(st, range(3000))
    f = st.results_path
    with open(f, "r+b") as fh:
        fh.seek(f.stat().st_size // 2)
        fh.write(np.random.default_rng(0).bytes(6000))
    with pytest.raises(StoreError, match="quick_check|unreadable"):
        _check(st)


@pytest.mark.parametrize(
    "statements, words",
    [
        (["DROP TABLE samples"], "not a results store"),
        (["DROP TABLE meta", "DROP TABLE samples"], "no tables"),
        (["UPDATE meta SET value = '9' WHERE key = 'schema_version'"], "schema version '9'"),
        (["UPDATE meta SET value = '[\"a\"]' WHERE key = 'input_names'"], "another study"),
        (["DELETE FROM samples WHERE idx = 7"], "numbered 0 .. 39"),
        (["DELETE FROM samples WHERE idx >= 30"], "has 30 sample rows, the study has 40"),
        (["DELETE FROM samples"], "no sample rows"),
        (["INSERT INTO samples (idx, inputs) VALUES (40, '{}')"], "has 41 sample rows"),
    ],
)
def test_schema_names_and_rows_are_checked(study, statements, words):
    _sql(study, *statements)
    with pytest.raises(StoreError, match=words):
        _check(study)


def test_the_rows_of_an_interrupted_extend_are_accepted(tmp_path):
    st = Study.create(tmp_path / "sob", model="linear", sampler="sobol", n=4, seed=1)
    d = len(st.inputs)
    with st.store() as store:  # extend stopped after the store's new rows, before study.json
        store.add_samples(sobol_rows(4, d), np.zeros((sobol_rows(8, d) - sobol_rows(4, d), d)), st.inputs.names)
    Study.open(st.path).check_store()


def test_opening_reports_a_damaged_store_with_the_restore_command(study):
    study.results_path.write_bytes(b"")
    with pytest.raises(StoreDamagedError, match=r"empty.*pericem study restore") as e:
        Study.open(study.path)
    assert e.value.problem == "empty (0 bytes)"
    assert Study.open(study.path, check_store=False).definition.n_rows == 40


def test_a_store_of_another_design_and_a_wrong_matrix_are_told_apart(study, tmp_path):
    other = Study.create(tmp_path / "o", model="linear", sampler="lhs", n=40, seed=2)
    own = study.results_path.read_bytes()
    shutil.copy(other.results_path, study.results_path)
    with pytest.raises(StoreDamagedError, match="another study or design"):
        Study.open(study.path)
    study.results_path.write_bytes(own)  # the store is right, the matrix another design's
    shutil.copy(other.path / "samples.npy", study.path / "samples.npy")
    with pytest.raises(StudyError, match="samples_sha256") as e:
        Study.open(study.path)
    assert not isinstance(e.value, StoreDamagedError)


# -- reading writes nothing, and loses nothing ------------------------------------------
def test_opening_and_reading_write_nothing_into_the_folder(study, capsys):
    record_in_process(study, range(10))
    before = _files(study.path)
    Study.open(study.path).status()
    assert study_main(["status", str(study.path), "--json"]) == 0
    assert _files(study.path) == before


def test_a_killed_writers_log_is_read_not_skipped(study, tmp_path):
    # a coordinator killed with committed batches still in its write-ahead log: a copy
    # of the folder at that moment (store and log) must show those results
    writer = ResultStore.open(study.results_path)
    try:
        record_in_process(study, range(10))
        copy = tmp_path / "copy"
        shutil.copytree(study.path, copy)
    finally:
        writer.close()
    assert os.path.getsize(copy / "results.sqlite-wal") > 0
    assert Study.open(copy).counts().done == 10


# -- restore rebuilds a damaged store ----------------------------------------------------
def test_restore_rebuilds_a_damaged_store_bit_for_bit_and_keeps_the_damaged_file(study, capsys):
    record_in_process(study, range(40))
    archive_study(study)
    with study.store_readonly() as st:
        rows = st.raw_rows()
    damaged = np.random.default_rng(4).bytes(5000)
    study.results_path.write_bytes(damaged)
    assert study_main(["status", str(study.path)]) == 2
    assert "pericem study restore" in capsys.readouterr().err
    before = _files(study.path)
    assert study_main(["restore", str(study.path), "--dry-run"]) == 0
    assert "restore 40 run(s) into a new store" in capsys.readouterr().out and _files(study.path) == before
    assert study_main(["restore", str(study.path)]) == 0
    assert "kept it as results.sqlite.damaged-" in capsys.readouterr().err
    kept = list(study.path.glob("results.sqlite.damaged-*"))
    assert [p.read_bytes() for p in kept] == [damaged]
    with Study.open(study.path).store_readonly() as st:
        again = st.raw_rows()
    # every result and its metadata the same bits (the archive keeps done rows only)
    assert [r[:2] + r[3:] for r in again] == [r[:2] + r[3:] for r in rows]


# -- errors of the file system and the store: one line, an exit code ---------------------
@pytest.mark.parametrize(
    "error, code, words",
    [
        (
            OSError(errno.ENOSPC, "No space left on device", "x/results.sqlite-wal"),
            2,
            "x/results.sqlite-wal: No space left on device",
        ),
        (PermissionError(errno.EACCES, "Permission denied", "x/.lock"), 2, "x/.lock: Permission denied"),
        (sqlite3.OperationalError("database or disk is full"), 2, "results.sqlite: database or disk is full"),
        (sqlite3.DatabaseError("database disk image is malformed"), 2, "damaged (database disk image"),
    ],
)
def test_store_and_file_system_errors_are_one_line(study, capsys, monkeypatch, error, code, words):
    def fail(*args, **kwargs):
        raise error

    monkeypatch.setattr(Study, "status", fail)
    assert study_main(["status", str(study.path)]) == code
    err = capsys.readouterr().err
    assert words in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_an_unexpected_error_keeps_its_traceback(study, monkeypatch):
    def bug(*args, **kwargs):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(Study, "status", bug)
    with pytest.raises(ZeroDivisionError):
        study_main(["status", str(study.path)])


def test_a_worker_that_dies_while_the_cluster_starts_is_one_line(study, tmp_path, subprocess_env):
    die = tmp_path / "die_at_start.py"
    die.write_text("import os\nos._exit(3)\n")
    env = dict(subprocess_env, DASK_DISTRIBUTED__WORKER__PRELOAD=f'["{die}"]')
    p = subprocess.run(
        [sys.executable, "-m", "pericem.cli", "study", "run", str(study.path), "--workers", "1", "--quiet"],
        env=env,
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert p.returncode == 1, p.stderr
    assert "did not start" in p.stderr and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert Study.open(study.path).counts().pending == 40


def test_scheduler_arguments_are_read_before_dask(tmp_path):
    assert check_scheduler_argument(None) is None
    assert check_scheduler_argument("tcp://10.0.0.1:8786") == "tcp://10.0.0.1:8786"
    f = tmp_path / "scheduler.json"
    f.write_text('{"type": "Scheduler", "address": "tcp://10.0.0.2:8786"}')
    assert check_scheduler_argument(str(f)) == "tcp://10.0.0.2:8786"
    for text in ("not json", "[1, 2]", '{"address": 3}', ""):
        f.write_text(text)
        with pytest.raises(SchedulerConnectError, match="not a Dask scheduler file"):
            check_scheduler_argument(str(f))
    with pytest.raises(SchedulerConnectError, match="folder"):
        check_scheduler_argument(str(tmp_path))


# -- the failure-probability interval ----------------------------------------------------
def test_wilson_intervals_are_scipys_binomial_ones():
    for n in (1, 2, 7, 40, 128):
        k = np.arange(n + 1)
        lo, hi = wilson_interval(k, n)
        for ki in k:
            ci = binomtest(int(ki), n).proportion_ci(confidence_level=0.95, method="wilson")
            assert np.isclose(lo[ki], ci.low, atol=1e-12) and np.isclose(hi[ki], ci.high, atol=1e-12)


def test_the_lhs_effective_size_keeps_the_interval_in_zero_one():
    for n in (2, 3, 16, 128):
        k = np.arange(n + 1)
        lo, hi = wilson_interval(k, n, n_eff=n - 1)
        p = k / n
        assert np.all(np.isfinite(lo) & np.isfinite(hi))
        assert np.all((0 <= lo) & (lo <= p) & (p <= hi) & (hi <= 1))
        iid_lo, iid_hi = wilson_interval(k, n)
        assert np.all(hi - lo >= iid_hi - iid_lo - 1e-15)  # n - 1 is never narrower
    with pytest.raises(ValueError):
        wilson_interval(np.array([5]), 4)
