"""S4: Legendre PCE, analytic Sobol' indices, validation, runs needed."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy.stats import qmc

from pericem.studies.analysis import sobol_from_outputs
from pericem.studies.inputs import InputSpec, InputTable
from pericem.studies.models import ISHIGAMI_INPUTS
from pericem.studies.samplers import sobol_design
from pericem.studies.surrogate import (
    fit_pce,
    fit_pce_select,
    hyperbolic_indices,
    legendre_design_matrix,
    pool_from_study,
    runs_needed,
    sobol_reference,
    study_runs_needed,
    total_degree_indices,
    transform_values,
    validate,
)
from studies_ishigami_ref import f_ishigami, ishigami_reference
from studies_sobol_stub import UVW, stub_sobol_study


def test_total_degree_basis_size_and_order():
    for d, p in [(1, 4), (3, 5), (11, 3)]:
        a = total_degree_indices(d, p)
        assert a.shape == (math.comb(d + p, p), d)
        assert len({tuple(r) for r in a}) == a.shape[0]
        assert a.sum(axis=1).max() == p and (a[0] == 0).all()
        assert np.all(np.diff(a.sum(axis=1)) >= 0)  # graded


def test_legendre_basis_is_orthonormal_under_the_uniform_law():
    g, w = np.polynomial.legendre.leggauss(12)
    X, Y = np.meshgrid(g, g, indexing="ij")
    W = (np.outer(w, w) / 4).ravel()  # density 1/4 on [-1,1]^2
    psi = legendre_design_matrix(np.c_[X.ravel(), Y.ravel()], total_degree_indices(2, 5))
    gram = psi.T @ (W[:, None] * psi)
    np.testing.assert_allclose(gram, np.eye(psi.shape[1]), atol=1e-12)


def test_pce_of_a_polynomial_is_exact_with_its_indices():
    # y = x1 + x1*x2 on U(-1,1)^2:  Var = 1/3 + 1/9, S1 = (3/4, 0), ST = (1, 1/4), S12 = 1/4
    t = InputTable((InputSpec("u", -1, 1, "-"), InputSpec("v", -1, 1, "-")))
    x = qmc.LatinHypercube(2, rng=1).random(30) * 2 - 1
    pce = fit_pce(x, x[:, 0] + x[:, 0] * x[:, 1], t, degree=3)
    s = pce.sobol()
    np.testing.assert_allclose(s["S1"], [0.75, 0.0], atol=1e-12)
    np.testing.assert_allclose(s["ST"], [1.0, 0.25], atol=1e-12)
    assert s["S2"][0, 1] == pytest.approx(0.25, abs=1e-12)
    assert pce.mean == pytest.approx(0.0, abs=1e-12)
    assert pce.variance == pytest.approx(1 / 3 + 1 / 9, rel=1e-12)
    assert pce.loo_error < 1e-20


@pytest.fixture(scope="module")
def ishigami_pool():
    x = ISHIGAMI_INPUTS.scale(qmc.LatinHypercube(3, rng=np.random.default_rng(11)).random(700))
    xt = ISHIGAMI_INPUTS.scale(qmc.LatinHypercube(3, rng=np.random.default_rng(12)).random(1000))
    return x, f_ishigami(x), xt, f_ishigami(xt)


def test_pce_recovers_ishigami_indices_with_few_runs(ishigami_pool):
    s1, st, s2, _ = ishigami_reference()
    x, y, xt, yt = ishigami_pool
    pce = fit_pce_select(x[:500], y[:500], ISHIGAMI_INPUTS)
    s = pce.sobol()
    np.testing.assert_allclose(s["S1"], s1, atol=0.01)
    np.testing.assert_allclose(s["ST"], st, atol=0.01)
    np.testing.assert_allclose(np.nan_to_num(s["S2"]), s2, atol=0.01)
    v = validate(pce, xt, yt)
    assert v["r2"] > 0.999 and v["rel_rmse"] < 0.03
    # with the same 500 runs, the Saltelli Monte Carlo estimate (N = 62) is far worse
    mc = sobol_from_outputs(ISHIGAMI_INPUTS, f_ishigami(sobol_design(ISHIGAMI_INPUTS, 62, 11)), bootstrap_seed=1)
    mc_err = max(np.max(np.abs(mc.S1 - s1)), np.max(np.abs(mc.ST - st)))
    pce_err = max(np.max(np.abs(s["S1"] - s1)), np.max(np.abs(s["ST"] - st)))
    assert pce_err < mc_err / 5


def test_runs_needed_for_ishigami_within_0_02(ishigami_pool):
    s1, st, _, _ = ishigami_reference()
    x, y, xt, yt = ishigami_pool
    r = runs_needed(
        x, y, ISHIGAMI_INPUTS, s1, st, tol=0.02, x_test=xt, y_test=yt, sizes=[50, 100, 200, 300, 400, 550, 700]
    )
    assert r.n_stable is not None and r.n_stable <= 550  # vs 8 N = thousands for Saltelli
    assert r.n_first is not None and r.n_first <= r.n_stable
    t = r.table.set_index("n")
    assert not t.loc[50, "within_tol"]  # too few runs really are too few
    assert (t.loc[r.n_stable :, "max_err_S1"] <= 0.02).all()
    assert (t.loc[r.n_stable :, "test_r2"] > 0.98).all()


def test_least_squares_refuses_underdetermined_fit():
    x = ISHIGAMI_INPUTS.scale(np.random.default_rng(0).random((10, 3)))
    with pytest.raises(ValueError, match="more than"):
        fit_pce(x, f_ishigami(x), ISHIGAMI_INPUTS, degree=3)
    ridge = fit_pce(x, f_ishigami(x), ISHIGAMI_INPUTS, degree=3, ridge=1e-3)
    assert np.isfinite(ridge.coef).all()


# ---------------------------------------------------------------------------------------
# transform="log" and the hyperbolic basis
# ---------------------------------------------------------------------------------------
def g_uvw(x):
    """g = 2 (u + u v) on U(-1, 1)^3: S1 = (3/4, 0, 0), ST = (1, 1/4, 0), S_uv = 1/4."""
    return 2.0 * (x[:, 0] + x[:, 0] * x[:, 1])


G_S1, G_ST = np.array([0.75, 0.0, 0.0]), np.array([1.0, 0.25, 0.0])


def test_log_transform_pce_has_the_indices_of_log_y():
    x = qmc.LatinHypercube(3, rng=np.random.default_rng(3)).random(16) * 2 - 1
    y = np.exp(g_uvw(x))
    pce = fit_pce(x, y, UVW, degree=2, transform="log")
    s = pce.sobol()
    np.testing.assert_allclose(s["S1"], G_S1, atol=1e-8)
    np.testing.assert_allclose(s["ST"], G_ST, atol=1e-8)
    assert s["S2"][0, 1] == pytest.approx(0.25, abs=1e-8)
    assert pce.transform == "log" and pce.mean == pytest.approx(0.0, abs=1e-8)
    assert pce.variance == pytest.approx(4 * (1 / 3 + 1 / 9), rel=1e-8)
    xt = qmc.LatinHypercube(3, rng=np.random.default_rng(4)).random(50) * 2 - 1
    np.testing.assert_allclose(pce.predict(xt), np.exp(g_uvw(xt)), rtol=1e-8)
    np.testing.assert_allclose(pce.predict(xt, transformed=True), g_uvw(xt), atol=1e-8)
    v = validate(pce, xt, np.exp(g_uvw(xt)))
    assert v["r2"] > 1 - 1e-12 and v["r2_qoi"] > 1 - 1e-12 and v["rel_rmse_qoi"] < 1e-6
    # the same runs, untransformed: indices of exp(g), which are not g's, and a poor fit
    raw = fit_pce(x, y, UVW, degree=2)
    r = raw.sobol()
    assert max(np.abs(r["S1"] - G_S1).max(), np.abs(r["ST"] - G_ST).max()) > 0.05
    vr = validate(raw, xt, np.exp(g_uvw(xt)))
    assert "r2_qoi" not in vr and vr["r2"] < 0.99
    # selection and runs_needed pass the transform through; refs are log-y indices
    sel = fit_pce_select(x, y, UVW, degrees=(1, 2), transform="log")
    assert sel.degree == 2 and sel.transform == "log"
    rn = runs_needed(x, y, UVW, G_S1, G_ST, sizes=[8, 16], degrees=(1, 2), transform="log")
    assert rn.n_stable == 16 and not rn.table.set_index("n").loc[8, "within_tol"]
    assert runs_needed(x, y, UVW, G_S1, G_ST, sizes=[16], degrees=(1, 2)).n_stable is None


def test_transform_values_refuses_bad_input():
    np.testing.assert_allclose(transform_values([1.0, math.e], "log"), [0.0, 1.0])
    assert transform_values([0.0, -1.0], None).tolist() == [0.0, -1.0]
    with pytest.raises(ValueError, match="positive"):
        transform_values([1.0, 0.0], "log")
    with pytest.raises(ValueError, match="transform"):
        transform_values([1.0], "sqrt")


def test_hyperbolic_basis():
    for d, p in [(1, 5), (4, 3), (11, 2)]:
        np.testing.assert_array_equal(hyperbolic_indices(d, p, 1.0), total_degree_indices(d, p))
    sizes = [hyperbolic_indices(11, p, 0.5).shape[0] for p in range(1, 7)]
    assert sizes == [12, 23, 34, 100, 111, 232]
    a = hyperbolic_indices(11, 4, 0.5)
    assert (a[0] == 0).all() and np.all(np.diff(a.sum(axis=1)) >= 0)
    assert len({tuple(r) for r in a}) == a.shape[0]
    kinds = {tuple(sorted(r[r > 0].tolist())) for r in a}
    assert kinds == {(), (1,), (2,), (3,), (4,), (1, 1)}  # (1,2): (1 + sqrt 2)^2 > 4
    with pytest.raises(ValueError):
        hyperbolic_indices(3, 2, 0.0)
    with pytest.raises(ValueError):
        hyperbolic_indices(3, 2, 1.5)


def test_hyperbolic_basis_fits_a_strongly_curved_input_with_few_runs():
    # y = psi_6(x1) + 0.5 psi_1(x2) on U(-1, 1)^6: S1 = (0.8, 0.2, 0, 0, 0, 0)
    t = InputTable(tuple(InputSpec(f"x{i}", -1, 1, "-") for i in range(6)))
    x = qmc.LatinHypercube(6, rng=np.random.default_rng(5)).random(150) * 2 - 1
    one = np.eye(6, dtype=np.int64)
    y = legendre_design_matrix(x, np.array([6 * one[0], one[1]])) @ np.array([1.0, 0.5])
    ref = np.array([0.8, 0.2, 0, 0, 0, 0])
    hyp = fit_pce_select(x, y, t, q=0.5)
    assert hyp.q == 0.5 and hyp.degree >= 6 and hyp.loo_error < 1e-20
    np.testing.assert_allclose(hyp.sobol()["S1"], ref, atol=1e-8)
    np.testing.assert_allclose(hyp.sobol()["ST"], ref, atol=1e-8)
    tot = fit_pce_select(x, y, t)  # total degree: 150 runs allow degree 3 at most
    assert tot.degree <= 3 and np.abs(tot.sobol()["S1"] - ref).max() > 0.1
    both = fit_pce_select(x, y, t, q=(1.0, 0.5))  # the LOO error picks the basis too
    assert both.q == 0.5 and both.degree == hyp.degree


def test_selection_ignores_a_fit_whose_loo_error_is_undefined():
    # x1 takes 3 values, one of them once: without that run, degree 2 in x1 is singular
    rng = np.random.default_rng(6)
    x1 = np.r_[np.full(10, -1.0), np.full(10, 0.0), 1.0]
    x = np.c_[x1, rng.uniform(-1, 1, x1.size)]
    y = x[:, 0] + x[:, 1] + 0.1 * np.sin(3 * x[:, 1])
    t = InputTable((InputSpec("a", -1, 1, "-"), InputSpec("b", -1, 1, "-")))
    assert fit_pce(x, y, t, degree=2).loo_error == math.inf
    best = fit_pce_select(x, y, t, degrees=(2, 1))  # the undefined one first
    assert best.degree == 1 and math.isfinite(best.loo_error)


def test_selection_is_not_stuck_on_a_nan_loo_error(monkeypatch):
    import dataclasses

    import pericem.studies.surrogate as sur

    real = sur.fit_pce

    def nan_for_degree_1(*a, **k):
        fit = real(*a, **k)
        return dataclasses.replace(fit, loo_error=math.nan) if fit.degree == 1 else fit

    monkeypatch.setattr(sur, "fit_pce", nan_for_degree_1)
    x = ISHIGAMI_INPUTS.scale(qmc.LatinHypercube(3, rng=np.random.default_rng(8)).random(60))
    best = sur.fit_pce_select(x, f_ishigami(x), ISHIGAMI_INPUTS, degrees=(1, 2, 3))
    assert best.degree > 1 and math.isfinite(best.loo_error)
    # nothing finite at all (constant y): the first admissible fit, not an error
    flat = sur.fit_pce_select(x, np.ones(60), ISHIGAMI_INPUTS, degrees=(1, 2))
    assert flat.degree == 1


def test_pool_from_study_all_rows_holds_out_whole_base_points():
    study, x = stub_sobol_study(16, 2, lambda x: np.exp(g_uvw(x)))
    xa, ya, xta, _ = pool_from_study(study, "y")  # default: A rows train, B rows test
    np.testing.assert_array_equal(xa, x[0::8])
    np.testing.assert_array_equal(xta, x[7::8])
    xp, yp, xt, yt = pool_from_study(study, "y", pool="all", holdout=0.25)
    assert xp.shape[0] == 12 * 8 and xt.shape[0] == 4 * 8
    np.testing.assert_array_equal(xp[:12], x[0:96:8])  # A rows of base points 0..11
    np.testing.assert_array_equal(xp[12:24], x[7:96:8])  # then their B rows
    np.testing.assert_array_equal(xp[24:30], x[1:7])  # then AB/BA rows of base point 0
    np.testing.assert_array_equal(xt, x[96:])
    # no held-out row shares a coordinate value with a training row
    for j in range(3):
        assert not set(xt[:, j]) & set(xp[:, j])
    np.testing.assert_allclose(yp, np.exp(g_uvw(xp)))
    with pytest.raises(ValueError, match="pool"):
        pool_from_study(study, "y", pool="B")


def test_study_runs_needed_uses_the_reference_of_the_transformed_qoi():
    study, x = stub_sobol_study(16, 2, lambda x: np.exp(g_uvw(x)))
    ref = sobol_reference(study, "y", transform="log", num_resamples=20)
    direct = sobol_from_outputs(UVW, g_uvw(x), num_resamples=20, bootstrap_seed=3)
    np.testing.assert_allclose(ref.S1, direct.S1, atol=1e-12)
    np.testing.assert_allclose(ref.ST_conf, direct.ST_conf, atol=1e-12)
    assert ref.qoi == "log(y)"
    r = study_runs_needed(study, "y", transform="log", sizes=[16, 32], degrees=(2,), num_resamples=20)
    np.testing.assert_allclose(r.reference["ST"], ref.ST, atol=1e-12)
    t = r.table.set_index("n")
    assert (t["test_r2"] > 1 - 1e-10).all() and (t["test_r2_qoi"] > 1 - 1e-10).all()
    # the PCE is exact, so its errors are the N = 16 Monte-Carlo errors themselves
    np.testing.assert_allclose(t.loc[32, "max_err_ST"], np.abs(G_ST - ref.ST).max(), atol=1e-8)


def test_s4_on_a_prefix_of_a_larger_design_is_s4_on_the_smaller_design():
    # a Sobol' design of base size 32 starts with the design of base size 16 (same
    # seed), so S4 on its N = 16 prefix must give exactly what it gives on the N = 16 study
    f = lambda x: np.exp(g_uvw(x))  # noqa: E731
    big, _ = stub_sobol_study(32, 2, f)
    small, _ = stub_sobol_study(16, 2, f)
    for a, b in zip(pool_from_study(big, "y", pool="all", n=16), pool_from_study(small, "y", pool="all")):
        np.testing.assert_array_equal(a, b)
    ra = sobol_reference(big, "y", transform="log", num_resamples=20, n=16)
    rb = sobol_reference(small, "y", transform="log", num_resamples=20)
    np.testing.assert_array_equal(ra.ST, rb.ST)
    np.testing.assert_array_equal(ra.S1_conf, rb.S1_conf)
    kw = dict(transform="log", sizes=[16, 32], degrees=(2,), num_resamples=20)
    ta = study_runs_needed(big, "y", n=16, **kw).table
    tb = study_runs_needed(small, "y", **kw).table
    pd.testing.assert_frame_equal(ta, tb)
    # and the whole design is not its prefix
    assert not np.array_equal(sobol_reference(big, "y", num_resamples=20).ST, rb.ST)
    with pytest.raises(ValueError, match=r"n: must be in \[2, 32\]"):
        pool_from_study(big, "y", n=64)


def test_the_surrogate_command_reports_what_study_runs_needed_gives(tmp_path, capsys):
    import json

    from pericem.studies.cli import main as study_main
    from pericem.studies.study import Study
    from studies_inprocess import record_in_process

    st = Study.create(tmp_path / "s", model="toy_column", sampler="sobol", n=32, seed=4, options={"t_max": 50.0})
    record_in_process(st, range(32 * 24))
    argv = ["surrogate", str(st.path), "--qoi", "t_f", "--log", "--size", "64", "--size", "200", "--resamples", "20"]
    assert study_main(argv + ["--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    r = study_runs_needed(st, "t_f", transform="log", q=[0.5], sizes=[64, 200], n=32, num_resamples=20)
    assert got["n"] == 32 and got["reference_runs"] == 768 and got["qoi"] == "log t_f"
    assert (got["n_first"], got["n_stable"]) == (r.n_first, r.n_stable)
    assert [row["n"] for row in got["by_size"]] == [64, 200]
    np.testing.assert_allclose([row["max_err_ST"] for row in got["by_size"]], r.table["max_err_ST"], rtol=0, atol=0)
    np.testing.assert_allclose([row["ST"] for row in got["reference"]], r.reference["ST"])
    # the toy's log t_f is additive (log D, log K_Ic, log E terms): a PCE of a few
    # hundred runs holds most of it on the held-out runs, and more runs hold more
    r2 = [row["test_r2"] for row in got["by_size"]]
    assert r2[1] > r2[0] and r2[1] > 0.95
    assert study_main(argv) == 0
    text = capsys.readouterr().out
    assert "reference:" in text and "first within +-0.02" in text
    # a prefix of the design is its reference: --n 16 is the first 384 runs
    assert (
        study_main(
            ["surrogate", str(st.path), "--qoi", "t_f", "--n", "16", "--size", "64", "--resamples", "20", "--json"]
        )
        == 0
    )
    assert json.loads(capsys.readouterr().out)["reference_runs"] == 384


@pytest.mark.parametrize(
    "extra, field",
    [
        (["--qoi", "nope"], "--qoi"),
        (["--qoi", "t_f", "--tol", "0"], "--tol"),
        (["--qoi", "t_f", "--holdout", "1"], "--holdout"),
        (["--qoi", "t_f", "--q", "1.5"], "--q"),
        (["--qoi", "t_f", "--size", "100000"], "--size"),
        (["--qoi", "t_f", "--n", "64"], "--n"),
    ],
)
def test_the_surrogate_command_refuses_bad_input_by_field(tmp_path, capsys, extra, field):
    from pericem.studies.cli import main as study_main
    from pericem.studies.study import Study
    from studies_inprocess import record_in_process

    st = Study.create(tmp_path / "s", model="toy_column", sampler="sobol", n=8, seed=4, options={"t_max": 50.0})
    record_in_process(st, range(8 * 24))
    assert study_main(["surrogate", str(st.path)] + extra) == 2
    assert field in capsys.readouterr().err


def test_the_surrogate_command_needs_a_sobol_study(tmp_path, capsys):
    from pericem.studies.cli import main as study_main
    from pericem.studies.study import Study

    st = Study.create(tmp_path / "s", model="toy_column", sampler="lhs", n=20, seed=4, options={"t_max": 50.0})
    assert study_main(["surrogate", str(st.path), "--qoi", "t_f"]) == 2
    assert "Sobol' study" in capsys.readouterr().err
