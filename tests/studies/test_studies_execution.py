"""Execution through Dask: failures and retry, determinism, worker loss, extension."""

from __future__ import annotations

import io
import json
import logging
import os
import signal
import threading
import time
from collections import Counter

import numpy as np
import pytest

from pericem.studies.analysis import FailedSamplesError, uncertainty_summary
from pericem.studies.execution import QUIET_LOCAL_CLUSTER, ProgressLine, connect, run_study
from pericem.studies.models import ishigami, linear
from pericem.studies.store import ResultStore
from pericem.studies.study import Study, StudyBusyError, StudyError


def _direct(study, fn):
    """Outputs computed in this process, row by row, as the reference."""
    return [fn(study.inputs.row_dict(r), study.definition.options) for r in study.samples()]


def _log_counts(path, study):
    """How many times each sample was executed, from the model's log lines."""
    rows = {tuple(study.inputs.row_dict(r).values()): i for i, r in enumerate(study.samples())}
    counts = Counter()
    with open(path) as fh:
        for line in fh:
            inputs = json.loads(line)["inputs"]
            counts[rows[tuple(inputs[n] for n in study.inputs.names)]] += 1
    return counts


def test_failed_samples_are_recorded_then_retried(tmp_path, client2):
    marker = tmp_path / "flaky"
    marker.touch()
    log = tmp_path / "exec.log"
    study = Study.create(
        tmp_path / "s",
        model="linear",
        sampler="lhs",
        n=40,
        seed=2,
        options={"fail_x1_above": 0.7, "fail_if_exists": str(marker), "log_file": str(log)},
    )
    x1 = study.samples()[:, 0]
    expect_failed = set(np.flatnonzero(x1 > 0.7).tolist())
    assert 0 < len(expect_failed) < 40

    s = run_study(study, client=client2, batch_size=3, progress=False)
    assert (s.done, s.failed, s.pending) == (40 - len(expect_failed), len(expect_failed), 0)
    df = study.dataframe()
    assert set(df.loc[df["status"] == "failed", "sample"]) == expect_failed
    errs = df.loc[df["status"] == "failed", "error"]
    assert errs.str.contains("RuntimeError: injected failure").all()
    assert study.status()["first_errors"]  # visible in `status`
    with pytest.raises(FailedSamplesError):
        uncertainty_summary(study)

    # a plain resume does not touch failed samples
    s = run_study(study, client=client2, progress=False)
    assert s.ran == 0 and s.failed == len(expect_failed)

    marker.unlink()  # the transient cause goes away
    s = run_study(study, client=client2, retry_failed=True, progress=False)
    assert s.complete and s.ran == len(expect_failed)
    counts = _log_counts(log, study)  # before _direct, which runs the model here too
    assert all(counts[i] == (2 if i in expect_failed else 1) for i in range(40))
    df = study.dataframe()
    np.testing.assert_array_equal(df["y"].to_numpy(), [o["y"] for o in _direct(study, linear)])
    uncertainty_summary(study)  # no longer blocked


def test_results_bit_identical_with_one_and_two_workers(tmp_path):
    outs = []
    for workers, batch in [(1, 7), (2, 3)]:
        study = Study.create(tmp_path / f"w{workers}", model="ishigami", sampler="sobol", n=32, seed=5)
        s = run_study(study, workers=workers, batch_size=batch, progress=False)
        assert s.complete
        df = study.dataframe()
        assert df["worker"].nunique() == workers
        with study.store_readonly() as st:
            raw = [r[-1] for r in st.raw_rows()]  # outputs JSON text, byte for byte
        outs.append((df["y"].to_numpy(), raw))
    assert outs[0][1] == outs[1][1]
    np.testing.assert_array_equal(outs[0][0], outs[1][0])
    ref = np.array([o["y"] for o in _direct(study, ishigami)])
    assert [v.hex() for v in outs[0][0]] == [v.hex() for v in ref]


def test_the_own_local_cluster_runs_its_workers_quiet():
    # the diagnostics that cost idle CPU are slowed or off on every worker of
    # pericem's LocalCluster (not only in the coordinator that configured it)
    from contextlib import ExitStack

    import dask

    with ExitStack() as stack:
        client = connect(stack, None, 2)
        seen = client.run(lambda: {k: dask.config.get(k) for k in QUIET_LOCAL_CLUSTER})
        assert len(seen) == 2
        for values in seen.values():
            assert values == QUIET_LOCAL_CLUSTER
    assert dask.config.get("distributed.worker.profile.enabled") is True


def test_killing_a_worker_mid_study_still_completes(tmp_path):
    from distributed import Client, LocalCluster

    log = tmp_path / "exec.log"
    study = Study.create(
        tmp_path / "s", model="linear", sampler="lhs", n=60, seed=9, options={"sleep": 0.05, "log_file": str(log)}
    )
    killed = {}

    def killer():
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                with ResultStore.open_readonly(study.results_path) as ro:
                    if ro.counts().done >= 10:
                        break
            except Exception:
                pass
            time.sleep(0.05)
        pid = pids[0]
        os.kill(pid, signal.SIGKILL)
        killed["pid"], killed["t"] = pid, time.time()

    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, dashboard_address=":0", silence_logs=logging.CRITICAL
        ) as cluster,
        Client(cluster) as client,
    ):
        pids = list(client.run(os.getpid).values())
        t = threading.Thread(target=killer, daemon=True)
        t.start()
        s = run_study(study, client=client, batch_size=2, progress=False)
        t.join(timeout=5)
    assert "pid" in killed
    assert s.complete and s.done == 60
    df = study.dataframe()
    assert len(df) == 60 and (df["attempts"] == 1).all()  # exactly one result per sample
    assert df["worker"].str.endswith(f"pid{killed['pid']}").any()  # it did work before
    assert (df["finished_at"] > killed["t"]).any()  # and the study went on after
    opts = {k: v for k, v in study.definition.options.items() if k != "log_file"}
    ref = [linear(study.inputs.row_dict(r), opts)["y"] for r in study.samples()]
    np.testing.assert_array_equal(df["y"].to_numpy(), ref)


def test_extend_doubles_sobol_and_reuses_finished_runs(tmp_path, client2):
    log = tmp_path / "exec.log"
    study = Study.create(tmp_path / "s", model="linear", sampler="sobol", n=8, seed=3, options={"log_file": str(log)})
    assert run_study(study, client=client2, progress=False).done == 80
    first = study.dataframe()
    study.extend()
    assert (study.definition.n, study.definition.n_rows) == (16, 160)
    reopened = Study.open(study.path)
    assert reopened.definition.n_rows == 160 and reopened.counts().pending == 80
    s = run_study(reopened, client=client2, progress=False)
    assert s.ran == 80 and s.complete
    counts = _log_counts(log, reopened)
    assert sorted(counts) == list(range(160)) and set(counts.values()) == {1}
    df = reopened.dataframe()
    np.testing.assert_array_equal(df["y"].to_numpy()[:80], first["y"].to_numpy())
    fresh = Study.create(tmp_path / "fresh", model="linear", sampler="sobol", n=16, seed=3)
    np.testing.assert_array_equal(fresh.samples(), reopened.samples())


def test_extend_only_for_sobol(tmp_path):
    study = Study.create(tmp_path / "s", model="linear", sampler="lhs", n=10, seed=3)
    with pytest.raises(StudyError, match="only Sobol"):
        study.extend()


def test_one_coordinator_at_a_time(tmp_path):
    study = Study.create(tmp_path / "s", model="linear", sampler="lhs", n=4, seed=3)
    with study.coordinator_lock():
        with pytest.raises(StudyBusyError):
            run_study(Study.open(study.path), workers=1, progress=False)


def test_progress_line_reports_done_rate_eta_failures(tmp_path, client2):
    buf = io.StringIO()
    bar = ProgressLine(total=100, done=10, failed=0, stream=buf, log_interval=0.0)
    bar.update(20, 2)
    line = buf.getvalue().strip()
    assert line.startswith("[study] 30/100 done (30.0%)")
    assert "runs/s" in line and "ETA" in line and line.endswith("failed 2")
    study = Study.create(tmp_path / "s", model="linear", sampler="lhs", n=12, seed=3)
    buf = io.StringIO()
    run_study(study, client=client2, progress=buf)
    assert "[study] 12/12 done (100.0%)" in buf.getvalue()
