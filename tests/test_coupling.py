"""Chemo-mechanical coupling against independent references: stress-free uniform
shrinkage, bending toward a degraded face, and symmetry of a symmetric problem."""

from __future__ import annotations

import numpy as np

from pericem.coupled import run_coupled
from pericem.materials import NOMINAL
from pericem.problem import disk, fixed, problem, rectangle, roller


def _spec(shape, constraints, sources, t_end, material=NOMINAL, spacing=0.5, dt=0.01):
    prob = problem(shape, spacing, constraints, material=material)
    return {
        "problem": prob,
        "transport": {"dt": dt, "half_steps": 1, "sources": sources, "infiltration": False},
        "run": {"t_max": t_end, "snapshot_times": [t_end - 1e-9]},
    }


def test_uniformly_degrading_free_disk_shrinks_by_alpha_without_stress():
    cx = cy = 3.0
    m = NOMINAL.with_(d_alpha=0.002, dK=0.0)  # constant rate: c = exp(-K t) exactly
    t_end, dt = 0.03, 0.01  # cycles of m dt = 0.01 yr; the last solve is at t_end - dt/2
    sp = _spec(
        disk(cx, cy, 3.0),
        [fixed("centre", disk(cx, cy, 0.05)), roller("rot", disk(cx + 1.0, cy, 0.05), (0, 1))],
        [disk(cx, cy, 10.0)],
        t_end,
        material=m,
        dt=dt,
    )
    r = run_coupled(sp)
    s = r.snapshots[-1]
    assert np.abs(s["c"] - np.exp(-m.K * t_end)).max() < 1e-12  # exact frozen-rate integration
    c_solve = np.exp(-m.K * (t_end - dt / 2))
    alpha = -m.d_alpha * (1 - c_solve)
    d = r.points - [cx, cy]
    rad = np.linalg.norm(d, axis=1)
    sel = rad > 0.5
    ur = np.einsum("ij,ij->i", s["u"][sel], d[sel]) / rad[sel]
    # every bond at its rest length: u = alpha r exactly (to the solver tolerance)
    assert np.abs(ur / rad[sel] - alpha).max() < 1e-6 * abs(alpha)


def test_beam_degraded_on_its_top_face_bends_toward_it():
    # free-free beam, held minimally; water on the top face only: the top shrinks
    L, H = 20.0, 2.0
    sp = _spec(
        rectangle(0, 0, L, H),
        [fixed("mid", disk(L / 2, 0.0, 0.05)), roller("end", disk(L, 0.0, 0.05), (0, 1))],
        [rectangle(-1, H - 0.3, L + 1, H + 1)],
        0.3,
    )
    r = run_coupled(sp)
    u = r.snapshots[-1]["u"]
    x = r.points
    ends = (np.abs(x[:, 1]) < 1e-9) & ((x[:, 0] < 1e-9) | (x[:, 0] > L - 1e-9))
    centre = (np.abs(x[:, 1]) < 1e-9) & (np.abs(x[:, 0] - L / 2) < 1e-9)
    # concave toward the shrinking top: the ends rise relative to the centre
    assert u[ends, 1].mean() - u[centre, 1].mean() > 0


def test_symmetric_problem_keeps_symmetric_fields():
    L, H = 8.0, 4.0
    sp = _spec(
        rectangle(0, 0, L, H),
        [fixed("mid", disk(L / 2, 0.0, 0.05)), roller("top", disk(L / 2, H, 0.05), (1, 0))],
        [disk(L / 2, H / 2, 0.6)],
        0.2,
    )
    r = run_coupled(sp)
    s = r.snapshots[-1]
    x = r.points
    key = {(round(a * 1e6), round(b * 1e6)): i for i, (a, b) in enumerate(x)}
    mirror = np.array([key[(round((L - a) * 1e6), round(b * 1e6))] for a, b in x])
    assert np.abs(s["w"] - s["w"][mirror]).max() < 1e-12
    assert np.abs(s["c"] - s["c"][mirror]).max() < 1e-12
    umax = np.abs(s["u"]).max()
    assert umax > 0
    assert np.abs(s["u"][:, 0] + s["u"][mirror, 0]).max() < 1e-8 * umax
    assert np.abs(s["u"][:, 1] - s["u"][mirror, 1]).max() < 1e-8 * umax
