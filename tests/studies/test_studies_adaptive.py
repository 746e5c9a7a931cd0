"""Adaptive Sobol' studies: N doubles until the widest CI half-width meets the target,
every earlier run reused."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from pericem.studies.adaptive import adapt_study, widest_half_width
from pericem.studies.execution import run_study
from pericem.studies.samplers import sobol_rows
from pericem.studies.study import Study


def _counting_runner(client, ran):
    def run(study, **_):
        ran.append(run_study(study, client=client, progress=False).ran)

    return run


def test_adapt_doubles_until_the_target_and_reuses_every_run(tmp_path, client2):
    study = Study.create(tmp_path / "s", model="ishigami", sampler="sobol", n=64, seed=7)
    ran: list[int] = []
    res = adapt_study(study, 0.15, qois=["y"], max_n=4096, run=_counting_runner(client2, ran))
    assert res.reached
    ns = [s.n for s in res.steps]
    assert ns == [64 * 2**k for k in range(len(ns))] and len(ns) >= 2
    # it stopped at the first N that meets the target
    assert res.steps[-1].widest_half_width <= 0.15
    assert all(s.widest_half_width > 0.15 for s in res.steps[:-1])
    # every sample ran exactly once: the extensions reused all earlier runs
    assert sum(ran) == sobol_rows(res.n, 3) == study.definition.n_rows
    assert ran[0] == sobol_rows(64, 3)
    # the reported width is the analysis's own, recomputed
    w, label = widest_half_width(study, ["y"])
    assert w == pytest.approx(res.steps[-1].widest_half_width)
    assert label == res.steps[-1].widest and "of y" in label
    saved = json.loads((study.path / "adaptive.json").read_text())
    assert saved["reached"] and [s["n"] for s in saved["steps"]] == ns


def test_adapt_reports_a_target_not_reached_by_max_n(tmp_path, client2):
    study = Study.create(tmp_path / "s", model="ishigami", sampler="sobol", n=64, seed=7)
    res = adapt_study(study, 0.001, max_n=128, run=_counting_runner(client2, []))
    assert not res.reached
    assert [s.n for s in res.steps] == [64, 128]
    assert "max_n = 128" in res.reason and res.steps[-1].widest_half_width > 0.001


def test_adapt_rejects_bad_input_by_field(tmp_path, client2):
    study = Study.create(tmp_path / "s", model="ishigami", sampler="sobol", n=64, seed=7)
    with pytest.raises(ValueError, match="target"):
        adapt_study(study, 0.0, run=_counting_runner(client2, []))
    with pytest.raises(ValueError, match="max_n"):
        adapt_study(study, 0.1, max_n=32, run=_counting_runner(client2, []))
    with pytest.raises(ValueError, match="qois"):
        adapt_study(study, 0.1, qois=["nope"], run=_counting_runner(client2, []))
    # Ishigami's output changes sign: its log is refused, not silently NaN
    with pytest.raises(ValueError, match="log"):
        adapt_study(study, 0.1, transform="log", run=_counting_runner(client2, []))


def test_adapt_cli_names_the_bad_field_and_exits_2(tmp_path, subprocess_env):
    study = Study.create(tmp_path / "s", model="ishigami", sampler="sobol", n=64, seed=7)
    r = subprocess.run(
        [sys.executable, "-m", "pericem.cli", "study", "adapt", str(study.path), "--target", "2"],
        capture_output=True,
        text=True,
        env=subprocess_env,
    )
    assert r.returncode == 2 and "--target" in r.stderr
    assert not (study.path / "adaptive.json").exists()
