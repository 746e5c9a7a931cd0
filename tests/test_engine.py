"""Engine foundation (issue: lattice, bonds, mechanics, penalties) against independent
references: the spec's horizon table, the lattice's exact homogeneous tensor, beam
theory, the elastic shrinkage solution, mirror symmetry and penalty insensitivity."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
from pathlib import Path

import meshio
import pytest

from pericem import _core
from pericem.calibrate import calibrate_c_k
from pericem.scenarios import bending, horizon_table, shrinkage_cylinder, tension

ROOT = Path(__file__).resolve().parents[1]


def test_a1_horizon_table_matches_the_spec_table():
    recs = horizon_table.records(horizon_table.run())
    assert all(r.passed for r in recs), [r for r in recs if not r.passed]


def test_a2_interior_moduli_match_the_lattice_tensor_within_1_percent():
    res = tension.run()
    lat = res["lattice"]
    assert abs(res["E_interior"] / lat["E_axis"] - 1) < 0.01
    assert abs(res["nu_interior"] / lat["nu_axis"] - 1) < 0.01
    # the N = 20 lattice is not isotropic (SCENARIOS.md A2): 2.86 instead of 3
    assert abs(lat["ratio"] - 2.86) < 0.01


def test_a3_calibrated_c_k_meets_timoshenko_within_1_percent_on_other_lattices():
    rec = calibrate_c_k(0.5)
    # the record's residual is its check run at the rescaled C_k: the elastic slope is
    # linear in C_k except for the supports' penalty (which does not scale), so it can
    # only show that linearity (measured 2e-7), not the fit to Timoshenko
    assert abs(rec["residual"]) < 1e-5
    # independent runs with the calibrated value on the other lattices (s = 1 and 0.25),
    # with the other coefficients changed (they must not enter the elastic slope): within
    # 1 %, the resolution spread of the slope (next test; measured 0.2 % at both)
    for s in (1.0, 0.25):
        r = bending.run(s, coefficients={"c_k": rec["value"], "c_t": 1.0, "c_c": 1.0, "c_d": 6.0})
        assert abs(r["slope"] / r["slope_timoshenko"] - 1) < 0.01, (s, r["slope"], r["slope_timoshenko"])
    # the published bending-only choice would give a different C_k (shear term ~8 %)
    assert rec["c_k_if_bending_only_with_E"] != pytest.approx(rec["value"], rel=1e-3)


def test_a3_slope_is_converged_in_resolution_with_rotation_free_supports():
    slopes = {s: bending.run(s)["slope"] for s in (1.0, 0.5, 0.25)}
    spread = (max(slopes.values()) - min(slopes.values())) / slopes[0.25]
    assert spread < 0.01, slopes


def test_a3_clamping_roller_regions_stiffen_the_beam():
    # holding u_y on a whole half-disk restrains rotation: stiffer than a simple support
    assert bending.run(0.5, support_kind="clamping_rollers")["slope"] > 1.1 * bending.run(0.5)["slope"]


def test_a3_bending_solution_is_mirror_symmetric():
    assert bending.mirror_asymmetry(bending.run(0.5)) < 1e-8


def test_results_change_less_than_1_percent_for_penalty_1e2_to_1e4():
    lo = bending.run(0.5, penalty_beta=1e2)["slope"]
    hi = bending.run(0.5, penalty_beta=1e4)["slope"]
    assert abs(lo / hi - 1) < 0.01
    tlo, thi = tension.run(penalty_beta=1e2), tension.run(penalty_beta=1e4)
    assert abs(tlo["E_interior"] / thi["E_interior"] - 1) < 0.01
    assert abs(tlo["nu_interior"] / thi["nu_interior"] - 1) < 0.01


def test_a6_shrinkage_profile_matches_elastic_solution():
    res = shrinkage_cylinder.run()
    assert res["max_rel_error"] < 0.05


def test_core_errors_arrive_as_python_exceptions():
    with pytest.raises(RuntimeError, match="panicked"):
        _core._panic_for_test()
    bad = {"shape": {"kind": "rectangle", "min": [0, 0], "max": [1, 1]}, "spacing": -0.5}
    with pytest.raises(ValueError, match="spacing"):
        _core.build_body(json.dumps(bad))
    with pytest.raises(ValueError, match="neighbours"):
        _core.build_body(json.dumps(dict(bad, spacing=0.5, neighbours=21)))


def test_two_simulations_in_threads_do_not_interact():
    ref = {s: bending.run(s)["slope"] for s in (1.0, 0.5)}
    got = {}

    def work(s):
        got[s] = bending.run(s)["slope"]

    ts = [threading.Thread(target=work, args=(s,)) for s in (1.0, 0.5)]
    [t.start() for t in ts]
    [t.join() for t in ts]
    assert got == ref


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "pericem.cli", *args], capture_output=True, text=True, cwd=cwd)


@pytest.mark.parametrize(
    "body,field",
    [
        ('scenario = "bending"\nbogus = 1\n', "bogus"),
        ('scenario = "bending"\n[lattice]\nspacing = "half"\n', "lattice.spacing"),
        ('scenario = "bending"\n[lattice]\nspacing = -0.5\n', "lattice.spacing"),
        ('scenario = "bending"\n[lattice]\nneighbours = 21\n', "lattice.neighbours"),
        ('scenario = "bending"\n[material]\nE = 1e6\n', "material.E"),
        ('scenario = "nope"\n', "scenario"),
    ],
)
def test_bad_deck_is_rejected_with_field_exit_2_and_no_output(tmp_path, body, field):
    deck = tmp_path / "deck.toml"
    out = tmp_path / "out"
    deck.write_text(body + f'\n[output]\ndirectory = "{out}"\n' if "[output]" not in body else body)
    r = _cli("run", str(deck), cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert field in r.stderr
    assert not out.exists()


def test_good_deck_writes_a_vtu_readable_by_meshio(tmp_path):
    deck = tmp_path / "deck.toml"
    out = tmp_path / "out"
    deck.write_text(f'scenario = "bending"\n[lattice]\nspacing = 1.0\n[output]\ndirectory = "{out}"\n')
    r = _cli("run", str(deck), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    m = meshio.read(out / "state.vtu")
    assert m.points.shape[1] == 3 and "u" in m.point_data and "damage" in m.point_data
    s = json.loads((out / "summary.json").read_text())
    assert s["slope"] > 0


def test_verify_json_lists_records(tmp_path):
    r = _cli("verify", "A1", "--json", cwd=tmp_path)
    assert r.returncode == 0
    recs = json.loads(r.stdout)
    assert {"case", "quantity", "value", "reference", "tolerance", "passed"} <= set(recs[0])


def test_envelope_factorization_and_solve_agree_with_faers_on_the_column_tangent():
    """pericem's envelope factorization (linalg/envelope.rs, the column's backend)
    against faer's supernodal one on the same assembled column tangent: the solutions
    differ by rounding only. The tangent carries stiff penalties (condition number
    ~1e8), hence the 1e-9 bound. The envelope of the band ordering stores fewer entries
    than faer's factor (that is why it is chosen)."""
    from pericem.scenarios import column

    d = _core.linear_kernel_timings(json.dumps(column.spec()["problem"]), 1.0, 2)
    assert d["unknowns"] == 1639 and d["backend"] == "envelope"
    assert 0.0 < d["solution_difference"] < 1e-9
    assert 0 < d["envelope_nnz"] < d["faer_nnz"]
    keys = [f"{p}_{k}_s" for p in ("factorization", "solve") for k in ("envelope", "faer")]
    assert all(len(d[k]) == 2 for k in keys)
