"""`pericem calibrate`: pericem computes its own PD coefficients (MODEL.md section 8),
in order: C_k (A3), C_t (A4), C_c (A5), C_d (A7, `scenarios/radial_diffusion.py`).

C_k from the elastic slope of un-notched three-point bending (A3) at s = 0.5 against
the shear-corrected (Timoshenko) beam solution. Every stiffness of the discrete problem
(bonds and penalties, eps = beta k / h) is proportional to C_k, so the slope is exactly
linear in C_k: one run at a trial C_k fixes it, and a second run at the result checks it
(the residual reported is that check's relative slope error).

The coefficients belong to one neighbour count N (`coefficients.py`). `neighbours` and
`spacing` choose the lattice of every calibration run; the default (N = 20, s = 0.5) is
the spec's. Each run takes the coefficients found before it from the record being built,
never from another file.
"""

from __future__ import annotations

from . import coefficients as _coefficients
from .scenarios import bending

DEFAULT_SPACING = 0.5


def calibrate_c_k(spacing: float = DEFAULT_SPACING, neighbours: int = 20, coefficients: dict | None = None) -> dict:
    trial = dict(coefficients or _coefficients.values(neighbours=neighbours))
    trial["c_k"] = _coefficients.CONTINUUM["c_k"]
    r0 = bending.run(spacing, neighbours, coefficients=trial)
    c_k = trial["c_k"] * r0["slope_timoshenko"] / r0["slope"]
    check = dict(trial, c_k=c_k)
    r1 = bending.run(spacing, neighbours, coefficients=check)
    residual = r1["slope"] / r1["slope_timoshenko"] - 1.0
    c_k_published = trial["c_k"] * r0["slope_bending_only"] / r0["slope"]
    return {
        "value": c_k,
        "calibrated": True,
        "scenario": f"A3 un-notched three-point bending, s = {spacing}, N = {neighbours}, elastic slope vs Timoshenko",
        "target": r1["slope_timoshenko"],
        "achieved": r1["slope"],
        "residual": residual,
        "c_k_if_bending_only_with_E": c_k_published,
    }


def _start(path, neighbours: int) -> dict:
    """The record to build on: the file's if it was calibrated at `neighbours`, else the
    continuum values (a file for another N says nothing about this one)."""
    if _coefficients.neighbours_of(path, neighbours) == neighbours:
        return _coefficients.load(path, neighbours)
    return {k: {"value": v, "calibrated": False} for k, v in _coefficients.CONTINUUM.items()}


def run(path=None, neighbours: int = 20, spacing: float = DEFAULT_SPACING) -> dict:
    """Calibrates in the order of MODEL.md section 8 and writes each result as soon as
    it is known (the later runs use the earlier coefficients)."""
    from .scenarios.compression import calibrate_c_c
    from .scenarios.notched_bending import calibrate_c_t
    from .scenarios.radial_diffusion import calibrate_c_d

    rec = _start(path, neighbours)
    steps = (
        ("c_k", lambda: calibrate_c_k(spacing, neighbours, _coefficients.values_of(rec))),
        ("c_t", lambda: calibrate_c_t(spacing, neighbours=neighbours, coefficients=_coefficients.values_of(rec))),
        ("c_c", lambda: calibrate_c_c(spacing, neighbours=neighbours, coefficients=_coefficients.values_of(rec))),
        ("c_d", lambda: calibrate_c_d(spacing, neighbours)),
    )
    for name, step in steps:
        rec[name] = step()
        _coefficients.save(rec, path, neighbours)
    return rec
