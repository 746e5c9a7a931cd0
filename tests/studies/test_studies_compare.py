"""``pericem study compare``: a model variant against the base model on the same design,
row by row, checked against what the analytic models make of their options."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pericem.studies.analysis import sobol_indices
from pericem.studies.cli import main as study_main
from pericem.studies.models import toy_column
from pericem.studies.paired import paired_comparison, paired_index_differences, shared_prefix
from pericem.studies.study import Study
from studies_inprocess import record_in_process
from studies_ishigami_ref import ishigami_reference


def _ishigami(tmp_path, name, n, a, seed=3):
    return Study.create(tmp_path / name, model="ishigami", sampler="sobol", n=n, seed=seed, options={"a": a})


def test_an_option_change_is_measured_row_by_row_on_the_shared_prefix(tmp_path):
    base = _ishigami(tmp_path, "a7", 32, 7.0)
    var = _ishigami(tmp_path, "a5", 16, 5.0)  # the first half of the same design
    record_in_process(base, range(base.definition.n_rows))
    record_in_process(var, range(var.definition.n_rows))
    k = var.definition.n_rows
    assert shared_prefix(base, var) == k
    r = paired_comparison(base, var)
    assert r["shared_rows"] == r["done_in_both"] == k
    assert r["options_differ"] == {"a": [7.0, 5.0]}
    e = r["qois"]["y"]
    # y(a=5) - y(a=7) = -2 sin^2 x2, computed here from the inputs alone
    x2 = var.samples()[:, 1]
    d = -2.0 * np.sin(x2) ** 2
    assert e["uncensored_in_both"] == k and e["censored_in_a_only"] == 0
    assert e["difference"]["mean"] == pytest.approx(d.mean(), rel=1e-12, abs=1e-12)
    assert e["difference"]["q50"] == pytest.approx(np.median(d), abs=1e-12)
    assert e["b_higher"] == 0 and e["b_lower"] == e["changed"] == int(np.sum(d < 0))
    assert e["sign_test_p"] < 1e-10
    assert "ratio" not in e  # the Ishigami function takes both signs


def test_the_change_is_traced_to_the_input_it_depends_on(tmp_path):
    # y(a=5) - y(a=7) = -2 sin^2 x2: a function of x2 alone, and not a monotone one
    base = _ishigami(tmp_path, "a7", 64, 7.0)
    var = _ishigami(tmp_path, "a5", 64, 5.0)
    record_in_process(base, range(base.definition.n_rows))
    record_in_process(var, range(var.definition.n_rows))
    dep = {t["input"]: t for t in paired_comparison(base, var)["qois"]["y"]["change_vs_inputs"]}
    rows = var.definition.n_rows
    # eta^2 of sin^2 x2 over ten equal-count bins of x2 ~ U(-pi, pi), by quadrature
    g = np.sin(np.linspace(-np.pi, np.pi, 200_001)[:-1] + np.pi / 200_000) ** 2
    means = g.reshape(10, -1).mean(axis=1)
    expected = np.mean((means - g.mean()) ** 2) / np.var(g)
    assert 0.8 < expected < 0.95
    assert dep["x2"]["eta2"] == pytest.approx(expected, abs=0.03)
    for other in ("x1", "x3"):
        assert dep[other]["eta2"] < 9 / rows + 0.03  # the bias of ten bins, plus noise
        assert abs(dep[other]["spearman"]) < 0.1
    assert abs(dep["x2"]["spearman"]) < 0.1  # rho misses it, eta^2 does not
    # the figure's arrays: the change on the rows, against the input found above
    from pericem.studies.paired import paired_panels

    p = paired_panels(base, var)["y"]
    assert p["input"] == "x2" and not p["positive"]
    np.testing.assert_allclose(p["change"], -2.0 * np.sin(p["input_values"]) ** 2, atol=1e-12)


def test_correlation_ratio_of_a_step_and_of_noise():
    from pericem.studies.paired import correlation_ratio

    x = np.linspace(0.0, 1.0, 1000)
    assert correlation_ratio(np.where(x < 0.5, 1.0, 0.0), x) == pytest.approx(1.0)
    assert correlation_ratio(np.ones(1000), x) == 0.0
    noise = np.random.default_rng(1).standard_normal(1000)
    assert correlation_ratio(noise, x) < 0.03


def test_censoring_moved_by_the_variant_is_counted_apart_and_not_differenced(tmp_path):
    common = dict(model="toy_column", sampler="lhs", n=200, seed=5)
    a = Study.create(tmp_path / "tmax10", **common, options={"t_max": 10.0})
    b = Study.create(tmp_path / "tmax1", **common, options={"t_max": 1.0})
    record_in_process(a, range(200))
    record_in_process(b, range(200))
    names = a.inputs.names
    t_F = np.array([toy_column(dict(zip(names, map(float, x))), {"t_max": 10.0})["t_F"] for x in a.samples()])
    r = paired_comparison(a, b, qois=["t_F"])
    e = r["qois"]["t_F"]
    over1 = np.isfinite(t_F) & (t_F > 1.0)
    assert over1.any() and (~over1).any()
    assert e["censored_in_b_only"] == int(over1.sum())
    assert e["censored_in_both"] == int(np.sum(~np.isfinite(t_F)))
    assert e["censored_in_a_only"] == 0
    # t_max does not move an uncensored value: every row left is identical
    assert e["identical"] == e["uncensored_in_both"] == int(np.sum(np.isfinite(t_F) & ~over1))
    assert e["changed"] == 0 and e["sign_test_p"] == 1.0
    assert e["ratio"]["q05"] == e["ratio"]["q95"] == 1.0 and e["log_ratio"]["mean"] == 0.0
    # the failure label: 'censored' where B censors and A does not
    same = r["labels"]["criterion"]["same"]
    assert same == 200 - int(over1.sum())


def test_a_running_variant_is_compared_on_the_rows_done_in_both(tmp_path):
    a = _ishigami(tmp_path, "a", 16, 7.0)
    b = _ishigami(tmp_path, "b", 16, 7.0)
    record_in_process(a, range(a.definition.n_rows))
    record_in_process(b, range(0, 100, 3))
    r = paired_comparison(a, b)
    assert r["done_in_both"] == len(range(0, 100, 3))
    e = r["qois"]["y"]
    assert e["identical"] == r["done_in_both"] and e["changed"] == 0
    assert paired_comparison(a, b, n_rows=10)["done_in_both"] == len(range(0, 10, 3))


def test_designs_that_share_no_row_are_refused_with_a_clear_error(tmp_path, capsys):
    a = _ishigami(tmp_path, "s3", 16, 7.0, seed=3)
    b = _ishigami(tmp_path, "s4", 16, 7.0, seed=4)
    record_in_process(a, range(10))
    record_in_process(b, range(10))
    with pytest.raises(ValueError, match="share no sample row"):
        paired_comparison(a, b)
    assert study_main(["compare", str(a.path), str(b.path)]) == 1
    assert "share no sample row" in capsys.readouterr().err
    lin = Study.create(tmp_path / "lin", model="linear", sampler="sobol", n=16, seed=3)
    with pytest.raises(ValueError, match="different inputs"):
        shared_prefix(a, lin)
    assert study_main(["compare", str(a.path), str(a.path), "--n", "0"]) == 2
    assert "--n" in capsys.readouterr().err


def test_cli_prints_and_writes_json(tmp_path, capsys):
    a = _ishigami(tmp_path, "a", 16, 7.0)
    b = _ishigami(tmp_path, "b", 16, 6.0)
    record_in_process(a, range(a.definition.n_rows))
    record_in_process(b, range(a.definition.n_rows))
    assert study_main(["compare", str(a.path), str(b.path)]) == 0
    out = capsys.readouterr().out
    assert "option a: 7.0 -> 6.0" in out and "y:" in out
    png = tmp_path / "cmp.png"
    assert study_main(["compare", str(a.path), str(b.path), "--plot", str(png)]) == 0
    assert png.stat().st_size > 1000 and f"wrote {png}" in capsys.readouterr().out
    assert study_main(["compare", str(a.path), str(b.path), "--sobol", "--resamples", "20"]) == 0
    assert "B - A on the first N = 16 base points" in capsys.readouterr().out
    assert study_main(["compare", str(a.path), str(b.path), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["qois"]["y"]["uncensored_in_both"] == a.definition.n_rows
    assert math.isfinite(r["qois"]["y"]["difference"]["mean"])


def test_paired_index_differences_recover_the_analytic_change_of_the_ishigami_indices(tmp_path):
    base = _ishigami(tmp_path, "a7", 512, 7.0)
    var = _ishigami(tmp_path, "a5", 512, 5.0)
    record_in_process(base, range(base.definition.n_rows))
    record_in_process(var, range(var.definition.n_rows))
    r = paired_index_differences(base, var, "y", resamples=300, conf_level=0.99, seed=1)
    assert r["N"] == 512 and r["runs"] == base.definition.n_rows
    # the point values are the analysis' (SALib's estimators)
    for study, key in ((base, "a"), (var, "b")):
        si = sobol_indices(study, "y", num_resamples=10)
        np.testing.assert_allclose([t[f"S1_{key}"] for t in r["inputs"]], si.S1, atol=1e-12)
        np.testing.assert_allclose([t[f"ST_{key}"] for t in r["inputs"]], si.ST, atol=1e-12)
    s1_7, st_7, _, _ = ishigami_reference(a=7.0)
    s1_5, st_5, _, _ = ishigami_reference(a=5.0)
    for i, t in enumerate(r["inputs"]):
        assert t["dS1_lo"] <= s1_5[i] - s1_7[i] <= t["dS1_hi"], t
        assert t["dST_lo"] <= st_5[i] - st_7[i] <= t["dST_hi"], t
    # pairing: the difference's interval is narrower than the two indices' own ones
    si7, si5 = sobol_indices(base, "y"), sobol_indices(var, "y")
    x1 = r["inputs"][0]
    assert x1["dST_hi"] - x1["dST_lo"] < si7.ST_conf[0] + si5.ST_conf[0]
    # a study against itself: every difference and interval is zero
    same = paired_index_differences(base, base, "y", resamples=20)
    assert all(t["dS1"] == t["dS1_lo"] == t["dS1_hi"] == 0.0 for t in same["inputs"])
    with pytest.raises(ValueError, match="n: must be"):
        paired_index_differences(base, var, "y", n=1024)
    lhs = Study.create(tmp_path / "lhs", model="ishigami", sampler="lhs", n=64, seed=3)
    with pytest.raises(ValueError, match="two Sobol' studies"):
        paired_index_differences(base, lhs, "y")
