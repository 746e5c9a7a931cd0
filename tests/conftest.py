"""Suite-wide isolation: every test (and every CLI subprocess it starts, which inherits
the environment) sees an empty per-user data folder of its own, so the suite never
reads a developer's calibrations from ~/.local/share/pericem nor writes there
(`pericem.coefficients.user_dir`)."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session", autouse=True)
def _private_user_data_dir(tmp_path_factory):
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("PERICEM_DATA_DIR", str(tmp_path_factory.mktemp("pericem-user-data")))
        yield
