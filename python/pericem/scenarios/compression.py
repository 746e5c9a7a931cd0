"""A5: compression of a 4 x 8 specimen: splitting, peak mean stress, and what C_c can do.

Geometry and loading (SCENARIOS.md A5): width 4, height 8; the points within `LAYER` =
0.6 cm of the bottom and top edges form clamped penalty layers (kind `fixed`: both
displacement components held), the top one driven downward, u = (0, -lambda) with the
load factor lambda the top displacement [cm]; the sides are free, so the specimen
barrels. Mean stress = (downward force of the top layer on the body) / width [GPa],
compressive positive. Material: pristine nominal values, both bond limits active. No
no-fail zones: the first breakage is lateral splitting at the free sides (measured
below), which is the physics under study; a no-fail band would only move it.

Lateral bonds. Under uniaxial compression with in-plane Poisson ratio nu' = 1/3, a
bond at angle theta to the horizontal has stretch (nu' cos^2 - sin^2) eps: positive,
i.e. tensile, exactly for theta < 30 degrees. Those are the "lateral" bonds; at N = 20
they are the horizontal (0 deg) and the 18.4 deg families, 6 of an interior point's 20
bonds. The breakage the core reports is a count, so the lateral fraction broken is
estimated as broken / (lateral bonds) while breakage is lateral only (checked: with a
diagnostic build exporting per-bond state, at s = 0.5, U = 0.0056 cm, the broken bonds
were 192 of 248 at 0 deg, 340 of 448 at 18.4 deg, 420 of 978 at 45 deg, 40 of 480 at
71.6 deg, none of 264 vertical: the 45-degree bonds break too once the slabs separate,
so the count-based fraction is an upper estimate after splitting).

Findings (C_k = 9.0, C_t = 1, C_c = 1 unless said; increment 1e-5 cm, peak to 1e-6 cm;
each run below 10 s), in `mechanism`:

      s [cm]  first bond [MPa]  half lateral [MPa]  peak [MPa]  no comp. limit  no tens. limit
      1       4.16              5.57                13.7        13.7            28.1
      0.5     5.98              7.91                12.5        15.1            29.4
      0.25    8.28              11.0                12.3        12.3            26.2

- Splitting starts far below sigma_c, at the free sides (s = 0.5: at mid-height;
  s = 0.25: next to the clamped layers, where the barrelling concentrates the lateral
  strain). The onset stress scales with lambda_max ~ h^(-1/2) (x 1.44 per halving of s:
  an un-notched specimen's strength in a K_Ic-based bond model is a resolution-dependent
  quantity); at s = 0.5 it is 6.0 MPa, as SCENARIOS.md predicts (6-7 MPa). Half of the
  lateral bonds then break in one burst (the load drops by about 15 %).
- The split specimen goes on carrying load through its vertical and steep bonds. The
  cap on the peak is the loss of stability of the split slabs: without compressive limit
  every run ends with `not_positive_definite`, no detached point. With a diagnostic
  build exporting the tangent (s = 0.5), its lowest eigenvalue drops from 0.196 (intact)
  to 0.010 when the specimen splits, stays there while the load rises, and turns
  negative when a few more bonds break; its mode is a lateral (x) motion of the outer
  slabs at the free sides, near mid-height (s = 0.5) or near the clamped layers
  (s = 0.25): buckling of the split columns, not loss of equilibrium by fragments.
- The peak moves with C_c only while C_c is small enough for bonds of the split slabs
  to reach the compressive limit first (s = 0.5: C_c = 0.5: 8.8 MPa, 0.75: 9.4, 1.0:
  12.5, 1.1: 13.7, >= 1.25 and no limit: 15.1; at s = 1 and 0.25 the limit at C_c = 1 is
  not reached before the buckling). C_c can lower the peak, never raise it above the
  buckling cap (12-15 MPa, resolution dependent): the peak cannot be brought to
  sigma_c = 35 MPa by C_c, and `calibrate_c_c` says so in its record.
- With the tensile limit off (no splitting) the compressive limit sets the peak and it
  is proportional to C_c (C_c = 1: 29.4 MPa at s = 0.5); C_c = 1.1915 gives sigma_c
  there. That is the value `calibrate_c_c` returns, flagged `calibrated = false`: it makes
  the bond compressive limit consistent with sigma_c in a specimen that does not split;
  with splitting the peak at that value is 14.7 MPa (residual -58 %).
- Increment: with no compressive limit the peak is 15.06-15.07 MPa for increments of
  1e-4 ... 2.5e-6 cm except one (2.5e-5 cm: 12.6 MPa, the instability triggered earlier
  on that breakage path); 1e-5 and finer agree, hence the default.
"""

from __future__ import annotations

import numpy as np

from .. import coefficients as _coefficients
from ..materials import NOMINAL, pristine_only
from ..problem import build_body, fixed, problem, rectangle, solve_static
from .notched_bending import FAILURES, run_to_peak
from .record import Record, relative, report

WIDTH, HEIGHT, LAYER = 4.0, 8.0, 0.6
LATERAL_ANGLE = 30.0  # degrees: bonds flatter than this stretch under uniaxial compression (nu' = 1/3)


def spec(
    spacing: float = 0.5,
    coefficients: dict | None = None,
    *,
    tension_limit: bool = True,
    compression_limit: bool = True,
    breakage: dict | None = None,
    material=NOMINAL,
    neighbours: int = 20,
    penalty_beta: float = 1e3,
) -> dict:
    return problem(
        rectangle(0.0, 0.0, WIDTH, HEIGHT),
        spacing,
        [
            fixed("bottom", rectangle(-1.0, -1.0, WIDTH + 1.0, LAYER)),
            fixed("top", rectangle(-1.0, HEIGHT - LAYER, WIDTH + 1.0, HEIGHT + 1.0), (0.0, -1.0)),
        ],
        neighbours=neighbours,
        material=pristine_only(material),
        coefficients=coefficients or _coefficients.values(),
        tension_limit=tension_limit,
        compression_limit=compression_limit,
        solver={"penalty_beta": penalty_beta},
        breakage=breakage,
    )


def bond_families(spacing: float = 0.5, neighbours: int = 20) -> dict:
    """Bond counts of the specimen by angle to the horizontal; `lateral`: < 30 degrees."""
    body = build_body(rectangle(0.0, 0.0, WIDTH, HEIGHT), spacing, neighbours)
    p, b = body["points"], body["bonds"]
    d = p[b[:, 1]] - p[b[:, 0]]
    ang = np.degrees(np.arctan2(np.abs(d[:, 1]), np.abs(d[:, 0])))
    fam = {float(a): int(np.sum(np.abs(ang - a) < 0.05)) for a in np.unique(np.round(ang, 1))}
    return {"total": int(b.shape[0]), "lateral": int(np.sum(ang < LATERAL_ANGLE - 1e-9)), "by_angle": fam}


def run(
    spacing: float = 0.5,
    coefficients: dict | None = None,
    increment: float = 1e-5,
    max_displacement: float = 0.03,
    stop_fraction: float | None = 0.5,
    tension_limit: bool = True,
    compression_limit: bool = True,
    breakage: dict | None = None,
    refine: int = 1,
    neighbours: int = 20,
) -> dict:
    """Mean stress against top displacement to past the peak; splitting onset; final state.

    The default increment (2.5e-5 cm, about 0.1 MPa) resolves the splitting onset; the
    peak is resolved to increment/10**refine by `run_to_peak`."""
    sp = spec(
        spacing,
        coefficients,
        tension_limit=tension_limit,
        compression_limit=compression_limit,
        breakage=breakage,
        neighbours=neighbours,
    )
    out = run_to_peak(sp, "top", 1, increment, max_displacement, stop_fraction, refine, probe_rounds=None)
    res = out["result"]
    u, force, broken = out["load"], out["force"], out["broken"]
    stress = force / WIDTH
    fam = bond_families(spacing, sp["body"]["neighbours"])
    first = np.flatnonzero(broken > 0)
    onset = None
    if first.size:
        k = int(first[0])
        onset = {
            "displacement": float(u[k]),
            "stress": float(stress[k]),
            "stress_before": float(stress[k - 1]) if k > 0 else 0.0,
            "bonds": int(broken[k]),
        }
    half = np.flatnonzero(broken >= 0.5 * fam["lateral"])
    majority = None
    if half.size:
        k = int(half[0])
        majority = {
            "displacement": float(u[k]),
            "stress": float(stress[k]),
            "stress_before": float(stress[k - 1]) if k > 0 else 0.0,
            "broken": int(broken[k]),
        }
    return {
        "spacing": spacing,
        "displacement": u,
        "mean_stress": stress,
        "broken": broken,
        "lateral_bonds": fam["lateral"],
        "bonds": fam["total"],
        "lateral_fraction_broken": broken / fam["lateral"],
        "peak_stress": out["peak"] / WIDTH,
        "peak_displacement": out["peak_load"],
        "peak_resolution": out["resolution"],
        "splitting_onset": onset,
        "half_lateral_broken": majority,
        "failure": out["failure"],
        "failure_displacement": out["failure_load"],
        "failures": res.failures,
        "detached": int(res.detached.sum()),
        "passes": out["passes"],
        "wall_s": out["wall_s"],
        "sigma_c_target": sp["material"]["compressive_strength"]["pristine"],
        "c_c": sp["coefficients"]["c_c"],
        "tension_limit": tension_limit,
        "compression_limit": compression_limit,
        "result": res,
        "spec": sp,
    }


def converged_state(res: dict):
    """The StaticResult at the last converged step. When the run ended in a failed
    solve, its final displacement is a failed Newton iterate: the run's path is re-run
    up to the last converged load factor (the core has no restart) and cached."""
    if "result_converged" in res:
        return res["result_converged"]
    r = res["result"]
    if res["failure"] is None:
        state = r
    else:
        ok = [f is None for f in r.failures]
        state = solve_static(res["spec"], r.load_factor[: int(np.sum(ok))])
    res["result_converged"] = state
    return state


def barrelling(res: dict) -> float:
    """Lateral bulge at the last converged state: mean u_x of the right free side minus
    the left one, at mid-height (+- 1 cm) [cm] (positive = the specimen widened)."""
    r = converged_state(res)
    p = r.points
    mid = np.abs(p[:, 1] - HEIGHT / 2) <= 1.0
    right = mid & (p[:, 0] > WIDTH - 1e-9)
    left = mid & (p[:, 0] < 1e-9)
    return float(r.u[right, 0].mean() - r.u[left, 0].mean())


def mechanism(spacing: float = 0.5, c_c_values=(0.5, 0.75, 1.25, 2.0), coefficients: dict | None = None) -> dict:
    """Which mechanism sets the peak, decided by whether the peak moves with C_c.

    Runs: the nominal C_c, the `c_c_values`, no compressive limit, and no tensile limit
    (no splitting). At the nominal C_c the peak is called set by the compressive limit
    when removing that limit raises it by more than 1 %; the cap (no compressive limit)
    is called buckling of the split columns when that run ends in a classified loss of
    positive definiteness with no detached point, loss of equilibrium when fragments
    detached. `sigma_c_reachable`: whether the cap reaches sigma_c at all."""
    base = dict(coefficients or _coefficients.values())
    rows = [_row(run(spacing, dict(base, c_c=c)), c) for c in c_c_values]
    free = run(spacing, base, compression_limit=False)
    nominal = run(spacing, base)
    unsplit = run(spacing, base, tension_limit=False)
    lifted = free["peak_stress"] / nominal["peak_stress"] - 1.0
    if free["detached"] > 0:
        cap_by = "loss of equilibrium (fragments detached)"
    elif free["failure"] in FAILURES:
        cap_by = f"buckling of the split columns ({free['failure']}, no detached points)"
    else:
        cap_by = "undetermined (the run without compressive limit did not end in a failure)"
    by = "compressive limit (removing it raises the peak), below the cap set by " + cap_by if lifted > 0.01 else cap_by
    rows = sorted(rows + [_row(nominal, base["c_c"])], key=lambda x: x["c_c"])
    return {
        "spacing": spacing,
        "by_c_c": rows,
        "no_compressive_limit": _row(free, None),
        "nominal": _row(nominal, base["c_c"]),
        "no_tensile_limit": _row(unsplit, base["c_c"]),
        "peak_rise_without_compressive_limit": lifted,
        "peak_set_by_at_nominal_c_c": by,
        "cap_set_by": cap_by,
        "sigma_c_reachable": bool(free["peak_stress"] >= free["sigma_c_target"]),
    }


def _row(r: dict, c_c) -> dict:
    return {
        "c_c": c_c,
        "peak_stress": r["peak_stress"],
        "peak_displacement": r["peak_displacement"],
        "splitting_onset_stress": r["splitting_onset"]["stress"] if r["splitting_onset"] else None,
        "half_lateral_broken_stress": r["half_lateral_broken"]["stress_before"] if r["half_lateral_broken"] else None,
        "failure": r["failure"],
        "detached": r["detached"],
        "wall_s": r["wall_s"],
    }


def _secant_c_c(
    spacing: float,
    base: dict,
    target: float,
    tension_limit: bool,
    tolerance: float,
    max_runs: int,
    neighbours: int = 20,
):
    """Secant iteration on C_c for the peak mean stress `target`, at most `max_runs` runs.

    Returns (C_c, its run, the history of runs). The C_c returned is always one that was
    run, with that run: the converged one, or, when `max_runs` ran out first, the run
    whose peak is nearest the target (the next secant candidate was never run, so it is
    not returned)."""
    if max_runs < 1:
        raise ValueError(f"max_runs must be at least 1, got {max_runs}")
    c = _coefficients.CONTINUUM["c_c"]
    hist = []
    best = None
    for _ in range(max_runs):
        r = run(spacing, dict(base, c_c=c), tension_limit=tension_limit, neighbours=neighbours)
        hist.append({"c_c": c, "peak_stress": r["peak_stress"]})
        miss = abs(r["peak_stress"] / target - 1.0)
        if best is None or miss < best[0]:
            best = (miss, c, r)
        if miss <= tolerance:
            break
        if len(hist) == 1:
            c_new = c * target / r["peak_stress"]
        else:
            a, b = hist[-2], hist[-1]
            slope = (b["peak_stress"] - a["peak_stress"]) / (b["c_c"] - a["c_c"]) if b["c_c"] != a["c_c"] else 0.0
            c_new = (
                b["c_c"] + (target - b["peak_stress"]) / slope if slope > 0 else b["c_c"] * target / b["peak_stress"]
            )
        c = c_new
    _, c, r = best
    return c, r, hist


def calibrate_c_c(
    spacing: float = 0.5,
    tolerance: float = 2e-3,
    max_runs: int = 5,
    coefficients: dict | None = None,
    neighbours: int = 20,
) -> dict:
    """C_c so that the A5 peak mean stress equals sigma_c (35 MPa), if C_c can do it.

    The compressive limit can only lower the peak (breaking bonds never strengthens), so
    the peak with no compressive limit is the most C_c can reach. If that cap is below
    sigma_c, the target is unreachable: the record says so (`calibrated = false`,
    `reachable = false`, `why_uncalibrated`, achieved = the peak at the returned
    value, residual against sigma_c), and the value returned is the C_c that gives sigma_c when splitting is
    suppressed (tensile limit off), i.e. the compressive bond limit consistent with
    sigma_c in a specimen that does not split. Otherwise a secant iteration on C_c with
    splitting active. `coefficients`: the others (calibrate C_k and C_t first: the
    splitting depends on C_t); default: the coefficient file's."""
    base = dict(coefficients or _coefficients.values(neighbours=neighbours))
    free = run(spacing, base, compression_limit=False, neighbours=neighbours)
    target = free["sigma_c_target"]
    cap = free["peak_stress"]
    scen = (
        f"A5 compression 4 x 8, clamped layers {LAYER} cm, s = {spacing}, N = {neighbours}, peak mean stress vs sigma_c"
    )
    if cap >= target * (1 - tolerance):
        c, r, hist = _secant_c_c(spacing, base, target, True, tolerance, max_runs, neighbours)
        residual = r["peak_stress"] / target - 1.0
        rec = {
            "value": c,
            "calibrated": bool(abs(residual) <= tolerance),
            "reachable": True,
            "scenario": scen,
            "target": target,
            "achieved": r["peak_stress"],
            "residual": residual,
            "runs": "; ".join(f"C_c = {h['c_c']:.6g}: {h['peak_stress'] * 1e3:.4g} MPa" for h in hist),
        }
        if not rec["calibrated"]:
            rec["why_uncalibrated"] = (
                f"peak mean stress is {residual:+.3%} from sigma_c after {len(hist)} runs (tolerance {tolerance:.2%})"
            )
        return rec
    c, r_unsplit, hist = _secant_c_c(spacing, base, target, False, tolerance, max_runs, neighbours)
    r = run(spacing, dict(base, c_c=c), neighbours=neighbours)
    return {
        "value": c,
        "calibrated": False,
        "reachable": False,
        "scenario": scen
        + "; NOT REACHABLE: lateral splitting then buckling of the split columns caps the peak below sigma_c "
        "whatever C_c; value = C_c giving sigma_c with the tensile limit off (no splitting)",
        "target": target,
        "achieved": r["peak_stress"],
        "residual": r["peak_stress"] / target - 1.0,
        "peak_cap_without_compressive_limit": cap,
        "peak_without_splitting": r_unsplit["peak_stress"],
        "residual_without_splitting": r_unsplit["peak_stress"] / target - 1.0,
        "splitting_onset_stress": r["splitting_onset"]["stress"] if r["splitting_onset"] else None,
        "half_lateral_broken_stress": r["half_lateral_broken"]["stress_before"] if r["half_lateral_broken"] else None,
        "end_of_run": r["failure"] or "stop rule",
        "runs_without_splitting": "; ".join(f"C_c = {h['c_c']:.6g}: {h['peak_stress'] * 1e3:.4g} MPa" for h in hist),
        "why_uncalibrated": (
            f"not reachable: lateral splitting caps the peak mean stress at {cap * 1e3:.4g} MPa, below "
            f"sigma_c = {target * 1e3:.4g} MPa, whatever C_c"
        ),
    }


def records(res: dict, calibration: dict | None = None) -> list[Record]:
    s = res["spacing"]
    out = [
        report(
            "A5",
            f"peak mean stress, s={s:g} [GPa]",
            res["peak_stress"],
            f"ends with {res['failure']}; sigma_c = {res['sigma_c_target']:g}",
        ),
        report(
            "A5",
            f"splitting onset mean stress, s={s:g} [GPa]",
            res["splitting_onset"]["stress"] if res["splitting_onset"] else float("nan"),
            "first bond broken",
        ),
        report(
            "A5",
            f"mean stress at half the lateral bonds broken, s={s:g} [GPa]",
            res["half_lateral_broken"]["stress_before"] if res["half_lateral_broken"] else float("nan"),
            "the load at which the splitting burst happened (it drops in that step)",
        ),
        report("A5", f"barrelling at the end (lateral bulge), s={s:g} [cm]", barrelling(res)),
    ]
    if calibration is not None:
        if calibration["reachable"]:
            out.append(
                relative(
                    "A5",
                    "calibrated peak mean stress vs sigma_c [GPa]",
                    calibration["achieved"],
                    calibration["target"],
                    0.02,
                )
            )
        else:
            out.append(
                relative(
                    "A5",
                    "peak mean stress vs sigma_c [GPa] (not reachable by C_c)",
                    calibration["achieved"],
                    calibration["target"],
                    None,
                    "splitting + buckling of the split columns cap the peak",
                )
            )
            out.append(
                relative(
                    "A5",
                    "peak without splitting vs sigma_c [GPa]",
                    calibration["peak_without_splitting"],
                    calibration["target"],
                    0.02,
                    "C_c fixed on the unsplit specimen",
                )
            )
    return out
