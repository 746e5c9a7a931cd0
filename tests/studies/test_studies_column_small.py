"""The real column studies at small scale: S1 in full (23 runs) and S3 with a small
Latin hypercube, through Dask, with their analyses and figures."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from pericem.studies import (
    Study,
    analyze_study,
    get_model,
    local_sensitivities,
    plot_study,
    run_study,
    uncertainty_summary,
)


def test_s1_column_full_oat_study(tmp_path):
    s = Study.create(tmp_path / "s1", model="column", sampler="oat", options={"t_max": 2.0})
    run_study(s, workers=2, progress=False)
    loc = local_sensitivities(s)
    d = loc[(loc.qoi == "t_f") & (loc.input == "D")].iloc[0]
    # t_f is set by wetting: more diffusivity, earlier first breakage (SCENARIOS.md C)
    assert d.y_upper < d.y_mid
    e = loc[(loc.qoi == "t_f") & (loc.input == "E")].iloc[0]
    assert abs(e.delta_upper) < abs(d.delta_upper)
    assert plot_study(s, "tornado", tmp_path / "tornado.png").stat().st_size > 1000
    # the discrete flaw is reported beside the analysis (DECISIONS.md, the discrete flaw)
    flaw = analyze_study(s)["model_configuration"]["flaw"]
    assert (flaw["selection"], flaw["points"], flaw["area"]) == ("radius", 6, 0.75)


def test_a_column_study_reports_the_flaw_its_options_select():
    column = get_model("column")
    assert column.describe({"t_max": 2.0, "flaw_selection": "area"})["flaw"]["points"] == 3
    assert column.describe({"spacing": 0.25})["flaw"]["points"] == 15
    assert get_model("toy_column").describe({"t_max": 2.0}) is None


def test_s3_column_small_latin_hypercube(tmp_path):
    s = Study.create(tmp_path / "s3", model="column", sampler="lhs", n=24, seed=3, options={"t_max": 1.0})
    run_study(s, workers=2, progress=False)
    df = s.dataframe()
    # each stored row is its own sample's run: fresh in-process runs (no Dask) of a few
    # rows, a censored one among them, give the same bits
    x, names = s.samples(), s.inputs.names
    column = get_model("column").load()
    for i in (0, 11, 23):
        fresh = column(dict(zip(names, map(float, x[i]))), dict(s.definition.options))
        row = df[df["sample"] == i].iloc[0]
        assert [row[k] for k in names] == x[i].tolist()
        assert (row["criterion"], bool(row["censored"])) == (fresh["criterion"], fresh["censored"]), i
        np.testing.assert_array_equal([row["t_f"], row["t_F"]], [fresh["t_f"], fresh["t_F"]])
    # physics: the first break comes before failure, and it is set by wetting, so its
    # rank order follows D (t_f ~ 1/D; censored rows, the slowest, at t_max)
    done = ~df["censored"].to_numpy(bool)
    assert done.sum() >= 12
    assert np.all(df["t_f"][done] < df["t_F"][done])
    t_f = np.where(done, df["t_f"], 1.0)
    assert stats.spearmanr(df["D"], t_f)[0] < -0.9
    summ = uncertainty_summary(s)
    assert summ["n"] == 24
    q = summ["quantities"]
    assert q["t_F"]["censored_fraction"] == pytest.approx(1 - done.mean())
    assert plot_study(s, "joint", tmp_path / "joint.png").stat().st_size > 1000
