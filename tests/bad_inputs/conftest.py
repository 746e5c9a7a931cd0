"""Fixtures of the bad-input suite; the harness itself is `bad_input_harness.py`."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture()
def workdir(tmp_path: Path) -> Path:
    """An empty working folder for one case."""
    d = tmp_path / "work"
    d.mkdir()
    return d
