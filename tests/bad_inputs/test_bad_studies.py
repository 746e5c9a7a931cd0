"""Bad study folders and arguments: each `pericem study ...` is refused with its exit
code, a one-line message that names the problem (and, for a damaged store, the
`study restore` command that rebuilds it), no traceback, and nothing written.

The studies are small `linear` and `toy_column` ones made through the Python API; the
commands run in a subprocess (the `refused` harness, bad_input_harness.py)."""

from __future__ import annotations

import ctypes
import json
import os
import sqlite3
import subprocess
import sys
from contextlib import closing
from pathlib import Path

import numpy as np
import pytest

from bad_input_harness import _env, refused, run_cli, tree_state
from pericem.studies import Study
from pericem.studies.store import SampleResult


def _study(
    root: Path,
    name: str = "s",
    model: str = "linear",
    sampler: str = "lhs",
    n: int = 20,
    seed: int = 0,
    options: dict | None = None,
    done: bool = False,
) -> Path:
    """A study folder under `root`; with `done`, every sample run in-process."""
    st = Study.create(root / name, model=model, sampler=sampler, n=n, seed=seed, options=options)
    if done:
        fn = st.definition.model_spec.load()
        x, names = st.samples(), st.inputs.names
        rows = [
            SampleResult(
                i, "done", fn(dict(zip(names, map(float, x[i]))), dict(st.definition.options)), None, 0.001, "w"
            )
            for i in range(len(x))
        ]
        with st.store() as store:
            store.record_batch(rows)
    return st.path


def _results(d: Path) -> Path:
    return d / "results.sqlite"


# -- the store ---------------------------------------------------------------------------
def test_an_empty_store_is_reported_with_the_restore_command(workdir):
    d = _study(workdir)
    _results(d).write_bytes(b"")
    refused(["study", "status", d], workdir, says=("results.sqlite", "empty", "pericem study restore"))


def test_a_truncated_store_is_reported_not_counted(workdir):
    d = _study(workdir, n=400, done=True)
    os.truncate(_results(d), _results(d).stat().st_size // 2)
    r = refused(["study", "status", d], workdir, says=("results.sqlite", "pericem study restore"))
    assert "done" not in r.stderr.split("restore")[0]


def test_garbage_bytes_are_not_an_sqlite_database(workdir):
    d = _study(workdir)
    _results(d).write_bytes(np.random.default_rng(1).bytes(8192))
    refused(["study", "analyze", d, "--json"], workdir, says=("not an sqlite database", "study restore"))


def test_garbage_inside_a_store_fails_sqlites_quick_check(workdir):
    d = _study(workdir, n=2000, done=True)
    f = _results(d)
    with open(f, "r+b") as fh:
        fh.seek(f.stat().st_size // 2)
        fh.write(np.random.default_rng(2).bytes(5000))
    refused(["study", "status", d], workdir, says=("results.sqlite", "study restore"))


def test_a_database_of_another_schema_is_not_a_results_store(workdir):
    d = _study(workdir)
    _results(d).unlink()
    with closing(sqlite3.connect(_results(d))) as c:
        c.execute("CREATE TABLE other (x INTEGER)")
        c.commit()
    refused(["study", "status", d], workdir, says=("tables", "not a results store", "study restore"))


def test_missing_rows_are_reported_not_counted_as_the_study(workdir):
    d = _study(workdir)
    with closing(sqlite3.connect(_results(d))) as c:
        c.execute("DELETE FROM samples WHERE idx >= 10")
        c.commit()
    refused(["study", "status", d, "--json"], workdir, says=("10 sample rows", "has 20", "study restore"))


def test_a_store_of_another_design_is_caught_on_open(workdir):
    d = _study(workdir, seed=0)
    other = _study(workdir, name="other", seed=1)
    os.replace(_results(other), _results(d))
    refused(["study", "status", d], workdir, says=("differ from the study's design", "study restore"))


def test_a_store_of_another_model_names_both_input_lists(workdir):
    d = _study(workdir)
    other = _study(workdir, name="toy", model="toy_column")
    os.replace(_results(other), _results(d))
    refused(
        ["study", "export", d, "--format", "csv", "--out", workdir / "x.csv"],
        workdir,
        says=("its inputs are", "another study"),
    )


def test_archive_refuses_a_damaged_store_and_writes_no_chunk(workdir):
    d = _study(workdir, done=True)
    os.truncate(_results(d), 4096)
    refused(["study", "archive", d], workdir, says=("study restore",))


def test_merge_refuses_a_damaged_source(workdir):
    d = _study(workdir)
    src = _study(workdir, name="copy")
    _results(src).write_bytes(b"")
    refused(["study", "merge", d, src], workdir, says=(str(_results(src)), "empty"))


def test_a_store_that_is_a_folder_is_one_line(workdir):
    d = _study(workdir)
    _results(d).unlink()
    _results(d).mkdir()
    refused(["study", "status", d], workdir, says=("results.sqlite",))


# -- the sample matrix and the definition ------------------------------------------------
def test_a_tampered_sample_matrix_is_refused_before_any_run(workdir):
    d = _study(workdir)
    m = np.load(d / "samples.npy")
    m[5, 0] = np.nextafter(m[5, 0], 2.0)
    np.save(d / "samples.npy", m)
    refused(["study", "run", d, "--workers", "1"], workdir, says=("samples.npy", "samples_sha256"))


def test_a_sample_matrix_that_is_not_npy_is_named(workdir):
    d = _study(workdir)
    (d / "samples.npy").write_bytes(b"not a numpy file")
    refused(["study", "status", d], workdir, says=("samples.npy", "unreadable", "regenerate"))


def test_a_definition_that_is_not_json_is_named(workdir):
    d = _study(workdir)
    (d / "study.json").write_text('{"model": "linear",')
    refused(["study", "status", d], workdir, says=("study.json", "not valid json"))


def test_a_binary_definition_is_named(workdir):
    d = _study(workdir)
    (d / "study.json").write_bytes(b"\xff\xfe\x00garbage")
    refused(["study", "analyze", d], workdir, says=("study.json", "not valid json"))


def test_a_definition_without_its_fields_is_named(workdir):
    d = _study(workdir)
    data = json.loads((d / "study.json").read_text())
    del data["inputs"]
    (d / "study.json").write_text(json.dumps(data))
    refused(["study", "status", d], workdir, says=("study.json", "not a study definition"))


def test_a_folder_that_is_not_a_study(workdir):
    (workdir / "plain").mkdir()
    refused(["study", "status", workdir / "plain"], workdir, says=("not a study directory",))


# -- --scheduler -------------------------------------------------------------------------
def test_a_scheduler_argument_that_is_a_text_file(workdir):
    d = _study(workdir)
    f = workdir / "notes.txt"
    f.write_text("hello\n")
    refused(["study", "run", d, "--scheduler", f], workdir, says=("--scheduler", "not a dask scheduler file"))


def test_a_scheduler_file_without_an_address(workdir):
    d = _study(workdir)
    f = workdir / "scheduler.json"
    f.write_text(json.dumps({"type": "Scheduler", "id": "x"}))
    refused(["study", "run", d, "--scheduler", f], workdir, says=("--scheduler", "no 'address'"))


def test_a_scheduler_argument_that_is_a_folder(workdir):
    d = _study(workdir)
    refused(["study", "run", d, "--scheduler", workdir], workdir, says=("--scheduler", "folder"))


# -- a read-only study folder ------------------------------------------------------------
def _no_permission_override() -> None:
    """In the child before exec: as root, drop CAP_DAC_OVERRIDE and CAP_DAC_READ_SEARCH
    from the bounding set, so file modes bind it as they bind a user."""
    libc = ctypes.CDLL(None, use_errno=True)
    for cap in (1, 2):
        if libc.prctl(24, cap, 0, 0, 0) != 0:  # PR_CAPBSET_DROP
            os._exit(97)


def _as_a_user(args, cwd: Path) -> subprocess.CompletedProcess:
    """The CLI run so that a 0555 folder is read-only for it, as root too."""
    pre = _no_permission_override if os.geteuid() == 0 else None
    p = subprocess.run(
        [sys.executable, "-m", "pericem.cli", *map(str, args)],
        cwd=cwd,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=120,
        preexec_fn=pre,
    )
    if p.returncode == 97:
        pytest.skip("cannot drop root's permission override here")
    return p


@pytest.fixture()
def readonly_study(workdir):
    d = _study(workdir, done=True)
    d.chmod(0o555)
    yield d
    d.chmod(0o755)


def test_run_in_a_read_only_study_folder_is_refused(workdir, readonly_study):
    before = tree_state(workdir)
    p = _as_a_user(["study", "run", readonly_study, "--retry-failed"], workdir)
    assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr
    assert "read-only" in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert tree_state(workdir) == before


def test_status_and_analyze_read_a_read_only_study_folder(workdir, readonly_study):
    before = tree_state(workdir)
    p = _as_a_user(["study", "status", readonly_study, "--json"], workdir)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["done"] == 20
    assert tree_state(workdir) == before


def test_create_in_a_read_only_folder_is_one_line(workdir):
    parent = workdir / "locked"
    parent.mkdir(mode=0o555)
    try:
        before = tree_state(workdir)
        p = _as_a_user(["study", "create", parent / "s", "--model", "linear", "--sampler", "lhs", "--n", "4"], workdir)
        assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr
        assert "permission denied" in p.stderr.lower() and len(p.stderr.strip().splitlines()) == 1
        assert tree_state(workdir) == before
    finally:
        parent.chmod(0o755)


# -- answers at the edges: all runs failed, none failed ----------------------------------
def _strict(text: str):
    def refuse(name):
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=refuse)


@pytest.mark.parametrize("t_max, p_last", [(1e6, 1.0), (1e-6, 0.0)])
def test_failure_of_an_lhs_where_all_or_none_failed(workdir, t_max, p_last):
    d = _study(workdir, model="toy_column", n=16, seed=2, options={"t_max": t_max}, done=True)
    before = tree_state(workdir)
    p = run_cli(["study", "failure", d, "--json"], workdir)
    assert p.returncode == 0, p.stderr
    out = _strict(p.stdout)
    for e in out["qois"].values():
        c = e["curve"]
        assert c["P"][-1] == p_last
        assert all(0.0 <= lo <= P <= hi <= 1.0 for lo, P, hi in zip(c["P_lo"], c["P"], c["P_hi"]))
    text = run_cli(["study", "failure", d], workdir)
    assert text.returncode == 0 and "nan" not in text.stdout.lower()
    assert tree_state(workdir) == before


# -- a closed stdout ---------------------------------------------------------------------
@pytest.mark.parametrize("extra", [[], ["--json"]])
def test_a_closed_pipe_exits_quietly(workdir, extra):
    d = _study(workdir, done=True)
    r, w = os.pipe()
    os.close(r)  # the reader is gone before the first byte: every write fails
    try:
        p = subprocess.run(
            [sys.executable, "-m", "pericem.cli", "study", "status", str(d), *extra],
            cwd=workdir,
            env=_env(),
            stdout=w,
            stderr=subprocess.PIPE,
            text=True,
            timeout=120,
        )
    finally:
        os.close(w)
    assert p.returncode == 141, p.stderr
    assert p.stderr == ""


def test_a_closed_pipe_ends_a_top_level_command_quietly_too(workdir):
    r, w = os.pipe()
    os.close(r)
    try:
        p = subprocess.run(
            [sys.executable, "-m", "pericem.cli", "verify", "A1", "--json"],
            cwd=workdir,
            env=_env(),
            stdout=w,
            stderr=subprocess.PIPE,
            text=True,
            timeout=120,
        )
    finally:
        os.close(w)
    assert (p.returncode, p.stderr) == (141, "")


def test_a_closed_pipe_under_head(workdir):
    d = _study(workdir, n=2000, done=True)
    cmd = f"{sys.executable} -m pericem.cli study analyze {d} --json | head -c1"
    p = subprocess.run(
        ["bash", "-o", "pipefail", "-c", cmd], cwd=workdir, env=_env(), capture_output=True, text=True, timeout=120
    )
    assert p.returncode in (0, 141) and p.stderr == "", p.stderr
    assert p.stdout == "{"
