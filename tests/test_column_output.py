"""The column on disk: a TOML deck (scenario "column") and `pericem run column --out`.

Checks: the deck's fields and ranges, no partial output on bad input, the written field
series against the physics it must show (broken bonds never heal, so damage only grows
through the series; no water source means no water and no damage), and that asking for
fields leaves the QoIs bit-identical to the study's field-less run."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import meshio
import numpy as np
import pytest

from pericem.deck import COLUMN_FIELDS, LATTICE_FIELDS, DeckError, parse
from pericem.scenarios import column

FAST = {"D": 2.0}  # fails at t_F ~ 0.4 yr: a 1-2 s run


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "pericem.cli", *args], capture_output=True, text=True, cwd=cwd)


def _deck(tmp_path: Path, body: str) -> Path:
    p = tmp_path / "column.toml"
    p.write_text('scenario = "column"\n' + body)
    return p


def test_the_deck_names_every_column_option():
    assert set(COLUMN_FIELDS) | set(LATTICE_FIELDS) == set(column.DEFAULTS)
    d = parse('scenario = "column"\n[lattice]\nspacing = 1.0\n[column]\nt_max = 2\nwater_source = false\n')
    assert d.column_options() == {"spacing": 1.0, "neighbours": 20, "t_max": 2.0, "water_source": False}
    column.spec(d.material, **d.column_options())  # every accepted deck is a valid spec
    exact = parse('scenario = "column"\n[column]\nlinear_prediction = false\n')
    assert column.spec(exact.material, **exact.column_options())["problem"]["breakage"] == {"linear_prediction": False}


@pytest.mark.parametrize(
    "body,field",
    [
        ("[column]\nflaw_radius = 5.0\n", "column.flaw_radius"),
        ("[column]\nhalf_steps = 0\n", "column.half_steps"),
        ("[column]\nwater_source = 1\n", "column.water_source"),
        ('[column]\nflaw_selection = "nearest"\n', "column.flaw_selection"),
        ('[column]\nlinear_prediction = "no"\n', "column.linear_prediction"),
        ("[column]\nbogus = 1\n", "column.bogus"),
        ("[column]\nt_max = 1.0\n[output]\nsnapshots = [0.5, 1.5]\n", "output.snapshots[1]"),
        ("[output]\nsnapshots = 0.5\n", "output.snapshots"),
        ("[solver]\nrtol = 1e-9\n", "solver"),
        ("[output]\nvtu = false\nsnapshots = [0.3]\n", "output.snapshots"),
    ],
)
def test_a_bad_column_deck_names_the_field_exits_2_and_writes_nothing(tmp_path, body, field):
    out = tmp_path / "out"
    deck = _deck(tmp_path, body + ("" if "[output]" in body else "[output]\n") + f'directory = "{out}"\n')
    r = _cli("run", str(deck), cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert field in r.stderr
    assert not out.exists() and not list(tmp_path.glob(".pericem-*"))


def test_column_only_keys_are_refused_for_other_scenarios():
    with pytest.raises(DeckError, match="column: applies to the scenario column only"):
        parse('scenario = "bending"\n[column]\nt_max = 1.0\n')
    with pytest.raises(DeckError, match="output.cycles"):
        parse('scenario = "tension"\n[output]\ncycles = true\n')


def test_set_values_are_range_checked_like_the_deck(tmp_path):
    for bad, words in (
        ("flaw_radius=5", ("flaw_radius", "allowed: [0.05, 2]")),
        ("neighbours=21", ("neighbours", "allowed")),
        ("half_steps=1.5", ("half_steps", "int")),
    ):
        r = _cli("run", "column", "--set", bad, cwd=tmp_path)
        assert r.returncode == 2 and all(w in r.stderr for w in words), r.stderr
    r = _cli("run", "column", "--snapshot", "0.3", cwd=tmp_path)
    assert r.returncode == 2 and "--out" in r.stderr


def _read_series(directory: Path) -> list[dict]:
    with open(directory / "snapshots.csv") as f:
        rows = list(csv.DictReader(f))
    for row in rows:
        m = meshio.read(directory / row["file"])
        row["data"] = m.point_data
        row["points"] = m.points
    return rows


def test_a_column_deck_writes_qois_fields_and_cycles_and_damage_only_grows(tmp_path):
    deck = _deck(
        tmp_path,
        "[material]\nD = 2.0\n[column]\nt_max = 2.0\n"
        '[output]\ndirectory = "out/col"\nsnapshots = [0.35]\ncycles = true\n',
    )
    r = _cli("run", str(deck), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "out" / "col"
    s = json.loads((out / "summary.json").read_text())
    assert s["material"]["D"] == 2.0 and s["options"]["t_max"] == 2.0
    assert s["flaw"] == {
        "selection": "radius",
        "radius": 0.5,
        "points": 6,
        "area": 0.75,
        "nominal_area": math.pi * 0.5**2 / 2,
    }  # DECISIONS.md, the discrete flaw
    assert 0 < s["t_f"] < s["t_F"] < 2.0 and s["censored"] is False and s["criterion"]

    rows = _read_series(out)
    labels = [row["label"] for row in rows]
    assert labels[0] == "first_breakage" and labels[-2:] == ["last_equilibrium", "failure"] and "t=0.35" in labels
    times = [float(row["time"]) for row in rows]
    assert times == sorted(times) and math.isclose(times[0], s["t_f"]) and math.isclose(times[-1], s["t_F"])
    pvd = (out / "fields" / "column.pvd").read_text()
    assert pvd.count("<DataSet") == len(rows)
    for row in rows:
        d = row["data"]
        assert {"u", "w", "c", "damage"} <= set(d)
        assert np.all((d["damage"] >= 0) & (d["damage"] <= 1))
        assert np.all((d["c"] >= 0) & (d["c"] <= 1))
    dmg = np.array([row["data"]["damage"] for row in rows])
    assert dmg[0].max() > 0  # the first broken bond shows
    assert np.all(np.diff(dmg, axis=0) >= 0)  # broken bonds never heal
    c = np.array([row["data"]["c"] for row in rows])
    assert np.all(np.diff(c, axis=0) <= 1e-15)  # decalcification is irreversible

    with open(out / "cycles.csv") as f:
        cyc = list(csv.DictReader(f))
    # every cycle that reached equilibrium, so all but the failure cycle
    assert len(cyc) == s["stats"]["cycles"] - 1
    # a cycle (0.002 yr) is two transport halves around its equilibrium solve
    mid = [float(row["cycle_end"]) - 0.001 for row in cyc]
    assert math.isclose(mid[-1] + 0.002, s["t_F"])
    broken = [int(row["bonds_broken"]) for row in cyc]
    assert broken == sorted(broken) and 0 < broken[-1] < s["stats"]["bonds_broken"]
    first = next(k for k, b in enumerate(broken) if b > 0)
    assert math.isclose(mid[first], s["t_f"])


def test_fields_on_request_leave_the_qois_of_the_study_run_unchanged(tmp_path):
    bare = column.run_qois(FAST, {"t_max": 2.0})
    r = _cli(
        "run",
        "column",
        "--json",
        "--set",
        "D=2.0",
        "--set",
        "t_max=2.0",
        "--out",
        str(tmp_path / "o"),
        "--snapshot",
        "0.3",
        "--cycles",
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert (s["t_f"], s["t_F"], s["criterion"], s["newton_iterations"]) == (
        bare["t_f"],
        bare["t_F"],
        bare["criterion"],
        bare["newton_iterations"],
    )
    assert (s["flaw_points"], s["flaw_area"]) == (6, 0.75)
    assert (tmp_path / "o" / "fields" / "column.pvd").is_file()


def test_set_flaw_selection_area_reaches_the_run_and_its_report(tmp_path):
    r = _cli(
        "run", "column", "--json", "--set", "D=2.0", "--set", "t_max=2.0", "--set", "flaw_selection=area", cwd=tmp_path
    )
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert (s["flaw_points"], s["flaw_area"]) == (3, 0.375)
    api = column.run_qois(FAST, {"t_max": 2.0, "flaw_selection": "area"})
    assert (s["t_f"], s["t_F"]) == (api["t_f"], api["t_F"])
    assert api["t_f"] > column.run_qois(FAST, {"t_max": 2.0})["t_f"]  # a smaller flaw wets its neighbours later


def test_a_censored_run_keeps_its_final_state(tmp_path):
    # no water source: nothing reacts, nothing breaks; the final state is the one written
    r = _cli(
        "run",
        "column",
        "--set",
        "water_source=false",
        "--set",
        "t_max=0.05",
        "--out",
        str(tmp_path / "o"),
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["censored"] is True and s["t_f"] is None and s["t_F"] is None
    rows = _read_series(tmp_path / "o")
    assert [row["label"] for row in rows] == ["final"]
    assert abs(float(rows[0]["time"]) - 0.05) < 1e-9
    d = rows[0]["data"]
    assert np.all(d["w"] == 0) and np.all(d["damage"] == 0) and np.all(d["c"] == 1)
    assert np.abs(d["u"]).max() > 0  # the column carries P


# Sample 21206 of the S2 design (Sobol', seed 1): fails early (t_F = 0.217 yr) by loss of
# positive definiteness, so its failure state carries the soft mode
SAMPLE_21206 = {
    "E": 33.552363293245435,
    "dE": -19.42668892070651,
    "K_Ic": 2.6711919233202934,
    "dK_Ic": -0.7099660103209317,
    "sigma_c": 40.399470754899085,
    "dsigma_c": -8.739744927734137,
    "D": 3.594495432171971,
    "dD": 24.25707331225276,
    "K": 32.61184375919402,
    "dK": 30.420947406440973,
    "d_alpha": 0.0021353079043328763,
}


def test_a_loss_of_positive_definiteness_writes_the_soft_mode_into_the_failure_state(tmp_path):
    sets = [a for k, v in SAMPLE_21206.items() for a in ("--set", f"{k}={v!r}")]
    r = _cli("run", "column", *sets, "--set", "t_max=1.0", "--out", str(tmp_path / "o"), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["criterion"] == "not_positive_definite" and s["material"] == SAMPLE_21206
    rows = _read_series(tmp_path / "o")
    with_mode = [row["label"] for row in rows if "soft_mode" in row["data"]]
    assert with_mode == ["failure"]
    mode = rows[-1]["data"]["soft_mode"][:, :2]
    assert np.all(np.isfinite(mode)) and np.abs(mode).max() > 0
    # the mode is where the summary says it is: its effective number of points
    m2 = (mode**2).sum(axis=1)
    participation = m2.sum() ** 2 / (m2**2).sum()
    assert math.isclose(participation, s["failure_mode"]["participation"], rel_tol=1e-6)
