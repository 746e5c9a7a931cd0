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

Where it writes and when (`run`): to the given path, else to the per-user data folder's
file of N (`coefficients.user_path`), never into the installed package; the target is
checked before any work (`coefficients.check_target`). Every step runs, so one call
reports every coefficient. The file is written once, atomically, at the end, and only if
every coefficient was calibrated or `allow_uncalibrated` is set (then the failed ones are
kept with ``calibrated = false`` and ``why_uncalibrated``). Otherwise nothing is written
and the target keeps what it held: a file that runs find must not silently change to
hold an uncalibrated coefficient. The records are returned either way, so a refused
calibration's numbers are not lost (`pericem calibrate` prints them).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from . import coefficients as _coefficients
from .scenarios import bending

DEFAULT_SPACING = 0.5


# The elastic slope is linear in C_k (DECISIONS.md "C_k is exactly linear"), so the check
# run meets the Timoshenko slope to the elastic solve's tolerance (measured |residual| <=
# 9.2e-8 on the four packaged lattices); a residual above this means the linearity failed
# and the value is not calibrated.
C_K_TOLERANCE = 1e-5


def calibrate_c_k(spacing: float = DEFAULT_SPACING, neighbours: int = 20, coefficients: dict | None = None) -> dict:
    trial = dict(coefficients or _coefficients.values(neighbours=neighbours))
    trial["c_k"] = _coefficients.CONTINUUM["c_k"]
    r0 = bending.run(spacing, neighbours, coefficients=trial)
    c_k = trial["c_k"] * r0["slope_timoshenko"] / r0["slope"]
    check = dict(trial, c_k=c_k)
    r1 = bending.run(spacing, neighbours, coefficients=check)
    residual = r1["slope"] / r1["slope_timoshenko"] - 1.0
    c_k_published = trial["c_k"] * r0["slope_bending_only"] / r0["slope"]
    met = abs(residual) <= C_K_TOLERANCE
    why = {} if met else {"why_uncalibrated": f"the check run misses the slope by {residual:.3e} > {C_K_TOLERANCE:g}"}
    return {
        "value": c_k,
        "calibrated": met,
        **why,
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


@dataclass
class Calibration:
    """What `run` did: the records of every coefficient, the target path, whether the
    file was written, {name: why} of the coefficients that could not be calibrated, and
    why the write failed (the file system's message) if it did."""

    records: dict
    path: Path
    written: bool
    uncalibrated: dict[str, str]
    write_error: str | None = None


def _steps(spacing: float, neighbours: int, rec: dict) -> tuple:
    """(name, step) in the order of MODEL.md section 8; each step reads the coefficients
    found before it from `rec` when it runs."""
    from .scenarios.compression import calibrate_c_c
    from .scenarios.notched_bending import calibrate_c_t
    from .scenarios.radial_diffusion import calibrate_c_d

    return (
        ("c_k", lambda: calibrate_c_k(spacing, neighbours, _coefficients.values_of(rec))),
        ("c_t", lambda: calibrate_c_t(spacing, neighbours=neighbours, coefficients=_coefficients.values_of(rec))),
        ("c_c", lambda: calibrate_c_c(spacing, neighbours=neighbours, coefficients=_coefficients.values_of(rec))),
        ("c_d", lambda: calibrate_c_d(spacing, neighbours)),
    )


def run(
    path=None, neighbours: int = 20, spacing: float = DEFAULT_SPACING, allow_uncalibrated: bool = False
) -> Calibration:
    """Calibrates every coefficient in order (the later runs use the earlier results) and
    writes the file to `path` (default: the per-user data folder's) when all were
    calibrated or `allow_uncalibrated` (module docstring). A bad target is a ValueError
    before any run."""
    target = _coefficients.check_target(
        path if path is not None else _coefficients.user_path(neighbours),
        neighbours,
        what="--file" if path is not None else "the per-user data folder's file",
    )
    rec = _start(target, neighbours)
    for name, step in _steps(spacing, neighbours, rec):
        rec[name] = step()
    missing = _coefficients.uncalibrated(rec)
    if missing and not allow_uncalibrated:
        return Calibration(rec, target, False, missing)
    try:
        _coefficients.save(rec, target, neighbours)
    except OSError as e:  # the folder changed during the run, or the disk is full
        return Calibration(rec, target, False, missing, e.strerror or str(e))
    return Calibration(rec, target, True, missing)
