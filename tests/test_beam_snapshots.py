"""B beam demonstration: the field snapshots (SCENARIOS.md B) and their pictures.

Quick beam: s = 1 cm, 4 yr, no shrinkage, published window (U = 0.001 cm in 80 increments),
a snapshot every 10 increments = 0.000125 cm of load-point displacement. The beam lies on
supports at the bottom face (y = 0, x = 8 and 72), is pushed down at the top centre
(x = 40, y = 10), and the notch cuts up from the bottom face to y = 1 at x = 40, where
water is held at w = 1.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pericem.materials import NOMINAL
from pericem.scenarios import beam_demo, bending


@pytest.fixture(scope="module")
def quick_run() -> dict:
    return beam_demo.run(4.0, 0.0, spacing=1.0, snapshot_every=beam_demo.SNAPSHOT_EVERY)


@pytest.fixture(scope="module")
def fields(quick_run):
    return beam_demo.snapshot_fields(quick_run)


def _at(points: np.ndarray, x: float, y: float) -> int:
    i = int(np.argmin(np.hypot(points[:, 0] - x, points[:, 1] - y)))
    assert np.hypot(*(points[i] - (x, y))) < 1e-9, f"no point at ({x}, {y})"
    return i


def test_interval_is_the_specs(quick_run, fields) -> None:
    # 0.000125 cm of displacement per snapshot = 10 increments of 0.001/80 cm
    assert beam_demo.SNAPSHOT_EVERY == 10
    _, snaps = fields
    assert len(snaps) == 8
    np.testing.assert_allclose([s["U"] for s in snaps], 0.000125 * np.arange(1, 9), rtol=1e-9)
    # the load point really moved by U (penalty pin: to about 1e-6 relative)
    P = quick_run["result"].points
    lp = _at(P, bending.LOAD_X, bending.HEIGHT)
    for snp, s in zip(quick_run["result"].snapshots, snaps):
        assert snp["u"][lp, 1] == pytest.approx(-s["U"], rel=1e-4)


def test_plot_snapshots_writes_png(quick_run, tmp_path: Path) -> None:
    path = tmp_path / "B_snapshots_none_4yr.png"
    key = beam_demo.plot_snapshots(quick_run, path, "quick beam, 4 yr", max_panels=6)
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
    import matplotlib.image as mpimg

    img = mpimg.imread(path)
    assert img.shape[0] > 300 and img.shape[1] > 300 and float(img[..., :3].std()) > 0.05
    # 6 of 8 rows, evenly chosen, first and last included
    assert key["shown"] == 6 and key["total"] == 8
    labels = [s["label"] for s in key["snapshots"]]
    assert labels[0] == "cycle=10" and labels[-1] == "cycle=80"
    assert key["interval_cm"] == pytest.approx(0.000125)
    assert key["f11_limit"] == pytest.approx(1e-5)
    for s in key["snapshots"]:
        assert s["min_f11"] < 0 < s["max_f11"] and 0 < s["max_w"] <= 1


def test_water_stays_in_range_and_total_grows(quick_run, fields) -> None:
    P, snaps = fields
    src = (np.abs(P[:, 0] - bending.LOAD_X) <= 1.0) & (P[:, 1] <= 1.0)
    assert src.any()
    means = []
    for s in snaps:
        w = s["w"]
        # explicit diffusion within its stable step is a convex combination: 0 <= w <= 1
        assert w.min() >= 0.0 and w.max() <= 1.0 + 1e-12
        np.testing.assert_allclose(w[src], 1.0)
        means.append(w.mean())
    # the bond sums conserve water and the sources hold the maximum (1), so the total
    # water can only grow (pointwise w may dip where the reaction raises D(c))
    assert np.all(np.diff(means) > 0)
    assert means[-1] > 3 * means[0]
    # after 4 yr the water is still near the notch: the beam ends are dry
    for s in snaps:
        assert s["w"][P[:, 0] < 20].max() < 1e-3 and s["w"][P[:, 0] > 60].max() < 1e-3


def test_fields_are_mirror_symmetric(fields) -> None:
    # geometry, supports, load and notch are symmetric about x = 40
    P, snaps = fields
    mirror = np.array([_at(P, 2 * bending.LOAD_X - x, y) for x, y in P])
    for s in snaps:
        np.testing.assert_allclose(s["w"][mirror], s["w"], atol=1e-9)
        np.testing.assert_allclose(s["f11"][mirror], s["f11"], atol=1e-9 * np.abs(s["f11"]).max())


def test_bending_signs_and_beam_theory(fields) -> None:
    P, snaps = fields
    tip = _at(P, 40.5, 1.5)  # bottom, just above the notch tip
    top = _at(P, 40.0, 10.0)  # top fibre under the load
    bot20, top20 = _at(P, 20.0, 0.0), _at(P, 20.0, 10.0)
    e, h = NOMINAL.E, bending.HEIGHT
    ratios = []
    for s in snaps:
        f = s["f11"]
        # sagging: tension at the bottom (most at the notch tip), compression at the top
        assert f[tip] > 0 and f[top] < 0
        assert f[bot20] > 0 and f[top20] < 0
        assert f[tip] == pytest.approx(f.max(), rel=1e-9)
        # at x = 20 the beam is dry and pristine: Euler-Bernoulli gives
        # f11(y) = M (h/2 - y) / (E h^3 / 12), M = (F/2)(20 - 8) from the measured reaction
        assert s["w"][bot20] < 1e-3
        m = 0.5 * s["force"] * (20.0 - bending.SUPPORTS[0])
        beam = [
            f[_at(P, 20.0, y)] / (12 * m * (h / 2 - y) / (e * h**3)) for y in (1.0, 2.0, 3.0, 4.0, 6.0, 7.0, 8.0, 9.0)
        ]
        # interior fibres: within 6 % of beam theory at every height (measured 2-5 % low at
        # s = 1: shear deformation 12 cm from the support and the discrete gradient)
        assert np.all(np.abs(np.array(beam) - 1) < 0.06), beam
        # neutral axis at mid-height
        assert abs(f[_at(P, 20.0, 5.0)]) < 0.02 * abs(f[bot20])
        ratios.append(f[bot20] / (6 * m / (e * h**2)))
    ratios = np.array(ratios)
    # the surface fibre sits below the interior ones (the peridynamic surface effect: a
    # face node misses half its family; measured 0.863), but not by more than 20 %
    assert np.all((ratios > 0.8) & (ratios < 0.95)), ratios
    # linear elastic there: strain proportional to the reaction force at every snapshot
    assert np.ptp(ratios) < 0.02 * ratios.mean()
    # the first snapshot (U = 1/8 of the window) is small beside the last
    first, last = np.abs(snaps[0]["f11"]).max(), np.abs(snaps[-1]["f11"]).max()
    assert first < 0.25 * last
    # the softer degraded zone round the notch concentrates strain more as it grows
    assert snaps[-1]["f11"][tip] / snaps[0]["f11"][tip] > snaps[-1]["U"] / snaps[0]["U"]
