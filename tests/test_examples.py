"""Every example in `examples/` runs as documented and shows what it says it shows."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

from pericem.scenarios import column

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _run(args, cwd):
    r = subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=cwd)
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_the_column_deck_gives_the_api_run_and_its_files(tmp_path):
    shutil.copy(EXAMPLES / "column.toml", tmp_path)
    _run(["-m", "pericem.cli", "run", "column.toml"], tmp_path)
    out = tmp_path / "out" / "column"
    s = json.loads((out / "summary.json").read_text())
    ref = column.run_qois({}, {"t_max": 2.0})  # the deck's values are the nominal ones
    assert (s["t_f"], s["t_F"], s["criterion"]) == (ref["t_f"], ref["t_F"], ref["criterion"])
    assert [x["label"] for x in s["snapshots"]] == ["first_breakage", "t=0.45", "t=0.5", "last_equilibrium", "failure"]
    assert (out / "fields" / "column.pvd").is_file() and (out / "cycles.csv").is_file()


def test_the_column_api_example(tmp_path):
    text = _run([str(EXAMPLES / "column_api.py")], tmp_path)  # it asserts its own claim
    assert "nominal: t_f = " in text and "earlier failure" in text


def test_the_ishigami_example_recovers_the_closed_form(tmp_path):
    text = _run([str(EXAMPLES / "ishigami_sobol.py"), "--n", "256"], tmp_path)
    rows = re.findall(r"S1 = (\S+) \+- (\S+) \(exact (\S+)\)\s+ST = (\S+) \+- (\S+) \(exact (\S+)\)", text)
    assert len(rows) == 3
    for s1, c1, e1, st, ct, et in (map(float, r) for r in rows):
        assert abs(s1 - e1) <= 3 * c1 and abs(st - et) <= 3 * ct
    assert "2048 of 2048 runs done, 0 failed" in text
