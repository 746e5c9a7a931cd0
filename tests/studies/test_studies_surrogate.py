"""S4: Legendre PCE, analytic Sobol' indices, validation, runs needed."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import qmc

from pericem.studies.analysis import sobol_from_outputs
from pericem.studies.inputs import InputSpec, InputTable
from pericem.studies.models import ISHIGAMI_INPUTS
from pericem.studies.samplers import sobol_design
from pericem.studies.surrogate import (
    fit_pce,
    fit_pce_select,
    legendre_design_matrix,
    runs_needed,
    total_degree_indices,
    validate,
)

from studies_ishigami_ref import f_ishigami, ishigami_reference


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
    mc = sobol_from_outputs(ISHIGAMI_INPUTS, f_ishigami(sobol_design(ISHIGAMI_INPUTS, 62, 11)),
                            bootstrap_seed=1)
    mc_err = max(np.max(np.abs(mc.S1 - s1)), np.max(np.abs(mc.ST - st)))
    pce_err = max(np.max(np.abs(s["S1"] - s1)), np.max(np.abs(s["ST"] - st)))
    assert pce_err < mc_err / 5


def test_runs_needed_for_ishigami_within_0_02(ishigami_pool):
    s1, st, _, _ = ishigami_reference()
    x, y, xt, yt = ishigami_pool
    r = runs_needed(x, y, ISHIGAMI_INPUTS, s1, st, tol=0.02, x_test=xt, y_test=yt,
                    sizes=[50, 100, 200, 300, 400, 550, 700])
    assert r.n_stable is not None and r.n_stable <= 550  # vs 8 N = thousands for Saltelli
    assert r.n_first is not None and r.n_first <= r.n_stable
    t = r.table.set_index("n")
    assert not t.loc[50, "within_tol"]  # too few runs really are too few
    assert (t.loc[r.n_stable:, "max_err_S1"] <= 0.02).all()
    assert (t.loc[r.n_stable:, "test_r2"] > 0.98).all()


def test_least_squares_refuses_underdetermined_fit():
    x = ISHIGAMI_INPUTS.scale(np.random.default_rng(0).random((10, 3)))
    with pytest.raises(ValueError, match="more than"):
        fit_pce(x, f_ishigami(x), ISHIGAMI_INPUTS, degree=3)
    ridge = fit_pce(x, f_ishigami(x), ISHIGAMI_INPUTS, degree=3, ridge=1e-3)
    assert np.isfinite(ridge.coef).all()
