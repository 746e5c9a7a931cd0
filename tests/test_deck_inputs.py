"""The one check of every column input (pericem.deck): the `--set` syntax shared by
`pericem run column` and `pericem study create`, the studies' stored options, the
spacing that must divide the column, the material checked with its degradation in the
user's units, and the resource estimate (pericem.resources) against measured runs."""

from __future__ import annotations

import glob
import json
import subprocess
import sys
from pathlib import Path

import pytest

from pericem import resources
from pericem.cli import _parse_sets
from pericem.deck import (
    COLUMN_FIELDS,
    LATTICE_FIELDS,
    DeckError,
    admissible_spacings_near,
    check_material,
    spacing_divides,
)
from pericem.materials import NOMINAL
from pericem.problem import build_body, rectangle
from pericem.scenarios import column
from pericem.studies.cli_common import parse_set
from pericem.studies.models import get_model

REPO = Path(__file__).resolve().parents[1]


def test_the_column_defaults_are_the_nominal_ones():
    """The defaults moved into the deck's fields; the values are the published ones."""
    assert column.DEFAULTS == {
        "spacing": 0.5,
        "neighbours": 20,
        "flaw_radius": 0.5,
        "flaw_selection": "radius",
        "no_fail_radius": 3.0,
        "dt": 0.001,
        "half_steps": 2,
        "t_max": 10.0,
        "load_scale": 1.0,
        "slider_bound": 0.1,
        "water_source": True,
        "subcycle": False,
        "linear_prediction": True,
        "converged_prediction": False,
        "quadrature": "points",
        "flaw_void": False,
        "flaw_source": "points",
        "infiltration_damage": 0.5,
        "flaw_alignment": False,
        "reaction_trigger": "point",
        "edge_probes": 0,
        "horizon": 0.0,
    }
    model = get_model("column")
    assert {o.name: o.default for o in model.options} == column.DEFAULTS
    assert all(o.field is {**LATTICE_FIELDS, **COLUMN_FIELDS}[o.name] for o in model.options)


@pytest.mark.parametrize("text", ["area", '"area"', "'area'", " area "])
def test_a_string_option_may_be_quoted_or_not_in_both_commands(text):
    _, run_options = _parse_sets([f"flaw_selection={text}"])
    study_options = parse_set([f"flaw_selection={text}"], get_model("column"))
    assert run_options == study_options == {"flaw_selection": "area"}


@pytest.mark.parametrize(
    "item,value",
    [
        ("spacing=0.3333333333333333", 1.0 / 3.0),
        ("neighbours=44", 44),
        ("t_max=2", 2.0),
        ("half_steps=4", 4),
        ("subcycle=true", True),
        ("subcycle=TRUE", True),
        ("water_source=false", False),
        ("dt=1e-3", 0.001),
    ],
)
def test_run_and_study_read_every_option_alike(item, value):
    name = item.split("=")[0]
    _, run_options = _parse_sets([item])
    model = get_model("column")
    study_options = model.validate_options(parse_set([item], model))
    assert run_options[name] == study_options[name] == value
    assert type(run_options[name]) is type(study_options[name]) is type(value)


def test_the_test_hook_models_keep_their_json_options(tmp_path):
    log = tmp_path / "x.log"
    model = get_model("linear")
    got = model.validate_options(parse_set(["sleep=0.05", f"log_file={log}", "fail_x1_above=0.7"], model))
    assert got == {"sleep": 0.05, "log_file": str(log), "fail_x1_above": 0.7}
    assert parse_set(['a="x"', "b=[1, 2]"]) == {"a": "x", "b": [1, 2]}  # no model: JSON as before


STORED_STUDIES = sorted(glob.glob(str(REPO / "data" / "studies" / "*" / "study.json")))


def test_the_stored_studies_are_found():
    # an empty glob (a moved folder) would leave the next test with no cases, passing vacuously
    assert len(STORED_STUDIES) >= 5


@pytest.mark.parametrize("path", STORED_STUDIES)
def test_the_stored_studies_options_still_validate_unchanged(path):
    """Reruns stay bit-identical: a stored option validates to the same value and type."""
    d = json.loads(Path(path).read_text())
    got = get_model(d["model"]).validate_options(d["options"])
    assert json.dumps(got, sort_keys=True) == json.dumps(d["options"], sort_keys=True)
    assert all(type(got[k]) is type(v) for k, v in d["options"].items())


def test_a_spacing_divides_the_column_only_as_a_whole_number_of_cells():
    for s in (2.0, 1.0, 0.8, 0.5, 1.0 / 3.0, 0.3333333333333333, 0.25, 0.2, 0.125, 0.1, 0.05):
        assert spacing_divides(s, (4.0, 24.0)), s
    for s in (0.7, 0.3, 0.45, 0.333, 1.5):
        assert not spacing_divides(s, (4.0, 24.0)), s
    assert admissible_spacings_near(0.7, (4.0, 24.0), 0.05, 2.0) == [0.8, 4.0 / 6.0]
    assert admissible_spacings_near(1.9, (4.0, 24.0), 0.05, 2.0) == [2.0, 4.0 / 3.0]
    with pytest.raises(
        DeckError,
        match=r"spacing: 0\.7 cm does not divide the 4 x 24 cm column.*"
        r"0\.8 \(= 4/5\) or 0\.6666666666666666 \(= 4/6\)",
    ):
        column.spec(spacing=0.7)


def test_the_material_is_checked_in_the_users_fields_and_units():
    with pytest.raises(
        ValueError,
        match=r"^material\.dK_Ic: -3 with K_Ic = 2\.8 gives a degraded K_Ic of -0\.2 "
        r"MPa cm\^1/2; allowed: dK_Ic > -K_Ic = -2\.8$",
    ):
        column.spec(NOMINAL.with_(dK_Ic=-3.0))
    with pytest.raises(ValueError, match=r"^material\.E: 10 with dE = -19"):
        column.spec(NOMINAL.with_(E=10.0))
    assert check_material({"E": 10, "dE": -5}) == {"E": 10.0, "dE": -5.0}
    with pytest.raises(DeckError, match=r"dE: -120\.0 out of range; allowed: \[-99, 0\] GPa and dE > -E = -30$"):
        check_material({"dE": -120.0})


@pytest.mark.parametrize("neighbours,spacing", [(20, 0.5), (44, 1.0 / 3.0), (20, 0.25)])
def test_the_estimated_lattice_is_the_built_one(neighbours, spacing):
    body = build_body(rectangle(0, 0, column.WIDTH, column.HEIGHT), spacing, neighbours)
    est = resources.column_estimate(column.WIDTH, column.HEIGHT, spacing, neighbours, 10.0, 0.001, 2)
    assert est.points == len(body["points"])
    assert est.bonds == pytest.approx(len(body["bonds"]), rel=0.03)


_MEASURE = """
import json, sys
from pericem.scenarios import column
from pericem.coupled import run_coupled

def peak_kb():
    # VmHWM: this process's peak RSS since its exec (getrusage's ru_maxrss is not:
    # Linux carries it over from the parent across fork and exec)
    return next(int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmHWM:"))

sp = column.spec(neighbours=int(sys.argv[1]), spacing=float(sys.argv[2]), t_max=0.1, subcycle=True)
before = peak_kb()
r = run_coupled(sp)
print(json.dumps({"kb": peak_kb() - before, "bonds": r.stats["bonds"], "factor_nnz": r.stats["factor_nnz"]}))
"""


@pytest.mark.parametrize("neighbours,spacing", [(80, 0.25), (120, 0.2)])
def test_the_memory_estimate_is_within_a_factor_two_of_a_measured_run(neighbours, spacing):
    """Peak RSS of a run in a fresh process, less its peak RSS before the run
    (measured 70 MB and 152 MB to t = 0.1 yr, estimated 78 MB and 177 MB)."""
    p = subprocess.run(
        [sys.executable, "-c", _MEASURE, str(neighbours), str(spacing)],
        capture_output=True,
        text=True,
        check=True,
        cwd=REPO,
    )
    measured = json.loads(p.stdout.strip().splitlines()[-1])
    est = resources.column_estimate(column.WIDTH, column.HEIGHT, spacing, neighbours, 0.1, 0.001, 2)
    assert est.bonds == pytest.approx(measured["bonds"], rel=0.03)
    assert est.factor_entries == pytest.approx(measured["factor_nnz"], rel=0.25)
    ratio = est.memory_bytes / (measured["kb"] * 1024.0)
    assert 0.5 < ratio < 2.0, (ratio, est.describe(), measured)


def test_a_run_over_a_budget_is_refused_before_any_lattice_is_built(monkeypatch):
    monkeypatch.setenv(resources.MEMORY_ENV, "1")
    with pytest.raises(
        resources.ResourceError,
        match=r"needs about 6\.\d+ MB of memory, more than "
        r"\$PERICEM_MEMORY_BUDGET_MB = 1 MB \(825 points",
    ):
        column.spec()
    monkeypatch.delenv(resources.MEMORY_ENV)
    monkeypatch.setenv(resources.TIME_ENV, "0.01")
    with pytest.raises(resources.ResourceError, match=r"would take about .* more than \$PERICEM_TIME_BUDGET_S"):
        column.configuration({})
    monkeypatch.setenv(resources.TIME_ENV, "1e9")
    assert column.spec()["problem"]["body"]["spacing"] == 0.5


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "pericem.cli", *args], capture_output=True, text=True, cwd=cwd)


def test_both_commands_take_a_string_quoted_or_not(tmp_path):
    runs = [
        _cli("run", "column", "--json", "--set", "t_max=0.01", "--set", f"flaw_selection={v}", cwd=tmp_path)
        for v in ("area", '"area"')
    ]
    assert all(r.returncode == 0 for r in runs), [r.stderr for r in runs]
    flaws = [{k: json.loads(r.stdout)[k] for k in ("flaw_points", "flaw_area")} for r in runs]
    area = column.flaw_geometry(flaw_selection="area")
    assert flaws[0] == flaws[1] == {"flaw_points": area["points"], "flaw_area": area["area"]}
    assert area["points"] != column.flaw_geometry()["points"]  # the area rule, not the radius
    for k, v in enumerate(("area", '"area"')):
        r = _cli(
            "study",
            "create",
            f"s{k}",
            "--model",
            "column",
            "--sampler",
            "lhs",
            "--n",
            "4",
            "--set",
            f"flaw_selection={v}",
            "--set",
            "spacing=0.3333333333333333",
            "--set",
            "neighbours=44",
            cwd=tmp_path,
        )
        assert r.returncode == 0, r.stderr
        options = json.loads((tmp_path / f"s{k}" / "study.json").read_text())["options"]
        assert options == {"flaw_selection": "area", "spacing": 1.0 / 3.0, "neighbours": 44}
