"""Single-file outputs (`study export`, `study plot`, `study compare --plot`): an
existing file, the user's or an earlier pericem one, is replaced only with
`--overwrite`, and the refusal comes before any work and changes nothing."""

from __future__ import annotations

from pathlib import Path

import pytest

from bad_input_harness import refused, run_cli
from pericem.studies import Study
from pericem.studies.store import SampleResult


def _done_study(root: Path, name: str = "s") -> Path:
    st = Study.create(root / name, model="linear", sampler="lhs", n=8, seed=0)
    fn = st.definition.model_spec.load()
    x, names = st.samples(), st.inputs.names
    rows = [
        SampleResult(i, "done", fn(dict(zip(names, map(float, x[i]))), {}), None, 0.001, "w") for i in range(len(x))
    ]
    with st.store() as store:
        store.record_batch(rows)
    return st.path


@pytest.mark.parametrize(
    "verb",
    [
        ["export", "--format", "csv"],
        ["plot", "histograms"],
    ],
)
def test_an_existing_user_file_is_not_replaced(workdir, verb):
    d = _done_study(workdir)
    mine = workdir / "mine.out"
    mine.write_text("the user's own file")
    cmd, *rest = verb
    refused(["study", cmd, d, *rest, "--out", mine], workdir, says=("--out", "mine.out", "--overwrite"))


def test_an_export_refuses_an_existing_provenance_sidecar(workdir):
    d = _done_study(workdir)
    (workdir / "x.csv.provenance.json").write_text("{}")
    refused(
        ["study", "export", d, "--format", "csv", "--out", workdir / "x.csv"],
        workdir,
        says=("x.csv.provenance.json", "--overwrite"),
    )


def test_compare_refuses_an_existing_plot_file_before_comparing(workdir):
    a, b = _done_study(workdir, "a"), _done_study(workdir, "b")
    (workdir / "p.png").write_text("not a figure")
    refused(["study", "compare", a, b, "--plot", workdir / "p.png"], workdir, says=("--plot", "p.png", "--overwrite"))


def test_overwrite_replaces_the_file(workdir):
    d = _done_study(workdir)
    out = workdir / "x.csv"
    out.write_text("old")
    p = run_cli(["study", "export", d, "--format", "csv", "--out", out, "--overwrite"], workdir)
    assert p.returncode == 0, p.stderr
    assert out.read_text().splitlines()[0].startswith("sample,status,") and len(out.read_text().splitlines()) == 9
    assert (workdir / "x.csv.provenance.json").is_file()
