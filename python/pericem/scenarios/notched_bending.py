"""A4: notched three-point bending: peak load, fracture toughness and the C_t calibration.

The A3 beam (80 x 10, span 64, rotation-free sliding-pin supports, load pin at the top
centre) with a slit notch of depth a = 1 cm rising from the bottom centre (x = 40):
width 0.1 s, so the points on the centre column below the tip are removed and the bonds
crossing it are cut (symmetric about x = 40). Load by centre displacement (the load
factor is the pin's downward displacement U in cm) until the load has dropped below
`stop_fraction` of its peak or a solve fails. K_I at peak from the SENB relation of
SCENARIOS.md A4 (`analytic.stress_intensity_3pb`). Material: pristine nominal values
(E = 30 GPa, K_Ic = 2.8 MPa cm^1/2, sigma_c = 35 MPa), both bond limits active.

Decisions, with the measurements behind them (s = 0.5, N = 20, C_k = 9.0, C_t = 1 unless
said; wall times on the 2-core development machine, shared):

- Peak = the largest reaction among the *converged* steps. The response is linear to
  within 0.1 % up to the first bond failure at the notch tip (U = 0.0035 cm, 5 bonds;
  7 bonds by the peak): there is hardly any pre-peak softening at this resolution. The
  peak is an instability: at the next increment the crack runs from the notch tip to
  mid-height within one load step (150-260 bonds). A failed step's reaction is that of a
  non-equilibrium Newton iterate, so it is kept out of the curve and reported apart
  (`failure`, `failure_displacement`).
- Displacement increment. Because the peak is the last stable state before the crack
  runs, a uniform increment d under-estimates it by up to d / U_peak. Measured (uniform
  steps, peak force [GPa cm] / U_peak): d = 2e-4: 1.6479e-3 / 0.0040 (-2.9 %);
  1e-4, 5e-5, 2.5e-5: 1.6891e-3 / 0.0041 (-0.5 %); 1e-5: 1.6974e-3 / 0.00412 (reference).
  The force at a given U is the same to 1e-8 whatever the increments that led there
  (breakage before the peak is path independent here), so the peak is resolved by
  nested refinement instead of small uniform steps: pass 0 uses `increment` (default
  1e-4); each further pass re-runs the same path with the bracket around the peak
  (the steps before and after it) subdivided by `refine_factor` (10). `refine` = 2 gives
  a resolution of 1e-6 cm (0.025 % of the peak) for ~3 times the cost of one pass;
  `run` reports each pass's peak (`passes`), i.e. the increment's effect on the peak.
  Intermediate passes stop before the bracket's end (already known to be past the
  peak), the last pass runs the whole range so the curve includes the post-peak step.
- Post-peak. When the crack-run step converges, the force drops at once to about 22 %
  of the peak and then decreases slowly as the crack grows; the default stop rule (30 %
  of the peak) ends the run there. Whether that step converges or ends in a classified
  `not_positive_definite` failure depends on round-off in the breakage order
  (U = 0.00415 reached from 0.0041 converged with 257 bonds broken in one run and failed
  with 159 in another). The failure is numerical, not structural: the points of the
  centre column (on the crack line) are left with only their two vertical, collinear
  bonds, a hinge mode held only by the 1e-10 stabilization; when such a bond is in
  compression its negative geometric stiffness k|lambda|/r makes the tangent
  indefinite (found with a diagnostic build exporting the tangent: the lowest
  eigenvalues after the crack run are 4e-9, the stabilization, on points (40, 3.0-4.0)
  with two vertical bonds). It affects only the post-peak branch, never the peak.
- No-fail zones: bonds with an end within `no_fail_radius` (default 1.5 cm) of a support
  or of the load point never break, so fracture starts at the notch and not under the
  pins (MODEL.md section 5). Sensitivity (`no_fail_sensitivity`, s = 0.5, calibrated
  C_t): the peak is identical, to the last digit, for radii 1.0, 1.5 and 2.0 (and for 0
  and 0.5): no bond under a pin breaks before the peak. The radius matters after it
  only: the load pin's zone bounds how far the crack can climb, and once the crack
  reaches it the unbreakable ligament under the pin carries load again; the stop rule
  (30 % of the peak) ends the run before that.
- Breakage schedule (`schedule_sensitivity`, `SCHEDULES`: initial inflation 1.2 ... 3,
  stages 2 ... 8, batch ratio 0.9 ... 1.0): the peak changes by at most 3e-9
  (relative) at s = 0.5 and at s = 1; batch ratio 1.0 costs 2.5 times more (one bond,
  or one exact tie, per round).
- Convergence series (`convergence_series`, C_t = 0.96213 calibrated at s = 0.5, peak to
  1e-6 cm; wall time of the three passes on the shared 2-core machine):

      s [cm]  points  F_peak [GPa cm]  K_I [MPa cm^1/2]  K_I/K_Ic-1  wall [s]
      1        1689   1.4322e-3        2.455             -12.3 %        2.6
      0.5      6578   1.6335e-3        2.800               0.0 %       18.9
      1/3     14667   1.7198e-3        2.948              +5.3 %       85
      0.25    25956   1.7645e-3        3.025              +8.0 %      247

  K_I rises with refinement by decreasing amounts (+0.345, +0.148, +0.077), roughly
  linearly in s, toward about 3.2-3.3 MPa cm^1/2: C_t is a resolution-specific
  coefficient, calibrated at s = 0.5 as the published model did. At s = 1 the curve
  shows a small pre-peak load drop (one stable crack advance at U = 3.2e-3 cm); at finer
  s the response is linear to the peak (7 bonds broken at the peak at every s).
- Calibration of C_t (`calibrate_c_t`): lambda_max is proportional to C_t and the
  response up to the peak is linear elastic with a handful of broken bonds, so the peak
  is near proportional to C_t: one run at the continuum start C_t = 1 gives the
  proportional estimate, a second run checks it, a secant step follows only if the
  check misses the tolerance. Runs after the first start with their fine steps in a
  window around the predicted peak displacement (U_peak scales with C_t too).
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
FAILURES = ("no_convergence", "not_positive_definite", "non_finite")


def spec(
    spacing: float = 0.5,
    coefficients: dict | None = None,
    no_fail_radius: float = 1.5,
    breakage: dict | None = None,
    material=NOMINAL,
    compression_limit: bool = True,
    **kw,
) -> dict:
    x = bending.LOAD_X
    return bending.spec(
        spacing,
        displacement=1.0,  # load factor = centre displacement [cm]
        coefficients=coefficients,
        slits=[slit((x, -1.0), (x, NOTCH_DEPTH), 0.1 * spacing)],
        material=material.with_(dE=0.0, dK_Ic=0.0, dsigma_c=0.0, d_alpha=0.0),
        tension_limit=True,
        compression_limit=compression_limit,
        no_fail=[
            disk(px, py, no_fail_radius)
            for px, py in ((bending.SUPPORTS[0], 0.0), (bending.SUPPORTS[1], 0.0), (x, bending.HEIGHT))
        ]
        if no_fail_radius > 0
        else [],
        breakage=breakage,
        **kw,
    )


# ---------------------------------------------------------------------------------------
# load stepping with nested refinement around the peak (shared with A5)
# ---------------------------------------------------------------------------------------


def _grid(a: float, b: float, d: float) -> np.ndarray:
    """a + d, a + 2d, ... up to b (inclusive within round-off)."""
    n = int(np.floor((b - a) / d + 1e-7))
    return a + d * np.arange(1, n + 1)


def load_steps(increment: float, max_load: float, levels=(), end: float | None = None) -> np.ndarray:
    """The coarse grid on (0, max_load] united with each refinement level (lo, hi, d):
    the grid lo + d, lo + 2d, ... on (lo, hi). Steps beyond `end` (exclusive) are
    dropped. Rounded to 1e-12 so that nested grids share their points exactly."""
    pts = [_grid(0.0, max_load, increment)]
    for lo, hi, d in levels:
        pts.append(_grid(lo, hi, d))
    s = np.unique(np.round(np.concatenate(pts), 12))
    s = s[s > 0.0]
    if end is not None:
        s = s[s < end - 1e-13]
    return s


def run_to_peak(
    sp: dict,
    constraint: str,
    component: int,
    increment: float,
    max_load: float,
    stop_fraction: float | None,
    refine: int = 2,
    refine_factor: int = 10,
    window: tuple[float, float] | None = None,
    probe_rounds: int | None = 25,
    resume: bool = True,
) -> dict:
    """Load stepping that resolves the peak of -reaction[constraint][component].

    Pass 0 runs the coarse grid (plus fine steps of increment/refine_factor inside
    `window`, if given). Each next pass adds a grid `refine_factor` times finer on the
    bracket (step before, step after) around the current peak and runs it from the
    checkpoint that the core kept before the peak step of the pass before
    (`problem.solve_static`): the path up to the bracket's start is the same steps, so the
    pass resumes there instead of repeating them, and its curve is to the bit the one a
    pass from zero would give (a probe's checkpoint serves the final pass only if no step
    before it reached the probes' round cap; else that pass starts from zero; `resume`
    False runs every pass from zero). Passes that only
    locate the bracket ("probes") stop before the bracket's end and cap the breakage
    rounds per step at `probe_rounds` (the steps before the peak need at most 4 rounds,
    the crack run 50-90: the cap only makes the failing step cheaper, and a capped step
    is past the peak anyway). The last pass runs the whole range with the schedule as
    given, and its own peak and bracket are checked again; its curve is returned.
    """
    stop = (constraint, component, stop_fraction) if stop_fraction is not None else None
    probe_sp = sp
    if probe_rounds is not None:
        probe_sp = dict(sp, breakage=dict(sp.get("breakage") or {}, max_rounds=int(probe_rounds)))
    levels: list[tuple[float, float, float]] = []
    if window is not None:
        levels.append((window[0], window[1], increment / refine_factor))
    target = increment / refine_factor**refine * (1 + 1e-6)
    passes = []
    end = None
    final = refine == 0 or (window is not None and refine == 1)  # the planned grid already meets the target
    t_all = time.perf_counter()
    checkpoint = None
    while True:
        steps = load_steps(increment, max_load, levels, end)
        run_sp = sp if final else probe_sp
        cap = (run_sp.get("breakage") or {}).get("max_rounds")
        resumable = resume and checkpoint is not None and checkpoint.resumable(steps, cap)
        start = checkpoint if resumable else None
        t0 = time.perf_counter()
        res = solve_static(run_sp, steps, stop_after_drop=stop, keep_checkpoint=resume, resume=start)
        wall = time.perf_counter() - t0
        checkpoint = res.checkpoint
        lf = res.load_factor
        force = -res.reactions[:, res.constraint_names.index(constraint), component]
        ok = np.array([f is None for f in res.failures], dtype=bool)
        kc = np.flatnonzero(ok)
        if kc.size == 0:
            raise RuntimeError(f"run_to_peak: the first step failed ({res.failures[0]})")
        k = int(kc[np.argmax(force[kc])])
        full = load_steps(increment, max_load, levels)  # the bracket ignores the truncation at `end`
        i_step = int(np.searchsorted(full, lf[k] - 1e-13))
        lo = float(full[i_step - 1]) if i_step > 0 else 0.0
        hi = float(full[i_step + 1]) if i_step + 1 < len(full) else None
        local = min(float(full[i_step]) - lo, (hi - float(full[i_step])) if hi is not None else np.inf)
        passes.append(
            {
                "resolution": local,
                "peak": float(force[k]),
                "at": float(lf[k]),
                "steps": int(lf.size),
                "wall_s": wall,
                "final": final,
                "resumed_after_steps": 0 if start is None else int(start.load_factors.size),
            }
        )
        resolved = local <= target or hi is None
        if final and (resolved or len(passes) >= 2 * refine + 4):  # guard: a peak that keeps moving ends here
            break
        if resolved:  # a probe resolved it: one full pass with the true schedule for the curve
            final, end = True, None
            continue
        levels.append((lo, hi, local / refine_factor))
        final = local / refine_factor <= target
        end = None if final else hi
    failure = next((f for f in res.failures if f is not None), None)
    return {
        "result": res,
        "load": lf[ok],
        "force": force[ok],
        "broken": np.asarray(res.info["broken"])[ok],
        "converged_steps": int(ok.sum()),
        "peak_index": int(np.searchsorted(lf[ok], lf[k] - 1e-13)),
        "peak": float(force[k]),
        "peak_load": float(lf[k]),
        "resolution": passes[-1]["resolution"],
        "failure": failure,
        "failure_load": float(lf[~ok][0]) if failure is not None else None,
        "failure_force": float(force[~ok][0]) if failure is not None else None,
        "passes": passes,
        "wall_s": time.perf_counter() - t_all,
        "wall_last_pass_s": passes[-1]["wall_s"],
    }


# ---------------------------------------------------------------------------------------
# A4
# ---------------------------------------------------------------------------------------


def run(
    spacing: float = 0.5,
    coefficients: dict | None = None,
    increment: float = 1e-4,
    max_displacement: float = 0.01,
    stop_fraction: float = 0.3,
    no_fail_radius: float = 1.5,
    breakage: dict | None = None,
    refine: int = 2,
    refine_factor: int = 10,
    window: tuple[float, float] | None = None,
    neighbours: int = 20,
    solver: dict | None = None,
    resume: bool = True,
    quadrature: str = "points",
) -> dict:
    """The A4 force-displacement curve with its peak resolved to increment/refine_factor**refine.

    `force`, `displacement`, `broken`: converged steps of the last pass (force per
    thickness [GPa cm] pushed by the pin; displacement [cm]). `wall_s`: all passes;
    `wall_last_pass_s`: the last pass alone (one curve). `solver`: solver options laid
    over the scenario's (`SolverOptions` fields, e.g. ``{"load_step_predictor": False}``).
    `resume`: the refinement passes resume from the checkpoint before the peak
    (`run_to_peak`); False repeats each pass from zero (the same curve, to the bit).
    `quadrature`: the horizon sums, "points" (the published) or "partial_volumes"."""
    sp = spec(spacing, coefficients, no_fail_radius, breakage, neighbours=neighbours, quadrature=quadrature)
    if solver:
        sp["solver"] = dict(sp.get("solver") or {}, **solver)
    out = run_to_peak(
        sp, "load", 1, increment, max_displacement, stop_fraction, refine, refine_factor, window, resume=resume
    )
    res = out["result"]
    f_peak = out["peak"]
    k_i = float(stress_intensity_3pb(f_peak, NOTCH_DEPTH, bending.HEIGHT, bending.SPAN))
    return {
        "spacing": spacing,
        "displacement": out["load"],
        "force": out["force"],
        "broken": out["broken"],
        "peak_force": f_peak,
        "peak_displacement": out["peak_load"],
        "peak_resolution": out["resolution"],
        "K_I": k_i,
        "K_Ic_target": (sp["material"]["toughness"]["pristine"]),
        "failures": res.failures,
        "failure": out["failure"],
        "failure_displacement": out["failure_load"],
        "passes": out["passes"],
        "wall_s": out["wall_s"],
        "wall_last_pass_s": out["wall_last_pass_s"],
        "newton_iterations": int(res.iterations.sum()),
        "solves": int(res.info["solves"].sum()),
        "n_points": int(res.points.shape[0]),
        "c_t": sp["coefficients"]["c_t"],
        "no_fail_radius": no_fail_radius,
        "result": res,
        "spec": sp,
    }


def damage_asymmetry(points: np.ndarray, damage: np.ndarray, x_mirror: float = bending.LOAD_X) -> float:
    """max |damage(x, y) - damage(2 x_mirror - x, y)| over the points (the point set is
    mirror symmetric by construction; a point without a mirror image raises)."""
    key = {(round(a * 1e6), round(b * 1e6)): i for i, (a, b) in enumerate(points)}
    worst = 0.0
    for i, (a, b) in enumerate(points):
        j = key[(round((2 * x_mirror - a) * 1e6), round(b * 1e6))]
        worst = max(worst, abs(float(damage[i]) - float(damage[j])))
    return worst


def crack_asymmetry(res) -> float:
    """Damage difference between mirror points (max over points), of a `run` result or
    a StaticResult."""
    r = res["result"] if isinstance(res, dict) else res
    return damage_asymmetry(r.points, r.damage)


def states_at(
    spacing: float,
    load_factors,
    coefficients: dict | None = None,
    no_fail_radius: float = 1.5,
    breakage: dict | None = None,
) -> list:
    """StaticResults at the end of each prefix of `load_factors` (the core returns the
    final state only; the same path is re-run, so the states are those of one run)."""
    sp = spec(spacing, coefficients, no_fail_radius, breakage)
    lf = list(load_factors)
    return [solve_static(sp, lf[: k + 1]) for k in range(len(lf))]


def no_fail_sensitivity(
    spacing: float = 0.5, radii=(1.0, 1.5, 2.0), coefficients: dict | None = None, refine: int = 2
) -> list[dict]:
    rows = []
    for r in radii:
        res = run(spacing, coefficients, no_fail_radius=r, refine=refine)
        rows.append(
            {
                "no_fail_radius": r,
                "peak_force": res["peak_force"],
                "K_I": res["K_I"],
                "peak_displacement": res["peak_displacement"],
                "failure": res["failure"],
                "wall_s": res["wall_s"],
            }
        )
    base = next((x for x in rows if abs(x["no_fail_radius"] - 1.5) < 1e-12), rows[0])
    for x in rows:
        x["peak_vs_1.5"] = x["peak_force"] / base["peak_force"] - 1.0
    return rows


SCHEDULES = (
    {"initial_inflation": 1.5, "stages": 4, "batch_ratio": 0.95},  # default
    {"initial_inflation": 1.2, "stages": 2, "batch_ratio": 0.9},
    {"initial_inflation": 3.0, "stages": 8, "batch_ratio": 1.0},
    {"initial_inflation": 3.0, "stages": 2, "batch_ratio": 0.95},
    {"initial_inflation": 1.2, "stages": 8, "batch_ratio": 1.0},
)
"""Breakage schedules spanning the documented range: initial inflation 1.2 ... 3,
stages 2 ... 8, batch ratio 0.9 ... 1.0 (corners of the box plus the default)."""


def schedule_sensitivity(
    spacing: float = 0.5, schedules=SCHEDULES, coefficients: dict | None = None, refine: int = 2
) -> list[dict]:
    rows = []
    for sch in schedules:
        res = run(spacing, coefficients, breakage=dict(sch), refine=refine)
        rows.append(
            dict(
                sch,
                peak_force=res["peak_force"],
                peak_displacement=res["peak_displacement"],
                K_I=res["K_I"],
                failure=res["failure"],
                wall_s=res["wall_s"],
            )
        )
    for x in rows:
        x["peak_vs_default"] = x["peak_force"] / rows[0]["peak_force"] - 1.0
    return rows


def convergence_series(
    spacings=(1.0, 0.5, 1.0 / 3.0, 0.25), coefficients: dict | None = None, refine: int = 2
) -> dict[float, dict]:
    """The A4 series of SCENARIOS.md (s = 1/3 and 0.25 take minutes: a command, not a test)."""
    return {s: run(s, coefficients, refine=refine) for s in spacings}


def increment_study(
    spacing: float = 0.5, increments=(2e-4, 1e-4, 5e-5, 2.5e-5, 1e-5), coefficients: dict | None = None
) -> list[dict]:
    """Uniform increments, no refinement: the increment's effect on the peak."""
    rows = []
    for d in increments:
        r = run(spacing, coefficients, increment=d, refine=0)
        rows.append(
            {
                "increment": d,
                "peak_force": r["peak_force"],
                "peak_displacement": r["peak_displacement"],
                "K_I": r["K_I"],
                "wall_s": r["wall_s"],
                "failure": r["failure"],
            }
        )
    return rows


def calibration_runs(
    spacing: float = 0.5,
    tolerance: float = 2e-3,
    max_runs: int = 4,
    refine: int = 2,
    coefficients: dict | None = None,
    neighbours: int = 20,
) -> tuple[dict, dict]:
    """`calibrate_c_t`'s record and the run at the returned value.

    The value returned is always one that was run: the converged one, or, when `max_runs`
    ran out first, the run whose K_I is nearest K_Ic (the next secant candidate was never
    run, so it is not returned)."""
    if max_runs < 1:
        raise ValueError(f"max_runs must be at least 1, got {max_runs}")
    base = dict(coefficients or _coefficients.values(neighbours=neighbours))
    c = _coefficients.CONTINUUM["c_t"]
    history = []
    window = None
    best = None
    for _ in range(max_runs):
        r = run(spacing, coefficients=dict(base, c_t=c), refine=refine, window=window, neighbours=neighbours)
        history.append((c, r["K_I"]))
        miss = abs(r["K_I"] / r["K_Ic_target"] - 1.0)
        if best is None or miss < best[0]:
            best = (miss, c, r)
        if miss <= tolerance:
            break
        if len(history) == 1:
            c_new = c * r["K_Ic_target"] / r["K_I"]
        else:
            (c0, k0), (c1, k1) = history[-2], history[-1]
            slope = (k1 - k0) / (c1 - c0) if c1 != c0 else 0.0
            c_new = c1 + (r["K_Ic_target"] - k1) / slope if slope > 0 else c1 * r["K_Ic_target"] / k1
        u_pred = r["peak_displacement"] * c_new / c
        window = (u_pred - 3e-4, u_pred + 2e-4)
        c = c_new
    _, c, r = best
    residual = r["K_I"] / r["K_Ic_target"] - 1.0
    calibrated = bool(abs(residual) <= tolerance)
    rec = {
        "value": c,
        "calibrated": calibrated,
        "scenario": f"A4 notched three-point bending, s = {spacing}, N = {neighbours}, a = {NOTCH_DEPTH} cm, no-fail radius 1.5 cm, "
        f"K_I at peak (SENB relation) vs K_Ic; peak resolved to {r['peak_resolution']:.1e} cm",
        "target": r["K_Ic_target"],
        "achieved": r["K_I"],
        "residual": residual,
        "peak_force": r["peak_force"],
        "peak_displacement": r["peak_displacement"],
        "runs": len(history),
        "K_I_at_continuum_c_t": history[0][1],
    }
    if not calibrated:
        rec["why_uncalibrated"] = (
            f"K_I at the peak is {residual:+.3%} from K_Ic after {len(history)} runs (tolerance {tolerance:.2%})"
        )
    return rec, r


def calibrate_c_t(
    spacing: float = 0.5,
    tolerance: float = 2e-3,
    max_runs: int = 4,
    refine: int = 2,
    coefficients: dict | None = None,
    neighbours: int = 20,
) -> dict:
    """C_t such that K_I at the A4 peak equals K_Ic (= 2.8 MPa cm^1/2, nominal pristine).

    Start at the continuum value C_t = 1 (MODEL.md section 4); proportional update
    C_t <- C_t K_Ic / K_I (the peak is near proportional to C_t), then secant steps
    until |K_I / K_Ic - 1| <= `tolerance` (default 0.2 %, above the peak's resolution of
    0.025 % at refine = 2). The residual reported is the last run's relative error.
    Record fields as `calibrate.calibrate_c_k`: value, calibrated, scenario, target,
    achieved, residual (+ peak, runs, K_I at C_t = 1; when not calibrated,
    why_uncalibrated). Measured at s = 0.5: C_t =
    0.96213, residual 2e-6, 2 runs, 27 s. `coefficients`: the other coefficients (C_k
    first: calibrate C_k before C_t); default: the coefficient file's."""
    return calibration_runs(spacing, tolerance, max_runs, refine, coefficients, neighbours)[0]


def records(res_by_s: dict[float, dict]) -> list[Record]:
    out = []
    for s, r in sorted(res_by_s.items(), reverse=True):
        tol = 0.02 if abs(s - 0.5) < 1e-12 else None
        out.append(relative("A4", f"K_I at peak, s={s:.3g} [GPa cm^1/2]", r["K_I"], r["K_Ic_target"], tol))
        out.append(report("A4", f"peak load, s={s:.3g} [GPa cm]", r["peak_force"]))
        out.append(
            report(
                "A4",
                f"displacement at peak, s={s:.3g} [cm]",
                r["peak_displacement"],
                f"resolved to {r['peak_resolution']:.1e} cm",
            )
        )
        out.append(
            report(
                "A4",
                f"wall time, s={s:.3g} [s]",
                r["wall_s"],
                f"{len(r['passes'])} passes; last pass {r['wall_last_pass_s']:.1f} s",
            )
        )
    return out
