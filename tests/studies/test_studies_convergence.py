"""The convergence table of a Sobol' study: prefixes of one design, log transform, the
largest finished prefix while the rest is pending, and the CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pericem.studies.analysis import finished_prefix, sobol_convergence, sobol_from_outputs
from pericem.studies.cli import main as study_main
from pericem.studies.samplers import sobol_rows
from pericem.studies.study import Study
from studies_inprocess import record_in_process


@pytest.fixture
def linear(tmp_path):
    st = Study.create(tmp_path / "lin", model="linear", sampler="sobol", n=64, seed=4)
    record_in_process(st, range(st.definition.n_rows))
    return st


def _y(study, n):
    with study.store_readonly() as st:
        rows = st.raw_rows(limit=sobol_rows(n, len(study.inputs)))
    return np.array([json.loads(r[8])["y"] for r in rows])


def test_each_prefix_row_is_the_analysis_of_that_prefix_alone(linear):
    conv = sobol_convergence(linear, "y", n_min=16, num_resamples=50)
    assert sorted(set(conv["N"])) == [16, 32, 64]
    d = len(linear.inputs)
    for n in (16, 64):
        direct = sobol_from_outputs(linear.inputs, _y(linear, n), num_resamples=50, bootstrap_seed=5)
        row = conv[conv["N"] == n]
        assert (row["runs"] == sobol_rows(n, d)).all()
        np.testing.assert_array_equal(row["ST"].to_numpy(), direct.ST)
        np.testing.assert_array_equal(row["S1_conf"].to_numpy(), direct.S1_conf)


def test_the_log_transform_analyses_log_of_the_qoi(linear, tmp_path):
    # the linear model's y = sum i x_i is positive on (0, 1)^4
    y = _y(linear, 64)
    assert np.all(y > 0)
    conv = sobol_convergence(linear, "y", n_min=64, num_resamples=50, transform="log")
    direct = sobol_from_outputs(linear.inputs, np.log(y), num_resamples=50, bootstrap_seed=5)
    np.testing.assert_array_equal(conv["ST"].to_numpy(), direct.ST)
    assert set(conv["qoi"]) == {"log y"}
    # log of a QoI that takes values <= 0 (Ishigami's) is refused, not NaN'd
    ish = Study.create(tmp_path / "ish", model="ishigami", sampler="sobol", n=8, seed=2)
    record_in_process(ish, range(ish.definition.n_rows))
    with pytest.raises(ValueError, match="transform log: y has values <= 0"):
        sobol_convergence(ish, "y", n_min=8, transform="log")
    with pytest.raises(ValueError, match="transform: must be none or log"):
        sobol_convergence(linear, "y", transform="sqrt")


def test_the_default_prefix_is_the_largest_finished_one(tmp_path):
    st = Study.create(tmp_path / "s", model="ishigami", sampler="sobol", n=32, seed=2)
    d = len(st.inputs)
    assert finished_prefix(st) is None
    record_in_process(st, range(sobol_rows(8, d)))
    assert finished_prefix(st) == 8
    record_in_process(st, range(sobol_rows(8, d), sobol_rows(32, d) - 1))
    assert finished_prefix(st) == 16  # one row of N = 32 is still pending
    record_in_process(st, [sobol_rows(32, d) - 1])
    assert finished_prefix(st) == 32


def test_the_cli_prints_the_table_of_the_finished_prefix(tmp_path, capsys):
    st = Study.create(tmp_path / "s", model="ishigami", sampler="sobol", n=32, seed=2)
    record_in_process(st, range(sobol_rows(16, len(st.inputs))))
    assert study_main(["convergence", str(st.path), "--n-min", "4", "--input", "x1", "--resamples", "40"]) == 0
    out = capsys.readouterr().out
    assert "prefixes N = 4 ... 16" in out and "y, x1:" in out and "x2" not in out
    assert out.count("  N ") == 3
    assert study_main(["convergence", str(st.path), "--n-min", "4", "--json", "--resamples", "40"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["n"] == 16 and {r["N"] for r in res["rows"]} == {4, 8, 16}
    # bad input names the field and exits 2
    assert study_main(["convergence", str(st.path), "--qoi", "z"]) == 2
    assert "--qoi" in capsys.readouterr().err
    assert study_main(["convergence", str(st.path), "--n", "64"]) == 2
    assert "--n: must be an integer in [2, 32] (got 64)" in capsys.readouterr().err
    # the pending part of N = 32 blocks an explicit --n 32
    assert study_main(["convergence", str(st.path), "--n", "32"]) == 1


def test_a_sobol_analysis_reports_the_outputs_distribution_and_criteria(tmp_path):
    # the analytic toy column with a short t_max, so that some runs are censored
    st = Study.create(tmp_path / "toy", model="toy_column", sampler="sobol", n=16, seed=3, options={"t_max": 1.0})
    record_in_process(st, range(st.definition.n_rows))
    from pericem.studies.analysis import analyze_study

    res = analyze_study(st, num_resamples=20, n=8)
    u = res["uncertainty"]
    k = sobol_rows(8, len(st.inputs))
    assert u["n"] == k  # the prefix only
    with st.store_readonly() as s:
        outs = [json.loads(r[8]) for r in s.raw_rows(limit=k)]
    crit = {}
    for o in outs:
        crit[o["criterion"]] = crit.get(o["criterion"], 0) + 1
    assert u["criteria"] == crit and "censored" in crit and len(crit) >= 2
    tF = np.array([o["t_F"] for o in outs], dtype=float)
    done = np.isfinite(tF)
    assert u["quantities"]["t_F"]["censored_fraction"] == pytest.approx(1 - done.mean())
    assert u["quantities"]["t_F"]["uncensored_quantiles"]["0.5"] == np.quantile(tF[done], 0.5)


def test_sobol_figures_use_the_finished_prefix_and_may_show_log_qois(tmp_path, capsys):
    from pericem.studies.figures import plot_study, sobol_panels

    st = Study.create(tmp_path / "lin", model="linear", sampler="sobol", n=32, seed=2)
    record_in_process(st, range(sobol_rows(16, len(st.inputs))))  # N = 32 half done
    for kind in ("convergence", "sobol-bars", "s2-heatmap"):
        out = plot_study(st, kind, tmp_path / f"{kind}.png", transform="log")
        assert out.stat().st_size > 1000
    # the bar and heat-map panels are titled by what was analysed, log y here
    panels = sobol_panels(st, transform="log")
    assert list(panels) == ["log y"] and panels["log y"].n == 16
    assert list(sobol_panels(st)) == ["y"]
    # an explicit prefix beyond what has run is refused, with no file written
    assert study_main(["plot", str(st.path), "convergence", "--n", "32", "--out", str(tmp_path / "c32.png")]) == 1
    assert "have not run yet" in capsys.readouterr().err
    assert not (tmp_path / "c32.png").exists()
    lhs = Study.create(tmp_path / "lhs", model="linear", sampler="lhs", n=8, seed=2)
    record_in_process(lhs, range(8))
    assert study_main(["plot", str(lhs.path), "joint", "--n", "8", "--out", str(tmp_path / "j.png")]) == 2
    assert "only for the Sobol' figures" in capsys.readouterr().err
    # log axes for the LHS figures, but not for a QoI that takes non-positive values
    assert study_main(["plot", str(lhs.path), "histograms", "--log", "--out", str(tmp_path / "h.png")]) == 0
    ish = Study.create(tmp_path / "ish", model="ishigami", sampler="lhs", n=64, seed=2)
    record_in_process(ish, range(64))
    assert (ish.dataframe()["y"] <= 0).any()  # the Ishigami function changes sign
    assert study_main(["plot", str(ish.path), "histograms", "--log", "--out", str(tmp_path / "j.png")]) == 1
    assert "log axes need positive values: y has" in capsys.readouterr().err
    assert not (tmp_path / "j.png").exists()
