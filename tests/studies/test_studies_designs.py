"""Input table and sample designs (OAT, Sobol'/Saltelli, LHS)."""

from __future__ import annotations

import numpy as np
import pytest

from pericem.studies.inputs import COLUMN_INPUTS, InputSpec, InputTable
from pericem.studies.samplers import (
    PrefixMismatchError,
    extend_sobol_design,
    lhs_design,
    make_design,
    oat_design,
    oat_labels,
    sobol_design,
    sobol_rows,
)

# The table of STUDIES.md, typed in again here (not imported) so a typo in inputs.py fails.
SPEC_TABLE = {
    "E": (23, 34, "GPa"),
    "dE": (-20, -18, "GPa"),
    "K_Ic": (2.5, 3.0, "MPa cm^1/2"),
    "dK_Ic": (-0.8, -0.7, "MPa cm^1/2"),
    "sigma_c": (30, 41, "MPa"),
    "dsigma_c": (-9, -8, "MPa"),
    "D": (0.026, 3.7, "cm^2/yr"),
    "dD": (5.8, 24.8, "cm^2/yr"),
    "K": (18, 33, "1/yr"),
    "dK": (29, 33, "1/yr"),
    "d_alpha": (0.0018, 0.0022, "-"),
}


def test_column_inputs_match_spec_table():
    assert COLUMN_INPUTS.names == list(SPEC_TABLE)
    for spec in COLUMN_INPUTS:
        lo, hi, unit = SPEC_TABLE[spec.name]
        assert (spec.lower, spec.upper, spec.unit) == (lo, hi, unit)


def test_input_table_rejects_bad_bounds_and_duplicates():
    with pytest.raises(ValueError, match="lower < upper"):
        InputSpec("x", 1.0, 1.0, "-")
    with pytest.raises(ValueError, match="duplicate"):
        InputTable((InputSpec("x", 0, 1, "-"), InputSpec("x", 0, 2, "-")))
    t = InputTable.from_list(COLUMN_INPUTS.to_list())
    assert t == COLUMN_INPUTS


def test_oat_design_has_23_rows_one_input_moved_each():
    m = oat_design(COLUMN_INPUTS)
    assert m.shape == (23, 11)
    mid = (COLUMN_INPUTS.lower + COLUMN_INPUTS.upper) / 2
    np.testing.assert_array_equal(m[0], mid)
    labels = oat_labels(COLUMN_INPUTS)
    assert len(labels) == 23 and labels[0] == (None, "mid")
    for r in range(1, 23):
        name, bound = labels[r]
        k = COLUMN_INPUTS.names.index(name)
        moved = np.flatnonzero(m[r] != mid)
        assert moved.tolist() == [k]
        expected = COLUMN_INPUTS.lower[k] if bound == "lower" else COLUMN_INPUTS.upper[k]
        assert m[r, k] == expected
    # every (input, bound) pair appears exactly once
    assert len(set(labels[1:])) == 22


@pytest.mark.parametrize("n", [7, 64, 250])
def test_lhs_one_sample_per_stratum_in_every_dimension(n):
    m = lhs_design(COLUMN_INPUTS, n, seed=3)
    assert m.shape == (n, 11)
    u = (m - COLUMN_INPUTS.lower) / (COLUMN_INPUTS.upper - COLUMN_INPUTS.lower)
    strata = np.floor(u * n).astype(int)
    for j in range(11):
        assert sorted(strata[:, j].tolist()) == list(range(n)), COLUMN_INPUTS.names[j]


def test_lhs_is_seeded():
    a = lhs_design(COLUMN_INPUTS, 20, seed=5)
    np.testing.assert_array_equal(a, lhs_design(COLUMN_INPUTS, 20, seed=5))
    assert not np.array_equal(a, lhs_design(COLUMN_INPUTS, 20, seed=6))


def test_sobol_design_size_and_saltelli_structure():
    d, n = 11, 32
    m = sobol_design(COLUMN_INPUTS, n, seed=11)
    assert m.shape == (sobol_rows(n, d), d) == (n * 24, 11)
    assert np.all(m >= COLUMN_INPUTS.lower) and np.all(m <= COLUMN_INPUTS.upper)
    step = 2 * d + 2
    for k in range(n):
        block = m[k * step : (k + 1) * step]
        a, b = block[0], block[-1]
        for i in range(d):
            ab, ba = block[1 + i], block[1 + d + i]
            # AB_i: A with column i from B;  BA_i: B with column i from A
            expect_ab = a.copy()
            expect_ab[i] = b[i]
            expect_ba = b.copy()
            expect_ba[i] = a[i]
            np.testing.assert_array_equal(ab, expect_ab)
            np.testing.assert_array_equal(ba, expect_ba)


@pytest.mark.parametrize("n", [4, 16, 256])
def test_sobol_design_is_prefix_extensible(n):
    small = sobol_design(COLUMN_INPUTS, n, seed=2)
    big = sobol_design(COLUMN_INPUTS, 2 * n, seed=2)
    assert big.shape[0] == 2 * small.shape[0]
    np.testing.assert_array_equal(big[: small.shape[0]], small)  # bit for bit
    np.testing.assert_array_equal(extend_sobol_design(COLUMN_INPUTS, small, 2 * n, 2), big)
    # the new rows are new points, not copies
    assert not np.isin(big[small.shape[0] :: 24, 0], small[::24, 0]).any()


def test_extend_refuses_a_foreign_prefix():
    other = sobol_design(COLUMN_INPUTS, 8, seed=1)
    with pytest.raises(PrefixMismatchError):
        extend_sobol_design(COLUMN_INPUTS, other, 16, seed=2)


def test_make_design_argument_checks():
    assert make_design("oat", COLUMN_INPUTS, None, None).n_rows == 23
    with pytest.raises(ValueError, match="n: not used by sampler oat"):
        make_design("oat", COLUMN_INPUTS, 10, 0)
    with pytest.raises(ValueError, match="sampler"):
        make_design("grid", COLUMN_INPUTS, 10, 0)
