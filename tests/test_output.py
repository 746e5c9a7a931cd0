"""Tests of pericem.output: VTU/PVD round trips, atomic writes, tables."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import meshio
import numpy as np
import pandas as pd
import pytest

from pericem import output


def _fields(n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    return {
        "w": rng.random(n),
        "damage": rng.random(n),
        "u": rng.standard_normal((n, 2)) * 1e-4,
        "F": np.eye(2) + rng.standard_normal((n, 2, 2)) * 1e-5,
        "intact_bonds": rng.integers(0, 20, n),
    }


def _points(n: int) -> np.ndarray:
    i = np.arange(n)
    return np.column_stack([0.5 * (i % 7), 0.5 * (i // 7)]).astype(float)


def _leftovers(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir() if ".tmp" in p.name)


def test_vtu_round_trip(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    n = 23
    pts = _points(n)
    fields = _fields(n, rng)
    path = output.write_vtu(tmp_path / "a.vtu", pts, fields)
    assert path == tmp_path / "a.vtu"
    m = meshio.read(tmp_path / "a.vtu")
    np.testing.assert_array_equal(m.points[:, :2], pts)
    np.testing.assert_array_equal(m.points[:, 2], 0.0)
    assert m.cells[0].type == "vertex"
    np.testing.assert_array_equal(m.cells[0].data.ravel(), np.arange(n))
    pd_ = m.point_data
    assert set(pd_) == set(fields)
    for name in ("w", "damage"):
        assert pd_[name].dtype == np.float64
        np.testing.assert_array_equal(pd_[name], fields[name])
    assert pd_["u"].shape == (n, 3)
    np.testing.assert_array_equal(pd_["u"][:, :2], fields["u"])
    np.testing.assert_array_equal(pd_["u"][:, 2], 0.0)
    assert pd_["F"].shape == (n, 9)
    T = pd_["F"].reshape(n, 3, 3)
    np.testing.assert_array_equal(T[:, :2, :2], fields["F"])
    np.testing.assert_array_equal(T[:, 2, :], 0.0)
    np.testing.assert_array_equal(T[:, :, 2], 0.0)
    assert pd_["intact_bonds"].dtype == np.float64
    np.testing.assert_array_equal(pd_["intact_bonds"], fields["intact_bonds"].astype(float))
    assert _leftovers(tmp_path) == []


def test_vtu_ascii_round_trip(tmp_path: Path) -> None:
    pts = _points(5)
    output.write_vtu(tmp_path / "b.vtu", pts, {"w": np.linspace(0, 1, 5)}, binary=False)
    m = meshio.read(tmp_path / "b.vtu")
    np.testing.assert_allclose(m.point_data["w"], np.linspace(0, 1, 5), rtol=1e-10)


def test_pvd_valid_xml(tmp_path: Path) -> None:
    entries = [(0.0, "s_00000.vtu"), (0.125, "s_00001.vtu"), (1e-7 / 3, "sub/s_00002.vtu")]
    output.write_pvd(tmp_path / "s.pvd", entries)
    root = ET.parse(tmp_path / "s.pvd").getroot()
    assert root.tag == "VTKFile" and root.attrib["type"] == "Collection"
    ds = root.find("Collection").findall("DataSet")
    assert [d.attrib["file"] for d in ds] == [e[1] for e in entries]
    assert [float(d.attrib["timestep"]) for d in ds] == [e[0] for e in entries]  # exact
    with pytest.raises(ValueError):
        output.write_pvd(tmp_path / "bad.pvd", [(float("nan"), "x.vtu")])
    assert not (tmp_path / "bad.pvd").exists()
    assert _leftovers(tmp_path) == []


def test_series_writer(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    n = 10
    pts = _points(n)
    d = tmp_path / "series"
    times = [0.0, 0.5, 1.25]
    with output.SeriesWriter(d, "beam") as sw:
        for k, t in enumerate(times):
            f = _fields(n, rng)
            vtu = sw.write(t, pts, f)
            assert vtu.name == f"beam_{k:05d}.vtu"
            # PVD is current after each step
            ds = ET.parse(d / "beam.pvd").getroot().find("Collection").findall("DataSet")
            assert len(ds) == k + 1
            assert [float(x.attrib["timestep"]) for x in ds] == times[: k + 1]
            for x in ds:
                assert (d / x.attrib["file"]).is_file()
            m = meshio.read(vtu)
            np.testing.assert_array_equal(m.point_data["w"], f["w"])
    assert sorted(p.name for p in d.iterdir()) == ["beam.pvd"] + [f"beam_{k:05d}.vtu" for k in range(3)]


def test_invalid_array_leaves_no_file(tmp_path: Path) -> None:
    pts = _points(6)
    bad_inputs = [
        {"w": np.zeros(5)},  # wrong length
        {"T": np.zeros((6, 2, 3))},  # unsupported shape
        {"s": np.array(["a"] * 6, dtype=object)},  # not numeric
    ]
    for bad in bad_inputs:
        with pytest.raises(ValueError):
            output.write_vtu(tmp_path / "x.vtu", pts, {"ok": np.ones(6), **bad})
        assert not (tmp_path / "x.vtu").exists()
    with pytest.raises(ValueError):
        output.write_vtu(tmp_path / "x.vtu", np.zeros((6, 4)), {})
    with pytest.raises(ValueError):
        output.write_vtu(tmp_path / "x.vtu", np.zeros((0, 2)), {})
    assert list(tmp_path.iterdir()) == []


def test_failure_during_write_keeps_previous_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pts = _points(6)
    target = tmp_path / "x.vtu"
    output.write_vtu(target, pts, {"w": np.full(6, 0.25)})
    before = target.read_bytes()

    def broken_write(filename: str, mesh: meshio.Mesh, **kw: object) -> None:
        with open(filename, "w") as f:  # a partial file, then a crash
            f.write("<VTKFile type=")
        raise RuntimeError("disk full")

    monkeypatch.setattr(meshio, "write", broken_write)
    with pytest.raises(RuntimeError, match="disk full"):
        output.write_vtu(target, pts, {"w": np.full(6, 0.75)})
    assert target.read_bytes() == before
    assert _leftovers(tmp_path) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.vtu"]


def test_tables_round_trip(tmp_path: Path) -> None:
    rng = np.random.default_rng(2)
    cols = {"U": rng.random(17) * 1e-3, "F": rng.standard_normal(17), "step": np.arange(17)}
    output.write_table_csv(tmp_path / "t.csv", cols)
    df = pd.read_csv(tmp_path / "t.csv")
    assert list(df.columns) == ["U", "F", "step"]
    for k, v in cols.items():
        np.testing.assert_array_equal(df[k].to_numpy(), v)  # exact float64 round trip
    output.write_table_parquet(tmp_path / "t.parquet", cols)
    dq = pd.read_parquet(tmp_path / "t.parquet")
    for k, v in cols.items():
        np.testing.assert_array_equal(dq[k].to_numpy(), v)
    with pytest.raises(ValueError):
        output.write_table_csv(tmp_path / "bad.csv", {"a": np.zeros(3), "b": np.zeros(4)})
    with pytest.raises(ValueError):
        output.write_table_parquet(tmp_path / "bad.parquet", {"a": np.zeros((3, 2))})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.csv", "t.parquet"]
