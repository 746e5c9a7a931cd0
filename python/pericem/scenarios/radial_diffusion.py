"""A7: radial transient diffusion in the annulus R_i = 1 < r < R_o = 11; calibrates C_d.

w = 1 held inside, w = 0 held outside, w = 0 initially, diffusion only (no reaction, no
mechanics), D = 1.4 cm^2/yr pristine (dD = 0), s = 0.5, N = 20, the lattice anchored on
the centre (a lattice point). w(r, t) is compared with ``analytic.radial_diffusion`` (steady
log profile plus the J0/Y0 eigen-series) at t = 0.5, 1, 2, 5, 10, 30 yr (the transient from
a front near the inner boundary to nearly steady) and at t = 200 yr (steady: the slowest
mode has decayed by exp(-27)).

Decisions (documented, measured at s = 0.5, N = 20):

- Held layers are nonlocal Dirichlet (volume) constraints. The body is the annulus
  R_i + s/2 - h <= r <= R_o - s/2 + h; the points with r <= R_i + s/2 are held at w = 1,
  those with r >= R_o - s/2 at w = 0, so each held layer is one horizon deep and every
  free point has its complete neighbourhood (no surface deficit; the held points deeper
  than h inside the hole would interact with no free point and are left out). The
  lattice radii are such that no point lies on r = R_i + s/2 or R_o - s/2 (a^2 + b^2 odd
  there), so the held sets are unambiguous: the inner one is the 16 points at r = 1,
  1.061, 1.118 plus the points inside, the first free ring is at r = 1.275.
- Where the analytic radii sit: exactly at the scenario's R_i = 1 and R_o = 11. Reason:
  the steady state does not depend on C_d, and a log fit to it (3 < r < 8) puts the
  effective Dirichlet radii of these held sets at 0.986 and 10.953, within s/10 of R_i
  and R_o; the effective boundary lies about 0.2 cm inside the held region, measured
  from the gap between the last held and the first free point. (The scenario's literal
  body, the annulus 1..11 with held layers only s/2 thick, r <= 1.25 and r >= 10.75,
  is a weak contact: its effective radii are 0.871 and 11.206 and its steady error
  against the 1..11 profile is 0.08, so it cannot verify anything at the 0.02 level.
  Holding only r <= 1 in the volume-constrained body gives 0.779.)
- Judged points: the free points farther than one horizon from both held layers,
  R_i + s/2 + h < r < R_o - s/2 - h (2.14 < r < 9.86 at s = 0.5), as A6 judges away from
  its interface. Within a horizon of the small inner held disk the nonlocal model has a
  boundary layer the continuum solution does not have: the first free ring (r = 1.275,
  8 points) is 0.024 below the log profile at steady state and 0.057 at t = 0.5. The
  maximum over all free points is reported beside the judged one, not hidden.
- Time step: the largest stable explicit step of the body (``Transport::stable_dt``,
  0.064 yr at C_d = 5.68), policy refuse; every output time is reached exactly by
  equal steps no longer than it.
- Calibration of C_d: the value minimising the largest judged error over the compared
  times (t = 0.5 ... 30; the steady state does not depend on C_d), by bounded Brent
  search (``scipy.optimize.minimize_scalar``) on [5.0, 6.4] around the bulk lattice value
  1/g = 5.679 (g = mean_J |Xi_J| / (4 h) = 0.17610 for N = 20, from the shell sums). The
  residual reported is that minimal maximum error. The record says `calibrated = false`
  when the minimum sits on the bracket's edge or misses the 0.02 tolerance.

Other lattices (`pericem calibrate --neighbours N --spacing s`):

- Held edges: R_I + 0.25 and R_O - 0.25 cm (`HELD_EDGE`), i.e. s/2 of the spec's lattice,
  kept in cm. With s/2 of the lattice in use the held disk shrinks with s, and at N = 44,
  s = 1/3 (the same horizon, 0.88 cm) the steady log fit put the effective inner radius
  at 0.885 instead of 0.986; the calibration then raised C_d to ~7.3 (1/g = 5.83) to make
  up for the farther source, and still missed the tolerance (0.02 at best). With the
  edge in cm the effective radii are 1.039 / 10.972 there (1.051 / 10.956 at N = 80,
  s = 1/4). At N = 20, s = 0.5 both rules are the same numbers.
- The bracket for N != 20 is 1/g -25 % ... +25 % (`default_bracket`); C_d still absorbs
  the remaining shift of the effective boundary (the calibrated value is ~10 % below 1/g
  at N = 44 and N = 80), and the record keeps 1/g beside it (`c_d_bulk_lattice`).
"""

from __future__ import annotations

import math

import numpy as np

from .. import coefficients as _coefficients
from ..analytic import radial_diffusion
from ..materials import NOMINAL, pristine_only
from ..problem import annulus, disk
from ..provenance import savefig
from ..transport import body, run_transport, source, spec as transport_spec, stable_dt
from .record import Record, report

R_I, R_O = 1.0, 11.0
# The held layers' edges lie this far inside the annulus [cm]: s/2 on the spec's lattice
# (s = 0.5), kept in cm on other lattices (module docstring, "held edges").
HELD_EDGE = 0.25
D = 1.4
TIMES = (0.5, 1.0, 2.0, 5.0, 10.0, 30.0)
STEADY_TIME = 200.0
TOLERANCE = 0.02
BRACKET = (5.0, 6.4)


def lattice_factor(neighbours: int = 20) -> float:
    """g = D_eff / (C_d D) = mean_J |Xi_J| / (4 h) of the bulk lattice, from the neighbour
    shells (units of s): an independent check of the core's value (0.17610 for N = 20)."""
    from .. import _core

    h = dict(_core.horizon_table(12.0))[neighbours]
    m = int(math.ceil(2 * h)) + 1
    r = [
        math.hypot(a, b) / 2
        for a in range(-m, m + 1)
        for b in range(-m, m + 1)
        if (a + b) % 2 == 0 and (a, b) != (0, 0) and math.hypot(a, b) / 2 <= h * (1 + 1e-9)
    ]
    if len(r) != neighbours:
        raise RuntimeError(f"shell count {len(r)} != N = {neighbours}")
    return sum(r) / (len(r) * 4 * h)


def _horizon(spacing: float, neighbours: int) -> float:
    from .. import _core

    return dict(_core.horizon_table(12.0))[neighbours] * spacing


def spec(c_d: float | None = None, spacing: float = 0.5, neighbours: int = 20, times=TIMES + (STEADY_TIME,)) -> dict:
    """The A7 TransportSpec (dt = the body's stable step)."""
    h = _horizon(spacing, neighbours)
    r_in, r_out = R_I + HELD_EDGE, R_O - HELD_EDGE
    r_body = r_out + h
    centre = _centre(spacing, neighbours)
    coeffs = dict(_coefficients.values())
    if c_d is not None:
        coeffs["c_d"] = float(c_d)
    sp = transport_spec(
        body(annulus(*centre, max(r_in - h, 0.0), r_body), spacing, neighbours, anchor=centre),
        dt=1.0,
        times=times,
        sources=[source(disk(*centre, r_in), 1.0), source(annulus(*centre, r_out, r_body + spacing), 0.0)],
        material=pristine_only(NOMINAL).with_(D=D),
        coefficients=coeffs,
        policy="refuse",
    )
    # a hair below the bound: the core reads the spec's JSON with serde_json's best-effort
    # float parser, which can land the bound itself one ulp above the bound it computes
    # (seen at N = 44, s = 1/3); the step count ceil(T / dt) is the same
    sp["dt"] = stable_dt(sp) * (1.0 - 1e-12)
    return sp


def _centre(spacing: float, neighbours: int) -> tuple[float, float]:
    """The annulus centre: origin at the lower-left corner of the body's bounding box."""
    r_body = R_O - HELD_EDGE + _horizon(spacing, neighbours)
    return (r_body, r_body)


class _Problem:
    """The body, the judged points and the exact solution there, computed once: the
    analytic solution and the point set do not depend on C_d."""

    def __init__(self, spacing: float, neighbours: int, times):
        self.spacing, self.neighbours = spacing, neighbours
        self.times = tuple(float(t) for t in times)
        self.h = _horizon(spacing, neighbours)
        probe = run_transport(dict(spec(None, spacing, neighbours, times=(0.0,))))
        c = np.asarray(_centre(spacing, neighbours))
        self.centre = c
        self.r = np.linalg.norm(probe.points - c, axis=1)
        self.free = ~probe.held
        lo, hi = R_I + HELD_EDGE + self.h, R_O - HELD_EDGE - self.h
        self.judged = self.free & (self.r > lo) & (self.r < hi)
        self.judged_range = (lo, hi)
        rf = self.r[self.free]
        self.exact_free = radial_diffusion(rf, np.asarray(self.times)[:, None], D, R_I, R_O)

    def errors(self, c_d: float):
        res = run_transport(spec(c_d, self.spacing, self.neighbours, self.times))
        e = res.w[:, self.free] - self.exact_free
        judged = self.judged[self.free]
        return res, np.abs(e[:, judged]).max(axis=1), np.abs(e).max(axis=1)


def run(c_d: float | None = None, spacing: float = 0.5, neighbours: int = 20, problem: _Problem | None = None) -> dict:
    """Runs A7 at ``c_d`` (default: the coefficient file's value) and compares."""
    if c_d is None:
        c_d = _coefficients.values()["c_d"]
    pb = problem or _Problem(spacing, neighbours, TIMES + (STEADY_TIME,))
    res, err_judged, err_all = pb.errors(c_d)
    # steady state: log fit over 3 < r < 8 gives the effective Dirichlet radii
    k = res.at(STEADY_TIME) if STEADY_TIME in pb.times else None
    fit = {}
    if k is not None:
        m = pb.free & (pb.r > 3.0) & (pb.r < 8.0)
        b, a = np.polyfit(np.log(pb.r[m]), res.w[k, m], 1)
        fit = {"R_i_effective": float(np.exp((1.0 - a) / b)), "R_o_effective": float(np.exp(-a / b))}
    return {
        "c_d": float(c_d),
        "times": np.asarray(pb.times),
        "max_error": err_judged,
        "max_error_all_free": err_all,
        "judged_range": pb.judged_range,
        "r": pb.r,
        "free": pb.free,
        "judged": pb.judged,
        "w": res.w,
        "dt": transport_dt(res, pb.times),
        "stable_dt": res.stable_dt,
        "wall_s": res.wall_s,
        "d_eff_bulk": float(c_d * lattice_factor(neighbours) * D),
        "spacing": spacing,
        "horizon": pb.h,
        **fit,
    }


def error(c_d: float, spacing: float = 0.5, neighbours: int = 20) -> float:
    """A7's error at ``c_d``: the largest judged |w - exact| over TIMES, the quantity
    `calibrate_c_d` minimises (its residual)."""
    return float(_Problem(spacing, neighbours, TIMES).errors(c_d)[1].max())


def transport_dt(res, times) -> float:
    """The largest step the run took (yr)."""
    t = np.concatenate([[0.0], np.asarray(times)])
    spans = np.diff(t)
    steps = np.maximum(res.steps, 1)
    return float((spans / steps).max())


def default_bracket(neighbours: int = 20) -> tuple[float, float]:
    """The search bracket: BRACKET at N = 20 (the one its calibration was made with),
    otherwise -25 % ... +25 % around the bulk lattice value 1/g of `neighbours` (the
    held layers shift the effective boundary by a lattice-dependent amount, which C_d
    absorbs: -10 % at N = 44, s = 1/3)."""
    if neighbours == 20:
        return BRACKET
    g = lattice_factor(neighbours)
    return (0.75 / g, 1.25 / g)


def calibrate_c_d(spacing: float = 0.5, neighbours: int = 20, bracket=None, xatol: float = 1e-3) -> dict:
    """C_d minimising max over t in TIMES of max |w - exact| on the judged points.

    Returns the coefficient record in the style of ``calibrate.calibrate_c_k``;
    `calibrated` only when the minimum is inside the bracket and within TOLERANCE
    (otherwise `why_uncalibrated` says which)."""
    from scipy.optimize import minimize_scalar

    bracket = bracket or default_bracket(neighbours)
    pb = _Problem(spacing, neighbours, TIMES)
    opt = minimize_scalar(
        lambda c: float(pb.errors(c)[1].max()), bounds=bracket, method="bounded", options={"xatol": xatol}
    )
    c_d = float(opt.x)
    _, judged, everywhere = pb.errors(c_d)
    g = lattice_factor(neighbours)
    at_edge = min(c_d - bracket[0], bracket[1] - c_d) < 10 * xatol
    rec = {
        "value": c_d,
        "calibrated": bool(not at_edge and judged.max() <= TOLERANCE),
        "scenario": (
            f"A7 radial transient diffusion, annulus {R_I:g}..{R_O:g}, s = {spacing}, N = {neighbours}, "
            f"t = {', '.join(f'{t:g}' for t in TIMES)} yr, judged {pb.judged_range[0]:.2f} < r < "
            f"{pb.judged_range[1]:.2f}"
        ),
        "target": "max |w - exact| over times",
        "achieved": float(judged.max()),
        "residual": float(judged.max()),
        "tolerance": TOLERANCE,
        "max_error_all_free": float(everywhere.max()),
        "c_d_bulk_lattice": 1.0 / g,
        "bracket_edge": bool(at_edge),
    }
    if at_edge:
        rec["why_uncalibrated"] = (
            f"bracket edge: the optimum C_d = {c_d:.5g} lies at the edge of the search bracket "
            f"[{bracket[0]:.5g}, {bracket[1]:.5g}]"
        )
    elif not rec["calibrated"]:
        rec["why_uncalibrated"] = f"max error {judged.max():.3g} above the tolerance {TOLERANCE:g}"
    return rec


def records(res: dict) -> list[Record]:
    out = []
    for t, e, ea in zip(res["times"], res["max_error"], res["max_error_all_free"]):
        if t == STEADY_TIME:
            out.append(
                Record(
                    "A7",
                    f"steady state (t = {t:g} yr): max |w - log profile| abs, judged points",
                    float(e),
                    0.0,
                    TOLERANCE,
                    bool(e < TOLERANCE),
                    "independent of C_d",
                )
            )
        else:
            out.append(
                Record(
                    "A7",
                    f"t = {t:g} yr: max |w - exact| abs, judged points",
                    float(e),
                    0.0,
                    TOLERANCE,
                    bool(e < TOLERANCE),
                    f"C_d = {res['c_d']:.4f}",
                )
            )
        out.append(
            report(
                "A7",
                f"t = {t:g} yr: max |w - exact| abs, all free points",
                float(ea),
                "includes the nonlocal boundary layer within h of the held layers",
            )
        )
    if "R_i_effective" in res:
        out.append(
            report("A7", "effective inner Dirichlet radius (steady log fit) [cm]", res["R_i_effective"], reference=R_I)
        )
        out.append(
            report("A7", "effective outer Dirichlet radius (steady log fit) [cm]", res["R_o_effective"], reference=R_O)
        )
    out.append(report("A7", "C_d g (bulk D_eff / D)", res["d_eff_bulk"] / D, reference=1.0))
    return out


def plot(res: dict, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2))
    rr = np.linspace(R_I, R_O, 400)
    colors = plt.cm.viridis(np.linspace(0, 0.9, len(res["times"])))
    for k, (t, col) in enumerate(zip(res["times"], colors)):
        free, judged = res["free"], res["judged"]
        ax.plot(res["r"][free & ~judged], res["w"][k, free & ~judged], ".", ms=1.5, color="0.7")
        ax.plot(res["r"][judged], res["w"][k, judged], ".", ms=1.5, color=col)
        ax.plot(rr, radial_diffusion(rr, t, D, R_I, R_O), "-", lw=0.8, color="k")
        ax.text(
            2.2 + 0.35 * k,
            float(radial_diffusion(2.2 + 0.35 * k, t, D, R_I, R_O)) + 0.02,
            f"{t:g}",
            fontsize=7,
            color=col,
        )
    for x in res["judged_range"]:
        ax.axvline(x, color="0.6", lw=0.5, ls=":")
    ax.set_xlabel("r [cm]")
    ax.set_ylabel("w")
    ax.set_title(
        f"A7: radial diffusion, C_d = {res['c_d']:.3f}; points (grey: within h of a held layer), exact (black)"
    )
    ax.title.set_fontsize(8)
    fig.tight_layout()
    savefig(fig, path, dpi=150)
    plt.close(fig)
