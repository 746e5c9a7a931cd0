"""Sobol' indices recovered against closed-form references (see studies_ishigami_ref.py)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pericem.studies.analysis import (
    FailedSamplesError,
    sobol_convergence,
    sobol_from_outputs,
    sobol_indices,
)
from pericem.studies.execution import run_study
from pericem.studies.models import ISHIGAMI_INPUTS, LINEAR_INPUTS, ishigami
from pericem.studies.samplers import sobol_design, sobol_rows
from pericem.studies.study import Study
from studies_ishigami_ref import A, B, f_ishigami, ishigami_reference


def test_ishigami_closed_form_matches_quadrature():
    s1, st, s2, v = ishigami_reference()
    g, w = np.polynomial.legendre.leggauss(40)
    x, w = g * math.pi, w / 2  # nodes on [-pi, pi], weights of the uniform density
    X1, X2, X3 = np.meshgrid(x, x, x, indexing="ij")
    W = w[:, None, None] * w[None, :, None] * w[None, None, :]
    F = np.sin(X1) + A * np.sin(X2) ** 2 + B * X3**4 * np.sin(X1)
    mean = np.sum(W * F)
    var = np.sum(W * (F - mean) ** 2)
    assert var == pytest.approx(v, rel=1e-10)
    cond = [np.einsum("ijk,j,k->i", F, w, w), np.einsum("ijk,i,k->j", F, w, w), np.einsum("ijk,i,j->k", F, w, w)]
    vi = np.array([np.sum(w * (c - mean) ** 2) for c in cond])
    np.testing.assert_allclose(vi / var, s1, atol=1e-10)
    f13 = np.einsum("ijk,j->ik", F, w)
    v13 = np.sum(w[:, None] * w[None, :] * (f13 - mean) ** 2) - vi[0] - vi[2]
    assert v13 / var == pytest.approx(s2[0, 2], abs=1e-10)


def test_model_function_is_ishigami():
    x = np.array([[0.3, -1.2, 2.5]])
    assert ishigami({"x1": 0.3, "x2": -1.2, "x3": 2.5}, {})["y"] == pytest.approx(f_ishigami(x)[0], rel=1e-15)


@pytest.fixture(scope="module")
def ishigami_study(tmp_path_factory, client2):
    path = tmp_path_factory.mktemp("ish") / "study"
    study = Study.create(path, model="ishigami", sampler="sobol", n=2048, seed=7)
    summary = run_study(study, client=client2, progress=False)
    assert summary.complete and summary.done == 2048 * 8
    return study


def test_ishigami_indices_within_confidence_intervals(ishigami_study):
    s1, st, s2, _ = ishigami_reference()
    r = sobol_indices(ishigami_study, "y")
    assert r.n == 2048
    for i in range(3):
        assert abs(r.S1[i] - s1[i]) <= r.S1_conf[i], (i, r.S1[i], s1[i], r.S1_conf[i])
        assert abs(r.ST[i] - st[i]) <= r.ST_conf[i], (i, r.ST[i], st[i], r.ST_conf[i])
        assert abs(r.S1[i] - s1[i]) < 0.03 and abs(r.ST[i] - st[i]) < 0.03
    for i, j in [(0, 1), (0, 2), (1, 2)]:
        assert abs(r.S2[i, j] - s2[i, j]) <= r.S2_conf[i, j], (i, j, r.S2[i, j])
    # S_3 = 0: its interval must contain zero and be reported as such; S_1, S_2 must not
    assert r.S1_indistinguishable_from_zero.tolist() == [False, False, True]
    flags = r.frame()["S1_not_distinguishable_from_zero"].tolist()
    assert flags == [False, False, True]
    s2f = r.s2_frame().set_index(["input_i", "input_j"])
    assert not s2f.loc[("x1", "x3"), "S2_not_distinguishable_from_zero"]


def test_convergence_uses_prefixes_of_the_same_design(ishigami_study):
    conv = sobol_convergence(ishigami_study, "y", n_min=512)
    assert sorted(set(conv["N"])) == [512, 1024, 2048]
    # the N=512 prefix must be a valid Saltelli design: identical to a fresh N=512 design
    fresh = sobol_design(ISHIGAMI_INPUTS, 512, seed=7)
    np.testing.assert_array_equal(ishigami_study.samples()[: sobol_rows(512, 3)], fresh)
    direct = sobol_from_outputs(ISHIGAMI_INPUTS, f_ishigami(fresh), num_resamples=100, bootstrap_seed=8)
    row = conv[conv["N"] == 512]
    np.testing.assert_allclose(row["S1"].to_numpy(), direct.S1, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(row["ST"].to_numpy(), direct.ST, rtol=1e-12, atol=1e-14)
    # CI half-widths shrink as N grows
    w = conv.groupby("N")["ST_conf"].mean()
    assert w[2048] < w[512]


def test_linear_model_indices_are_squared_weights():
    # y = sum c_i x_i, x_i ~ U(0,1) independent: V_i = c_i^2/12, no interactions
    c = np.arange(1, 5, dtype=float)
    ref = c**2 / np.sum(c**2)
    x = sobol_design(LINEAR_INPUTS, 1024, seed=3)
    r = sobol_from_outputs(LINEAR_INPUTS, x @ c, bootstrap_seed=4)
    np.testing.assert_allclose(r.S1, ref, atol=0.02)
    np.testing.assert_allclose(r.ST, ref, atol=0.02)
    assert np.nanmax(np.abs(r.S2)) < 0.03


def test_bootstrap_seed_zero_is_refused():
    x = sobol_design(LINEAR_INPUTS, 8, seed=3)
    with pytest.raises(ValueError, match="bootstrap_seed"):
        sobol_from_outputs(LINEAR_INPUTS, x.sum(axis=1), bootstrap_seed=0)


def test_sobol_analysis_needs_a_complete_design(tmp_path):
    study = Study.create(tmp_path / "s", model="ishigami", sampler="sobol", n=4, seed=1)
    from pericem.studies.analysis import IncompleteStudyError

    with pytest.raises(IncompleteStudyError):
        sobol_indices(study, "y")
    from pericem.studies.store import SampleResult

    with study.store() as st:
        st.record_batch(
            [SampleResult(i, "done", {"y": float(i)}, None, 0.0, "w") for i in range(31)]
            + [SampleResult(31, "failed", None, "boom", 0.0, "w")]
        )
    with pytest.raises(FailedSamplesError, match="retry-failed"):
        sobol_indices(study, "y")


def test_a_finished_prefix_of_an_unfinished_design_is_analysed_alone(tmp_path, capsys):
    """`analyze --n`: while an extended design runs, its finished first N base points
    give the indices of N (the design is prefix-extensible), the same as the direct
    analysis of those outputs; the whole study still refuses."""
    from pericem.studies import cli
    from pericem.studies.analysis import IncompleteStudyError, _default_bootstrap_seed, analyze_study
    from pericem.studies.store import SampleResult

    d = len(ISHIGAMI_INPUTS)
    study = Study.create(tmp_path / "s", model="ishigami", sampler="sobol", n=16, seed=1)
    x = np.load(study.path / "samples.npy")
    done = sobol_rows(8, d)
    y = np.array([ishigami(dict(zip(ISHIGAMI_INPUTS.names, row)), {})["y"] for row in x[:done]])
    with study.store() as st:
        st.record_batch([SampleResult(i, "done", {"y": float(y[i])}, None, 0.0, "w") for i in range(done)])
    with pytest.raises(IncompleteStudyError):
        analyze_study(study)
    res = analyze_study(study, n=8)
    direct = sobol_from_outputs(ISHIGAMI_INPUTS, y, qoi="y", bootstrap_seed=_default_bootstrap_seed(study))
    assert res["n"] == 8 and res["sobol"]["y"]["N"] == 8
    # first order and total (with their intervals) and second order, exactly
    assert res["sobol"]["y"]["first_order"] == direct.to_json()["first_order"]
    assert res["sobol"]["y"]["second_order"] == direct.to_json()["second_order"]
    assert res["sobol"]["y"]["convergence"][-1]["N"] == 8
    # the command line: the prefix works, a prefix beyond the design is a usage error
    assert cli.main(["analyze", str(study.path), "--json", "--n", "8"]) == 0
    assert json.loads(capsys.readouterr().out)["n"] == 8
    assert cli.main(["analyze", str(study.path), "--n", "32"]) == 2
    assert "--n" in capsys.readouterr().err
    assert cli.main(["analyze", str(study.path)]) == 1


def test_an_index_at_round_off_is_reported_as_zero_whatever_its_interval():
    # an input that changes no output leaves estimator remainders of a few ulps with
    # intervals of the same size; they must not read as "distinguishable from zero"
    from pericem.studies.analysis import ZERO_FLOOR, SobolIndices

    tiny = 2.220446049250313e-16
    s2 = np.full((2, 2), np.nan)
    s2c = np.full((2, 2), np.nan)
    s2[0, 1], s2c[0, 1] = tiny, 1.655e-16
    si = SobolIndices(
        "y",
        ("a", "b"),
        8,
        np.array([tiny, 0.5]),
        np.array([1e-16, 0.1]),
        np.array([0.0, 0.5]),
        np.array([0.0, 0.1]),
        s2,
        s2c,
        0.95,
    )
    assert si.S1_indistinguishable_from_zero.tolist() == [True, False]
    assert si.s2_frame()["S2_not_distinguishable_from_zero"].tolist() == [True]
    # and a real, tiny but resolved index stays resolved
    s2[0, 1], s2c[0, 1] = 10 * ZERO_FLOOR, ZERO_FLOOR
    si = SobolIndices(
        "y",
        ("a", "b"),
        8,
        np.array([10 * ZERO_FLOOR, 0.5]),
        np.array([ZERO_FLOOR, 0.1]),
        np.array([0.0, 0.5]),
        np.array([0.0, 0.1]),
        s2,
        s2c,
        0.95,
    )
    assert si.S1_indistinguishable_from_zero.tolist() == [False, False]
    assert si.s2_frame()["S2_not_distinguishable_from_zero"].tolist() == [False]
