"""Outputs written through a temporary file or directory get the modes that open and
mkdir give under the umask, not tempfile's owner-only 0600 / 0700."""

from __future__ import annotations

import os
import stat

import numpy as np
import pytest

from pericem import coefficients, output
from pericem.output_directory import OutputDirectory
from pericem.studies.study import Study


def _mode(p):
    return stat.S_IMODE(os.stat(p).st_mode)


@pytest.fixture(params=[0o022, 0o002, 0o077])
def umask(request):
    old = os.umask(request.param)
    yield request.param
    os.umask(old)


def test_atomic_outputs_follow_the_umask(tmp_path, umask):
    f, d = 0o666 & ~umask, 0o777 & ~umask
    output.write_table_csv(tmp_path / "t.csv", {"a": np.arange(3.0)})
    assert _mode(tmp_path / "t.csv") == f
    coefficients.save({"c_k": {"value": 9.0}}, tmp_path / "c.toml")
    assert _mode(tmp_path / "c.toml") == f
    OutputDirectory.checked(tmp_path / "run", flag="--out").write(lambda tmp: (tmp / "x.txt").write_text("x"), "test")
    assert _mode(tmp_path / "run") == d and _mode(tmp_path / "run" / "x.txt") == f
    st = Study.create(tmp_path / "s", model="ishigami", sampler="sobol", n=8, seed=1)
    assert _mode(st.path) == d
    for name in ("study.json", "samples.npy"):
        assert _mode(st.path / name) == f
