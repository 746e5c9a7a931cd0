"""The coefficient files belong to one neighbour count: a run at another N is refused by
name, a file without the field is N = 20's, and a calibration for another N starts from
the continuum values and writes its own file. Runs find files through one search order
(argument, $PERICEM_COEFFICIENTS, the per-user data folder, the package) and record
which, with the uncalibrated coefficients; `calibrate` never writes into the package
and exits 1, writing nothing, when a coefficient could not be calibrated unless
--allow-uncalibrated (the calibration steps are stand-ins here: the logic, not the
numerics)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from pericem import calibrate, coefficients
from pericem.scenarios import bending, column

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
    old.write_text("format_version = 1\n[coefficients.c_k]\nvalue = 9.0\ncalibrated = true\n")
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
    # result meets the Timoshenko slope to round-off whatever the lattice: that shows the
    # linearity only, the fit is its own target
    rec = calibrate.calibrate_c_k(0.5, 36, dict(coefficients.CONTINUUM))
    assert abs(rec["residual"]) < 1e-6
    assert "N = 36" in rec["scenario"]
    # independent runs with the value at N = 36 on two other resolutions: within 2 %, the
    # slope's resolution spread on this lattice (measured -1.5 % at s = 1, +1.2 % at 0.25;
    # a C_k 3 % off fails at one of them)
    for s in (1.0, 0.25):
        r = bending.run(s, 36, coefficients=dict(coefficients.CONTINUUM, c_k=rec["value"]))
        assert abs(r["slope"] / r["slope_timoshenko"] - 1) < 0.02, (s, r["slope"], r["slope_timoshenko"])
    rec20 = calibrate.calibrate_c_k(0.5, 20, dict(coefficients.CONTINUUM))
    assert rec["value"] != pytest.approx(rec20["value"], rel=1e-3)  # the coefficient depends on N


def test_c_k_is_uncalibrated_when_its_check_run_misses_the_slope(monkeypatch):
    # a stand-in A3 whose slope is not linear in C_k (slope ~ sqrt(C_k)): the rescaled
    # value then misses the target, and the record must say so instead of claiming it
    def fake_run(spacing, neighbours, coefficients):
        slope = 2.0 * coefficients["c_k"] ** 0.5
        return {"slope": slope, "slope_timoshenko": 10.0, "slope_bending_only": 11.0}

    monkeypatch.setattr(calibrate.bending, "run", fake_run)
    rec = calibrate.calibrate_c_k(0.5, 20, dict(coefficients.CONTINUUM))
    assert not rec["calibrated"]
    assert abs(rec["residual"]) > calibrate.C_K_TOLERANCE
    assert "misses the slope" in rec["why_uncalibrated"]
    # and with a linear stand-in it is calibrated, to round-off
    monkeypatch.setattr(
        calibrate.bending,
        "run",
        lambda s, n, coefficients: {**fake_run(s, n, coefficients), "slope": 0.7 * coefficients["c_k"]},
    )
    rec = calibrate.calibrate_c_k(0.5, 20, dict(coefficients.CONTINUUM))
    assert rec["calibrated"] and abs(rec["residual"]) < 1e-12 and "why_uncalibrated" not in rec


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--neighbours", "21"], "argument --neighbours: 21 not allowed; allowed: 4, 8, 20, 36"),
        (["--spacing", "5"], "argument --spacing: 5.0 out of range"),
        (["--spacing", "x"], "argument --spacing: expected float, got 'x'"),
    ],
)
def test_calibrate_refuses_a_bad_lattice_by_name(args, needle, tmp_path):
    out = tmp_path / "c.toml"
    p = subprocess.run(
        [sys.executable, "-m", "pericem.cli", "calibrate", "--file", str(out), *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert p.returncode == 2
    assert needle in p.stderr
    assert not out.exists()


def test_a_deck_on_a_lattice_without_coefficients_exits_2_with_nothing_written(tmp_path):
    deck = tmp_path / "d.toml"
    deck.write_text('scenario = "bending"\n[lattice]\nneighbours = 36\n')
    out = tmp_path / "out"
    env = {**os.environ, "PERICEM_COEFFICIENTS": str(tmp_path / "missing.toml")}
    p = subprocess.run(
        [sys.executable, "-m", "pericem.cli", "run", str(deck), "--out", str(out)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=env,
    )
    assert p.returncode == 2
    assert "neighbours: 36 has no coefficient file" in p.stderr
    assert not out.exists()


# --- where coefficient files live, which one a run uses, and what calibrate writes ---


def _calibrated(name: str, value: float) -> dict:
    return {"value": value, "calibrated": True, "scenario": f"fake {name}", "residual": 0.0}


def _fake_steps(failing: dict | None = None):
    """calibrate._steps stand-in: every coefficient calibrated at its continuum value
    plus 0.01, except those of `failing` ({name: why}), returned uncalibrated."""
    failing = failing or {}

    def steps(spacing, neighbours, rec):
        def one(name):
            if name in failing:
                return lambda: {
                    "value": 1.5,
                    "calibrated": False,
                    "reachable": False,
                    "why_uncalibrated": failing[name],
                }
            return lambda: _calibrated(name, coefficients.CONTINUUM[name] + 0.01)

        return tuple((k, one(k)) for k in coefficients.CONTINUUM)

    return steps


def _package_state() -> dict:
    """Every file of the installed package with its size, mtime and contents' hash."""
    import hashlib

    out = {}
    for p in sorted(coefficients.PACKAGE_DIR.rglob("*")):
        if p.is_file() and "__pycache__" not in p.parts:
            st = p.stat()
            out[str(p)] = (st.st_size, st.st_mtime_ns, hashlib.sha256(p.read_bytes()).hexdigest())
    return out


@pytest.fixture()
def user_data(tmp_path, monkeypatch):
    """An empty per-user data folder and no PERICEM_COEFFICIENTS."""
    d = tmp_path / "user-data"
    monkeypatch.setenv("PERICEM_DATA_DIR", str(d))
    monkeypatch.delenv("PERICEM_COEFFICIENTS", raising=False)
    return d


def test_the_user_data_folder_is_pericem_data_dir_else_xdg_else_home(tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.delenv("PERICEM_DATA_DIR", raising=False)
    monkeypatch.delenv("XDG_DATA_HOME", raising=False)
    assert coefficients.user_dir() == tmp_path / "home" / ".local" / "share" / "pericem"
    monkeypatch.setenv("XDG_DATA_HOME", "relative/ignored")  # the XDG spec ignores a relative path
    assert coefficients.user_dir() == tmp_path / "home" / ".local" / "share" / "pericem"
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    assert coefficients.user_dir() == tmp_path / "xdg" / "pericem"
    monkeypatch.setenv("PERICEM_DATA_DIR", str(tmp_path / "own"))
    assert coefficients.user_dir() == tmp_path / "own"
    assert coefficients.user_path(20) == tmp_path / "own" / "coefficients.toml"
    assert coefficients.user_path(44) == tmp_path / "own" / "coefficients_n44.toml"


def test_the_search_order_is_argument_env_user_folder_package(user_data, tmp_path, monkeypatch):
    assert coefficients.locate() == (coefficients.DEFAULT_PATH, "package")
    assert coefficients.locate(neighbours=44) == (coefficients.packaged_path(44), "package")
    mine = coefficients.save(_record(9.1), neighbours=20)  # default target: the user folder
    assert mine == user_data / "coefficients.toml"
    assert coefficients.locate() == (mine, "user data folder")
    assert coefficients.values(neighbours=20)["c_k"] == 9.1
    assert coefficients.locate(neighbours=44)[1] == "package"  # the user folder has no N = 44 file
    env = coefficients.save(_record(9.2), tmp_path / "env.toml")
    monkeypatch.setenv("PERICEM_COEFFICIENTS", str(env))
    assert coefficients.locate() == (env, "PERICEM_COEFFICIENTS")
    assert coefficients.values(neighbours=20)["c_k"] == 9.2
    arg = coefficients.save(_record(9.3), tmp_path / "arg.toml")
    assert coefficients.locate(arg) == (arg, "argument")
    assert coefficients.values(arg, neighbours=20)["c_k"] == 9.3


def test_a_missing_file_for_another_n_names_both_places_searched(user_data):
    with pytest.raises(
        ValueError, match=r"neighbours: 36 has no coefficient file \(neither .*coefficients_n36.toml nor "
    ):
        coefficients.values(neighbours=36)


def test_an_unreadable_coefficient_file_is_a_value_error_naming_it(tmp_path, monkeypatch):
    monkeypatch.setenv("PERICEM_COEFFICIENTS", str(tmp_path))  # a folder
    with pytest.raises(ValueError, match=rf"coefficient file {tmp_path}: cannot be read"):
        coefficients.values(neighbours=20)
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b"\xff\xfe not toml")
    with pytest.raises(ValueError, match=r"bad.toml: cannot be read as TOML"):
        coefficients.load(bad)


def test_save_refuses_the_installed_package(user_data):
    before = _package_state()
    with pytest.raises(ValueError, match="inside the installed pericem package"):
        coefficients.save(_record(9.0), coefficients.DEFAULT_PATH)
    assert _package_state() == before


def test_provenance_names_the_file_its_hash_and_the_uncalibrated(user_data):
    import hashlib

    p = coefficients.provenance(20)
    assert p["path"] == str(coefficients.DEFAULT_PATH) and p["source"] == "package" and p["packaged"]
    assert p["sha256"] == hashlib.sha256(coefficients.DEFAULT_PATH.read_bytes()).hexdigest()
    assert p["neighbours"] == 20
    # the published C_c is not reachable (A5, docs/DECISIONS.md): every run says so
    assert p["uncalibrated"] == ["c_c"] and p["why_uncalibrated"]["c_c"].startswith("not reachable: lateral splitting")
    assert coefficients.notes(p) == []  # the packaged file: no stderr line
    assert coefficients.uncalibrated_line(p) == f"c_c ({p['why_uncalibrated']['c_c']})"
    rec = _record(9.1)
    for k in ("c_t", "c_c", "c_d"):
        rec[k] = _calibrated(k, 1.0)
    mine = coefficients.save(rec)
    q = coefficients.provenance(20)
    assert (q["path"], q["source"], q["packaged"], q["uncalibrated"]) == (str(mine), "user data folder", False, [])
    assert coefficients.notes(q) == [
        f"coefficients from {mine} (via the per-user data folder), not the packaged calibration"
    ]
    assert coefficients.uncalibrated_line(q) is None
    missing = coefficients.provenance(20, path=user_data / "none.toml")
    assert missing["sha256"] is None and missing["uncalibrated"] == list(coefficients.CONTINUUM)
    assert "continuum starting value" in missing["why_uncalibrated"]["c_k"]


def test_calibrate_writes_the_user_folder_and_never_the_package(user_data, monkeypatch, capsys):
    from pericem import cli

    monkeypatch.setattr(calibrate, "_steps", _fake_steps())
    before = _package_state()
    assert cli.main(["calibrate"]) == 0
    assert _package_state() == before
    written = user_data / "coefficients.toml"
    assert coefficients.values(written, neighbours=20)["c_k"] == pytest.approx(9.61)
    assert f"wrote {written}" in capsys.readouterr().err
    assert cli.main(["calibrate", "--neighbours", "44", "--spacing", "0.3333333333333333"]) == 0
    assert coefficients.neighbours_of(user_data / "coefficients_n44.toml") == 44
    assert coefficients.locate(neighbours=44) == (user_data / "coefficients_n44.toml", "user data folder")
    assert _package_state() == before


def test_a_coefficient_that_cannot_be_calibrated_exits_1_and_writes_nothing(user_data, tmp_path, monkeypatch, capsys):
    from pericem import cli

    monkeypatch.setattr(
        calibrate, "_steps", _fake_steps({"c_c": "not reachable: fake cap", "c_d": "bracket edge: fake"})
    )
    assert cli.main(["calibrate"]) == 1
    out = capsys.readouterr()
    assert "c_c could not be calibrated: not reachable: fake cap" in out.err
    assert "c_d could not be calibrated: bracket edge: fake" in out.err
    assert "nothing written" in out.err and "--allow-uncalibrated" in out.err
    assert json.loads(out.out)["c_k"]["calibrated"] is True  # the numbers are still shown
    assert not user_data.exists()
    # an existing target keeps what it held
    old = coefficients.save(_record(9.05), tmp_path / "old.toml")
    content = old.read_bytes()
    assert cli.main(["calibrate", "--file", str(old)]) == 1
    assert old.read_bytes() == content


def test_allow_uncalibrated_writes_them_marked_and_runs_say_so(user_data, monkeypatch, capsys):
    from types import SimpleNamespace

    from pericem import cli
    from pericem.materials import NOMINAL
    from pericem.scenarios import column_output

    monkeypatch.setattr(calibrate, "_steps", _fake_steps({"c_t": "K_I 3 % from K_Ic (fake)"}))
    assert cli.main(["calibrate", "--allow-uncalibrated"]) == 0
    assert "c_t could not be calibrated" in capsys.readouterr().err
    rec = coefficients.load(neighbours=20)
    assert rec["c_t"]["calibrated"] is False and rec["c_t"]["why_uncalibrated"] == "K_I 3 % from K_Ic (fake)"
    assert rec["c_k"]["calibrated"] is True
    # a run's summary records the file and the uncalibrated coefficient
    result = SimpleNamespace(
        failure_mode=None, t_f=1.0, t_F=2.0, criterion="test", censored=False, preload_broken=0, stats={}
    )
    s = column_output.summary(NOMINAL, {}, result)["provenance"]["coefficients"]
    assert s["path"] == str(user_data / "coefficients.toml") and not s["packaged"]
    assert s["uncalibrated"] == ["c_t"] and s["why_uncalibrated"] == {"c_t": "K_I 3 % from K_Ic (fake)"}
    # the command line prints which file (stderr) and puts what is uncalibrated in the summary
    cli._note_coefficients(None)
    err = capsys.readouterr().err
    assert f"pericem: coefficients from {user_data / 'coefficients.toml'}" in err and "in use" not in err
    assert cli._uncalibrated(s) == {"uncalibrated_coefficients": "c_t (K_I 3 % from K_Ic (fake))"}


def test_calibrate_notes_an_env_file_that_overrides_what_it_wrote(user_data, tmp_path, monkeypatch, capsys):
    from pericem import cli

    monkeypatch.setattr(calibrate, "_steps", _fake_steps())
    monkeypatch.setenv("PERICEM_COEFFICIENTS", str(tmp_path / "other.toml"))
    assert cli.main(["calibrate"]) == 0
    assert "PERICEM_COEFFICIENTS=" in capsys.readouterr().err
    assert (user_data / "coefficients.toml").exists()


def test_calibrate_builds_on_its_target_only(user_data, tmp_path, monkeypatch):
    seen = {}

    def steps(spacing, neighbours, rec):
        seen["start"] = coefficients.values_of(rec)
        return _fake_steps()(spacing, neighbours, rec)

    monkeypatch.setattr(calibrate, "_steps", steps)
    target = coefficients.save(_record(9.05), tmp_path / "t.toml")
    res = calibrate.run(target)
    assert seen["start"]["c_k"] == 9.05 and res.written and res.uncalibrated == {}
    calibrate.run()  # the user folder has no file yet: the continuum values, not the packaged file
    assert seen["start"] == coefficients.CONTINUUM


def test_a_calibration_step_says_why_it_is_not_calibrated():
    from pericem.scenarios import radial_diffusion as a7

    assert coefficients.why_uncalibrated({"calibrated": True}) is None
    assert coefficients.why_uncalibrated({"calibrated": False, "bracket_edge": True}).startswith("optimum at the edge")
    assert "residual" in coefficients.why_uncalibrated({"calibrated": False, "residual": 0.1})
    rec = a7.calibrate_c_d(0.5, 20, bracket=(5.0, 5.3))  # the optimum (5.70) lies outside
    assert rec["calibrated"] is False and rec["why_uncalibrated"].startswith("bracket edge: the optimum C_d = 5.29")
    assert rec["why_uncalibrated"].endswith("edge of the search bracket [5, 5.3]")
    assert coefficients.why_uncalibrated(rec) == rec["why_uncalibrated"]
