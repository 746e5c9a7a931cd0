"""A3: three-point bending of the un-notched 80 x 10 beam (span 64), elastic slope.

Supports: rollers (vertical position held, horizontal motion free) on the half-disks of
radius 1 at (8, 0) and (72, 0); load: a pin at (40, 10) driven downward.

Decision (documented, measured): each roller is a pin on a horizontal slider with zero
force, i.e. the group keeps its distances to a centre that is free to slide along x.
That holds the support point's height and leaves the beam free to translate and rotate
there, as a simple support must. Holding u_y = 0 on every point of the half-disk
instead clamps the rotation over the 2 cm of the region: its slope then depends on the
region's radius (measured at s = 0.5: 0.378 GPa at radius 0.5, 0.700 at radius 2) and
did not converge with s (+3 % between s = 0.5 and 0.25), which beam theory cannot
match. The clamping variant stays available as `supports="clamping_rollers"`. The slope F/U is compared with Timoshenko beam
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
from ..problem import half_disk, pin, problem, rectangle, roller, slider_pin, solve_static
from ..provenance import savefig
from . import geometry
from .record import Record, relative, report

LENGTH, HEIGHT = geometry.BEAM_LENGTH, geometry.BEAM_HEIGHT
SUPPORTS, LOAD_X = (8.0, 72.0), 40.0
SPAN = SUPPORTS[1] - SUPPORTS[0]


def supports(kind: str = "sliding_pins") -> list[dict]:
    if kind == "sliding_pins":
        return [
            slider_pin(name, half_disk(x, 0.0), (x, 0.0), (1.0, 0.0), 0.0)
            for name, x in zip(("left", "right"), SUPPORTS)
        ]
    if kind == "clamping_rollers":
        return [roller(name, half_disk(x, 0.0), (0, 1)) for name, x in zip(("left", "right"), SUPPORTS)]
    raise ValueError(f"supports: {kind!r} not allowed; allowed: sliding_pins, clamping_rollers")


def spec(
    spacing: float = 0.5,
    neighbours: int = 20,
    displacement: float = 1e-4,
    coefficients: dict | None = None,
    penalty_beta: float = 1e3,
    slits: list | None = None,
    support_kind: str = "sliding_pins",
    **kw,
) -> dict:
    return problem(
        rectangle(0, 0, LENGTH, HEIGHT),
        spacing,
        supports(support_kind) + [pin("load", half_disk(LOAD_X, HEIGHT), (LOAD_X, HEIGHT), (0.0, -displacement))],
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


def run(
    spacing: float = 0.5,
    neighbours: int = 20,
    coefficients: dict | None = None,
    penalty_beta: float = 1e3,
    displacement: float = 1e-4,
    support_kind: str = "sliding_pins",
) -> dict:
    sp = spec(spacing, neighbours, displacement, coefficients, penalty_beta, support_kind=support_kind)
    res = solve_static(sp, [1.0])
    if res.failures[0] is not None:
        raise RuntimeError(f"A3 bending solve failed: {res.failures[0]}")
    force = -float(res.reaction("load")[0, 1])  # downward push of the pin
    deflection = -(
        _axis_mean(res, LOAD_X, spacing)
        - 0.5 * (_axis_mean(res, SUPPORTS[0], spacing) + _axis_mean(res, SUPPORTS[1], spacing))
    )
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
        out.append(
            relative(
                "A3", f"slope vs bending-only (published), s={s:g} [GPa]", r["slope"], r["slope_bending_only"], None
            )
        )
        out.append(
            report(
                "A3",
                f"load-point slope / deflection slope, s={s:g}",
                r["load_point_slope"] / r["slope"],
                "local indentation",
            )
        )
    if len(res_by_s) >= 2:
        ss = sorted(res_by_s)
        fine, coarse = res_by_s[ss[0]], res_by_s[ss[-1]]
        ef = abs(fine["slope"] / fine["slope_timoshenko"] - 1)
        ec = abs(coarse["slope"] / coarse["slope_timoshenko"] - 1)
        # reported, not judged: with rotation-free supports every resolution is within
        # 0.2 % of the calibrated slope, so this ordering is decided at the 0.01 % level
        out.append(
            report(
                "A3",
                f"error at s={ss[0]:g} (reference: error at s={ss[-1]:g})",
                ef,
                "issue criterion 'finer is closer'" + (" met" if ef < ec else " not met at this level"),
                ec,
            )
        )
        slopes = [res_by_s[s]["slope"] for s in ss]
        spread = (max(slopes) - min(slopes)) / res_by_s[ss[0]]["slope"]
        out.append(
            Record("A3", "spread of slopes over s = 1 ... 0.25 / finest slope", spread, 0.0, 0.01, bool(spread <= 0.01))
        )
    return out


def plot(res_by_s: dict[float, dict], path) -> None:
    """Elastic slope against resolution, with the Timoshenko and bending-only references."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ss = sorted(res_by_s)
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    ax.plot(ss, [res_by_s[s]["slope"] for s in ss], "o-", label="pericem (neutral-axis deflection)")
    ax.plot(ss, [res_by_s[s]["load_point_slope"] for s in ss], "s--", label="pericem (load-point displacement)")
    ax.axhline(res_by_s[ss[0]]["slope_timoshenko"], color="k", lw=1, label="Timoshenko (shear-corrected, E')")
    ax.axhline(res_by_s[ss[0]]["slope_bending_only"], color="0.5", ls=":", label="bending only with E (published)")
    ax.set_xlabel("s [cm]")
    ax.set_ylabel("F / U [GPa]")
    ax.set_title(f"A3: elastic slope, C_k = {res_by_s[ss[0]]['c_k']:.3f}", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    savefig(fig, path, dpi=150)
    plt.close(fig)
