"""Shared fixtures for the studies tests.

Worker processes (LocalCluster, ``dask worker``, CLI subprocesses) must import pericem:
``subprocess_env`` puts ``<repo>/python`` on PYTHONPATH, and the session sets it in
``os.environ`` as well so LocalCluster's spawned workers inherit it.
"""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PYDIR = REPO / "python"
if str(PYDIR) not in sys.path:
    sys.path.insert(0, str(PYDIR))


def _env_with_pythonpath() -> dict[str, str]:
    env = dict(os.environ)
    parts = [str(PYDIR)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
    env["PYTHONPATH"] = os.pathsep.join(dict.fromkeys(parts))
    return env


@pytest.fixture(scope="session", autouse=True)
def _pythonpath_for_workers():
    old = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = _env_with_pythonpath()["PYTHONPATH"]
    yield
    if old is None:
        os.environ.pop("PYTHONPATH", None)
    else:
        os.environ["PYTHONPATH"] = old


@pytest.fixture()
def subprocess_env() -> dict[str, str]:
    return _env_with_pythonpath()


@pytest.fixture(scope="session")
def client2(_pythonpath_for_workers):
    """One LocalCluster (2 worker processes, 1 thread each) shared by most tests."""
    from distributed import Client, LocalCluster

    cluster = LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=logging.ERROR
    )
    client = Client(cluster)
    yield client
    client.close()
    cluster.close()
