"""Lattices other than the spec's (N = 20, s = 0.5): the A7 held layers keep their
effective Dirichlet radii within a tenth of a horizon of R_i and R_o (a boundary layer
is a horizon deep), the C_d record says when its search failed, and the horizon series
refuses a lattice without its own coefficients."""

from __future__ import annotations

import numpy as np
import pytest

from pericem import coefficients
from pericem.scenarios import column_horizon, radial_diffusion as a7


def _effective_radii(spacing: float, neighbours: int) -> tuple[float, float, float]:
    r = a7.run(c_d=1.0 / a7.lattice_factor(neighbours), spacing=spacing, neighbours=neighbours)
    return r["R_i_effective"], r["R_o_effective"], r["horizon"]


@pytest.mark.parametrize("neighbours, spacing", [(20, 0.5), (44, 1.0 / 3.0)])
def test_a7_effective_boundaries_lie_within_a_tenth_of_a_horizon(neighbours, spacing):
    # the steady state does not depend on C_d; its log fit places the held layers'
    # effective Dirichlet radii, to be compared with the scenario's R_i = 1, R_o = 11
    ri, ro, h = _effective_radii(spacing, neighbours)
    assert abs(ri - a7.R_I) < 0.1 * h, (ri, h)
    assert abs(ro - a7.R_O) < 0.1 * h, (ro, h)


def test_a7_held_edges_at_half_the_lattice_spacing_would_miss_at_n44(monkeypatch):
    # the rule replaced in session 15: the held edge at s/2 of the lattice in use moves
    # the effective inner radius by more than a tenth of a horizon on the finer lattice
    s = 1.0 / 3.0
    monkeypatch.setattr(a7, "HELD_EDGE", s / 2)
    ri, _, h = _effective_radii(s, 44)
    assert abs(ri - a7.R_I) > 0.1 * h, (ri, h)


def test_a7_spec_lattice_is_unchanged_by_the_held_edge_rule():
    # at s = 0.5 the edge in cm and s/2 are the same number, so N = 20's calibration
    # stands: a fresh calibration finds the packaged C_d again (to the search's xatol)
    assert a7.HELD_EDGE == 0.5 / 2
    packaged = coefficients.load(coefficients.DEFAULT_PATH)["c_d"]
    assert packaged["calibrated"] and "s = 0.5, N = 20" in packaged["scenario"]
    assert abs(a7.calibrate_c_d(0.5, 20)["value"] - packaged["value"]) <= 1e-3


def test_a7_calibration_on_the_bracket_edge_is_not_called_calibrated():
    rec = a7.calibrate_c_d(0.5, 20, bracket=(5.0, 5.3))  # the optimum (5.70) lies outside
    assert rec["bracket_edge"] is True
    assert rec["calibrated"] is False


def test_a7_bracket_of_another_lattice_is_centred_on_its_bulk_value():
    lo, hi = a7.default_bracket(44)
    bulk = 1.0 / a7.lattice_factor(44)
    assert lo < bulk < hi
    assert np.isclose(np.sqrt(lo * hi), bulk, rtol=0.05)


def test_horizon_series_pairs_keep_the_horizon_and_divide_the_column():
    h0 = column_horizon.horizon(*column_horizon.SERIES[0])
    for n, s in column_horizon.SERIES:
        assert abs(column_horizon.horizon(n, s) / h0 - 1) < 0.021
        for length in (4.0, 24.0):
            assert abs(length / s - round(length / s)) < 1e-9


def test_horizon_series_refuses_a_lattice_without_its_coefficients(tmp_path, monkeypatch):
    monkeypatch.setenv("PERICEM_COEFFICIENTS", str(tmp_path / "missing.toml"))
    with pytest.raises(ValueError, match=r"neighbours: 44 has no coefficient file"):
        column_horizon.run_row(44, 1.0 / 3.0, t_max=0.01)
    monkeypatch.setenv("PERICEM_COEFFICIENTS", str(coefficients.DEFAULT_PATH))
    with pytest.raises(ValueError, match=r"neighbours: 44, but .* calibrated at N = 20"):
        column_horizon.run_row(44, 1.0 / 3.0, t_max=0.01)


def test_first_break_moves_little_at_a_fixed_horizon_but_collapses_at_a_fixed_neighbour_count():
    # docs/COLUMN.md: with each lattice's bulk C_d (1/g, an exact shell sum), t_f moves
    # by under 10 % from (N, s) = (20, 1/2) to (44, 1/3) at the same horizon (and stays
    # within -16 % ... +5 % up to N = 120, too slow for a test), while the same
    # refinement at N = 20 (the horizon shrinking with s) shortens it about 4x
    from pericem.scenarios import column

    def t_f(n, s):
        return column_horizon.run_row(n, s, overrides={"c_d": 1.0 / a7.lattice_factor(n)}, t_max=0.45)["t_f"]

    fixed_horizon = t_f(44, 1.0 / 3.0) / t_f(20, 0.5)
    fixed_n = column.run(spacing=1.0 / 3.0, t_max=0.45).t_f / column.run(t_max=0.45).t_f
    assert abs(fixed_horizon - 1.0) < 0.1, fixed_horizon
    assert fixed_n < 0.3, fixed_n


def test_d_perturbation_rows_are_ordered_and_the_first_break_falls_with_d():
    # faster transport wets the flaw's neighbours sooner: t_f cannot rise with D
    rows = column_horizon.d_perturbations(20, 0.5, factors=(0.98, 1.0, 1.02), t_max=0.45)
    assert [r["D_factor"] for r in rows] == [0.98, 1.0, 1.02]
    t_f = [r["t_f"] for r in rows]
    assert t_f[0] > t_f[1] > t_f[2], t_f


def test_horizon_row_refuses_an_unknown_coefficient_override_by_name():
    with pytest.raises(ValueError, match=r"overrides: \['c_x'\] unknown; allowed: \['c_c', 'c_d', 'c_k', 'c_t'\]"):
        column_horizon.run_row(20, 0.5, overrides={"c_x": 1.0}, t_max=0.01)
