"""First cracking as a crack of stated lengths (`drivers/first_crack.rs`) on the nominal
column, against an independent NumPy reading of the same run's fields."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pericem.problem import build_body, rectangle
from pericem.scenarios import column

LENGTHS = (0.5, 1.0, 2.0)
HALF_CYCLE = 0.001  # the equilibrium of a cycle is at its middle (t_f's convention)


@pytest.fixture(scope="module")
def run():
    return column.run(snapshot_times=(0.1, 0.45, 0.5), record_cycles=True, crack_lengths=LENGTHS)


def _crack_length(body: dict, mech: np.ndarray, intact: np.ndarray) -> float:
    """3 pi / (4 h) sum_I phi_I dV, phi_I = 1 - intact bonds / mechanical bonds of I,
    each bond weighted by its quadrature fraction (dV = s^2 / 2, the close-packed
    lattice's point volume)."""
    n = body["points"].shape[0]
    i, j = body["bonds"][:, 0], body["bonds"][:, 1]
    f = np.asarray(body["fraction"], dtype=float)
    init = np.bincount(i, mech * f, n) + np.bincount(j, mech * f, n)
    now = np.bincount(i, intact * f, n) + np.bincount(j, intact * f, n)
    phi = np.where(init > 0, 1.0 - now / np.where(init > 0, init, 1.0), 0.0)
    return 3.0 * math.pi / (4.0 * body["horizon"]) * phi.sum() * body["dv"]


@pytest.fixture(scope="module")
def partial_run():
    return column.run(
        snapshot_times=(0.1, 0.45, 0.5), record_cycles=True, crack_lengths=LENGTHS, quadrature="partial_volumes"
    )


@pytest.mark.parametrize("quadrature", ["points", "partial_volumes"])
def test_the_recorded_crack_length_is_the_damage_integral_of_the_fields(quadrature, run, partial_run):
    if quadrature == "partial_volumes":
        run = partial_run
    body = build_body(rectangle(0, 0, column.WIDTH, column.HEIGHT), 0.5, 20, quadrature=quadrature)
    snaps = {round(s["time"], 6): s for s in run.snapshots}
    mech = snaps[0.1]["intact"].astype(float)  # nothing is broken before t_f = 0.419
    assert mech.size == body["bonds"].shape[0]
    for t in (0.45, 0.5):
        k = int(np.argmin(np.abs(run.cycles["time"] - t)))
        expected = _crack_length(body, mech, snaps[t]["intact"].astype(float))
        assert expected > 0.0
        assert run.cycles["crack_length"][k] == pytest.approx(expected, rel=1e-12)


def test_each_first_crack_time_interpolates_the_cycles_where_its_length_is_crossed(run):
    t = run.cycles["time"] - HALF_CYCLE
    length = run.cycles["crack_length"]
    assert np.all(np.diff(length) >= 0.0)  # damage only grows
    for target, got in zip(LENGTHS, run.t_crack):
        k = int(np.argmax(length >= target))
        assert length[k] >= target > length[k - 1]
        expected = t[k - 1] + (target - length[k - 1]) / (length[k] - length[k - 1]) * (t[k] - t[k - 1])
        assert got == pytest.approx(expected, rel=1e-12)


def test_first_crack_times_lie_between_the_first_break_and_failure_in_order(run):
    assert run.t_f <= run.t_crack[0] <= run.t_crack[1] <= run.t_crack[2] <= run.t_F


def test_asking_for_crack_lengths_changes_no_other_result(run):
    plain = column.run()
    assert (plain.t_f, plain.t_F, plain.criterion) == (run.t_f, run.t_F, run.criterion)
    assert plain.t_crack == []
    assert plain.stats["bonds_broken"] == run.stats["bonds_broken"]


def test_a_length_that_is_not_positive_is_refused_naming_the_field():
    from pericem.coupled import run_coupled

    sp = column.spec(crack_lengths=(1.0, -0.5), t_max=0.01)
    with pytest.raises(ValueError, match=r"run\.crack_lengths\[1\]"):
        run_coupled(sp)
