"""A3: three-point bending of the un-notched 80 x 10 beam (span 64), elastic slope.

Supports: rollers (u_y held) on the half-disks of radius 1 at (8, 0) and (72, 0); load:
a pin at (40, 10) driven downward. The slope F/U is compared with Timoshenko beam
theory (shear coefficient 5/6, plane-strain E' and G) and with the bending-only formula
of the published calibration.

Decision (documented): U is the beam's deflection, the vertical displacement of the
neutral axis at mid-span relative to the neutral axis above the supports (mean over the
points within s of those three axis points). The load-point displacement also contains
the local indentation under the pin and the supports, which beam theory does not model;
its slope is reported beside it.
"""

from __future__ import annotations

import numpy as np

from .. import coefficients as _coefficients
from ..analytic import bending_only_compliance, timoshenko_compliance
from ..materials import NOMINAL, pristine_only
from ..problem import half_disk, pin, problem, rectangle, roller, solve_static
from .record import Record, relative, report

LENGTH, HEIGHT, SUPPORTS, LOAD_X = 80.0, 10.0, (8.0, 72.0), 40.0
SPAN = SUPPORTS[1] - SUPPORTS[0]


def spec(spacing: float = 0.5, neighbours: int = 20, displacement: float = 1e-4, coefficients: dict | None = None,
         penalty_beta: float = 1e3, slits: list | None = None, **kw) -> dict:
    return problem(
        rectangle(0, 0, LENGTH, HEIGHT),
        spacing,
        [
            roller("left", half_disk(SUPPORTS[0], 0.0), (0, 1)),
            roller("right", half_disk(SUPPORTS[1], 0.0), (0, 1)),
            pin("load", half_disk(LOAD_X, HEIGHT), (LOAD_X, HEIGHT), (0.0, -displacement)),
        ],
        neighbours=neighbours,
        material=kw.pop("material", pristine_only(NOMINAL)),
        coefficients=coefficients or _coefficients.values(),
        slits=slits,
        solver={"penalty_beta": penalty_beta},
        **kw,
    )


def _axis_mean(res, x0: float, spacing: float) -> float:
    p = res.points
    sel = (np.abs(p[:, 0] - x0) <= spacing * 1.001) & (np.abs(p[:, 1] - HEIGHT / 2) <= spacing * 1.001)
    return float(res.u[sel, 1].mean())


def run(spacing: float = 0.5, neighbours: int = 20, coefficients: dict | None = None, penalty_beta: float = 1e3,
        displacement: float = 1e-4) -> dict:
    sp = spec(spacing, neighbours, displacement, coefficients, penalty_beta)
    res = solve_static(sp, [1.0])
    if res.failures[0] is not None:
        raise RuntimeError(f"A3 bending solve failed: {res.failures[0]}")
    force = -float(res.reaction("load")[0, 1])  # downward push of the pin
    deflection = -(_axis_mean(res, LOAD_X, spacing) - 0.5 * (_axis_mean(res, SUPPORTS[0], spacing) + _axis_mean(res, SUPPORTS[1], spacing)))
    e = NOMINAL.E
    return {
        "spacing": spacing,
        "force": force,
        "deflection": deflection,
        "slope": force / deflection,
        "load_point_slope": force / displacement,
        "slope_timoshenko": 1.0 / timoshenko_compliance(e, 0.25, SPAN, HEIGHT),
        "slope_bending_only": 1.0 / bending_only_compliance(e, SPAN, HEIGHT),
        "c_k": sp["coefficients"]["c_k"],
        "result": res,
        "spec": sp,
    }


def mirror_asymmetry(res: dict) -> float:
    """max |u(x, y) - M u(L - x, y)| / max |u| with M the mirror (u_x -> -u_x)."""
    r = res["result"]
    p = r.points
    key = {(round(a * 1e6), round(b * 1e6)): i for i, (a, b) in enumerate(p)}
    worst = 0.0
    for i, (a, b) in enumerate(p):
        j = key[(round((LENGTH - a) * 1e6), round(b * 1e6))]
        worst = max(worst, abs(r.u[i, 0] + r.u[j, 0]), abs(r.u[i, 1] - r.u[j, 1]))
    return worst / np.abs(r.u).max()


def records(res_by_s: dict[float, dict]) -> list[Record]:
    out = []
    for s, r in sorted(res_by_s.items(), reverse=True):
        judged = 0.02 if abs(s - 0.5) < 1e-12 else None
        out.append(relative("A3", f"slope vs Timoshenko, s={s:g} [GPa]", r["slope"], r["slope_timoshenko"], judged))
        out.append(relative("A3", f"slope vs bending-only (published), s={s:g} [GPa]", r["slope"], r["slope_bending_only"], None))
        out.append(report("A3", f"load-point slope / deflection slope, s={s:g}", r["load_point_slope"] / r["slope"], "local indentation"))
    if len(res_by_s) >= 2:
        ss = sorted(res_by_s)
        fine, coarse = res_by_s[ss[0]], res_by_s[ss[-1]]
        ef = abs(fine["slope"] / fine["slope_timoshenko"] - 1)
        ec = abs(coarse["slope"] / coarse["slope_timoshenko"] - 1)
        out.append(Record("A3", f"error at s={ss[0]:g} below error at s={ss[-1]:g}", ef, ec, None, bool(ef < ec)))
    return out
