"""Fracture verification (issue 3, Python side): A4 notched bending and A5 compression.

Everything runs at s = 0.5 or coarser. Targets are the spec's: K_Ic = 2.8 MPa cm^1/2
(A4) and sigma_c = 35 MPa (A5, where the spec itself expects C_c may not be able to
reach it: the test then checks the honest record). The breakage-schedule range tested
is the documented one: initial inflation 1.2 ... 3, stages 2 ... 8, batch ratio
0.9 ... 1.0 (`notched_bending.SCHEDULES`).
"""

from __future__ import annotations

import numpy as np
import pytest

from pericem import coefficients as _coefficients
from pericem.problem import solve_static
from pericem.scenarios import bending, compression, notched_bending

S = 0.5


@pytest.fixture(scope="module")
def a4_calibration():
    # refine = 1 resolves the peak to 1e-5 cm (0.25 %); the command uses refine = 2.
    # Returns the record and the run at the calibrated value.
    return notched_bending.calibration_runs(S, tolerance=5e-3, refine=1)


@pytest.fixture(scope="module")
def a4_calibrated_run(a4_calibration):
    return a4_calibration[1]


def test_a4_calibrated_c_t_meets_k_ic_at_s_05(a4_calibration):
    rec, r = a4_calibration
    assert rec["calibrated"]
    assert rec["target"] == pytest.approx(2.8e-3, rel=1e-12)  # K_Ic in GPa cm^1/2
    assert r["c_t"] == rec["value"] and r["K_I"] == rec["achieved"]
    assert r["peak_resolution"] <= 1.0001e-5
    # the peak is the largest converged reaction of the run
    assert r["peak_force"] == pytest.approx(r["force"].max(), rel=1e-15)
    # the record's residual is its own stopping rule (|residual| <= tolerance): check the
    # value instead on an independent run at the calibrated C_t, from scratch on another
    # load path (no fine window), with K_I from its peak by the SENB relation written out
    # here. 1 %: the calibration tolerance (0.5 %) plus the peak resolution (1e-5 cm,
    # 0.25 % of the peak displacement; the force is flat at the peak, so less in F)
    fresh = notched_bending.run(S, coefficients=dict(r["spec"]["coefficients"]), refine=1)
    assert fresh["c_t"] == rec["value"]
    x = notched_bending.NOTCH_DEPTH / bending.HEIGHT
    f_x = 3 * np.sqrt(x) * (1.99 - x * (1 - x) * (2.15 - 3.93 * x + 2.7 * x**2)) / (2 * (1 + 2 * x) * (1 - x) ** 1.5)
    k_i = fresh["peak_force"] * bending.SPAN * f_x / bending.HEIGHT**1.5
    assert k_i == pytest.approx(2.8e-3, rel=0.01), (k_i, fresh["peak_force"], r["peak_force"])


def test_a4_refinement_passes_resumed_from_the_checkpoint_give_the_curve_of_passes_from_zero():
    # s = 1 keeps it quick; each refinement pass resumes at the bracket's start
    resumed = notched_bending.run(1.0, refine=2)
    from_zero = notched_bending.run(1.0, refine=2, resume=False)
    assert [p["resumed_after_steps"] for p in from_zero["passes"]] == [0] * len(from_zero["passes"])
    assert all(p["resumed_after_steps"] > 0 for p in resumed["passes"][1:]), resumed["passes"]
    assert len(resumed["passes"]) == len(from_zero["passes"]) >= 2
    for key in ("displacement", "force", "broken"):
        assert np.array_equal(resumed[key], from_zero[key]), key
    assert resumed["peak_force"] == from_zero["peak_force"]
    assert resumed["failures"] == from_zero["failures"]
    # the passes cover the same steps, of which the resumed ones took only those after
    # their checkpoints
    assert [p["steps"] for p in resumed["passes"]] == [p["steps"] for p in from_zero["passes"]]


def test_a4_peak_is_insensitive_to_the_breakage_schedule():
    base = None
    for sch in notched_bending.SCHEDULES:
        r = notched_bending.run(1.0, breakage=dict(sch), refine=1)
        if base is None:
            base = r["peak_force"]
        assert abs(r["peak_force"] / base - 1) < 0.02, (sch, r["peak_force"], base)


def test_a4_crack_initiation_is_symmetric(a4_calibrated_run):
    r = a4_calibrated_run
    broken = r["broken"]
    grows = np.flatnonzero(np.diff(np.concatenate([[0], broken])) > 0)
    assert grows.size >= 1, "no breakage before the peak"
    # the first two steps with new breakage. Before the first breakage the response is
    # elastic, hence path independent: each check jumps to the last unbroken state in
    # one step and then follows the run's own steps (the broken counts must match it)
    ks = grows[:2]
    u = r["displacement"]
    start = int(grows[0]) - 1
    assert start >= 0 and broken[start] == 0
    for k in ks:
        state = solve_static(r["spec"], u[start : k + 1])
        assert state.failures[-1] is None
        assert int(state.info["broken"][-1]) == int(broken[k])
        assert notched_bending.crack_asymmetry(state) == 0.0
        assert state.damage.max() > 0.0


def test_a4_run_past_the_peak_ends_by_the_drop_or_a_classified_failure(a4_calibrated_run):
    r = a4_calibrated_run
    assert r["failure"] is None or r["failure"] in notched_bending.FAILURES
    if r["failure"] is None:
        assert r["force"][-1] < 0.3 * r["peak_force"]  # the stop rule ended it after the drop
    else:
        fails = [f for f in r["failures"] if f is not None]
        assert fails == [r["failure"]] and r["failures"][-1] == r["failure"]  # only the last step failed
    assert r["displacement"][-1] >= r["peak_displacement"]


def test_broken_bonds_stay_broken_and_carry_no_force():
    """Counts never decrease; the damage field never decreases at any point (so no bond
    heals); and after splitting, unloading leaves no force and reloading the other way
    (tension) is softer than the intact specimen: broken bonds carry no force in either
    direction."""
    sp = compression.spec(S)
    u = list(np.round(np.arange(1, 31) * 1e-4, 12))  # past splitting (about 1.4e-3 cm)
    full = solve_static(sp, u)
    assert all(f is None for f in full.failures)
    broken = np.asarray(full.info["broken"])
    assert broken[-1] > 100
    assert np.all(np.diff(broken) >= 0)
    previous = np.zeros(full.points.shape[0])
    for k in (9, 14, 19, 24, 29):
        state = solve_static(sp, u[: k + 1])
        assert np.all(state.damage >= previous - 1e-15)
        previous = state.damage
    np.testing.assert_array_equal(previous, full.damage)
    # unload (two states), then pull in tension: a damaged but elastic body, so the
    # secant stiffness is the same at both unloading states and in tension (a broken
    # bond that carried force again, e.g. a lateral bond in compression under tension's
    # Poisson contraction, would bring the tensile stiffness back toward the intact one)
    intact = solve_static(sp, [-1e-4])
    k_intact = -intact.reaction("top")[0, 1] / -1e-4  # stiffness: downward push / downward displacement
    path = solve_static(sp, u + [5e-4, 2.5e-4, -1e-4])
    assert all(f is None for f in path.failures)
    assert np.all(np.asarray(path.info["broken"])[-3:] == broken[-1])  # no breakage on the way back
    top = -path.reaction("top")[:, 1]
    k_a, k_b, k_t = top[-3] / 5e-4, top[-2] / 2.5e-4, top[-1] / -1e-4
    assert abs(k_b / k_a - 1) < 0.01  # unloading is linear through the origin: no force left at zero
    assert abs(k_t / k_b - 1) < 0.01
    assert 0 < k_t < 0.9 * k_intact  # the split specimen is much softer than the intact one


@pytest.fixture(scope="module")
def a5_calibration():
    return compression.calibrate_c_c(S)


def test_a5_c_c_calibration_meets_sigma_c_or_says_why_not(a5_calibration):
    rec = a5_calibration
    sigma_c = 35e-3
    assert rec["target"] == pytest.approx(sigma_c, rel=1e-12)
    if rec["reachable"]:
        assert rec["calibrated"] and abs(rec["residual"]) <= 0.02
    else:
        # the most C_c can reach (no compressive limit) is below sigma_c: not faked
        assert not rec["calibrated"]
        assert rec["peak_cap_without_compressive_limit"] < sigma_c
        assert rec["achieved"] <= rec["peak_cap_without_compressive_limit"] * (1 + 1e-9)
        assert abs(rec["residual"] - (rec["achieved"] / sigma_c - 1)) < 1e-12
        # the value returned gives sigma_c in the specimen that cannot split. Its own
        # residual there is the secant's stopping rule, so check it by runs the secant
        # never made: without splitting the peak is set by the compressive bond limit
        # alone and is proportional to C_c, so 0.8 and 1.25 times the value give 0.8 and
        # 1.25 sigma_c (to the calibration's 0.2 %; measured 1e-5 and 3e-4)
        base = _coefficients.values()
        for f in (0.8, 1.25):
            r = compression.run(S, dict(base, c_c=f * rec["value"]), tension_limit=False)
            assert r["peak_stress"] / (f * sigma_c) == pytest.approx(1.0, abs=2e-3), (f, r["peak_stress"])


def test_a5_splits_before_the_peak_and_ends_in_a_classified_failure():
    r = compression.run(S)
    onset = r["splitting_onset"]
    assert onset is not None and r["half_lateral_broken"] is not None
    assert onset["stress"] < r["half_lateral_broken"]["stress_before"] < r["peak_stress"]
    assert onset["stress"] < 0.5 * r["sigma_c_target"]  # spec A5: splitting far below sigma_c
    # loaded past the peak with no stop rule: the run returns a classified failure, no exception
    past = solve_static(r["spec"], np.round(np.arange(1, 301) * 1e-4, 12))
    fails = [f for f in past.failures if f is not None]
    assert len(fails) == 1 and past.failures[-1] in notched_bending.FAILURES
    assert past.load_factor[-1] < 0.03
    assert compression.barrelling(r) > 0.0  # the free sides bulged outward


@pytest.mark.parametrize("tension_limit", [False, True])
def test_a5_secant_out_of_runs_returns_a_c_c_that_was_run_with_its_own_run(tension_limit):
    # A tolerance no run meets forces the exit by max_runs. The C_c returned must be one
    # of the runs made (the next secant candidate was never run), the nearest to the
    # target, and its peak must be what a fresh run at that C_c gives.
    base = _coefficients.values()
    target = 35e-3
    c, r, hist = compression._secant_c_c(S, base, target, tension_limit, 1e-12, 2)
    assert len(hist) == 2 and all(abs(h["peak_stress"] / target - 1) > 1e-12 for h in hist)
    assert c in [h["c_c"] for h in hist]
    assert abs(r["peak_stress"] / target - 1) == min(abs(h["peak_stress"] / target - 1) for h in hist)
    fresh = compression.run(S, dict(base, c_c=c), tension_limit=tension_limit)
    assert fresh["peak_stress"] == r["peak_stress"]
    with pytest.raises(ValueError):
        compression._secant_c_c(S, base, target, tension_limit, 1e-12, 0)


def test_a4_secant_out_of_runs_returns_a_c_t_that_was_run_with_its_own_run():
    # as for C_c: a tolerance no run meets forces the exit by max_runs; the record's value
    # is the C_t of the run returned with it, the one of the runs made nearest K_Ic
    rec, r = notched_bending.calibration_runs(1.0, tolerance=1e-12, max_runs=2, refine=1)
    assert rec["runs"] == 2 and not rec["calibrated"]
    assert r["c_t"] == rec["value"] and r["K_I"] == rec["achieved"]
    first = rec["K_I_at_continuum_c_t"]
    assert abs(rec["residual"]) <= abs(first / rec["target"] - 1)
    with pytest.raises(ValueError):
        notched_bending.calibration_runs(1.0, max_runs=0)
