"""Probability of failure by time t and service-life quantiles (failure_probability.py),
against exact distributions, the distribution-free bounds they rely on, and the CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import stats
from scipy.stats import qmc

from pericem.studies.cli import main as study_main
from pericem.studies.failure_probability import (
    failure_curve,
    quantile_interval,
    study_failure_probability,
    wilson_interval,
)
from pericem.studies.study import Study
from studies_inprocess import record_in_process


def test_the_curve_of_censored_exponential_times_is_within_dkw_of_the_exact_cdf():
    # T ~ Exp(1), censored at t_max = 2: the empirical curve must be uniformly within
    # the DKW bound of the exact CDF (a distribution-free statement, here at 99.9 %)
    rng = np.random.default_rng(11)
    n, t_max = 4000, 2.0
    t = rng.exponential(size=n)
    cens = t > t_max
    t = np.where(cens, np.nan, t)
    grid = np.linspace(0.0, t_max, 400, endpoint=False)
    c = failure_curve(t, cens, grid, t_max=t_max)
    exact = 1.0 - np.exp(-grid)
    eps = math.sqrt(math.log(2 / 1e-3) / (2 * n))
    assert np.max(np.abs(c["P"] - exact)) <= eps
    inside = (c["P_lo"] <= exact) & (exact <= c["P_hi"])
    assert inside.mean() >= 0.9  # pointwise 95 % bands
    assert np.all(np.diff(c["P"]) >= 0)


def test_censored_runs_are_never_counted_and_nothing_is_claimed_beyond_t_max():
    t = np.array([0.5, 1.0, np.nan, 1.5])
    cens = np.array([False, False, True, False])
    c = failure_curve(t, cens, [0.4, 0.5, 1.2, 1.9], t_max=2.0)
    assert c["failed"].tolist() == [0, 1, 2, 3] and c["P"].tolist() == [0, 0.25, 0.5, 0.75]
    with pytest.raises(ValueError, match="t_max"):
        failure_curve(t, cens, [2.0], t_max=2.0)


def test_wilson_interval_matches_its_formula_and_covers_binomial_proportions():
    k, n = np.array([0, 3, 5, 10]), 10
    lo, hi = wilson_interval(k, n)
    assert lo[0] == 0 and math.isclose(hi[-1], 1) and lo[2] < 0.5 < hi[2]
    # its end points are where the score test is on the edge: |k/n - p| = z sqrt(p (1 - p) / n)
    z = stats.norm.ppf(0.975)
    for end in (lo[1:3], hi[1:3]):
        assert np.allclose(np.abs(k[1:3] / n - end), z * np.sqrt(end * (1 - end) / n))
    # coverage by simulation at p = 0.2, n = 100: close to 95 %
    rng = np.random.default_rng(3)
    k = rng.binomial(100, 0.2, size=20000)
    lo, hi = wilson_interval(k, 100)
    cover = ((lo <= 0.2) & (0.2 <= hi)).mean()
    assert 0.93 <= cover <= 0.97


def test_quantile_intervals_cover_with_at_least_their_stated_probability():
    rng = np.random.default_rng(5)
    n, p, reps = 200, 0.1, 2000
    xi = stats.expon.ppf(p)
    hits, cov = 0, None
    for _ in range(reps):
        x = rng.exponential(size=n)
        q = quantile_interval(x, np.zeros(n, bool), p)
        cov = q["coverage"]
        hits += q["lo"] <= xi <= q["hi"]
    assert cov >= 0.95
    assert hits / reps >= cov - 3 * math.sqrt(cov * (1 - cov) / reps)


def test_a_quantile_beyond_the_uncensored_runs_is_not_invented():
    t = np.array([0.1, 0.2, np.nan, np.nan])
    q = quantile_interval(t, np.array([False, False, True, True]), 0.9)
    assert q["value"] is None and q["hi"] is None


def test_owens_bound_lhs_variance_of_an_indicator_is_at_most_n_over_n_minus_1_mc():
    # the basis of the LHS intervals' effective size n - 1
    n, reps = 10, 4000
    f = lambda u: (u[:, 0] + u[:, 1] < 0.8).astype(float)  # noqa: E731
    means = [f(qmc.LatinHypercube(d=2, seed=s).random(n)).mean() for s in range(reps)]
    p = 0.8**2 / 2
    var_mc = p * (1 - p) / n
    assert np.var(means, ddof=1) <= n / (n - 1) * var_mc


def _toy(tmp_path, sampler, n, t_max=1.5):
    st = Study.create(tmp_path / sampler, model="toy_column", sampler=sampler, n=n, seed=4, options={"t_max": t_max})
    rows = len(st.samples())
    record_in_process(st, range(rows))
    return st


def test_a_toy_lhs_study_matches_its_model_distribution_and_ignores_the_substitution(tmp_path):
    st = _toy(tmp_path, "lhs", 800)
    res = study_failure_probability(st, ("t_F",))
    e = res["qois"]["t_F"]
    assert res["interval"].startswith("lhs") and 0 < e["censored_fraction"] < 0.5
    c = e["curve"]
    # the exact distribution of the toy's t_F, from 10^6 Monte Carlo draws of its formula
    rng = np.random.default_rng(0)
    lo, hi = st.inputs.lower, st.inputs.upper
    u = lo + (hi - lo) * rng.random((1_000_000, len(lo)))
    x = dict(zip(st.inputs.names, u.T))
    tf = 0.1 / x["D"] * (x["K_Ic"] / 2.75) ** 2 * np.sqrt(30.0 / x["E"])
    tF = tf * (1 + x["sigma_c"] / 30) + 0.3 * 30 / x["K"] + 50 * (x["d_alpha"] - 0.002)
    exact = np.searchsorted(np.sort(tF), c["t"], side="right") / tF.size
    assert np.max(np.abs(c["P"] - exact)) <= math.sqrt(math.log(2 / 1e-3) / (2 * 800))
    assert ((c["P_lo"] <= exact) & (exact <= c["P_hi"])).mean() >= 0.9
    assert math.isclose(c["P"].iloc[-1], 1 - e["censored_fraction"])
    # the curve does not depend on the value a censored run would be given
    from pericem.studies.analysis import _complete_frame, qoi_values

    df = _complete_frame(st)
    v1, c1 = qoi_values(df, "t_F", 1.5, 1.0)
    v2, c2 = qoi_values(df, "t_F", 1.5, 2.0)
    a = failure_curve(v1, c1, c["t"], t_max=1.5)
    b = failure_curve(v2, c2, c["t"], t_max=1.5)
    assert a.equals(b)


def test_cli_failure_json_and_refusals(tmp_path, capsys):
    st = _toy(tmp_path, "lhs", 64)
    assert study_main(["failure", str(st.path), "--json", "--time", "0.5", "--time", "1.0"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["qois"]["t_F"]["curve"]["t"] == [0.5, 1.0]
    assert [q["p"] for q in out["qois"]["t_f"]["quantiles"]] == [0.01, 0.05, 0.1, 0.5]
    assert study_main(["failure", str(st.path), "--time", "1.5"]) == 2  # t_max
    assert study_main(["failure", str(st.path), "--p", "1.0"]) == 2
    assert study_main(["failure", str(st.path), "--n", "8"]) == 2  # not a Sobol' study
    assert study_main(["analyze", str(st.path), "--json"]) == 0
    an = json.loads(capsys.readouterr().out)
    assert an["failure_probability"]["quantiles"]["t_F"] == out["qois"]["t_F"]["quantiles"]
    oat = _toy(tmp_path, "oat", None)
    assert study_main(["failure", str(oat.path)]) == 2
    capsys.readouterr()


def test_a_sobol_study_uses_its_finished_prefix_and_the_figure_is_written(tmp_path, capsys):
    st = Study.create(tmp_path / "s", model="toy_column", sampler="sobol", n=16, seed=3, options={"t_max": 1.5})
    d = len(st.inputs)
    record_in_process(st, range(8 * (2 * d + 2)))  # the N = 8 prefix only
    assert study_main(["failure", str(st.path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n_runs"] == 8 * (2 * d + 2) and out["interval"].startswith("iid")
    png = tmp_path / "fp.png"
    assert study_main(["plot", str(st.path), "failure-probability", "--out", str(png)]) == 0
    assert png.stat().st_size > 1000
    assert study_main(["plot", str(st.path), "failure-probability", "--log", "--out", str(png)]) == 2
