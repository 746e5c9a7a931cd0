"""Transport verification through the binding: A7 (radial diffusion, C_d calibration),
A8 (reaction-diffusion fronts), water conservation and the stability refusal.

References are independent of the code under test: the Bessel series of
``analytic.radial_diffusion`` (itself checked in tests/test_analytic.py), the erfc front
2 erfcinv(1/2) sqrt(D t), the lattice factor g from the N = 20 neighbour shells by hand,
and the bar's conductance from its bond list.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from pericem import coefficients as _coefficients
from pericem.materials import NOMINAL, pristine_only
from pericem.problem import rectangle
from pericem.scenarios import radial_diffusion as A7, reaction_front as A8
from pericem.transport import body, initial, run_transport, source, spec, stable_dt

S = 0.5


def g_by_hand() -> float:
    """g = mean_J |Xi_J| / (4 h) for N = 20: shells (units of s) 4 at 1/sqrt2, 4 at 1,
    4 at sqrt2, 8 at sqrt(10)/2; h = sqrt(N dV / pi) = sqrt(10/pi) s."""
    total = 4 / math.sqrt(2) + 4 + 4 * math.sqrt(2) + 8 * math.sqrt(10) / 2
    return total / (20 * 4 * math.sqrt(10 / math.pi))


@pytest.fixture(scope="module")
def calibration():
    return A7.calibrate_c_d()


@pytest.fixture(scope="module")
def a7(calibration):
    return A7.run(calibration["value"])


@pytest.fixture(scope="module")
def a8(calibration):
    coeffs = dict(_coefficients.values(), c_d=calibration["value"])
    return A8.run(coefficients=coeffs)


# --- A7 ---------------------------------------------------------------------------------


def test_a7_calibration_record_describes_the_run_at_its_value(calibration, a7):
    # bookkeeping only: the residual is the calibration's own objective at its optimum,
    # so it is no evidence that C_d is right (the next tests check that)
    assert calibration["calibrated"] is True
    assert not calibration["bracket_edge"]
    assert set(A7.TIMES) <= set(a7["times"].tolist())
    compared = np.isin(a7["times"], A7.TIMES)
    assert a7["max_error"][compared].max() == pytest.approx(calibration["residual"], rel=1e-9)
    # the judged set is most of the annulus, not a token few points
    assert a7["judged"].sum() > 0.7 * a7["free"].sum()


#: Times the calibration never saw, between and beyond its own (A7.TIMES).
HELD_OUT_TIMES = (0.75, 1.5, 3.0, 7.0, 20.0)


def test_a7_calibrated_c_d_predicts_the_bessel_series_at_times_it_was_not_fitted_to(calibration):
    assert not set(HELD_OUT_TIMES) & set(A7.TIMES)
    r = A7.run(calibration["value"], problem=A7._Problem(S, 20, HELD_OUT_TIMES))
    assert r["times"].tolist() == list(HELD_OUT_TIMES)
    assert np.all(r["max_error"] < A7.TOLERANCE), r["max_error"]
    # one parameter, no overfit: the unseen times are no worse than the fitted ones
    assert r["max_error"].max() <= 1.1 * calibration["residual"], (r["max_error"], calibration["residual"])


def test_a7_calibrated_c_d_is_the_bulk_lattice_value(calibration):
    # D_eff = C_d g D in the bulk: the calibration should land near C_d = 1/g
    assert calibration["value"] * g_by_hand() == pytest.approx(1.0, abs=0.02)


def test_a7_tolerance_discriminates_a_wrong_c_d(calibration):
    # +-20 % on C_d must fail the 0.02 target (so the check is not vacuous)
    for f in (0.8, 1.2):
        r = A7.run(calibration["value"] * f)
        assert r["max_error"].max() > A7.TOLERANCE, (f, r["max_error"])


def test_a7_steady_state_follows_the_log_profile(a7):
    k = int(np.nonzero(a7["times"] == A7.STEADY_TIME)[0][0])
    r, w = a7["r"][a7["judged"]], a7["w"][k, a7["judged"]]
    log_profile = np.log(r / A7.R_O) / np.log(A7.R_I / A7.R_O)
    assert np.abs(w - log_profile).max() < A7.TOLERANCE
    # the held layers put the effective Dirichlet radii at R_i and R_o within s/5
    assert abs(a7["R_i_effective"] - A7.R_I) < S / 5
    assert abs(a7["R_o_effective"] - A7.R_O) < S / 5


# --- A8 ---------------------------------------------------------------------------------


def test_a8_bar_factor_matches_the_narrow_bar_value():
    # the core's tests measure 0.833 for a bar 1.5 wide from their own bond sums
    assert A8.bar_factor(1.5) == pytest.approx(0.833, abs=0.005)
    assert A8.bar_factor(8.0) == pytest.approx(0.965, abs=0.005)


def test_a8_diffusion_front_follows_the_erfc_law(a8):
    base = a8["cases"]["dD=0"]
    t, x = base["times"], base["diffusion_front"]
    assert np.all(np.isfinite(x))
    assert a8["d_eff"] == pytest.approx(base["c_d"] * g_by_hand() * A8.D, rel=1e-6)
    law = 2 * 0.4769362762044699 * np.sqrt(a8["bar_factor"] * a8["d_eff"] * t)
    assert np.abs(x - law).max() < S / 2, x - law
    bulk = 2 * 0.4769362762044699 * np.sqrt(a8["d_eff"] * t)
    assert np.abs(x - bulk).max() < S, x - bulk
    # the scenario's figures: about 3.6 cm at 10 yr and 11.3 cm at 100 yr (D = 1.4)
    assert abs(x[0] - 3.6) < S and abs(x[-1] - 11.3) < S
    # the front speed measures the bar's diffusivity, free of any boundary offset
    assert a8["d_from_front_speed"] == pytest.approx(a8["d_bar"], rel=0.03)


def test_a8_reaction_front_stays_on_the_diffusion_front(a8):
    for name, case in a8["cases"].items():
        both = np.isfinite(case["reaction_front"]) & np.isfinite(case["diffusion_front"])
        assert both.sum() >= 5, name
        gap = np.abs(case["reaction_front"] - case["diffusion_front"])[both]
        assert gap.max() < S, (name, gap)


def test_a8_degradation_speeds_up_the_front(a8):
    slow = a8["cases"]["dD=0"]["diffusion_front"]
    fast = a8["cases"][f"dD={A8.DD_NOMINAL:g}"]["diffusion_front"]
    ok = np.isfinite(fast)
    assert ok.sum() >= 5
    assert np.all(fast[ok] > slow[ok] + 2 * S)


# --- conservation, stability through the binding ----------------------------------------


def _small(**kw) -> dict:
    shape = rectangle(0.0, 0.0, 6.0, 3.0)
    return spec(
        body(shape, S),
        dt=kw.pop("dt", 1.0),
        times=kw.pop("times", (0.5, 1.0, 2.0)),
        material=kw.pop("material", pristine_only(NOMINAL)),
        coefficients=dict(_coefficients.values(), c_d=5.7),
        **kw,
    )


def test_closed_body_conserves_water():
    # half the body wet, no source: water spreads, reacts, and D(c) changes with c
    sp = _small(
        initial=[initial(rectangle(0.0, 0.0, 3.0, 3.0), 1.0)],
        reaction=True,
        material=pristine_only(NOMINAL).with_(dD=15.3),
        policy="subcycle",
        dt=0.05,
    )
    r = run_transport(sp)
    assert np.abs(r.total_water - r.total_water0).max() <= 1e-12 * r.total_water0
    assert np.all(r.inflow == 0.0)
    w0 = np.where(r.points[:, 0] <= 3.0 + 1e-9, 1.0, 0.0)
    assert np.abs(r.w[-1] - w0).max() > 0.2  # the state did move
    assert r.c[-1].min() < 0.5  # and reacted


def test_change_of_water_equals_inflow_with_a_source():
    sp = _small(
        sources=[source(rectangle(-1.0, -1.0, S / 2, 4.0), 1.0)],
        reaction=True,
        material=NOMINAL.with_(dK=0.0),
        policy="subcycle",
        dt=0.05,
    )
    r = run_transport(sp)
    change = r.total_water - r.total_water0
    assert np.all(r.inflow > 0.0)
    assert np.abs(change - r.inflow).max() <= 1e-12 * r.inflow.max()


def test_unstable_dt_is_refused_and_subcycling_equals_small_steps():
    sp = _small(sources=[source(rectangle(-1.0, -1.0, S / 2, 4.0), 1.0)])
    bound = stable_dt(sp)
    with pytest.raises(ValueError, match="dt") as e:
        run_transport(dict(sp, dt=1.5 * bound))
    msg = str(e.value)
    named = [float(m) for m in re.findall(r"\d+\.\d+e[-+]?\d+", msg)]
    assert any(abs(v / bound - 1) < 1e-5 for v in named), msg
    # the same dt with subcycling runs 2 substeps per step, exactly like the small step
    big = run_transport(dict(sp, dt=1.5 * bound, policy="subcycle", times=[1.0]))
    assert big.substeps[0] == 2
    small = run_transport(dict(sp, dt=1.0 / (2 * big.steps[0]), times=[1.0]))
    assert small.steps[0] == 2 * big.steps[0]
    assert np.abs(big.w - small.w).max() < 1e-13


def test_a_step_made_unstable_by_degradation_is_refused():
    # dD > 0: the bound shrinks as c falls; a dt stable for the pristine body must be
    # refused during the run, never taken
    sp = _small(
        sources=[source(rectangle(-1.0, -1.0, S / 2, 4.0), 1.0)],
        reaction=True,
        material=NOMINAL.with_(dK=0.0),
        times=(5.0,),
    )
    sp["dt"] = stable_dt(sp)
    with pytest.raises(ValueError, match="dt"):
        run_transport(sp)


def test_unknown_spec_fields_are_refused():
    sp = _small()
    sp["sourcez"] = []
    with pytest.raises(ValueError, match="sourcez"):
        run_transport(sp)
