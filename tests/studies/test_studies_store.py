"""Results store (SQLite, WAL) and export round-trip."""

from __future__ import annotations

import math
import sqlite3

import numpy as np
import pandas as pd
import pytest

from pericem.studies.execution import run_batch
from pericem.studies.store import ResultStore, SampleResult, read_export, to_xarray
from pericem.studies.study import Study


def _store(tmp_path, n=5):
    m = np.arange(2 * n, dtype=float).reshape(n, 2) / 7.0
    return ResultStore.create(tmp_path / "r.sqlite", ["a", "b"], m), m


def test_store_is_wal_with_one_pending_row_per_sample(tmp_path):
    st, m = _store(tmp_path)
    with st:
        assert st._conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        c = st.counts()
        assert (c.total, c.pending, c.done, c.failed) == (5, 5, 0, 0)
        df = st.to_dataframe()
        np.testing.assert_array_equal(df[["a", "b"]].to_numpy(), m)  # inputs exact via JSON


def test_done_rows_are_never_overwritten_and_batches_are_atomic(tmp_path):
    st, _ = _store(tmp_path)
    with st:
        st.record_batch(
            [SampleResult(0, "done", {"y": 1.5}, None, 0.1, "w1"), SampleResult(1, "failed", None, "boom", 0.1, "w1")]
        )
        # a duplicate delivery of sample 0 must not change it; failed 1 may be replaced
        n = st.record_batch(
            [
                SampleResult(0, "done", {"y": 99.0}, None, 0.1, "w2"),
                SampleResult(1, "done", {"y": 2.5}, None, 0.1, "w2"),
            ]
        )
        assert n == 1
        df = st.to_dataframe().set_index("sample")
        assert df.loc[0, "y"] == 1.5 and df.loc[0, "worker"] == "w1"
        assert df.loc[1, "y"] == 2.5 and df.loc[1, "attempts"] == 2
        # a batch that fails half-way leaves nothing behind
        bad = SampleResult(3, "done", {"y": 4.0}, None, 0.1, "w")
        object.__setattr__(bad, "status", "weird")  # violates the CHECK constraint in SQL
        with pytest.raises(sqlite3.IntegrityError):
            st.record_batch([SampleResult(2, "done", {"y": 3.0}, None, 0.1, "w"), bad])
        assert st.counts().done == 2  # sample 2 rolled back with the batch
    with ResultStore.open_readonly(tmp_path / "r.sqlite") as ro:
        assert ro.counts().done == 2
        with pytest.raises(PermissionError):
            ro.record_batch([])


def test_readonly_reader_sees_commits_while_writer_is_open(tmp_path):
    st, _ = _store(tmp_path)
    with st, ResultStore.open_readonly(tmp_path / "r.sqlite") as ro:
        assert ro.counts().done == 0
        st.record_batch([SampleResult(4, "done", {"y": 0.0}, None, 0.0, "w")])
        assert ro.counts().done == 1


def test_float_outputs_round_trip_bit_exact(tmp_path):
    st, _ = _store(tmp_path, n=3)
    values = [0.1 + 0.2, math.pi * 1e-300, float.fromhex("0x1.fffffffffffffp+1023")]
    with st:
        st.record_batch([SampleResult(i, "done", {"y": v}, None, 0.0, "w") for i, v in enumerate(values)])
        got = st.to_dataframe()["y"].to_list()
    assert [v.hex() for v in got] == [v.hex() for v in values]


def _toy_study_results(tmp_path, n, seed):
    """A toy_column LHS study (t_max 1 yr: floats, NaN, strings, booleans), its sample
    matrix and its run results, not yet recorded."""
    study = Study.create(tmp_path / "s", model="toy_column", sampler="lhs", n=n, seed=seed, options={"t_max": 1.0})
    m = study.samples()
    res = run_batch("toy_column", study.definition.options, study.inputs.names, np.arange(n), m)
    return study, m, res


def test_export_round_trip_parquet_and_csv(tmp_path):
    # toy_column with a low t_max gives floats, NaN, strings and booleans
    study, m, res = _toy_study_results(tmp_path, n=40, seed=4)
    res[3] = SampleResult(3, "failed", None, "Traceback ...\nRuntimeError: x", 0.0, "w")
    with study.store() as st:
        st.record_batch(res)
    df = study.dataframe()
    assert df["censored"].dtype == object or str(df["censored"].dtype) == "boolean"
    assert df["censored"].sum() > 0 and df["t_F"].isna().sum() > 1
    for fmt in ("parquet", "csv"):
        out = tmp_path / f"out.{fmt}"
        with study.store_readonly() as ro:
            ro.export(out, fmt)
        back = read_export(out)
        assert list(back.columns) == list(df.columns)
        assert len(back) == len(df)
        for col in ["sample", "wall_s", "finished_at", *study.inputs.names, "t_f", "t_F"]:
            np.testing.assert_array_equal(back[col].to_numpy(float), df[col].to_numpy(float), err_msg=f"{fmt} {col}")
        for col in ["status", "criterion"]:
            assert back[col].fillna("").astype(str).tolist() == df[col].fillna("").astype(str).tolist()
        cens = pd.array(back["censored"].tolist(), dtype="boolean")
        assert cens.fillna(False).tolist() == pd.array(df["censored"].tolist(), dtype="boolean").fillna(False).tolist()
        assert back.loc[3, "status"] == "failed" and "RuntimeError" in back.loc[3, "error"]


def test_results_load_as_an_xarray_dataset_bit_exact(tmp_path):
    study, m, res = _toy_study_results(tmp_path, n=12, seed=5)
    with study.store() as st:
        st.record_batch(res)
    df = study.dataframe()
    ds = study.dataset()
    assert ds.sizes["sample"] == 12 and ds.attrs["inputs"] == list(study.inputs.names)
    np.testing.assert_array_equal(ds["sample"].to_numpy(), df["sample"].to_numpy())
    for col in [*study.inputs.names, "t_f", "t_F", "wall_s"]:
        np.testing.assert_array_equal(ds[col].to_numpy().astype(float), df[col].to_numpy(float), err_msg=col)
    # the inputs are exactly the sample matrix written before the runs
    np.testing.assert_array_equal(np.column_stack([ds[n].to_numpy() for n in ds.attrs["inputs"]]), m)
    # an export loads back into the same dataset
    out = tmp_path / "r.parquet"
    with study.store_readonly() as ro:
        ro.export(out, "parquet")
    back = to_xarray(read_export(out), study.inputs.names)
    np.testing.assert_array_equal(back["t_F"].to_numpy().astype(float), ds["t_F"].to_numpy().astype(float))
    with pytest.raises(ValueError, match="sample"):
        to_xarray(df.drop(columns="sample"))


def test_status_reports_the_recent_rate_and_what_is_left_at_it(tmp_path, capsys):
    from pericem.studies.cli import main as study_main

    study = Study.create(tmp_path / "s", model="ishigami", sampler="sobol", n=8, seed=1)
    assert study.status()["recent"] is None  # nothing has finished
    n = study.definition.n_rows
    t0 = 1.8e9
    with study.store() as st:  # 20 runs finished 0.5 s apart: 2 runs/s
        st.put_done((i, '{"y": 1.0}', 0.1, "w", 1, t0 + 0.5 * i) for i in range(20))
    r = study.status(recent_runs=10)["recent"]
    assert r["runs"] == 10 and r["first_finished"] == t0 + 5.0 and r["last_finished"] == t0 + 9.5
    assert r["runs_per_s"] == pytest.approx(2.0)
    assert r["pending_s_at_rate"] == pytest.approx((n - 20) / 2.0)
    assert study_main(["status", str(study.path)]) == 0
    assert f"the {n - 20} pending would take" in capsys.readouterr().out
