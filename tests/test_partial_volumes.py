"""Partial-volume quadrature from Python: the column's option, and the fractions of the
body against an independent sampling of the lattice cells."""

from __future__ import annotations

import numpy as np
import pytest

from pericem.problem import build_body, rectangle
from pericem.scenarios import column


def test_the_columns_quadrature_option_is_checked_by_its_field():
    assert column.check_options({"quadrature": "partial_volumes"})["quadrature"] == "partial_volumes"
    with pytest.raises(ValueError, match="quadrature"):
        column.check_options({"quadrature": "exact"})


def test_the_fractions_are_the_cells_share_inside_the_horizon_by_sampling():
    s = 0.5
    b = build_body(rectangle(0, 0, 6, 6), s, 20, quadrature="partial_volumes")
    x, bonds, frac, h = b["points"], b["bonds"], np.asarray(b["fraction"]), b["horizon"]
    assert np.all((frac > 0) & (frac <= 1))
    # a uniform sample of the diamond cell |dx| + |dy| <= s/2
    rng = np.random.default_rng(7)
    u = rng.uniform(-s / 2, s / 2, size=(400_000, 2))
    cell = u[np.abs(u).sum(axis=1) <= s / 2]
    xi = x[bonds[:, 1]] - x[bonds[:, 0]]
    cut = np.flatnonzero(frac < 1)
    for k in cut[:: max(1, cut.size // 40)]:
        sampled = np.mean(np.hypot(*(xi[k] + cell).T) <= h)
        # binomial standard error below 1e-3 with ~200,000 samples
        assert sampled == pytest.approx(frac[k], abs=4e-3), (xi[k], sampled, frac[k])
    whole = frac == 1
    assert np.all(np.hypot(*xi[whole].T) + s / 2 <= h * (1 + 1e-9) + 1e-12)
