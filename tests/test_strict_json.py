"""Every JSON the command line prints is standard JSON: a strict parser (one that refuses
NaN and the infinities) reads each command's ``--json`` output, and a missing number is
null (`pericem.json_output.strict_json`)."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pericem import cli
from pericem.json_output import strict_json, to_strict
from pericem.studies import Study

sys.path.insert(0, str(Path(__file__).resolve().parent / "studies"))
from studies_inprocess import record_in_process  # noqa: E402


def strict_loads(text: str):
    """json.loads that refuses NaN, Infinity and -Infinity (RFC 8259 JSON only)."""

    def refuse(name: str):
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=refuse)


def test_non_finite_numbers_become_null_and_numpy_values_plain_ones():
    obj = {
        "nan": math.nan,
        "inf": -math.inf,
        "f32": np.float32(0.5),
        "i": np.int64(3),
        "b": np.bool_(True),
        "arr": np.array([1.0, np.nan]),
        "t": (1, 2),
        "na": pd.NA,
        "nested": [{"x": np.float64("inf")}],
        7: "int key",
    }
    out = strict_loads(strict_json(obj))
    assert out == {
        "nan": None,
        "inf": None,
        "f32": 0.5,
        "i": 3,
        "b": True,
        "arr": [1.0, None],
        "t": [1, 2],
        "na": None,
        "nested": [{"x": None}],
        "7": "int key",
    }


def test_finite_floats_keep_every_bit():
    x = [0.1, 1 / 3, 5e-324, 1.7976931348623157e308, -0.0]
    back = strict_loads(strict_json(x))
    assert [v.hex() for v in back] == [v.hex() for v in x]


def test_an_unknown_object_is_an_error_not_a_string():
    with pytest.raises(TypeError):
        strict_json({"x": object()})
    assert to_strict({"keep": "text", "none": None}) == {"keep": "text", "none": None}


# -- every command ---------------------------------------------------------------------
@pytest.fixture(scope="module")
def studies(tmp_path_factory):
    """A toy Sobol' study and a variant on the same design (censoring at another t_max),
    an LHS where every run fails and one where none does, all run in-process."""
    root = tmp_path_factory.mktemp("strict-json")
    made = {}
    for name, sampler, n, t_max in [
        ("sobol", "sobol", 32, 1.5),
        ("sobol_b", "sobol", 32, 1.2),
        ("lhs_all", "lhs", 24, 1e6),
        ("lhs_none", "lhs", 24, 1e-6),
        ("lhs", "lhs", 64, 1.5),
    ]:
        st = Study.create(root / name, model="toy_column", sampler=sampler, n=n, seed=3, options={"t_max": t_max})
        record_in_process(st, range(st.definition.n_rows))
        made[name] = str(st.path)
    return made


def _json_of(capsys, args) -> object:
    code = cli.main([str(a) for a in args])
    out = capsys.readouterr()
    assert code == 0, out.err
    return strict_loads(out.out)


STUDY_COMMANDS = [
    ("status", ["study", "status", "{sobol}", "--json"]),
    ("analyze sobol", ["study", "analyze", "{sobol}", "--json"]),
    ("analyze lhs", ["study", "analyze", "{lhs}", "--json"]),
    ("analyze lhs, all failed", ["study", "analyze", "{lhs_all}", "--json"]),
    ("convergence", ["study", "convergence", "{sobol}", "--n-min", "8", "--resamples", "10", "--json"]),
    ("failure lhs, all failed", ["study", "failure", "{lhs_all}", "--json"]),
    ("failure lhs, none failed", ["study", "failure", "{lhs_none}", "--json"]),
    ("failure sobol", ["study", "failure", "{sobol}", "--json"]),
    ("fit", ["study", "fit", "{lhs}", "--qoi", "t_f", "--input", "D", "--resamples", "10", "--json"]),
    (
        "surrogate",
        ["study", "surrogate", "{sobol}", "--qoi", "t_f", "--log", "--size", "48", "--resamples", "10", "--json"],
    ),
    ("surrogate --split", ["study", "surrogate", "{sobol}", "--qoi", "t_f", "--log", "--split", "48", "--json"]),
    ("compare", ["study", "compare", "{sobol}", "{sobol_b}", "--json"]),
    ("compare --sobol", ["study", "compare", "{sobol}", "{sobol_b}", "--sobol", "--resamples", "10", "--json"]),
]


@pytest.mark.parametrize("label, args", STUDY_COMMANDS, ids=[c[0] for c in STUDY_COMMANDS])
def test_every_study_json_output_is_strict_json(studies, capsys, label, args):
    _json_of(capsys, [a.format(**studies) for a in args])


def test_failure_where_every_lhs_run_failed_has_intervals_not_nan(studies, capsys):
    out = _json_of(capsys, ["study", "failure", studies["lhs_all"], "--json"])
    c = out["qois"]["t_F"]["curve"]
    assert c["P"][-1] == 1.0 and c["P_hi"][-1] == 1.0 and 0.8 < c["P_lo"][-1] < 1.0


def test_failure_where_no_lhs_run_failed_gives_null_quantiles(studies, capsys):
    out = _json_of(capsys, ["study", "failure", studies["lhs_none"], "--json"])
    q = out["qois"]["t_F"]["quantiles"]
    assert all(r["value"] is None for r in q)
    c = out["qois"]["t_F"]["curve"]
    assert max(c["P"]) == 0.0 and all(0.0 < hi < 1.0 for hi in c["P_hi"])


def test_verify_json_is_strict(capsys):
    out = _json_of(capsys, ["verify", "A1", "--json"])
    assert out and all(r["case"] == "A1" for r in out)


def test_run_column_json_is_strict(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = _json_of(capsys, ["run", "column", "--set", "t_max=0.05", "--json"])
    assert out["censored"] is True and out["t_F"] is None


def test_calibrate_prints_strict_json_even_with_an_uncalibrated_nan(capsys, tmp_path, monkeypatch):
    # a step whose achieved value is undefined (NaN) is printed as null, not as NaN
    from pericem import calibrate

    def steps(spacing, neighbours, rec):
        ok = lambda name: lambda: {"value": 1.0, "calibrated": True, "target": 1.0, "achieved": 1.0, "residual": 0.0}  # noqa: E731
        bad = lambda: {"value": 1.5, "calibrated": False, "achieved": math.nan, "why_uncalibrated": "test"}  # noqa: E731
        return (("c_k", ok("c_k")), ("c_t", bad), ("c_c", ok("c_c")), ("c_d", ok("c_d")))

    monkeypatch.setattr(calibrate, "_steps", steps)
    out = _json_of(capsys, ["calibrate", "--file", tmp_path / "c.toml", "--allow-uncalibrated"])
    assert out["c_t"]["achieved"] is None and out["c_t"]["calibrated"] is False


def test_run_deck_prints_strict_json(capsys, tmp_path):
    deck = tmp_path / "t.toml"
    deck.write_text('scenario = "tension"\n[output]\nvtu = false\n')
    out = _json_of(capsys, ["run", deck, "--out", tmp_path / "o"])
    assert math.isfinite(out["E_interior"]) and "uncalibrated_coefficients" in out
    strict_loads((tmp_path / "o" / "summary.json").read_text())
