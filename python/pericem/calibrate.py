"""`pericem calibrate`: pericem computes its own PD coefficients (MODEL.md section 8),
in order: C_k (A3), C_t (A4), C_c (A5), C_d (A7, `scenarios/radial_diffusion.py`).

C_k from the elastic slope of un-notched three-point bending (A3) at s = 0.5 against
the shear-corrected (Timoshenko) beam solution. Every stiffness of the discrete problem
(bonds and penalties, eps = beta k / h) is proportional to C_k, so the slope is exactly
linear in C_k: one run at a trial C_k fixes it, and a second run at the result checks it
(the residual reported is that check's relative slope error).
"""

from __future__ import annotations

from . import coefficients as _coefficients
from .scenarios import bending


def calibrate_c_k(spacing: float = 0.5) -> dict:
    trial = dict(_coefficients.values())
    trial["c_k"] = _coefficients.CONTINUUM["c_k"]
    r0 = bending.run(spacing, coefficients=trial)
    c_k = trial["c_k"] * r0["slope_timoshenko"] / r0["slope"]
    check = dict(trial, c_k=c_k)
    r1 = bending.run(spacing, coefficients=check)
    residual = r1["slope"] / r1["slope_timoshenko"] - 1.0
    c_k_published = trial["c_k"] * r0["slope_bending_only"] / r0["slope"]
    return {
        "value": c_k,
        "calibrated": True,
        "scenario": f"A3 un-notched three-point bending, s = {spacing}, N = 20, elastic slope vs Timoshenko",
        "target": r1["slope_timoshenko"],
        "achieved": r1["slope"],
        "residual": residual,
        "c_k_if_bending_only_with_E": c_k_published,
    }


def run(path=None) -> dict:
    """Calibrates in the order of MODEL.md section 8 and writes each result as soon as
    it is known (the later runs use the earlier coefficients)."""
    from .scenarios.radial_diffusion import calibrate_c_d

    rec = _coefficients.load(path)
    rec["c_k"] = calibrate_c_k()
    _coefficients.save(rec, path)
    try:  # fracture calibration lands with the A4/A5 scenarios
        from .scenarios.compression import calibrate_c_c
        from .scenarios.notched_bending import calibrate_c_t
    except ImportError:
        calibrate_c_t = calibrate_c_c = None
    if calibrate_c_t is not None:
        rec["c_t"] = calibrate_c_t()
        _coefficients.save(rec, path)
        rec["c_c"] = calibrate_c_c()
        _coefficients.save(rec, path)
    rec["c_d"] = calibrate_c_d()
    _coefficients.save(rec, path)
    return rec
