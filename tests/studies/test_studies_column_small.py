"""The real column studies at small scale: S1 in full (23 runs) and S3 with a small
Latin hypercube, through Dask, with their analyses and figures."""

from __future__ import annotations

import numpy as np

from pericem.studies import Study, local_sensitivities, plot_study, run_study, uncertainty_summary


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


def test_s3_column_small_latin_hypercube(tmp_path):
    s = Study.create(tmp_path / "s3", model="column", sampler="lhs", n=24, seed=3, options={"t_max": 1.0})
    run_study(s, workers=2, progress=False)
    summ = uncertainty_summary(s)
    assert summ["n"] == 24
    q = summ["quantities"]
    assert set(q) >= {"t_f", "t_F"}
    assert plot_study(s, "joint", tmp_path / "joint.png").stat().st_size > 1000
