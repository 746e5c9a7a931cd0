"""The coefficient files belong to one neighbour count: a run at another N is refused by
name, a file without the field is N = 20's, and a calibration for another N starts from
the continuum values and writes its own file."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from pericem import calibrate, coefficients
from pericem.scenarios import column

ROOT = Path(__file__).resolve().parents[1]


def _record(c_k: float) -> dict:
    rec = coefficients.load(Path("/nonexistent/coefficients.toml"))
    rec["c_k"] = {"value": c_k, "calibrated": True, "scenario": "test", "residual": 0.0}
    return rec


def test_a_file_records_its_neighbour_count_and_a_file_without_it_is_n20(tmp_path):
    p36 = coefficients.save(_record(9.3), tmp_path / "n36.toml", neighbours=36)
    assert coefficients.neighbours_of(p36) == 36
    assert coefficients.values(p36, neighbours=36)["c_k"] == 9.3
    old = tmp_path / "old.toml"  # the format before the field existed
    old.write_text('format_version = 1\n[coefficients.c_k]\nvalue = 9.0\ncalibrated = true\n')
    assert coefficients.neighbours_of(old) == 20
    assert coefficients.values(old, neighbours=20)["c_k"] == 9.0
    assert coefficients.neighbours_of(tmp_path / "missing.toml") is None


def test_a_file_of_another_neighbour_count_is_refused_by_name(tmp_path):
    p36 = coefficients.save(_record(9.3), tmp_path / "n36.toml", neighbours=36)
    with pytest.raises(ValueError, match=r"neighbours: 20.*calibrated at N = 36.*calibrate --neighbours 20"):
        coefficients.values(p36, neighbours=20)
    with pytest.raises(ValueError, match=r"neighbours: 44 has no coefficient file"):
        coefficients.values(tmp_path / "missing.toml", neighbours=44)
    # N = 20 without a file keeps the continuum values (the state before `calibrate`)
    assert coefficients.values(tmp_path / "missing.toml", neighbours=20) == coefficients.CONTINUUM


def test_packaged_files_are_named_by_neighbour_count():
    assert coefficients.packaged_path(20) == coefficients.DEFAULT_PATH
    assert coefficients.packaged_path(None) == coefficients.DEFAULT_PATH
    assert coefficients.packaged_path(36).name == "coefficients_n36.toml"
    assert coefficients.packaged_path(36).parent == coefficients.DEFAULT_PATH.parent


def test_the_column_refuses_coefficients_of_another_neighbour_count(tmp_path, monkeypatch):
    monkeypatch.setenv("PERICEM_COEFFICIENTS", str(coefficients.DEFAULT_PATH))  # N = 20's file
    with pytest.raises(ValueError, match=r"neighbours: 36, but the coefficient file .* N = 20"):
        column.spec(neighbours=36, spacing=0.5)
    assert column.spec()["problem"]["coefficients"] == coefficients.values(coefficients.DEFAULT_PATH)


def test_a_calibration_for_another_n_starts_from_the_continuum(tmp_path):
    p = coefficients.save(_record(9.0), tmp_path / "c.toml", neighbours=20)
    start36 = calibrate._start(p, 36)
    assert {k: v["value"] for k, v in start36.items()} == coefficients.CONTINUUM
    assert not any(v["calibrated"] for v in start36.values())
    assert calibrate._start(p, 20)["c_k"]["value"] == 9.0  # the same N builds on the file


def test_calibrate_c_k_at_another_neighbour_count_meets_timoshenko():
    # the slope is linear in C_k (every stiffness scales with it), so the check run at the
    # result must meet the Timoshenko slope to round-off, whatever the lattice
    rec = calibrate.calibrate_c_k(0.5, 36, dict(coefficients.CONTINUUM))
    assert abs(rec["residual"]) < 1e-6
    assert "N = 36" in rec["scenario"]
    rec20 = calibrate.calibrate_c_k(0.5, 20, dict(coefficients.CONTINUUM))
    assert rec["value"] != pytest.approx(rec20["value"], rel=1e-3)  # the coefficient depends on N


@pytest.mark.parametrize("args, needle", [
    (["--neighbours", "21"], "argument --neighbours: 21 not allowed; allowed: 4, 8, 20, 36"),
    (["--spacing", "5"], "argument --spacing: 5.0 out of range"),
    (["--spacing", "x"], "argument --spacing: expected float, got 'x'"),
])
def test_calibrate_refuses_a_bad_lattice_by_name(args, needle, tmp_path):
    out = tmp_path / "c.toml"
    p = subprocess.run([sys.executable, "-m", "pericem.cli", "calibrate", "--file", str(out), *args],
                       capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 2
    assert needle in p.stderr
    assert not out.exists()


def test_a_deck_on_a_lattice_without_coefficients_exits_2_with_nothing_written(tmp_path):
    deck = tmp_path / "d.toml"
    deck.write_text('scenario = "bending"\n[lattice]\nneighbours = 36\n')
    out = tmp_path / "out"
    env = {**os.environ, "PERICEM_COEFFICIENTS": str(tmp_path / "missing.toml")}
    p = subprocess.run([sys.executable, "-m", "pericem.cli", "run", str(deck), "--out", str(out)],
                       capture_output=True, text=True, cwd=ROOT, env=env)
    assert p.returncode == 2
    assert "neighbours: 36 has no coefficient file" in p.stderr
    assert not out.exists()
