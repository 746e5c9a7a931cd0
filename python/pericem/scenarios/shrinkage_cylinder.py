"""A6: shrinkage cylinder. Disk r_o = 8 with a core r < r_i = 2h degraded in shrinkage
only (alpha = -0.002, elastic properties pristine), outer surface free.

Rigid modes removed minimally: the centre point is fixed and the point at (r, 0) from
the centre, r = 2 cm, is held on a roller normal to y (rotation). By symmetry both are
reaction-free in the exact solution. The radial displacement is compared with the
plane-strain eigenstrain solution (`analytic.shrinkage_cylinder_u`) away from the
interface (|r - r_i| > h) and the free surface (r < r_o - h), where the non-local
model smooths the solution over about h.
"""

from __future__ import annotations

import numpy as np

from .. import coefficients as _coefficients
from ..analytic import shrinkage_cylinder_u
from ..materials import NOMINAL, pristine_only
from ..problem import disk, fixed, problem, roller, solve_static
from ..provenance import savefig
from . import geometry
from .record import Record, report

R_OUT = geometry.CYLINDER_R_OUT
CENTRE = (R_OUT, R_OUT)


def run(spacing: float = 0.5, neighbours: int = 20, alpha: float = 0.002, coefficients: dict | None = None) -> dict:
    from .. import _core

    h = dict(_core.horizon_table(12.0))[neighbours] * spacing
    r_i = 2.0 * h
    cx, cy = CENTRE
    tiny = 0.1 * spacing
    spec = problem(
        disk(cx, cy, R_OUT),
        spacing,
        [fixed("centre", disk(cx, cy, tiny)), roller("rotation", disk(cx + 2.0, cy, tiny), (0, 1))],
        neighbours=neighbours,
        material=pristine_only(NOMINAL).with_(d_alpha=alpha),
        coefficients=coefficients or _coefficients.values(),
        state=[{"region": disk(cx, cy, r_i), "c": 0.0}],
    )
    res = solve_static(spec, [1.0])
    if res.failures[0] is not None:
        raise RuntimeError(f"A6 solve failed: {res.failures[0]}")
    d = res.points - np.array(CENTRE)
    r = np.linalg.norm(d, axis=1)
    ur = np.where(r > 0, np.einsum("ij,ij->i", res.u, d) / np.where(r > 0, r, 1.0), 0.0)
    # the model's alpha is negative for shrinkage
    exact = shrinkage_cylinder_u(r, r_i, R_OUT, -alpha)
    judged = (np.abs(r - r_i) > h) & (r < R_OUT - h) & (r > 0)
    err = np.abs(ur[judged] - exact[judged]).max() / np.abs(exact).max()
    ut = np.where(r > 0, (d[:, 0] * res.u[:, 1] - d[:, 1] * res.u[:, 0]) / np.where(r > 0, r, 1.0), 0.0)
    return {
        "r": r,
        "u_r": ur,
        "u_exact": exact,
        "r_i": r_i,
        "h": h,
        "max_rel_error": float(err),
        "max_tangential": float(np.abs(ut).max() / np.abs(exact).max()),
        "result": res,
        "spec": spec,
    }


def records(res: dict) -> list[Record]:
    return [
        Record(
            "A6",
            "max |u_r - exact| / max|u| away from interface and surface",
            res["max_rel_error"],
            0.0,
            0.05,
            res["max_rel_error"] <= 0.05,
        ),
        report(
            "A6", "max tangential / max radial displacement", res["max_tangential"], "symmetry of the radial solution"
        ),
    ]


def plot(res: dict, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(res["r"], res["u_r"] * 1e3, ".", ms=2, label="pericem")
    rr = np.linspace(0, R_OUT, 400)
    from ..analytic import shrinkage_cylinder_u as f

    ax.plot(rr, f(rr, res["r_i"], R_OUT, -0.002) * 1e3, "k-", lw=1, label="plane-strain elasticity")
    ax.axvline(res["r_i"], color="0.6", lw=0.5)
    ax.set_xlabel("r [cm]")
    ax.set_ylabel("u_r [1e-3 cm]")
    ax.legend()
    ax.set_title("A6: shrinkage cylinder")
    fig.tight_layout()
    savefig(fig, path, dpi=150)
    plt.close(fig)
