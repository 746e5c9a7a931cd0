"""The archive keeps a study's done runs as immutable chunks: restoring it on a clone gives
the same store rows, bit for bit; archiving is append-only and deterministic; a damaged
chunk or a conflicting store is refused with nothing written."""

from __future__ import annotations

import gzip
import hashlib
import json
import os

import pytest

from pericem.studies.archive import ArchiveError, archive_study, restore_study
from pericem.studies.cli import main as study_main
from pericem.studies.study import Study
from studies_inprocess import record_in_process as _run


def _rows(study):
    with study.store_readonly() as st:
        return st.raw_rows()


def _sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture
def study(tmp_path):
    return Study.create(tmp_path / "s", model="ishigami", sampler="sobol", n=8, seed=1)


def test_restore_on_a_clone_gives_the_store_rows_bit_for_bit(study, tmp_path):
    n = study.definition.n_rows
    _run(study, range(0, n, 2))
    _run(study, [1])
    a = archive_study(study)
    assert (a.chunk, a.rows, a.total_rows) == ("chunk-00000.jsonl.gz", n // 2 + 1, n // 2 + 1)
    want = _rows(study)
    # a clone has the definition, the samples and the archive, but no store
    study.results_path.unlink()
    r = restore_study(Study.open(study.path))
    assert (r.restored, r.identical, r.created) == (n // 2 + 1, 0, True)
    assert _rows(study) == want
    # restoring again takes nothing: every row is already there and identical
    r = restore_study(study)
    assert (r.restored, r.identical, r.created) == (0, n // 2 + 1, False)


def test_archiving_is_append_only_and_writes_nothing_when_nothing_is_new(study):
    _run(study, range(5))
    first = archive_study(study)
    chunk0 = study.path / "archive" / first.chunk
    sha0 = _sha(chunk0)
    assert archive_study(study).chunk is None
    _run(study, range(5, 9))
    second = archive_study(study)
    assert (second.chunk, second.rows, second.total_rows) == ("chunk-00001.jsonl.gz", 4, 9)
    assert _sha(chunk0) == sha0  # the first chunk's bytes never change
    with gzip.open(study.path / "archive" / second.chunk, "rt") as fh:
        assert [json.loads(line)[0] for line in fh] == [5, 6, 7, 8]
    manifest = json.loads((study.path / "archive" / "manifest.json").read_text())
    assert [(c["rows"], c["first"], c["last"]) for c in manifest["chunks"]] == [(5, 0, 4), (4, 5, 8)]


def test_the_chunk_bytes_depend_only_on_the_rows(tmp_path):
    shas = []
    for name in ("a", "b"):
        s = Study.create(tmp_path / name, model="ishigami", sampler="sobol", n=8, seed=1)
        _run(s, range(7))
        with s.store() as st:  # the same rows: the same finish times too
            with st.transaction() as cur:
                cur.execute("UPDATE samples SET finished_at = 1797000000.25 + idx")
        shas.append(_sha(s.path / "archive" / archive_study(s).chunk))
    assert shas[0] == shas[1]


def test_restore_fills_only_the_rows_a_partial_store_lacks(study, tmp_path):
    _run(study, range(6))
    archive_study(study)
    want = _rows(study)
    # a store that kept only some of the runs (another copy, or an older one)
    os.replace(study.results_path, tmp_path / "full.sqlite")
    s2 = Study.create(tmp_path / "s2", model="ishigami", sampler="sobol", n=8, seed=1)
    _run(s2, [0, 1])
    os.replace(s2.results_path, study.results_path)
    r = restore_study(study)
    assert (r.restored, r.identical, r.created) == (4, 2, False)
    got = _rows(study)
    # the restored rows are the archived ones in every field; the two the store had
    # keep their own record (the same outputs, their own finish time)
    assert got[2:] == want[2:]
    assert [r[8] for r in got[:2]] == [r[8] for r in want[:2]]


def test_a_damaged_chunk_is_refused_with_nothing_written(study):
    _run(study, range(4))
    chunk = study.path / "archive" / archive_study(study).chunk
    study.results_path.unlink()
    data = bytearray(chunk.read_bytes())
    data[-12] ^= 1
    chunk.write_bytes(bytes(data))
    with pytest.raises(ArchiveError, match=r"chunk-00000\.jsonl\.gz: sha256 differs"):
        restore_study(study)
    assert not study.results_path.exists()
    chunk.unlink()
    with pytest.raises(ArchiveError, match="listed in manifest.json but missing"):
        restore_study(study)


def test_a_store_with_other_results_is_refused_with_nothing_written(study):
    _run(study, range(4))
    archive_study(study)
    with study.store() as st:
        with st.transaction() as cur:
            cur.execute("UPDATE samples SET outputs=? WHERE idx=2", (json.dumps({"y": 0.5}),))
            cur.execute("UPDATE samples SET status='pending', outputs=NULL WHERE idx=3")
    before = _rows(study)
    with pytest.raises(ArchiveError, match=r"1 sample\(s\) done in the store have other outputs"):
        restore_study(study)
    assert _rows(study) == before  # sample 3 was not restored either


def test_the_cli_archives_restores_and_tells_a_clone_what_to_do(study, capsys):
    _run(study, range(3))
    assert study_main(["archive", str(study.path)]) == 0
    assert "wrote chunk-00000.jsonl.gz: 3 run(s)" in capsys.readouterr().out
    study.results_path.unlink()
    assert study_main(["status", str(study.path)]) == 2
    assert "run `pericem study restore" in capsys.readouterr().err
    assert study_main(["restore", str(study.path), "--dry-run"]) == 0
    assert "would restore 3 run(s) into a new store" in capsys.readouterr().out
    assert not study.results_path.exists()
    assert study_main(["restore", str(study.path)]) == 0
    out = capsys.readouterr().out
    assert "restored 3 run(s) into a new store" in out and f"3/{study.definition.n_rows} done" in out


def test_a_second_archive_at_the_same_time_is_refused(study):
    import fcntl

    from pericem.studies.study import StudyBusyError

    _run(study, range(3))
    (study.path / "archive").mkdir()
    fd = os.open(study.path / "archive" / ".lock", os.O_RDWR | os.O_CREAT)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        with pytest.raises(StudyBusyError, match="being written by another archive"):
            archive_study(study)
    finally:
        os.close(fd)
    assert archive_study(study).rows == 3  # and once the other is done, it goes ahead
