"""The attacked column (SCENARIOS.md C): failure-time detection and its responses to
load, diffusivity and water, determinism, and the factorization-reuse shortcut."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pericem.coupled import run_coupled
from pericem.materials import NOMINAL
from pericem.scenarios import column

CLASSIFIED = {"no_convergence", "not_positive_definite", "non_finite", "slider_runaway"}


@pytest.fixture(scope="module")
def nominal():
    return column.run()


def test_nominal_column_breaks_before_it_fails_under_force_control(nominal):
    assert nominal.preload_broken == 0  # preload alone breaks no bond
    assert not nominal.censored
    assert nominal.criterion in CLASSIFIED
    assert 0.0 < nominal.t_f < nominal.t_F < column.DEFAULTS["t_max"]


def test_nominal_failure_is_a_structural_mode_not_a_local_mechanism(nominal):
    # the soft mode of the last Newton matrix spreads over the cracked section, far more
    # points than one family (21 at 20 neighbours, the local-mechanism limit)
    mode = nominal.failure_mode
    assert mode is not None and mode["converged"]
    assert mode["participation"] > 5 * 21, mode["participation"]
    assert mode["slider_share"] < 0.5


def test_t_f_and_t_F_do_not_depend_on_the_breakage_schedule():
    rows = column.schedule_sensitivity()
    assert len(rows) == 6
    t_f = {r["t_f"] for r in rows}
    assert len(t_f) == 1, rows  # the first break comes from a full solve in every schedule
    t_F = [r["t_F"] for r in rows]
    assert all(r["criterion"] in CLASSIFIED for r in rows)
    assert max(t_F) / min(t_F) - 1 < 0.02, rows
    assert all(r["mode_points"] > 5 * 21 for r in rows), rows


def test_raising_the_load_shortens_t_F(nominal):
    heavier = column.run(load_scale=1.5)
    assert heavier.t_F < nominal.t_F


def test_raising_D_shortens_t_f(nominal):
    slow = column.run(NOMINAL.with_(D=0.7))
    assert slow.t_f > nominal.t_f


def test_without_water_the_column_is_censored_at_t_max():
    r = column.run(water_source=False, t_max=1.0)
    assert r.censored and r.t_F is None and r.t_f is None and r.criterion is None
    q = column.run_qois({}, {"water_source": False, "t_max": 1.0})
    assert q["censored"] and math.isnan(q["t_F"]) and q["criterion"] == "censored"


def test_repeated_runs_give_bit_identical_qois(nominal):
    again = column.run()
    assert (again.t_f, again.t_F, again.criterion) == (nominal.t_f, nominal.t_F, nominal.criterion)
    assert again.stats["bonds_broken"] == nominal.stats["bonds_broken"]


def test_factorization_reuse_does_not_change_the_qois(nominal):
    sp = column.spec()
    sp["problem"]["solver"] = {"reuse_factorization": False}
    direct = run_coupled(sp)
    assert (direct.t_f, direct.t_F, direct.criterion) == (nominal.t_f, nominal.t_F, nominal.criterion)
    assert direct.stats["factorizations"] > nominal.stats["factorizations"]


def test_newton_shortcuts_do_not_change_the_qois(nominal):
    # the stagnation test (no convergence once the residual has fallen by less than 2
    # over 8 iterations) only cuts Newton solves that max_iterations would also fail;
    # the PCG pace test only gives up early on a step that is refactorized anyway, and
    # the PCG tolerance is loosened only to 1e-3 of the convergence target: without
    # them the run spends more iterations and reaches the same QoIs and mode
    sp = column.spec()
    sp["problem"]["solver"] = {"stagnation_window": 0, "pcg_pace_slack": 0.0, "pcg_target_fraction": 0.0}
    full = run_coupled(sp)
    assert (full.t_f, full.t_F, full.criterion) == (nominal.t_f, nominal.t_F, nominal.criterion)
    assert full.stats["bonds_broken"] == nominal.stats["bonds_broken"]
    assert full.failure_mode["participation"] > 5 * 21
    assert full.stats["newton_iterations"] > nominal.stats["newton_iterations"] + 30


def test_the_speculative_trial_tangent_gives_the_same_bits():
    # assembling the tangent at the line search's trial state (when it is unlikely to
    # converge) only saves evaluating that state again: every field, count and the
    # failure mode are the same bits as with it off; only the evaluation counts move
    runs = []
    for ratio in (0.0, 1e5, 1.0):
        sp = column.spec(snapshot_times=(0.45, 0.5), record_cycles=True)
        sp["problem"]["solver"] = {"speculative_tangent_ratio": ratio}
        runs.append(run_coupled(sp))
    off = runs[0]
    for on in runs[1:]:
        assert (on.t_f, on.t_F, on.criterion) == (off.t_f, off.t_F, off.criterion)
        assert on.failure_mode.keys() == off.failure_mode.keys()
        for k, v in off.failure_mode.items():
            assert np.array_equal(np.asarray(on.failure_mode[k]), np.asarray(v)), k
        assert json.dumps(on.cycles, default=str) == json.dumps(off.cycles, default=str)
        assert len(on.snapshots) == len(off.snapshots) > 2
        for a, b in zip(on.snapshots, off.snapshots):
            for k in ("u", "w", "c", "intact"):
                assert np.array_equal(np.asarray(a[k]), np.asarray(b[k]))
        work = {"evaluations", "hessian_evaluations"}
        assert {k: v for k, v in on.stats.items() if k not in work and not k.endswith("_s")} == {
            k: v for k, v in off.stats.items() if k not in work and not k.endswith("_s")
        }
        assert on.stats["evaluations"] < off.stats["evaluations"]
        assert on.stats["hessian_evaluations"] > off.stats["hessian_evaluations"]


@pytest.mark.parametrize(
    "option,value,message",
    [
        ("stagnation_window", 40, r"solver\.stagnation_window: must be in \[0, 32\]"),
        ("weak_point_bonds", 9, r"solver\.weak_point_bonds: must be in \[0, 8\]"),
        ("stagnation_ratio", 1.0, r"solver\.stagnation_ratio: must be in \(0, 1\)"),
        ("pcg_pace_slack", -1.0, r"solver\.pcg_pace_slack: must be >= 0"),
        ("pcg_target_fraction", 0.5, r"solver\.pcg_target_fraction: must be in \[0, 0\.1\]"),
        ("speculative_tangent_ratio", -1.0, r"solver\.speculative_tangent_ratio: must be >= 0 and finite"),
    ],
)
def test_a_bad_solver_option_names_the_field_and_its_range(option, value, message):
    sp = column.spec()
    sp["problem"]["solver"] = {option: value}
    with pytest.raises(ValueError, match=message):
        run_coupled(sp)


def test_skipped_solves_are_exact():
    # with no reaction before wetting, skipping cannot change the state: a run that is
    # forced to solve each cycle (a tiny load ramp) gives the same first breakage time
    r = column.run(t_max=0.5)
    assert r.stats["skipped_solves"] > 0
    sp = column.spec(t_max=0.5)
    sp["run"]["load_start"] = 1.0
    sp["run"]["load_increment"] = 1e-15  # forces a solve every cycle, negligible load change
    # the slider force is not scaled by the load factor, so this only defeats the skip
    forced = run_coupled(sp)
    assert forced.stats["skipped_solves"] == 0
    assert forced.t_f == r.t_f


def test_bad_column_option_is_rejected():
    with pytest.raises(ValueError, match="flaw_radius"):
        column.spec(flaw_radius=-1.0)
    with pytest.raises(ValueError, match="unknown"):
        column.spec(bogus=1)


def test_cli_run_column_prints_json_qois_and_rejects_bad_sets(tmp_path):
    import json
    import subprocess
    import sys

    r = subprocess.run(
        [sys.executable, "-m", "pericem.cli", "run", "column", "--json", "--set", "t_max=0.2"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert {"t_f", "t_F", "criterion", "censored", "wall_s", "cycles", "newton_iterations"} <= set(out)
    assert out["censored"] is True  # nothing can fail within 0.2 yr
    assert out["failure_mode"] is None  # no failure, no mode
    for bad, field in (("D=-1", "D"), ("bogus=1", "bogus"), ("spacing=abc", "spacing")):
        r = subprocess.run(
            [sys.executable, "-m", "pericem.cli", "run", "column", "--set", bad],
            capture_output=True,
            text=True,
            cwd=tmp_path,
        )
        assert r.returncode == 2 and field in r.stderr


# Sample 43 of the S2 design (Sobol', seed 1): a tough paste whose cracking leaves
# linkages of points hanging by two bonds each. Without the weak-point hold, Newton
# swings them through line-search cut-backs, and t_F depends on the tolerance
# (0.367 yr at rtol 1e-8 against 0.337 yr at 1e-9; docs/STUDIES.md).
SAMPLE_43 = {
    "E": 29.809850071556866,
    "dE": -18.70397201180458,
    "K_Ic": 2.8863545921631157,
    "dK_Ic": -0.7304270148277283,
    "sigma_c": 38.69779256731272,
    "dsigma_c": -8.154504056088626,
    "D": 3.5163349907752126,
    "dD": 18.88788024727255,
    "K": 30.830627630464733,
    "dK": 31.0178775601089,
    "d_alpha": 0.0021044024731963875,
}


def _run_with(material, **solver):
    sp = column.spec(material)
    sp["problem"]["solver"] = solver
    return run_coupled(sp)


def test_holding_weakly_bonded_points_makes_t_F_independent_of_the_tolerance():
    m = NOMINAL.with_(**SAMPLE_43)
    held = {rtol: _run_with(m, rtol=rtol) for rtol in (1e-7, 1e-8, 1e-9)}
    assert len({r.t_F for r in held.values()}) == 1
    assert all(r.stats["weak_holds"] > 0 for r in held.values())
    # t_f (the first break) never depended on it
    assert len({r.t_f for r in held.values()}) == 1
    # the same input without the hold: the tolerance moves t_F, at twice the Newton work
    free = {rtol: _run_with(m, rtol=rtol, weak_point_bonds=0) for rtol in (1e-8, 1e-9)}
    assert free[1e-8].t_F != free[1e-9].t_F
    assert free[1e-8].stats["weak_holds"] == 0
    assert free[1e-8].stats["newton_iterations"] > 1.5 * held[1e-8].stats["newton_iterations"]


def test_the_per_cycle_work_adds_up_to_the_run_totals():
    # a run stopped before failure records every cycle: its per-cycle breakage rounds,
    # solves and Newton iterations add up to the run's totals (plus the preload solve,
    # which is the whole of a run limited to 0 cycles), a skipped solve records no work,
    # and a cycle whose bonds broke did at least one round
    sp = column.spec()
    sp["run"]["max_cycles"] = 0
    pre = run_coupled(sp).stats
    assert pre["cycles"] == 0 and pre["newton_iterations"] > 0
    r = column.run(t_max=0.46, record_cycles=True)
    assert r.censored and r.stats["bonds_broken"] > 0
    c = {
        k: np.asarray(v, dtype=np.int64)
        for k, v in r.cycles.items()
        if k in ("rounds", "predictions", "solves", "newton_iterations", "broken")
    }
    assert len(c["rounds"]) == r.stats["cycles"]
    assert c["rounds"].sum() == r.stats["breakage_rounds"]
    assert c["solves"].sum() + pre["solves"] == r.stats["solves"]
    assert c["newton_iterations"].sum() + pre["newton_iterations"] == r.stats["newton_iterations"]
    assert np.all(c["predictions"] <= c["rounds"])
    idle = (c["solves"] == 0) & (c["predictions"] == 0)
    assert idle.sum() == r.stats["skipped_solves"]
    grew = np.diff(np.concatenate([[0], c["broken"]])) > 0
    assert np.all(c["rounds"][grew] > 0)


def test_an_unstable_transport_step_is_refused_in_the_specs_terms():
    """The user sets transport.dt; the refused step is its half. The message names the
    field the user set, the bound, the time, and both ways out."""
    with pytest.raises(
        ValueError,
        match=r"transport\.dt: 0\.05 yr gives transport half steps of "
        r"0\.025 yr, above the stable explicit step .* at t = .*"
        r"transport\.subcycle = true",
    ):
        column.run(dt=0.05, t_max=2.0)


def test_subcycling_is_exact_below_the_bound_and_converges_above_it():
    a, b = column.run(t_max=0.6), column.run(t_max=0.6, subcycle=True)
    assert (a.t_f, a.t_F, a.criterion) == (b.t_f, b.t_F, b.criterion)
    counts = lambda r: {k: v for k, v in r.stats.items() if not k.endswith("_s")}  # noqa: E731
    assert counts(a) == counts(b)
    # above the bound (dt = 0.05 and 0.025; the plain run refuses both, the bound falls
    # to 0.016 by t = 0.5) the subcycled run completes and converges to the fine-step run
    # `a` (dt = 0.001): t_f within one step, t_F within three, its error falling at about
    # first order as dt halves (measured 0.125 -> 0.050)
    coarse, finer = (column.run(dt=dt, t_max=2.0, subcycle=True) for dt in (0.05, 0.025))
    assert abs(coarse.t_f - a.t_f) <= 0.05 and abs(finer.t_f - a.t_f) <= 0.025
    err_coarse, err_finer = abs(coarse.t_F - a.t_F), abs(finer.t_F - a.t_F)
    assert err_coarse <= 3 * 0.05 and err_finer <= 3 * 0.025, (coarse.t_F, finer.t_F, a.t_F)
    assert err_finer < 0.6 * err_coarse, (coarse.t_F, finer.t_F, a.t_F)


def test_cli_reports_an_unstable_step_once_and_writes_nothing(tmp_path):
    import contextlib
    import io

    from pericem import cli

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        rc = cli.main(["run", "column", "--set", "dt=0.05", "--set", "t_max=2", "--out", str(tmp_path / "out")])
    assert rc == 2
    line = err.getvalue().strip()
    assert line.startswith("pericem: invalid input: transport.dt: 0.05 yr") and line.count("invalid input") == 1
    assert not (tmp_path / "out").exists() and list(tmp_path.iterdir()) == []


def test_the_spec_flaw_holds_three_points_on_its_circle_at_s_half():
    # DECISIONS.md "The column's discrete flaw": on the spec's lattice the flaw circle
    # (radius 0.5 about (4, 12)) passes through three lattice points, which the core's
    # region test includes, so the discrete flaw is 6 points (0.75 cm^2), 1.9x the
    # half-disk; the held set is the core's own (a transport run on the column's body)
    from pericem.problem import disk
    from pericem.transport import body, run_transport, source, spec as transport_spec

    sp = column.spec()
    b = sp["problem"]["body"]
    tr = run_transport(
        transport_spec(
            body(b["shape"], b["spacing"], b["neighbours"]),
            dt=1e-3,
            times=(0.0,),
            sources=[source(disk(4.0, 12.0, 0.5), 1.0)],
        )
    )
    held = {tuple(np.round(q, 9)) for q in tr.points[np.asarray(tr.held, bool)]}
    assert held == {(4.0, 12.0), (3.75, 11.75), (3.75, 12.25), (3.5, 12.0), (4.0, 11.5), (4.0, 12.5)}
    area = len(held) * 0.5**2 / 2
    assert area == 0.75 and area / (np.pi * 0.5**2 / 2) > 1.9


def _core_held_points(region: dict, spacing: float) -> set:
    """The points the core itself holds for a source region on the column's body."""
    from pericem.transport import body, run_transport, source, spec as transport_spec

    tr = run_transport(
        transport_spec(
            body(column.rectangle(0, 0, 4, 24), spacing, 20),
            dt=1e-3 * spacing**2 / 0.25,
            times=(0.0,),
            sources=[source(region, 1.0)],
        )
    )
    return {tuple(np.round(q, 9)) for q in tr.points[np.asarray(tr.held, bool)]}


@pytest.mark.parametrize("spacing", [0.5, 0.25, 0.125])
def test_area_selected_flaw_is_the_closest_whole_shell_set_to_the_half_disk(spacing):
    # flaw_selection = "area": the core's held set (its own region test) must be
    # mirror-symmetric about y = 12, its volume within half the next shell of the
    # nominal half-disk, and no other whole-shell disk may come closer (brute force
    # over the point distances, independent of the shell code)
    geo = column.flaw_geometry(spacing=spacing, flaw_selection="area")
    held = _core_held_points(column.flaw_region(spacing, 0.5, "area"), spacing)
    assert len(held) == geo["points"]
    assert held == {(x, round(24.0 - y, 9)) for x, y in held}
    dv = spacing**2 / 2
    nominal = np.pi * 0.5**2 / 2
    assert geo["area"] == len(held) * dv and geo["nominal_area"] == nominal
    X = np.array(sorted(_core_held_points(column.disk(4.0, 12.0, 3.0), spacing)))
    d = np.hypot(X[:, 0] - 4.0, X[:, 1] - 12.0)
    candidates = [int((d <= r + 1e-9).sum()) * dv for r in np.unique(np.round(d, 9))]
    assert abs(geo["area"] - nominal) == min(abs(a - nominal) for a in candidates)
    # no held point on the circle the region test uses
    assert np.min(np.abs(d - geo["radius"])) > 0.05 * spacing


def test_area_selected_flaw_at_the_spec_lattice_drops_the_three_points_on_the_circle():
    geo = column.flaw_geometry(flaw_selection="area")
    spec_geo = column.flaw_geometry()
    assert (spec_geo["points"], spec_geo["area"]) == (6, 0.75)
    assert (geo["points"], geo["area"]) == (3, 0.375)  # 1 + 2 shells: 0.95 of the half-disk
    assert 0.3536 < geo["radius"] < 0.5


def test_flaw_selection_is_validated_and_the_default_is_the_spec_rule():
    assert column.spec()["problem"]["non_mechanical"] == [column.disk(4.0, 12.0, 0.5)]
    with pytest.raises(ValueError, match="flaw_selection: 'nearest' not allowed; allowed: radius, area"):
        column.spec(flaw_selection="nearest")
    from pericem.deck import COLUMN_FIELDS, DeckError

    with pytest.raises(DeckError, match="flaw_selection"):
        COLUMN_FIELDS["flaw_selection"].check("column.flaw_selection", "nearest")
