"""A8: reaction-diffusion front in a quasi-one-dimensional bar 40 x 4 (length x width).

w = 1 held at the left end, impermeable elsewhere, w = 0 and c = 1 initially; (P9)-(P11)
with the step trigger (react where w >= 1/2) and K = 22/yr. Two cases: constant
diffusivity (dD = 0) and the nominal dD = 15.3 (D rises from 1.4 to 16.7 cm^2/yr as c
falls). Profiles of w and c at t = 10, 20, ..., 100 yr; positions of the diffusion front
(w = 1/2) and of the reaction front (c = 1/2) against time.

Decisions (documented, measured at s = 0.5, N = 20):

- Width 4 cm (8 cells). A bar conducts less than the bulk along its axis: its surface
  points miss the bonds that would cross the surface. The bar's own diffusivity is the
  cross-section mean of (dV / (2 V_h)) kappa sum_J Xi_x^2 / |Xi| (continuum limit of
  (P9), ``physics/transport.rs``), which this module computes from the body's bonds
  (:func:`bar_factor`, independently of the transport code): relative to the bulk it is
  0.767, 0.833, 0.870, 0.910, 0.931, 0.965 for widths 1, 1.5, 2, 3, 4, 8 cm. The front
  scales with the square root: at width 2 it would run 6.7 % (0.75 cm at 100 yr) behind
  the bulk law, more than s, so the scenario's check "0.954 sqrt(D t)" could only be
  made against the bar's own diffusivity. At width 4 the expected factor is 0.931
  (front 3.5 % behind the bulk law, 0.4 cm at 100 yr), so the front is judged twice:
  against 0.954 sqrt(D_bar t) within s/2 (the sharp check, D_bar = 0.931 D_eff) and
  against the bulk law 0.954 sqrt(D_eff t) within s (the scenario's statement). D_eff =
  C_d g D is the bulk lattice diffusivity (g = 0.17610 for N = 20); with the calibrated
  C_d of A7 (5.70) it is D to 0.3 %. The speed of the front between 10 and 100 yr
  measures the bar's diffusivity independently of any boundary offset (judged within
  3 % of D_bar).
- Water source: the first full lattice layer of the left end, the points with
  x <= s/2 (columns x = 0 and x = s/2), held at w = 1 (as in the core's front tests:
  the effective boundary is then 0.12-0.14 cm inside the bar, a fixed offset well within
  s; holding only the column x = 0 is a weak contact 0.4 cm behind).
- K = 22/yr constant (dK = 0) in both cases: the scenario names the nominal K only;
  ``run(dK=...)`` varies it.
- Fronts: the field is averaged over each point column (the columns are s/2 apart and
  alternate between the two sub-lattices; the problem is one-dimensional, so the column
  mean is the profile along the axis) and the first crossing of 1/2 from the left end is
  interpolated linearly between columns.
- Time step: the largest stable explicit step, policy refuse. With dD = 0 it is the
  pristine body's bound (0.064 yr at C_d = 5.70: 1570 steps to 100 yr, 0.1 s); with
  dD = 15.3 it is the bound of the fully degraded body (c = 0 everywhere, 12 times
  smaller: 18720 steps, 2-3 s), which no later state can undercut since D(c) is largest
  at c = 0. Within a step: transport, then reaction with the new w (rate frozen over the
  step, exact exponential), then the conductances from the new c (``transport_api.rs``).

Measured (s = 0.5, N = 20, C_d = 5.697 from A7): with dD = 0 the diffusion front is at
3.56, 4.99, 6.08, ..., 11.02 cm at 10, 20, 30, ..., 100 yr, 0.107-0.109 cm ahead of
0.954 sqrt(D_bar t) at every time (the fixed offset of the held layer) and within 0.29 cm
of the bulk law; the front speed gives D_bar to 0.1 %; the reaction front is within 0.12 cm
of it. With dD = 15.3 the degraded zone behind the front conducts 12 times more and the
front runs at about 4.7 sqrt(t) cm (14.8 cm at 10 yr, 33.4 cm at 50 yr): faster even than
erfc diffusion at the degraded D (3.8 sqrt(t)), because ahead of the front the pristine
paste nearly blocks the water, so the wet zone fills up like a one-phase Stefan problem
(a water balance with a linear profile from 1 to 1/2 behind it gives
x = sqrt(4/3 D_degraded t), about 4.6 sqrt(t) with the bar factor).
The front reaches the impermeable far end of the 40 cm bar between 60 and 70 yr; from
then on there is no front inside the bar (reported, not judged). The reaction front stays
within 0.06 cm of the diffusion front as long as both exist.
"""

from __future__ import annotations

import json

import numpy as np

from .. import coefficients as _coefficients
from ..analytic import erfc_front
from ..materials import NOMINAL, pristine_only
from ..problem import rectangle
from ..provenance import savefig
from ..transport import body, run_transport, source, spec as transport_spec, stable_dt, state
from .radial_diffusion import lattice_factor
from .record import Record, report

LENGTH, WIDTH = 40.0, 4.0
D, DD_NOMINAL, K = 1.4, 15.3, 22.0
TIMES = tuple(float(t) for t in range(10, 101, 10))
FRONT_FACTOR = float(erfc_front(1.0, 1.0))  # 2 erfcinv(1/2) = 0.9539


def bar_factor(width: float = WIDTH, spacing: float = 0.5, neighbours: int = 20, length: float = LENGTH) -> float:
    """Axial conductance of the bar relative to the bulk: the cross-section mean over one
    x-period (width s) of points in the middle of the bar of sum_J Xi_x^2/|Xi|, divided by
    its bulk value (1/2) sum_J |Xi| (shell sums). Computed from the body's bonds."""
    from .. import _core

    d = _core.build_body(
        json.dumps(
            {"shape": rectangle(0.0, 0.0, length, width), "spacing": spacing, "neighbours": neighbours, "slits": []}
        )
    )
    p = np.asarray(d["points"]).reshape(-1, 2)
    bonds = np.asarray(d["bonds"]).reshape(-1, 2)
    xi = p[bonds[:, 1]] - p[bonds[:, 0]]
    q = xi[:, 0] ** 2 / np.linalg.norm(xi, axis=1)
    tot = np.zeros(len(p))
    np.add.at(tot, bonds[:, 0], q)
    np.add.at(tot, bonds[:, 1], q)
    x0 = length / 2
    sel = (p[:, 0] > x0 + 1e-9 * spacing) & (p[:, 0] <= x0 + spacing * (1 + 1e-9))
    h = dict(_core.horizon_table(12.0))[neighbours]
    bulk = 0.5 * spacing * 4.0 * h * neighbours * lattice_factor(neighbours)  # (1/2) sum_J |Xi_J|
    return float(tot[sel].mean() / bulk)


def axis_profile(points: np.ndarray, field: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Column means of ``field`` (the columns of points with equal x, s/2 apart)."""
    key = np.round(points[:, 0] / (spacing / 2)).astype(int)
    cols, inv = np.unique(key, return_inverse=True)
    sums = np.zeros(cols.size)
    np.add.at(sums, inv, field)
    counts = np.bincount(inv, minlength=cols.size)
    return cols * (spacing / 2), sums / counts


def crossing(x: np.ndarray, f: np.ndarray, level: float = 0.5) -> float:
    """First crossing of ``level`` from the left end, linear between columns (NaN if none)."""
    g = f - level
    left = np.sign(g[0])
    for k in range(len(g) - 1):
        if g[k + 1] == 0.0:
            return float(x[k + 1])
        if np.sign(g[k + 1]) != left:
            return float(x[k] + (x[k + 1] - x[k]) * g[k] / (g[k] - g[k + 1]))
    return float("nan")


def spec(
    dD: float = 0.0,
    dK: float = 0.0,
    spacing: float = 0.5,
    neighbours: int = 20,
    width: float = WIDTH,
    coefficients: dict | None = None,
    times=TIMES,
) -> dict:
    """The A8 TransportSpec; dt = the stable step of the most conductive state reachable."""
    shape = rectangle(0.0, 0.0, LENGTH, width)
    sp = transport_spec(
        body(shape, spacing, neighbours),
        dt=1.0,
        times=times,
        sources=[source(rectangle(-1.0, -1.0, spacing / 2, width + 1.0), 1.0)],
        material=pristine_only(NOMINAL).with_(D=D, dD=dD, K=K, dK=dK),
        coefficients=coefficients or _coefficients.values(),
        reaction=True,
        policy="refuse",
    )
    # D(c) = D + dD (1 - c) is largest at c = 0 for dD > 0: that state's bound holds throughout
    probe = dict(sp, state=[state(shape, 0.0)]) if dD > 0 else sp
    sp["dt"] = stable_dt(probe)
    return sp


def run_case(
    dD: float = 0.0,
    dK: float = 0.0,
    spacing: float = 0.5,
    neighbours: int = 20,
    width: float = WIDTH,
    coefficients: dict | None = None,
) -> dict:
    sp = spec(dD, dK, spacing, neighbours, width, coefficients)
    res = run_transport(sp)
    fronts_w, fronts_c, prof_w, prof_c = [], [], [], []
    for k in range(len(res.times)):
        x, pw = axis_profile(res.points, res.w[k], spacing)
        _, pc = axis_profile(res.points, res.c[k], spacing)
        prof_w.append(pw)
        prof_c.append(pc)
        fronts_w.append(crossing(x, pw))
        fronts_c.append(crossing(x, pc))
    c_d = sp["coefficients"]["c_d"]
    d_eff = c_d * lattice_factor(neighbours) * D
    return {
        "dD": dD,
        "dK": dK,
        "c_d": c_d,
        "times": res.times,
        "x": x,
        "w_profile": np.array(prof_w),
        "c_profile": np.array(prof_c),
        "diffusion_front": np.array(fronts_w),
        "reaction_front": np.array(fronts_c),
        "dt": sp["dt"],
        "steps": int(res.steps.sum()),
        "wall_s": res.wall_s,
        "d_eff": d_eff,
        "n_points": int(res.points.shape[0]),
        "water_balance": float(abs(res.total_water[-1] - res.total_water0 - res.inflow[-1]) / res.inflow[-1]),
    }


def run(
    spacing: float = 0.5, neighbours: int = 20, width: float = WIDTH, coefficients: dict | None = None, dK: float = 0.0
) -> dict:
    """Both cases, with the references: the bar's own law, the bulk law, the literal D."""
    f = bar_factor(width, spacing, neighbours)
    cases = {
        name: run_case(dd, dK, spacing, neighbours, width, coefficients)
        for name, dd in (("dD=0", 0.0), (f"dD={DD_NOMINAL:g}", DD_NOMINAL))
    }
    base = cases["dD=0"]
    t = base["times"]
    d_bar = f * base["d_eff"]
    xf = base["diffusion_front"]
    k10, k100 = int(np.argmin(np.abs(t - 10.0))), int(np.argmin(np.abs(t - 100.0)))
    d_speed = ((xf[k100] - xf[k10]) / (FRONT_FACTOR * (np.sqrt(t[k100]) - np.sqrt(t[k10])))) ** 2
    return {
        "cases": cases,
        "spacing": spacing,
        "width": width,
        "bar_factor": f,
        "d_eff": base["d_eff"],
        "d_bar": d_bar,
        "d_from_front_speed": float(d_speed),
        "front_bar_law": FRONT_FACTOR * np.sqrt(d_bar * t),
        "front_bulk_law": FRONT_FACTOR * np.sqrt(base["d_eff"] * t),
        "front_literal": FRONT_FACTOR * np.sqrt(D * t),
    }


def records(res: dict) -> list[Record]:
    s = res["spacing"]
    base = res["cases"]["dD=0"]
    out = []
    for t, x, xb, xk, xl in zip(
        base["times"], base["diffusion_front"], res["front_bar_law"], res["front_bulk_law"], res["front_literal"]
    ):
        e_bar, e_bulk = abs(x - xb), abs(x - xk)
        out.append(
            Record(
                "A8",
                f"dD=0, t = {t:g} yr: |front - 0.954 sqrt(D_bar t)| abs [cm]",
                float(e_bar),
                0.0,
                0.5 * s,
                bool(e_bar <= 0.5 * s),
                f"front {x:.3f} cm, bar law {xb:.3f} cm",
            )
        )
        out.append(
            Record(
                "A8",
                f"dD=0, t = {t:g} yr: |front - 0.954 sqrt(D_eff t)| abs [cm]",
                float(e_bulk),
                0.0,
                s,
                bool(e_bulk <= s),
                f"bulk law {xk:.3f} cm, literal D = 1.4: {xl:.3f} cm",
            )
        )
    out.append(
        Record(
            "A8",
            "dD=0: D from the front speed (10 to 100 yr) vs D_bar",
            res["d_from_front_speed"],
            res["d_bar"],
            0.03,
            bool(abs(res["d_from_front_speed"] / res["d_bar"] - 1) <= 0.03),
            f"bar factor {res['bar_factor']:.4f}, D_eff {res['d_eff']:.4f}",
        )
    )
    for name, case in res["cases"].items():
        t = case["times"]
        both = np.isfinite(case["reaction_front"]) & np.isfinite(case["diffusion_front"])
        gap = np.abs(case["reaction_front"] - case["diffusion_front"])[both]
        span = f"{t[both].min():g}-{t[both].max():g} yr" if both.any() else "no time"
        worst = float(gap.max()) if both.any() else float("nan")
        out.append(
            Record(
                "A8",
                f"{name}: max |reaction front - diffusion front|, {span}, abs [cm]",
                worst,
                0.0,
                s,
                bool(both.sum() >= 5 and worst <= s),
                "judged where both fronts lie inside the bar (at least 5 times)",
            )
        )
        last = int(np.nonzero(both)[0].max()) if both.any() else None
        if last is not None:
            out.append(
                report("A8", f"{name}: diffusion front at {t[last]:g} yr [cm]", float(case["diffusion_front"][last]))
            )
        if not both.all():
            out.append(
                report(
                    "A8",
                    f"{name}: first output time with no front inside the bar [yr]",
                    float(t[~both].min()),
                    "the bar is wetted beyond w = 1/2 to its far end",
                )
            )
        lam = case["diffusion_front"][both] / np.sqrt(t[both])
        if lam.size:
            out.append(
                report(
                    "A8",
                    f"{name}: front / sqrt(t) over {span} [cm/yr^0.5] (spread max-min in note)",
                    float(np.median(lam)),
                    f"spread {lam.max() - lam.min():.3f}",
                )
            )
        out.append(
            report("A8", f"{name}: run time [s]", case["wall_s"], f"{case['steps']} steps of {case['dt']:.4g} yr")
        )
    return out


def plot(res: dict, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(res["cases"])
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5))
    for col, name in enumerate(names):
        case = res["cases"][name]
        ax = axes[0, col]
        colors = plt.cm.viridis(np.linspace(0, 0.9, len(case["times"])))
        for k, (t, c) in enumerate(zip(case["times"], colors)):
            ax.plot(case["x"], case["w_profile"][k], "-", color=c, lw=1, label=f"{t:g} yr" if k % 3 == 0 else None)
            ax.plot(case["x"], case["c_profile"][k], "--", color=c, lw=1)
        ax.set_xlim(0, LENGTH if col else 16)
        ax.set_xlabel("x [cm]")
        ax.set_ylabel("w (solid), c (dashed)")
        ax.set_title(f"A8 profiles, {name}, every 10 yr")
        ax.legend(fontsize=7)
        ax = axes[1, col]
        t = case["times"]
        ax.plot(t, case["diffusion_front"], "o", ms=4, label="diffusion front w = 1/2")
        ax.plot(t, case["reaction_front"], "x", ms=6, label="reaction front c = 1/2")
        tt = np.linspace(0, t[-1], 200)
        ax.plot(
            tt, FRONT_FACTOR * np.sqrt(res["d_bar"] * tt), "k-", lw=0.8, label="0.954 sqrt(D_bar t), D_bar at dD = 0"
        )
        ax.plot(tt, FRONT_FACTOR * np.sqrt(res["d_eff"] * tt), "k:", lw=0.8, label="0.954 sqrt(D_eff t), bulk, dD = 0")
        ax.set_xlabel("t [yr]")
        ax.set_ylabel("front position [cm]")
        ax.set_title(f"A8 fronts, {name}")
        ax.legend(fontsize=7)
    fig.tight_layout()
    savefig(fig, path, dpi=150)
    plt.close(fig)
