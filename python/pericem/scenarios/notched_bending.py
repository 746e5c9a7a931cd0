"""A4: notched three-point bending: peak load and fracture toughness.

The A3 beam with a slit notch of depth a = 1 cm rising from the bottom centre (x = 40):
width 0.1 s, so the points on the centre column below the tip are removed and the
bonds crossing it are cut (symmetric about x = 40). Load by centre displacement in
equal increments until the load has dropped below `stop_fraction` of its peak.
K_I at peak from the SENB relation of SCENARIOS.md A4 (`analytic.stress_intensity_3pb`).
No-fail zones (bonds with an end within `no_fail_radius` of a support or load point
never break) keep fracture at the notch and away from the pins.
"""

from __future__ import annotations

import time

import numpy as np

from .. import coefficients as _coefficients
from ..analytic import stress_intensity_3pb
from ..materials import NOMINAL
from ..problem import disk, slit, solve_static
from . import bending
from .record import Record, relative, report

NOTCH_DEPTH = 1.0


def spec(spacing: float = 0.5, coefficients: dict | None = None, no_fail_radius: float = 1.5, breakage: dict | None = None,
         material=NOMINAL, compression_limit: bool = True, **kw) -> dict:
    x = bending.LOAD_X
    return bending.spec(
        spacing,
        displacement=1.0,  # load factor = centre displacement [cm]
        coefficients=coefficients,
        slits=[slit((x, -1.0), (x, NOTCH_DEPTH), 0.1 * spacing)],
        material=material.with_(dE=0.0, dK_Ic=0.0, dsigma_c=0.0, d_alpha=0.0),
        tension_limit=True,
        compression_limit=compression_limit,
        no_fail=[disk(px, py, no_fail_radius) for px, py in ((bending.SUPPORTS[0], 0.0), (bending.SUPPORTS[1], 0.0), (x, bending.HEIGHT))],
        breakage=breakage,
        **kw,
    )


def run(spacing: float = 0.5, coefficients: dict | None = None, increment: float = 5e-5, max_displacement: float = 0.01,
        stop_fraction: float = 0.3, no_fail_radius: float = 1.5, breakage: dict | None = None) -> dict:
    sp = spec(spacing, coefficients, no_fail_radius, breakage)
    steps = np.arange(1, int(round(max_displacement / increment)) + 1) * increment
    t0 = time.perf_counter()
    res = solve_static(sp, steps, stop_after_drop=("load", 1, stop_fraction))
    wall = time.perf_counter() - t0
    force = -res.reactions[:, res.constraint_names.index("load"), 1]
    disp = res.load_factor
    k = int(np.argmax(force))
    f_peak = float(force[k])
    k_i = float(stress_intensity_3pb(f_peak, NOTCH_DEPTH, bending.HEIGHT, bending.SPAN))
    return {
        "spacing": spacing,
        "displacement": disp,
        "force": force,
        "broken": res.info["broken"],
        "peak_force": f_peak,
        "peak_displacement": float(disp[k]),
        "K_I": k_i,
        "K_Ic_target": (sp["material"]["toughness"]["pristine"]),
        "failures": res.failures,
        "wall_s": wall,
        "newton_iterations": int(res.iterations.sum()),
        "solves": int(res.info["solves"].sum()),
        "c_t": sp["coefficients"]["c_t"],
        "result": res,
        "spec": sp,
    }


def crack_asymmetry(res: dict) -> float:
    """Damage difference between mirror points (max over points)."""
    r = res["result"]
    p = r.points
    key = {(round(a * 1e6), round(b * 1e6)): i for i, (a, b) in enumerate(p)}
    worst = 0.0
    for i, (a, b) in enumerate(p):
        j = key.get((round((bending.LENGTH - a) * 1e6), round(b * 1e6)))
        worst = max(worst, abs(r.damage[i] - r.damage[j]))
    return worst


def records(res_by_s: dict[float, dict]) -> list[Record]:
    out = []
    for s, r in sorted(res_by_s.items(), reverse=True):
        tol = 0.02 if abs(s - 0.5) < 1e-12 else None
        out.append(relative("A4", f"K_I at peak, s={s:.3g} [GPa cm^1/2]", r["K_I"], r["K_Ic_target"], tol))
        out.append(report("A4", f"peak load, s={s:.3g} [GPa cm]", r["peak_force"]))
        out.append(report("A4", f"displacement at peak, s={s:.3g} [cm]", r["peak_displacement"]))
        out.append(report("A4", f"wall time, s={s:.3g} [s]", r["wall_s"]))
    return out


def plot_curves(res_by_s: dict[float, dict], path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4))
    for s, r in sorted(res_by_s.items(), reverse=True):
        ax.plot(r["displacement"] * 1e3, r["force"] * 1e3, "-", lw=1.2, label=f"s = {s:.3g} cm")
    ax.set_xlabel("centre displacement U [1e-3 cm]")
    ax.set_ylabel("force per thickness F [MPa cm]")
    ax.set_title("A4: notched three-point bending")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def plot_crack(res: dict, path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r = res["result"]
    fig, ax = plt.subplots(figsize=(8, 2.2))
    sel = (np.abs(r.points[:, 0] - bending.LOAD_X) < 8)
    sc = ax.scatter(r.points[sel, 0], r.points[sel, 1], c=r.damage[sel], s=6, cmap="inferno_r", vmin=0, vmax=0.5)
    fig.colorbar(sc, ax=ax, label="damage")
    ax.set_aspect("equal")
    ax.set_title(f"A4 crack path (damage), s = {res['spacing']:.3g} cm, end of run")
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
