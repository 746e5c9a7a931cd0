"""The `pericem study` CLI: bad input, coordinator kill -9 and resume, external cluster."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from pericem.studies import cli
from pericem.studies.models import linear
from pericem.studies.store import ResultStore
from pericem.studies.study import Study

CLI = [sys.executable, "-m", "pericem.studies.cli"]


def _listing(path: Path) -> list[str]:
    return sorted(str(p.relative_to(path)) for p in path.rglob("*"))


@pytest.mark.parametrize(
    "argv, field",
    [
        (["create", "{d}/s", "--sampler", "sobol", "--n", "0", "--model", "linear"], "--n"),
        (["create", "{d}/s", "--sampler", "sobol", "--n", str(2**21), "--model", "linear"], "--n"),
        (["create", "{d}/s", "--sampler", "lhs", "--model", "linear"], "--n"),
        (["create", "{d}/s", "--sampler", "oat", "--n", "5", "--model", "linear"], "--n"),
        (["create", "{d}/s", "--sampler", "lhs", "--n", "9", "--seed", "-1", "--model", "linear"], "--seed"),
        (["create", "{d}/s", "--sampler", "lhs", "--n", "9", "--model", "linear", "--set", "sleep=-1"], "sleep"),
        (["create", "{d}/s", "--sampler", "lhs", "--n", "9", "--model", "linear", "--set", "nope=1"], "nope"),
        (["create", "{d}/s", "--sampler", "lhs", "--n", "9", "--model", "ishigami", "--set", "a=seven"], "option a"),
        (["create", "{d}/s", "--sampler", "lhs", "--n", "9", "--model", "linear", "--set", "novalue"], "--set"),
        # the column's options are checked by the deck's fields (pericem.deck) at creation
        (
            [
                "create",
                "{d}/s",
                "--sampler",
                "lhs",
                "--n",
                "9",
                "--model",
                "column",
                "--set",
                'flaw_selection="nearest"',
            ],
            "flaw_selection: 'nearest' not allowed; allowed: radius, area",
        ),
        (
            ["create", "{d}/s", "--sampler", "lhs", "--n", "9", "--model", "column", "--set", "flaw_radius=-1"],
            "flaw_radius: -1.0 out of range; allowed: [0.05, 2] cm",
        ),
        (
            ["create", "{d}/s", "--sampler", "lhs", "--n", "9", "--model", "column", "--set", "bogus=1"],
            "option bogus: not an option of model column",
        ),
    ],
)
def test_create_bad_input_exit_2_names_field_and_writes_nothing(tmp_path, capsys, argv, field):
    before = _listing(tmp_path)
    rc = cli.main([a.format(d=tmp_path) for a in argv])
    err = capsys.readouterr().err
    assert rc == 2
    assert field in err and "error" in err
    assert _listing(tmp_path) == before


def test_argparse_level_errors_exit_2(tmp_path, capsys):
    for argv in (
        ["create", str(tmp_path / "s"), "--sampler", "grid", "--model", "linear"],
        ["create", str(tmp_path / "s"), "--sampler", "lhs", "--n", "x", "--model", "linear"],
        ["create", str(tmp_path / "s"), "--sampler", "lhs", "--n", "4", "--model", "nosuch"],
    ):
        with pytest.raises(SystemExit) as exc:
            cli.main(argv)
        assert exc.value.code == 2
    assert _listing(tmp_path) == []


def test_commands_on_bad_dirs_and_wrong_kinds(tmp_path, capsys):
    assert cli.main(["status", str(tmp_path / "none")]) == 2
    assert "DIR" in capsys.readouterr().err
    s = tmp_path / "lhs"
    assert cli.main(["create", str(s), "--sampler", "lhs", "--n", "4", "--model", "linear"]) == 0
    assert cli.main(["create", str(s), "--sampler", "lhs", "--n", "4", "--model", "linear"]) == 2
    assert "already exists" in capsys.readouterr().err
    assert cli.main(["extend", str(s)]) == 2
    assert "only sobol" in capsys.readouterr().err
    assert cli.main(["run", str(s), "--workers", "0"]) == 2
    assert "--workers" in capsys.readouterr().err
    assert cli.main(["run", str(s), "--scheduler", "tcp://127.0.0.1:1", "--connect-timeout", "1"]) == 2
    assert "--scheduler" in capsys.readouterr().err
    assert cli.main(["plot", str(s), "tornado", "--out", str(tmp_path / "t.png")]) == 2
    assert "KIND" in capsys.readouterr().err
    assert cli.main(["export", str(s), "--format", "csv", "--out", str(tmp_path / "no" / "x.csv")]) == 2
    assert "--out" in capsys.readouterr().err
    assert not (tmp_path / "t.png").exists()
    assert cli.main(["analyze", str(s)]) == 1  # not run yet: state, not input
    assert "not run yet" in capsys.readouterr().err
    assert cli.main(["status", str(s), "--json"]) == 0
    st = json.loads(capsys.readouterr().out)
    assert (st["rows"], st["pending"], st["complete"]) == (4, 4, False)


def test_public_api_names_resolve():
    import pericem.studies as studies

    for name in studies.__all__:
        assert getattr(studies, name) is not None, name
    with pytest.raises(AttributeError):
        studies.no_such_name  # noqa: B018


def test_column_model_is_lazy_and_reports_missing_module(tmp_path, capsys, monkeypatch):
    code = "import sys, pericem.studies; print('pericem.scenarios.column' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=dict(os.environ), timeout=60)
    assert out.stdout.strip() == "False"
    monkeypatch.setitem(sys.modules, "pericem.scenarios.column", None)  # import fails
    s = tmp_path / "col"
    assert cli.main(["create", str(s), "--sampler", "oat", "--model", "column", "--set", "t_max=5"]) == 0
    assert cli.main(["run", str(s), "--workers", "1"]) == 1
    err = capsys.readouterr().err
    assert "pericem.scenarios.column" in err and "run_qois" in err
    assert Study.open(s).counts().pending == 23  # nothing was marked failed


def _wait(pred, timeout, what):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = pred()
        if v:
            return v
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def _done_set(path):
    try:
        with ResultStore.open_readonly(path) as ro:
            return set(ro.indices(["done"]))
    except Exception:
        return set()


def _exec_counts(log, study):
    rows = {tuple(r.tolist()): i for i, r in enumerate(study.samples())}
    c = Counter()
    for line in Path(log).read_text().splitlines():
        inp = json.loads(line)["inputs"]
        c[rows[tuple(inp[n] for n in study.inputs.names)]] += 1
    return c


def test_coordinator_kill_9_then_resume(tmp_path, subprocess_env):
    log = tmp_path / "exec.log"
    d = tmp_path / "s"
    n = 60
    assert (
        cli.main(
            [
                "create",
                str(d),
                "--sampler",
                "lhs",
                "--n",
                str(n),
                "--seed",
                "3",
                "--model",
                "linear",
                "--set",
                "sleep=0.05",
                "--set",
                f"log_file={log}",
            ]
        )
        == 0
    )
    study = Study.open(d)
    proc = subprocess.Popen(
        CLI + ["run", str(d), "--workers", "2", "--batch", "2"],
        env=subprocess_env,
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    try:
        _wait(lambda: len(_done_set(study.results_path)) >= 10, 90, "first commits")
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        try:  # the run's worker processes (same session) must not outlive the test
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.communicate(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    committed = _done_set(study.results_path)  # exactly what had been committed
    assert 10 <= len(committed) < n
    time.sleep(0.3)
    before = _exec_counts(log, study)

    out = subprocess.run(
        CLI + ["run", str(d), "--workers", "2", "--batch", "2"],
        env=subprocess_env,
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert out.returncode == 0, out.stderr
    assert "done" in out.stderr and "runs/s" in out.stderr  # progress line
    df = Study.open(d).dataframe()
    assert len(df) == n and df["sample"].tolist() == list(range(n))
    assert (df["status"] == "done").all() and (df["attempts"] == 1).all()
    after = _exec_counts(log, study)
    for i in committed:  # nothing that finished was recomputed
        assert after[i] == 1 and before[i] == 1
    assert all(after[i] >= 1 for i in range(n))
    # only samples that were in flight at the kill can have run twice
    assert sum(after.values()) - n <= 2 * (2 * 2 + 2)
    opts = {k: v for k, v in study.definition.options.items() if k != "log_file"}
    ref = [linear(study.inputs.row_dict(r), opts)["y"] for r in study.samples()]
    np.testing.assert_array_equal(df["y"].to_numpy(), ref)


def test_study_on_external_dask_scheduler_and_workers(tmp_path, subprocess_env):
    sched_file = tmp_path / "scheduler.json"
    procs = []
    try:
        procs.append(
            subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "dask",
                    "scheduler",
                    "--host",
                    "127.0.0.1",
                    "--port",
                    "0",
                    "--no-dashboard",
                    "--scheduler-file",
                    str(sched_file),
                ],
                env=subprocess_env,
                start_new_session=True,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
        _wait(lambda: sched_file.exists() and sched_file.stat().st_size > 0, 60, "scheduler")
        addr = _wait(lambda: json.loads(sched_file.read_text()).get("address"), 10, "address")
        assert addr.startswith("tcp://127.0.0.1:")
        procs.append(
            subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "dask",
                    "worker",
                    addr,
                    "--nworkers",
                    "2",
                    "--nthreads",
                    "1",
                    "--host",
                    "127.0.0.1",
                    "--no-dashboard",
                ],
                env=subprocess_env,
                start_new_session=True,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
        d = tmp_path / "s"
        assert cli.main(["create", str(d), "--sampler", "sobol", "--n", "8", "--seed", "1", "--model", "ishigami"]) == 0
        from distributed import Client

        with Client(addr, timeout=30) as c:  # wait until both workers have joined
            c.wait_for_workers(2, timeout=60)
        out = subprocess.run(
            CLI + ["run", str(d), "--scheduler", addr, "--quiet"],
            env=subprocess_env,
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert out.returncode == 0, out.stderr
        df = Study.open(d).dataframe()
        assert (df["status"] == "done").all() and len(df) == 64
        assert df["worker"].str.startswith("tcp://127.0.0.1:").all()
        assert df["worker"].nunique() == 2
        from pericem.studies.models import ishigami

        study = Study.open(d)
        ref = [ishigami(study.inputs.row_dict(r), {})["y"] for r in study.samples()]
        np.testing.assert_array_equal(df["y"].to_numpy(), ref)
    finally:
        for p in reversed(procs):
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
        for p in reversed(procs):
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=15)
