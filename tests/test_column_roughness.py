"""The roughness scan (scenarios/column_roughness.py): its variogram against closed forms
for a smooth and for a jumping response, its refusals, and its runs against the study's
own entry point on the spec's lattice."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import numpy as np
import pytest

from pericem.scenarios import column, column_roughness as cr


@pytest.mark.parametrize("lag", [1, 3, 10])
def test_variogram_of_a_line_grows_with_the_square_of_the_lag(lag):
    x = np.linspace(0.0, 2.0, 41)
    a = -1.7
    dx = x[1] - x[0]
    assert cr.variogram(a * x + 0.3, lag) == pytest.approx(0.5 * a * a * (lag * dx) ** 2, rel=1e-12)
    assert cr.changed_fraction(a * x, lag) == 1.0


@pytest.mark.parametrize("lag", [1, 4, 16])
def test_variogram_of_one_jump_is_flat_per_crossing_pair(lag):
    n, jump = 65, 0.25
    y = np.where(np.arange(n) < 30, 1.0, 1.0 + jump)
    # k of the n - k pairs at lag k straddle the jump
    assert cr.variogram(y, lag) == pytest.approx(0.5 * jump**2 * lag / (n - lag), rel=1e-12)
    assert cr.changed_fraction(y, lag) == pytest.approx(lag / (n - lag), rel=1e-12)


def test_summary_rounds_lags_to_whole_steps_and_skips_unresolvable_ones():
    res = {"x": np.linspace(0, 1, 9), "t_F": np.exp(np.linspace(0, 1, 9)), "t_f": np.exp(np.linspace(0, 2, 9))}
    rows = cr.summary(res, lag_fractions=(1 / 64, 1 / 8, 1 / 4, 2.0))
    assert [r["lag_steps"] for r in rows] == [1, 2]  # 1/64 of 8 steps rounds to 0; 2.0 is past the ends
    assert rows[1]["gamma_log_t_F"] == pytest.approx(0.5 * (2 / 8) ** 2)
    assert rows[1]["gamma_log_t_f"] == pytest.approx(0.5 * (4 / 8) ** 2)


def test_bad_lags_inputs_and_ranges_are_refused_with_the_field_named():
    with pytest.raises(ValueError, match="lag"):
        cr.variogram([1.0, 2.0], 2)
    with pytest.raises(ValueError, match="input.*'E'"):
        cr.input_range("Young")
    with pytest.raises(ValueError, match="points"):
        cr.scan("E", 2)
    with pytest.raises(ValueError, match="upper"):
        cr.scan("E", 5, lower=30.0, upper=30.0)


def test_cli_refuses_an_unknown_input_and_a_bad_spacing(capsys):
    assert cr.main(["Young", "--points", "3"]) == 2
    assert "input" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        cr.main(["E", "--spacing", "1/0"])
    assert e.value.code == 2


def test_scan_on_the_spec_lattice_runs_the_study_model():
    # the scan goes through the horizon series' run_row (subcycled transport, the lattice's
    # coefficient file); on N = 20 its times must be the study entry point's, bit for bit
    res = cr.scan("K_Ic", 3, neighbours=20, spacing=0.5)
    assert res["x"][0] == 2.5 and res["x"][-1] == 3.0
    for x, tf, tF in zip(res["x"], res["t_f"], res["t_F"]):
        q = column.run_qois({"K_Ic": float(x)}, {})
        assert (tf, tF) == (q["t_f"], q["t_F"])


def test_documented_scans_parse_with_the_module_as_it_is_now():
    doc = (Path(__file__).resolve().parents[1] / "docs" / "S4_SURROGATE.md").read_text()
    cmds = re.findall(r"python -m pericem\.scenarios\.column_roughness ([^#\n]+)", doc)
    assert len(cmds) >= 4
    for c in cmds:
        a = cr.build_parser().parse_args(shlex.split(c))
        cr.input_range(a.input)


def test_exact_path_option_reaches_the_breakage_schedule_and_the_default_leaves_it_alone():
    assert column.spec()["problem"]["breakage"] == {}  # the core's default schedule, as every study row ran
    assert column.spec(linear_prediction=False)["problem"]["breakage"] == {"linear_prediction": False}
    with pytest.raises(ValueError, match="linear_prediction"):
        column.spec(linear_prediction="no")
    a = cr.build_parser().parse_args(["K_Ic", "--exact-path"])
    assert a.exact_path
