"""S1 local table, S3 summary, censoring rule, figures and `analyze` on toy-column studies.

``toy_column`` is an analytic stand-in with the column's 11 inputs and its outputs
(t_f, t_F, criterion, censored), so these tests exercise the column pipeline end to end.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from matplotlib.image import imread

from pericem.studies import cli
from pericem.studies.analysis import (
    WARNING_TIME,
    censoring_effect,
    local_sensitivities,
    lognormal_fit,
    minimum_warning_time,
    qoi_values,
    sobol_from_outputs,
    uncertainty_summary,
)
from pericem.studies.execution import run_study
from pericem.studies.inputs import COLUMN_INPUTS
from pericem.studies.models import toy_column
from pericem.studies.study import Study

T_MAX = 2.0


@pytest.fixture(scope="module")
def studies(tmp_path_factory, client2):
    root = tmp_path_factory.mktemp("toy")
    made = {
        "oat": Study.create(root / "oat", model="toy_column", sampler="oat", options={"t_max": T_MAX}),
        "sobol": Study.create(
            root / "sobol", model="toy_column", sampler="sobol", n=64, seed=2, options={"t_max": T_MAX}
        ),
        "sobol_nocens": Study.create(
            root / "sobol2", model="toy_column", sampler="sobol", n=64, seed=2, options={"t_max": 1000.0}
        ),
        "lhs": Study.create(root / "lhs", model="toy_column", sampler="lhs", n=400, seed=5, options={"t_max": T_MAX}),
    }
    for s in made.values():
        assert run_study(s, client=client2, progress=False).complete
    return made


def test_censoring_rule_substitutes_t_max_only_for_censored_runs():
    df = pd.DataFrame(
        {
            "sample": range(4),
            "t_f": [0.5, 1.0, math.nan, 0.2],
            "t_F": [1.0, math.nan, math.nan, 3.0],
            "censored": [False, True, True, True],
        }
    )
    tf, cf = qoi_values(df, "t_f", t_max=2.0)
    tF, cF = qoi_values(df, "t_F", t_max=2.0, factor=2.0)
    assert tf.tolist() == [0.5, 1.0, 2.0, 0.2] and cf.tolist() == [False, False, True, False]
    assert tF.tolist() == [1.0, 4.0, 4.0, 4.0] and cF.tolist() == [False, True, True, True]
    bad = df.assign(censored=[False, False, True, True])
    with pytest.raises(ValueError, match="non-censored"):
        qoi_values(bad, "t_F", t_max=2.0)


def test_lognormal_fit_recovers_parameters():
    rng = np.random.default_rng(0)
    x = np.r_[rng.lognormal(mean=0.5, sigma=0.3, size=20000), [0.0, -1.0]]
    fit = lognormal_fit(x)
    assert fit["mu"] == pytest.approx(0.5, abs=0.01)
    assert fit["sigma"] == pytest.approx(0.3, abs=0.01)
    assert fit["n_excluded_nonpositive"] == 2


def test_local_sensitivities_match_direct_model_runs(studies):
    table = local_sensitivities(studies["oat"])
    assert len(table) == 22 and list(dict.fromkeys(table["qoi"])) == ["t_f", "t_F"]
    opts = {"t_max": T_MAX}
    mid = dict(zip(COLUMN_INPUTS.names, COLUMN_INPUTS.mid.tolist()))
    y_mid = toy_column(mid, opts)
    for row in table.itertuples():
        lo = toy_column({**mid, row.input: row.lower}, opts)
        hi = toy_column({**mid, row.input: row.upper}, opts)
        if row.censored:
            continue
        assert row.delta_lower == pytest.approx(lo[row.qoi] - y_mid[row.qoi], abs=1e-15)
        assert row.delta_upper == pytest.approx(hi[row.qoi] - y_mid[row.qoi], abs=1e-15)
    for q in ("t_f", "t_F"):
        sw = table[table["qoi"] == q]["swing"].to_numpy()
        assert np.all(np.diff(sw) <= 0)  # tornado order
        assert table[table["qoi"] == q]["input"].iloc[0] == "D"  # t_f ~ 1/D
    # no effect at all for inputs the toy does not use
    assert (table[table["input"] == "dK"]["swing"] == 0).all()


def test_uncertainty_summary_with_censoring(studies):
    s = studies["lhs"]
    df = s.dataframe()
    cens = df["censored"].to_numpy(bool)
    assert 0 < cens.mean() < 0.2
    summary = uncertainty_summary(s)
    q = summary["quantities"]
    tF = np.where(cens, T_MAX, df["t_F"].to_numpy(float))
    tf = np.where(np.isnan(df["t_f"].to_numpy(float)), T_MAX, df["t_f"].to_numpy(float))
    assert q["t_F"]["censored_fraction"] == pytest.approx(cens.mean())
    assert q["t_F"]["mean"] == pytest.approx(tF.mean(), rel=1e-12)
    assert q["t_F"]["quantiles"]["0.5"] == pytest.approx(np.median(tF), rel=1e-12)
    assert q["t_f"]["mean"] == pytest.approx(tf.mean(), rel=1e-12)
    seen = ~cens & ~np.isnan(df["t_f"].to_numpy(float))
    mw = summary["minimum_warning_time"]
    assert mw["value"] == pytest.approx(np.min((tF - tf)[seen]))  # no substituted time in it
    assert mw["n_observed"] == seen.sum() and mw["n_observed"] + mw["n_failure_censored"] + mw["n_not_cracked"] == 400
    from scipy import stats

    assert summary["correlation"]["between"] == ["t_f", "t_F"]
    assert summary["correlation"]["spearman"] == pytest.approx(stats.spearmanr(tf, tF)[0])
    assert summary["correlation"]["pearson"] == pytest.approx(np.corrcoef(tf, tF)[0, 1])
    assert summary["correlation"]["spearman"] > 0.5  # t_F grows with t_f in the toy
    for name in ("t_f", "t_F"):
        assert q[name]["lognormal"]["n_used"] == 400
    # runs censored before even t_f get t_F - t_f = t_max - t_max = 0: left out of the fit
    w = q[WARNING_TIME]["lognormal"]
    assert w["n_excluded_nonpositive"] == int(np.sum(tF - tf <= 0))
    assert w["n_used"] + w["n_excluded_nonpositive"] == 400


def test_censoring_effect_is_reported_and_zero_without_censoring(studies):
    ce = censoring_effect(studies["sobol"], "t_F", factors=(1.0, 2.0), num_resamples=20)
    df = studies["sobol"].dataframe().sort_values("sample")
    cens = df["censored"].to_numpy(bool)
    assert ce.attrs["censored_fraction"] == pytest.approx(cens.mean()) and 0 < cens.mean() < 1
    # the indices under each rule are those of the outputs with f t_max put in by hand
    t_F = df["t_F"].to_numpy(float)
    st = [sobol_from_outputs(COLUMN_INPUTS, np.where(cens, f * T_MAX, t_F), num_resamples=20).ST for f in (1, 2)]
    np.testing.assert_allclose(ce["ST@1tmax"], st[0], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(ce["ST@2tmax"], st[1], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(ce["max_abs_dST"], np.abs(st[1] - st[0]), rtol=1e-12, atol=1e-15)
    assert ce.set_index("input").loc["D", "max_abs_dST"] > 0
    none = censoring_effect(studies["sobol_nocens"], "t_F", num_resamples=20)
    assert none.attrs["censored_fraction"] == 0
    assert (none["max_abs_dS1"] == 0).all() and (none["max_abs_dST"] == 0).all()


@pytest.mark.parametrize(
    "key, kind",
    [
        ("oat", "tornado"),
        ("sobol", "sobol-bars"),
        ("sobol", "s2-heatmap"),
        ("sobol", "convergence"),
        ("lhs", "joint"),
        ("lhs", "histograms"),
    ],
)
def test_every_figure_is_a_command(studies, tmp_path, key, kind):
    out = tmp_path / f"{kind}.png"
    assert cli.main(["plot", str(studies[key].path), kind, "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    img = imread(out)
    assert img.shape[0] > 100 and img.shape[1] > 100 and img.std() > 0.01  # not blank


def test_analyze_json_for_each_sampler(studies, capsys):
    for key, field in [("oat", "local_sensitivities"), ("sobol", "sobol"), ("lhs", "uncertainty")]:
        assert cli.main(["analyze", str(studies[key].path), "--json"]) == 0
        res = json.loads(capsys.readouterr().out)
        assert field in res
    assert cli.main(["analyze", str(studies["sobol"].path), "--json"]) == 0
    sob = json.loads(capsys.readouterr().out)["sobol"]
    assert set(sob) == {"t_f", "t_F"}
    assert len(sob["t_F"]["first_order"]) == 11 and "censoring_effect" in sob["t_F"]
    assert cli.main(["analyze", str(studies["lhs"].path)]) == 0
    assert "minimum warning time" in capsys.readouterr().out


def _masked(values, t_max):
    v = np.array(values, dtype=float)
    cens = np.isnan(v)
    return np.where(cens, t_max, v), cens


def test_minimum_warning_time_uses_no_substituted_time():
    t_max = 10.0
    tf = _masked([1.0, 2.0, 9.5, np.nan], t_max)  # the last run never cracks
    tF = _masked([1.3, 2.1, np.nan, np.nan], t_max)  # the third cracks, does not fail
    mw = minimum_warning_time(tf, tF, np.arange(4), t_max)
    # the run that never cracked would give t_max - t_max = 0 under substitution
    assert mw["value"] == pytest.approx(0.1) and mw["sample"] == 1
    assert (mw["n_observed"], mw["n_failure_censored"], mw["n_not_cracked"]) == (2, 1, 1)
    # run 2 cracked at 9.5 and had not failed at 10: its warning time is > 0.5, above 0.1
    assert mw["exact"] and mw["lower"] == mw["value"]


def test_minimum_warning_time_bound_when_a_censored_run_could_be_shorter():
    t_max = 10.0
    tf = _masked([1.0, 9.95], t_max)
    tF = _masked([1.3, np.nan], t_max)
    mw = minimum_warning_time(tf, tF, np.array([7, 8]), t_max)
    assert mw["value"] == pytest.approx(0.3) and mw["sample"] == 7
    assert not mw["exact"] and mw["lower"] == pytest.approx(0.05)
    none = minimum_warning_time(_masked([np.nan], t_max), _masked([np.nan], t_max), np.array([0]), t_max)
    assert none["value"] is None and none["n_not_cracked"] == 1


def test_lognormal_fit_reports_how_well_it_fits():
    rng = np.random.default_rng(3)
    good = lognormal_fit(rng.lognormal(mean=-0.6, sigma=0.8, size=20000))
    # DKW: a correct model's empirical CDF is within 0.02 everywhere with prob. 1 - 2e-7
    assert good["ks_distance"] < 0.02
    # the column's t_f ~ 1/D with D uniform on the STUDIES.md range: not log-normal
    bad = lognormal_fit(0.6 / rng.uniform(0.026, 3.7, size=20000))
    assert bad["ks_distance"] > 0.05


@pytest.mark.parametrize("kind", ["joint", "histograms"])
def test_lhs_figures_on_log_axes(studies, tmp_path, kind):
    out = tmp_path / f"{kind}-log.png"
    assert cli.main(["plot", str(studies["lhs"].path), kind, "--log", "--out", str(out)]) == 0
    img = imread(out)
    assert img.shape[0] > 100 and img.std() > 0.01
    lin = tmp_path / f"{kind}.png"
    assert cli.main(["plot", str(studies["lhs"].path), kind, "--out", str(lin)]) == 0
    assert lin.read_bytes() != out.read_bytes()


def test_log_is_refused_where_it_means_nothing(studies, tmp_path):
    assert cli.main(["plot", str(studies["oat"].path), "tornado", "--log", "--out", str(tmp_path / "t.png")]) != 0
    assert not (tmp_path / "t.png").exists()
