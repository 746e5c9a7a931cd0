"""Every output records its provenance (`pericem.provenance`): the code (version, git
commit, build id), the coefficient file and its hash, every effective option, the
lattice and the unit of every quantity. Checked on a column run's summary.json, a
verification deck's, a study's study.json and export, and a figure's PNG metadata."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

import pericem
from pericem import coefficients, provenance
from pericem.problem import build_body, rectangle
from pericem.scenarios import column
from pericem.studies.figures import plot_study
from pericem.studies.models import get_model
from pericem.studies.store import SampleResult
from pericem.studies.study import Study, code_version


def _cli(*args, cwd, env=None):
    return subprocess.run(
        [sys.executable, "-m", "pericem.cli", *args], capture_output=True, text=True, cwd=cwd, env=env
    )


def _sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _leaves(d, prefix=""):
    """(dotted path, value) of every leaf of a JSON object; a list of numbers is one
    leaf (a vector quantity), a list of objects contributes its objects' leaves, and
    None or an empty list none (nothing there has a unit)."""
    for k, v in d.items():
        path = f"{prefix}{k}"
        if v is None or v == []:
            continue
        if isinstance(v, dict):
            yield from _leaves(v, path + ".")
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for x in v:
                yield from _leaves(x, path + ".")
        else:
            yield path, v


@pytest.fixture()
def own_coefficients(tmp_path):
    """A copy of the packaged N = 20 file with a comment added (so its hash is its own),
    named by PERICEM_COEFFICIENTS for the run."""
    p = tmp_path / "my_coefficients.toml"
    p.write_text(coefficients.packaged_path(20).read_text() + "\n# a copy for the provenance test\n")
    env = dict(os.environ, PERICEM_COEFFICIENTS=str(p))
    return p, env


def test_a_column_runs_summary_records_code_coefficients_options_lattice_and_units(tmp_path, own_coefficients):
    coeff_file, env = own_coefficients
    r = _cli(
        "run", "column", "--set", "t_max=0.01", "--set", "D=2.0", "--out", str(tmp_path / "o"), cwd=tmp_path, env=env
    )
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    p = s["provenance"]

    assert p["code"]["pericem"] == pericem.__version__
    assert set(p["code"]) >= {"pericem", "git_commit", "git_dirty", "build_id"}
    assert p["code"]["build_id"] == _sha256(provenance.core_path())

    assert p["coefficients"]["path"] == str(coeff_file.absolute())
    assert p["coefficients"]["sha256"] == _sha256(coeff_file) != _sha256(coefficients.packaged_path(20))

    # every option, the ones not given at their defaults; the given options stay as given
    assert p["options"] == {**column.DEFAULTS, "t_max": 0.01}
    assert s["options"] == {"t_max": 0.01}
    assert p["material"] == s["material"] and p["material"]["D"] == 2.0 and len(p["material"]) == 11

    body = build_body(rectangle(0, 0, column.WIDTH, column.HEIGHT), 0.5, 20)
    lat = p["lattice"]
    assert (lat["neighbours"], lat["spacing"]) == (20, 0.5)
    assert lat["points"] == len(body["points"]) and lat["bonds"] == len(body["bonds"]) == s["stats"]["bonds"]
    assert lat["horizon"] == body["horizon"] and abs(lat["h_over_s"] - 1.784) < 1e-3  # MODEL.md's table

    units = p["units"]
    assert units["t_f"] == units["t_F"] == "yr"
    assert units["material.E"] == "GPa" and units["material.K_Ic"] == "MPa cm^1/2"
    assert units["material.sigma_c"] == "MPa" and units["material.D"] == "cm^2/yr"
    assert units["material.K"] == "1/yr" and units["material.d_alpha"] == "1"
    assert units["options.spacing"] == units["lattice.horizon"] == "cm" and units["flaw.area"] == "cm^2"
    # every quantity of the summary has a unit (the provenance block itself is not a quantity)
    for path, _ in _leaves({k: v for k, v in s.items() if k != "provenance"}):
        if not path.startswith("coefficients.") or path == "coefficients.neighbours":
            assert path in units, path
    for path, _ in _leaves({k: p[k] for k in ("options", "material", "lattice")}):
        assert path in units, path


def test_a_failed_runs_summary_gives_every_quantity_a_unit():
    from pericem.materials import NOMINAL
    from pericem.scenarios import column_output

    m = NOMINAL.with_(D=3.5)
    s = column_output.summary(m, {"t_max": 2.0}, column.run(m, t_max=2.0))
    assert s["failure_mode"] is not None and s["t_F"] is not None
    units = s["provenance"]["units"]
    for path, _ in _leaves({k: v for k, v in s.items() if k not in ("provenance", "coefficients")}):
        assert path in units, path


def test_every_column_option_has_a_unit():
    assert set(provenance.COLUMN_OPTION_UNITS) == set(column.DEFAULTS)


def test_a_verification_decks_summary_records_its_provenance(tmp_path):
    deck = tmp_path / "bending.toml"
    deck.write_text('scenario = "bending"\n[lattice]\nspacing = 1.0\n[output]\ndirectory = "out"\n')
    r = _cli("run", str(deck), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    p = s["provenance"]
    assert p["code"]["pericem"] == pericem.__version__
    assert p["coefficients"]["sha256"] == _sha256(coefficients.packaged_path(20))
    # penalty_beta was not given: its default is recorded
    assert p["options"]["spacing"] == 1.0 and p["options"]["solver"]["penalty_beta"] == 1e3
    assert p["lattice"]["spacing"] == 1.0 and p["lattice"]["points"] > 0 and p["lattice"]["bonds"] > 0
    for path, _ in _leaves({k: v for k, v in s.items() if k != "provenance"}):
        assert path in p["units"], path
    assert "provenance" not in json.loads(r.stdout)  # stdout keeps to the results


def test_a_studys_definition_records_provenance_and_old_definitions_still_load(tmp_path):
    s = Study.create(tmp_path / "st", model="column", sampler="oat", options={"t_max": 0.5})
    d = json.loads((tmp_path / "st" / "study.json").read_text())
    assert d["options"] == {"t_max": 0.5}  # what validates and reruns, unchanged
    p = d["provenance"]
    assert p["code"]["pericem"] == pericem.__version__
    assert p["options"] == {**column.DEFAULTS, "t_max": 0.5}
    assert p["coefficients"]["sha256"] == _sha256(coefficients.resolve(None, 20))
    assert p["lattice"]["points"] == 825 and p["lattice"]["bonds"] == 7346
    assert p["units"]["inputs.K_Ic"] == "MPa cm^1/2" and p["units"]["outputs.t_F"] == "yr"
    assert {k for k in d["code"]} >= {"pericem", "git_commit", "build_id", "numpy", "SALib"}
    assert Study.open(tmp_path / "st").definition.provenance == p

    # a definition written before the block existed loads, and re-writes without one
    del d["provenance"]
    (tmp_path / "st" / "study.json").write_text(json.dumps(d))
    old = Study.open(tmp_path / "st")
    assert old.definition.provenance == {} and "provenance" not in old.definition.to_json()
    assert s.definition.options == old.definition.options


def _record_in_process(study) -> None:
    """Run every sample with the study's model in this process and record it."""
    fn = get_model(study.definition.model).load()
    x, names, options = study.samples(), study.inputs.names, dict(study.definition.options)
    res = [
        SampleResult(i, "done", fn(dict(zip(names, map(float, x[i]))), options), None, 0.001, "w0")
        for i in range(len(x))
    ]
    with study.store() as st:
        st.record_batch(res)


@pytest.mark.parametrize("fmt", ["parquet", "csv"])
def test_a_study_export_records_the_study_and_the_unit_of_every_column(tmp_path, fmt):
    study = Study.create(tmp_path / "st", model="toy_column", sampler="oat")
    _record_in_process(study)
    out = tmp_path / f"all.{fmt}"
    r = _cli("study", "export", str(tmp_path / "st"), "--out", str(out), "--format", fmt, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    side = json.loads(provenance.sidecar_path(out).read_text())
    table = pd.read_parquet(out) if fmt == "parquet" else pd.read_csv(out)
    assert len(table) == study.definition.n_rows
    assert set(table.columns) <= set(side["units"])
    assert side["units"]["t_F"] == "yr" and side["units"]["E"] == "GPa" and side["units"]["wall_s"] == "s"
    assert side["code"]["pericem"] == pericem.__version__
    assert side["study"]["model"] == "toy_column" and side["study_provenance"]["options"] == {"t_max": 10.0}
    if fmt == "parquet":
        assert provenance.read_parquet_record(out) == side


def test_a_figure_records_its_provenance_in_the_png(tmp_path):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from PIL import Image

    fig = Figure()
    FigureCanvasAgg(fig)
    fig.add_subplot().plot([0, 1], [0, 1])
    provenance.savefig(fig, tmp_path / "plain.png", dpi=50)
    rec = provenance.read_png_metadata(tmp_path / "plain.png")
    assert rec["code"]["pericem"] == pericem.__version__
    assert rec["coefficients"]["sha256"] == _sha256(coefficients.packaged_path(20))
    with Image.open(tmp_path / "plain.png") as im:
        assert im.text["Software"].startswith(f"pericem {pericem.__version__}")

    # a study's figure records the study's provenance
    study = Study.create(tmp_path / "st", model="toy_column", sampler="oat")
    _record_in_process(study)
    plot_study(study, "tornado", tmp_path / "t.png")
    rec = provenance.read_png_metadata(tmp_path / "t.png")
    assert rec["study"]["model"] == "toy_column" and rec["study"]["path"] == str((tmp_path / "st").absolute())
    assert rec["study_provenance"] == study.definition.provenance


def test_without_a_git_checkout_the_build_id_identifies_the_code(monkeypatch):
    monkeypatch.setattr(provenance, "_git", lambda *args: None)  # e.g. installed from a wheel
    code = provenance.code_identity()
    assert code["git_commit"] is None and code["git_dirty"] is None
    assert code["build_id"] == _sha256(provenance.core_path())
    assert provenance.software_line(code) == f"pericem {pericem.__version__} (build sha256:{code['build_id']})"
    assert code_version()["build_id"] == code["build_id"] and code_version()["git_commit"] is None


def test_a_repository_that_does_not_track_the_package_gives_no_commit(tmp_path, monkeypatch):
    # a wheel installed into a virtual environment inside some other repository
    pkg = tmp_path / "repo" / "venv" / "pericem"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    subprocess.run(["git", "init", "-q", str(tmp_path / "repo")], check=True)
    monkeypatch.setattr(provenance, "PACKAGE_DIR", pkg)
    assert provenance.git_commit() is None


def test_in_this_checkout_the_commit_is_head_and_the_index_is_not_rewritten():
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=provenance.PACKAGE_DIR, capture_output=True, text=True)
    if head.returncode != 0:
        pytest.skip("not a git checkout")
    index = Path(
        subprocess.run(
            ["git", "rev-parse", "--git-path", "index"], cwd=provenance.PACKAGE_DIR, capture_output=True, text=True
        ).stdout.strip()
    )
    if not index.is_absolute():
        index = provenance.PACKAGE_DIR / index
    before = index.stat().st_mtime_ns
    code = provenance.code_identity()
    assert code["git_commit"] == head.stdout.strip() and isinstance(code["git_dirty"], bool)
    assert index.stat().st_mtime_ns == before
