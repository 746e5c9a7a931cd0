"""Power-law fits of a QoI against one input (power_law.py), against exact laws."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pericem.studies.cli import main as study_main
from pericem.studies.power_law import power_law_fit, study_power_law
from pericem.studies.study import Study
from studies_inprocess import record_in_process


def test_an_exact_power_law_is_recovered_exactly():
    x = np.geomspace(0.1, 10, 50)
    r = power_law_fit(x, 3.0 * x**-0.7)
    assert math.isclose(r["exponent"], -0.7, abs_tol=1e-12) and math.isclose(r["prefactor"], 3.0, rel_tol=1e-12)
    assert math.isclose(r["r2"], 1.0) and r["log_residual_sd"] < 1e-12


def test_the_exponent_interval_covers_the_truth_under_multiplicative_noise():
    rng = np.random.default_rng(2)
    hits = 0
    for _ in range(100):
        x = rng.uniform(0.1, 5, 200)
        y = 2.0 * x**-1.3 * np.exp(rng.normal(0, 0.3, x.size))
        r = power_law_fit(x, y, num_resamples=200, seed=int(rng.integers(1, 1 << 30)))
        hits += r["exponent_lo"] <= -1.3 <= r["exponent_hi"]
    assert hits >= 88  # nominal 95; a binomial(100, 0.95) is >= 88 with probability > 0.999


def test_bad_values_are_refused():
    with pytest.raises(ValueError, match="positive"):
        power_law_fit(np.array([1.0, 2.0, 0.0]), np.array([1.0, 2.0, 3.0]))


def test_the_toy_columns_first_breakage_is_inverse_in_D(tmp_path, capsys):
    # toy: t_f = 0.1 / D (K_Ic / 2.75)^2 (30 / E)^0.5, the other inputs independent of D,
    # so log t_f against log D has slope exactly -1 in expectation
    st = Study.create(tmp_path / "s", model="toy_column", sampler="lhs", n=400, seed=5, options={"t_max": 50.0})
    record_in_process(st, range(400))
    r = study_power_law(st, "t_f", "D")
    assert r["exponent_lo"] <= -1.0 <= r["exponent_hi"] and abs(r["exponent"] + 1) < 0.02
    assert r["censored_excluded"] == 0 and r["r2"] > 0.95
    assert study_main(["fit", str(st.path), "--qoi", "t_f", "--input", "D", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["exponent"] == r["exponent"]
    assert study_main(["fit", str(st.path), "--qoi", "nope", "--input", "D"]) == 2
    assert study_main(["fit", str(st.path), "--qoi", "t_f", "--input", "nope"]) == 2
    capsys.readouterr()
