"""The split of a Monte-Carlo S_T into what a PCE holds and what it does not."""

from __future__ import annotations

import numpy as np
import pytest

from pericem.studies.analysis import sobol_from_outputs
from pericem.studies.samplers import sobol_design
from pericem.studies.surrogate import fit_pce_select, pool_from_study
from pericem.studies.surrogate_gap import (
    jansen_total,
    saltelli_parts,
    surrogate_gap,
    total_effect_split,
)
from studies_sobol_stub import UVW, stub_sobol_study


def test_saltelli_parts_follow_salibs_layout():
    x = sobol_design(UVW, 4, 1)
    a, b, ab, ba = saltelli_parts(np.arange(x.shape[0], dtype=float), 3)
    assert a.tolist() == [0, 8, 16, 24] and b.tolist() == [7, 15, 23, 31]
    assert ab[0].tolist() == [1, 2, 3] and ba[0].tolist() == [4, 5, 6]
    # AB_i is A with column i from B
    np.testing.assert_array_equal(x[1, [1, 2]], x[0, [1, 2]])
    assert x[1, 0] == x[7, 0]
    with pytest.raises(ValueError, match="whole blocks"):
        saltelli_parts(np.zeros(9), 3)


def test_jansen_total_is_salibs_total_index():
    x = sobol_design(UVW, 256, 3)
    y = np.sin(x[:, 0]) + 2 * x[:, 1] ** 2 + x[:, 0] * x[:, 2]
    ref = sobol_from_outputs(UVW, y, num_resamples=10, bootstrap_seed=1)
    np.testing.assert_allclose(jansen_total(y, 3), ref.ST, rtol=1e-12, atol=1e-15)


def test_the_split_is_exact_and_a_pure_function_of_one_input_stays_on_it():
    x = sobol_design(UVW, 256, 5)
    g = x[:, 0] + 0.5 * x[:, 1]
    r = 0.3 * np.sign(x[:, 2])  # a residual that depends on w only
    s = total_effect_split(g, r, 3)
    np.testing.assert_allclose(s["T_y"], s["T_g"] + s["cross"] + s["T_r"], rtol=1e-12)
    np.testing.assert_allclose(s["T_y"], jansen_total(g + r, 3), rtol=1e-14)
    # A and AB_u, AB_v share w, so r cancels in their differences; only w carries it
    assert s["T_r"][0] == 0.0 and s["T_r"][1] == 0.0 and s["T_r"][2] > 0.05
    np.testing.assert_array_equal(s["cross"][:2], [0.0, 0.0])
    # and independent noise adds about var(noise) / var(y) to every input's T
    noise = np.random.default_rng(0).normal(0.0, 0.1, g.size)
    sn = total_effect_split(g, noise, 3)
    np.testing.assert_allclose(sn["T_r"], 0.01 / sn["var_y"], rtol=0.15)


def test_surrogate_gap_finds_a_step_the_polynomial_cannot_hold():
    # smooth in u and v, a small jump in w: a low-degree PCE holds u and v exactly, so
    # every bit of the model's S_T that it misses is on w
    f = lambda x: 2 * x[:, 0] + x[:, 0] * x[:, 1] + 0.2 * (x[:, 2] > 0.3)  # noqa: E731
    study, x = stub_sobol_study(512, 2, f)
    frame, summary = surrogate_gap(study, "y", transform=None, q=1.0, size=600, degrees=range(1, 5))
    t = frame.set_index("input")
    # the columns are what they say: the MC index is Jansen on the model's own outputs
    np.testing.assert_allclose(t["ST_mc"], jansen_total(f(x), 3), rtol=1e-12)
    np.testing.assert_allclose(t["ST_mc"], t["ST_mc_of_pce"] + t["cross"] + t["residual"], rtol=1e-12)
    assert summary["runs"] == x.shape[0] and summary["size"] == 600
    # the PCE is the one S4 fits on the first 600 runs of pool_from_study's pool
    xp, yp, _, _ = pool_from_study(study, "y", pool="all")
    ref = fit_pce_select(xp[:600], yp[:600], UVW, range(1, 5), q=1.0)
    np.testing.assert_array_equal(t["ST_pce"], ref.sobol()["ST"])
    # a jump keeps part of its variance beyond the PCE's degree (its Legendre
    # coefficients decay like 1/k): on the runs it was not fitted to, the PCE misses what
    # the L2 projection of the step onto degree <= p misses, by hand from
    # int_a^1 P_k = (P_{k-1}(a) - P_{k+1}(a)) / (2k + 1), E[P_k^2] = 1 / (2k + 1) on U(-1, 1),
    # plus the regression's excess, about terms / size on unseen points
    step = 0.2 * (x[:, 2] > 0.3)
    share = summary["residual_var_other"] * np.var(f(x)) / np.var(step)
    leg = np.polynomial.legendre.legval
    a, p_deg = 0.3, summary["degree"]
    c = [0.2 * (leg(a, np.eye(k + 2)[k - 1]) - leg(a, np.eye(k + 2)[k + 1])) / 2 for k in range(1, p_deg + 1)]
    held = sum(ck**2 / (2 * k + 1) for k, ck in enumerate(c, 1)) / (0.04 * 0.35 * 0.65)
    missed = 1.0 - held  # 0.1203 at degree 4 (0.185 at degree 3)
    assert p_deg == 4
    assert 0.98 * missed <= share <= missed * (1 + 2 * summary["terms"] / summary["size"]), (share, missed)
    assert t.loc["w", "residual"] > 20 * max(t.loc["u", "residual"], t.loc["v", "residual"])
    # changing u or v always changes the output; changing w only when it crosses 0.3
    a, b = x[0::8], x[7::8]
    flips = np.mean((a[:, 2] > 0.3) != (b[:, 2] > 0.3))
    np.testing.assert_allclose(t["changed"], [1.0, 1.0, flips], rtol=0, atol=0)
    # the PCE's analytic S_T of u and v agree with Jansen on its own predictions to MC error
    assert abs(t.loc["u", "ST_pce"] - t.loc["u", "ST_mc_of_pce"]) < 0.02


def test_surrogate_gap_refuses_an_impossible_size_and_a_non_sobol_study():
    study, _ = stub_sobol_study(16, 2, lambda x: x[:, 0])
    with pytest.raises(ValueError, match=r"size: must be in \[2, 96\]"):
        surrogate_gap(study, "y", transform=None, size=500)
    study.definition.sampler = "lhs"
    with pytest.raises(ValueError, match="sobol study"):
        surrogate_gap(study, "y", transform=None)


def test_the_surrogate_commands_split_is_surrogate_gap(tmp_path, capsys):
    import json

    from pericem.studies.cli import main as study_main
    from pericem.studies.study import Study
    from studies_inprocess import record_in_process

    st = Study.create(tmp_path / "s", model="toy_column", sampler="sobol", n=16, seed=4, options={"t_max": 50.0})
    record_in_process(st, range(16 * 24))
    argv = ["surrogate", str(st.path), "--qoi", "t_F", "--log", "--split", "200"]
    assert study_main(argv + ["--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    frame, summary = surrogate_gap(st, "t_F", transform="log", q=[0.5], size=200)
    assert got["terms"] == summary["terms"] and got["runs"] == 384
    np.testing.assert_array_equal([r["residual"] for r in got["by_input"]], frame["residual"])
    assert study_main(argv) == 0
    assert "residual variance / variance of the QoI" in capsys.readouterr().out
    assert study_main(argv[:-1] + ["5000"]) == 2
    assert "--split" in capsys.readouterr().err
    assert study_main(argv + ["--size", "64"]) == 2
    assert "--size: not with --split" in capsys.readouterr().err
