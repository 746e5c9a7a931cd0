"""`convergence.estimate` against sequences whose limit and order are known exactly, and
`pericem converge` end to end on A7 (two quick levels)."""

from __future__ import annotations

import json
import math

import pytest

from pericem import coefficients, converge
from pericem.cli import main
from pericem.convergence import SAFETY_FACTOR, estimate, observed_order, relative_changes

COLUMN_SPACINGS = [1 / 2, 1 / 3, 1 / 4, 1 / 5]  # unequal refinement ratios


@pytest.mark.parametrize("p", [0.5, 1.0, 1.7, 2.0, 4.0])
def test_an_exact_power_law_gives_back_its_order_and_limit(p):
    f = [3.0 + 2.0 * s**p for s in COLUMN_SPACINGS]
    e = estimate(COLUMN_SPACINGS, f)
    assert e["method"] == "richardson" and e["asymptotic"] is True
    assert e["observed_order"] == pytest.approx(p, rel=1e-9)
    assert e["previous_order"] == pytest.approx(p, rel=1e-9)
    assert e["extrapolated"] == pytest.approx(3.0, abs=1e-10)
    # the GCI of an exact power law is the safety factor times the finest value's error
    assert e["error_bar"] == pytest.approx(SAFETY_FACTOR * (f[-1] - 3.0), rel=1e-8)


def test_three_levels_fit_an_order_that_four_levels_can_refute():
    three = estimate(COLUMN_SPACINGS[1:], [1.0 + s**2 for s in COLUMN_SPACINGS[1:]])
    assert three["method"] == "richardson, unchecked" and three["asymptotic"] is None
    # a coarse level off the power law: the earlier triple gives another order
    f = [1.0 + s**2 for s in COLUMN_SPACINGS]
    f[0] += 0.2
    four = estimate(COLUMN_SPACINGS, f)
    assert four["observed_order"] == pytest.approx(2.0, rel=1e-9)
    assert four["asymptotic"] is False and four["method"] == "richardson, order unstable"


def test_a_constant_ratio_gives_the_closed_form_order():
    s = [0.4, 0.2, 0.1]
    f = [1.0, 1.3, 1.4]  # e21 / e32 = 3, r = 2: p = log 3 / log 2
    assert observed_order(s, f) == pytest.approx(math.log(3.0) / math.log(2.0), rel=1e-10)


def test_a_decreasing_and_an_increasing_sequence_give_the_same_order():
    up = [1.0 - s**1.3 for s in COLUMN_SPACINGS]
    down = [1.0 + s**1.3 for s in COLUMN_SPACINGS]
    assert estimate(COLUMN_SPACINGS, up)["observed_order"] == pytest.approx(1.3, rel=1e-9)
    assert estimate(COLUMN_SPACINGS, down)["observed_order"] == pytest.approx(1.3, rel=1e-9)


def test_an_oscillating_sequence_gets_no_order_and_its_spread():
    e = estimate([0.5, 1 / 3, 0.25], [1.0, 1.2, 1.1])
    assert e["method"] == "oscillating"
    assert e["observed_order"] is None and e["extrapolated"] is None
    assert e["error_bar"] == pytest.approx(0.2)
    assert e["finest_relative_change"] == pytest.approx(-0.1 / 1.2)


def test_a_change_that_does_not_shrink_fast_enough_has_no_order_in_range():
    # e21 / e32 below the p -> 0 limit log(s1/s2) / log(s2/s3): the change does not shrink
    e = estimate([0.5, 1 / 3, 0.25], [1.0, 1.1, 1.2])
    assert e["method"] == "order out of range" and e["observed_order"] is None
    assert e["error_bar"] == pytest.approx(0.2)


def test_two_levels_give_the_change_only():
    e = estimate([0.5, 0.25], [2.0, 2.5])
    assert e["method"] == "two levels" and e["extrapolated"] is None
    assert e["finest_relative_change"] == pytest.approx(0.25)
    assert e["error_bar"] == pytest.approx(0.5)


def test_a_missing_value_leaves_every_estimate_null():
    e = estimate([0.5, 1 / 3, 0.25], [0.5, None, 0.6])
    assert e["method"] == "missing value"
    assert e["observed_order"] is None and e["extrapolated"] is None and e["error_bar"] is None
    assert relative_changes([0.5, None, 0.6]) == [None, None]


def test_a_settled_value_is_its_own_extrapolation():
    e = estimate([0.5, 1 / 3, 0.25], [1.0, 2.0, 2.0])
    assert e["method"] == "settled" and e["extrapolated"] == 2.0 and e["error_bar"] == 0.0


def test_spacings_must_decrease():
    with pytest.raises(ValueError, match="decrease"):
        estimate([0.25, 0.5, 1 / 3], [1.0, 1.1, 1.15])


def test_a_categorical_qoi_reports_whether_its_last_levels_agree():
    levels = [(20, 0.5), (44, 1 / 3), (80, 0.25)]
    vals = [{"criterion": c} for c in ("no_convergence", "slider_bound", "no_convergence")]
    (rec,) = converge.records("column", "horizon", levels, vals)
    assert rec["method"] == "categorical" and rec["settled"] is False
    assert [x["value"] for x in rec["levels"]] == ["no_convergence", "slider_bound", "no_convergence"]


def test_records_carry_each_levels_horizon_or_the_fixed_one():
    levels = [(20, 0.5), (44, 1 / 3), (80, 0.25)]
    vals = [{"t_f": v} for v in (0.3, 0.31, 0.315)]
    (tuned,) = converge.records("column", "horizon", levels, vals)
    assert [x["horizon"] for x in tuned["levels"]] == [converge.horizon(n, s) for n, s in levels]
    (fixed,) = converge.records("column", "horizon", levels, vals, 0.89)
    assert [x["horizon"] for x in fixed["levels"]] == [0.89, 0.89, 0.89]


def test_levels_parse_fractions_and_refuse_what_no_lattice_has():
    assert converge.parse_levels("20:1/2, 44:1/3") == [(20, 0.5), (44, 1 / 3)]
    for bad, said in (
        ("20:1/2", "at least two"),
        ("20:1/3,20:1/2", "decrease"),
        ("21:1/2,44:1/3", "neighbours"),
        ("20:1/2,44:x", "fraction"),
        ("20-1/2,44:1/3", "N:s"),
        ("20:1/2,44:9", "spacing"),
    ):
        with pytest.raises(ValueError, match="--levels") as e:
            converge.parse_levels(bad)
        assert said in str(e.value)


def test_converge_refuses_bad_input_before_any_level_with_exit_2(tmp_path, capsys):
    for argv in (
        ["converge", "beam"],
        ["converge", "diffusion", "--levels", "20:1/2"],
        ["converge", "column", "--levels", "20:1/2,20:0.3"],  # 0.3 does not divide the column
    ):
        assert main([*argv, "--out", str(tmp_path / "o")]) == 2
        assert "pericem" in capsys.readouterr().err
        assert not (tmp_path / "o").exists()


def test_converge_diffusion_end_to_end(tmp_path, capsys):
    out = tmp_path / "study"
    assert main(["converge", "diffusion", "--sequence", "ratio", "--levels", "20:1/2,20:1/3", "--json",
                 "--out", str(out)]) == 0  # fmt: skip
    recs = json.loads(capsys.readouterr().out)
    (rec,) = recs  # the ratio sequence reports no coefficients (one file for all levels)
    assert rec["scenario"] == "diffusion" and rec["qoi"] == "error" and rec["method"] == "two levels"
    assert [x["neighbours"] for x in rec["levels"]] == [20, 20]
    # the N = 20, s = 1/2 level is the calibration's own run: its error is C_d's residual
    assert rec["levels"][0]["value"] == pytest.approx(coefficients.load(None, 20)["c_d"]["residual"], rel=1e-9)
    assert {p.name for p in out.iterdir()} >= {"convergence.json", "convergence.md", "convergence.png"}
    assert json.loads((out / "convergence.json").read_text())["records"] == recs


def test_the_horizon_sequence_reports_each_levels_coefficients(capsys):
    assert main(["converge", "diffusion", "--levels", "20:1/2,44:1/3", "--json"]) == 0
    recs = {(r["scenario"], r["qoi"]): r for r in json.loads(capsys.readouterr().out)}
    for c in converge.COEFFICIENTS:
        got = [x["value"] for x in recs[("coefficients", c)]["levels"]]
        assert got == [coefficients.values(neighbours=n)[c] for n in (20, 44)]
    assert recs[("diffusion", "error")]["levels"][1]["value"] == pytest.approx(
        coefficients.load(None, 44)["c_d"]["residual"], rel=1e-9
    )


def test_the_columns_options_and_bulk_coefficients_are_checked_before_any_level(tmp_path, capsys):
    for argv in (
        ["converge", "diffusion", "--set", "quadrature=partial_volumes"],  # the column and bending only
        ["converge", "diffusion", "--coefficients", "bulk"],
        ["converge", "column", "--set", "flaw_source=cells"],
        ["converge", "column", "--set", "E=20"],  # a material input, not an option
        ["converge", "column", "--set", "spacing=0.25"],  # the levels' own
        ["converge", "column", "--levels", "20:1/2,136:4/21"],  # no calibration at N = 136
    ):
        assert main([*argv, "--out", str(tmp_path / "o")]) == 2, argv
        assert "pericem" in capsys.readouterr().err
        assert not (tmp_path / "o").exists()
    # with bulk coefficients N = 136 needs no file: the check passes
    converge.check_study("column", "horizon", [(20, 0.5), (136, 4 / 21)], {}, "bulk")


def test_bulk_coefficients_follow_the_horizon_moments():
    """Partial volumes hold the bulk moments within 2.4 % from N = 20 (CONVERGENCE.md),
    so their bulk coefficients sit near the continuum's 9.6 and 6; point quadrature's
    carry its -7 ... +10 % moment errors."""
    for n, s in ((20, 0.5), (44, 1 / 3), (80, 0.25), (136, 4 / 21)):
        c = converge.bulk_coefficients(n, s, "partial_volumes")
        assert c["c_t"] == c["c_c"] == 1.0
        assert abs(c["c_k"] / 9.6 - 1) < 0.025 and abs(c["c_d"] / 6.0 - 1) < 0.01, (n, c)
    assert abs(converge.bulk_coefficients(44, 1 / 3)["c_k"] / 9.6 - 1) > 0.05


def test_converge_column_with_options_and_bulk_coefficients(capsys):
    argv = ["converge", "column", "--levels", "20:1/2,44:1/3", "--coefficients", "bulk",
            "--set", "quadrature=partial_volumes", "--set", "t_max=0.45", "--json"]  # fmt: skip
    assert main(argv) == 0
    recs = {(r["scenario"], r["qoi"]): r for r in json.loads(capsys.readouterr().out)}
    for c in converge.COEFFICIENTS:
        got = [x["value"] for x in recs[("coefficients", c)]["levels"]]
        assert got == [converge.bulk_coefficients(n, s, "partial_volumes")[c] for n, s in ((20, 0.5), (44, 1 / 3))]
    # the N = 20 level is the column run with those coefficients and options
    from pericem.scenarios import column

    direct = column.run(
        quadrature="partial_volumes",
        t_max=0.45,
        subcycle=True,
        coefficients=converge.bulk_coefficients(20, 0.5, "partial_volumes"),
    )
    assert recs[("column", "t_f")]["levels"][0]["value"] == direct.t_f
    assert recs[("column", "t_F")]["method"] == "missing value"  # censored at 0.45 yr


def test_bending_takes_the_quadrature_and_nothing_else(tmp_path, capsys):
    for argv in (
        ["converge", "bending", "--set", "flaw_source=region"],
        ["converge", "bending", "--set", "quadrature=exact"],
        ["converge", "compression", "--coefficients", "bulk"],
    ):
        assert main([*argv, "--out", str(tmp_path / "o")]) == 2, argv
        assert "pericem" in capsys.readouterr().err
    converge.check_study("bending", "horizon", [(20, 0.5), (44, 1 / 3)], {"quadrature": "partial_volumes"}, "bulk")
    from pericem.scenarios import notched_bending

    assert notched_bending.spec(0.5, quadrature="partial_volumes")["body"]["quadrature"] == "partial_volumes"
    assert "quadrature" not in notched_bending.spec(0.5)["body"]
