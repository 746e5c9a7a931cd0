"""Sharded runs on copies of a study, merged back: the same results as one run, every
sample run once, other designs and differing results refused with nothing written."""

from __future__ import annotations

import shutil
import sqlite3
import subprocess
import sys

import pytest

from pericem.studies.execution import run_study
from pericem.studies.merge import MergeConflictError, merge_study
from pericem.studies.study import Study


def _rows(study):
    with study.store_readonly() as st:
        return {int(r[0]): (r[1], r[8], int(r[5])) for r in st.raw_rows()}


def _copy(study, path):
    shutil.copytree(study.path, path)
    return Study.open(path)


def test_two_shards_merged_equal_one_full_run(tmp_path, client2):
    base = Study.create(tmp_path / "base", model="ishigami", sampler="sobol", n=32, seed=3)
    full = _copy(base, tmp_path / "full")
    a, b = _copy(base, tmp_path / "a"), _copy(base, tmp_path / "b")
    run_study(full, client=client2, progress=False)
    ra = run_study(a, client=client2, progress=False, shard=(1, 2))
    rb = run_study(b, client=client2, progress=False, shard=(2, 2))
    n = base.definition.n_rows
    # the shards are disjoint and cover the study
    assert ra.ran + rb.ran == n and ra.ran == (n + 1) // 2
    assert ra.pending == n - ra.ran
    m = merge_study(base, a)
    assert (m.merged, m.identical, m.source_failed, m.beyond) == (ra.ran, 0, 0, 0)
    m = merge_study(base, b)
    assert m.merged == rb.ran
    assert base.counts().finished
    got, want = _rows(base), _rows(full)
    # the same outputs to the bit, each sample run once
    assert {i: r[1] for i, r in got.items()} == {i: r[1] for i, r in want.items()}
    assert all(r[2] == 1 for r in got.values())
    # merging again takes nothing and finds every run identical
    m = merge_study(base, a)
    assert (m.merged, m.identical) == (0, ra.ran)


def test_a_larger_sobol_copy_gives_its_prefix_rows(tmp_path, client2):
    small = Study.create(tmp_path / "small", model="ishigami", sampler="sobol", n=16, seed=5)
    big = _copy(small, tmp_path / "big").extend()
    run_study(big, client=client2, progress=False)
    m = merge_study(small, big)
    assert m.merged == small.definition.n_rows
    assert m.beyond == big.definition.n_rows - small.definition.n_rows
    assert small.counts().finished


def test_another_design_is_refused_by_field_and_nothing_is_written(tmp_path, client2):
    base = Study.create(tmp_path / "base", model="ishigami", sampler="sobol", n=16, seed=3)
    other = Study.create(tmp_path / "other", model="ishigami", sampler="sobol", n=16, seed=4)
    run_study(other, client=client2, progress=False)
    with pytest.raises(MergeConflictError, match="^seed:"):
        merge_study(base, other)
    lhs_a = Study.create(tmp_path / "la", model="ishigami", sampler="lhs", n=20, seed=1)
    lhs_b = Study.create(tmp_path / "lb", model="ishigami", sampler="lhs", n=40, seed=1)
    with pytest.raises(MergeConflictError, match="^n:"):
        merge_study(lhs_a, lhs_b)
    with pytest.raises(MergeConflictError, match="^source:"):
        merge_study(base, base)
    assert base.counts().done == 0


def test_differing_results_are_refused_with_the_samples_named(tmp_path, client2):
    base = Study.create(tmp_path / "base", model="ishigami", sampler="sobol", n=16, seed=3)
    a = _copy(base, tmp_path / "a")
    run_study(base, client=client2, progress=False, shard=(1, 2))
    run_study(a, client=client2, progress=False)
    # a run of the copy that gives another result (as another code version would)
    con = sqlite3.connect(a.results_path)
    con.execute("UPDATE samples SET outputs='{\"y\":1.5}' WHERE idx=2")
    con.commit()
    con.close()
    before = _rows(base)
    with pytest.raises(MergeConflictError, match=r"^outputs: 1 sample\(s\).*\[2\]"):
        merge_study(base, a)
    assert _rows(base) == before  # all or nothing


def test_cli_shard_and_merge(tmp_path, subprocess_env):
    def cli(*args):
        return subprocess.run(
            [sys.executable, "-m", "pericem.studies.cli", *map(str, args)],
            capture_output=True,
            text=True,
            env=subprocess_env,
            timeout=300,
        )

    base = tmp_path / "s"
    assert cli("create", base, "--model", "ishigami", "--sampler", "lhs", "--n", "12", "--seed", "1").returncode == 0
    shutil.copytree(base, tmp_path / "c")
    bad = cli("run", base, "--shard", "3/2", "--workers", "1", "--quiet")
    assert bad.returncode == 2 and "--shard" in bad.stderr and "1 <= K <= M" in bad.stderr
    r = cli("run", tmp_path / "c", "--shard", "1/3", "--workers", "1", "--quiet")
    assert r.returncode == 0, r.stderr
    assert "4/12 done" in r.stdout
    dry = cli("merge", base, tmp_path / "c", "--dry-run")
    assert dry.returncode == 0 and "would merge 4 run(s)" in dry.stdout
    assert "0/12 done" in dry.stdout
    m = cli("merge", base, tmp_path / "c")
    assert m.returncode == 0 and "merged 4 run(s)" in m.stdout and "4/12 done" in m.stdout
    missing = cli("merge", base, tmp_path / "nope")
    assert missing.returncode == 2 and "DIR" in missing.stderr
