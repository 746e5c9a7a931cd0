"""Discretization-error estimates of a refinement sequence: successive relative changes,
the observed order of convergence, a Richardson-extrapolated value and an error bar.

A sequence is a list of levels, coarse to fine, each with its lattice spacing s and a
value f(s). The model of the error is f(s) = f* + C s^p: at a fixed horizon s is h/m,
the spacing relative to the horizon; at a fixed ratio m it is proportional to the
horizon itself. Refinement ratios need not be constant (the column's fixed-horizon
lattices are s = 1/2, 1/3, 1/4, 1/5), so the order comes from the last three levels by
solving

    (f1 - f2) / (f2 - f3) = (s1^p - s2^p) / (s2^p - s3^p)

for p (Celik et al. 2008, "Procedure for estimation and reporting of uncertainty due to
discretization in CFD applications", J. Fluids Eng. 130, 078001, for unequal ratios),
by bisection on p in [`MIN_ORDER`, `MAX_ORDER`]; the left side, e21/e32 with
e21 = f1 - f2, must be positive (monotone convergence) and the right side is monotone in
p, so the root is unique when it exists.

- Monotone, with an order in range: f* = f3 + (f3 - f2) / ((s2/s3)^p - 1), and the error
  bar of the finest value is Roache's grid convergence index with the three-level
  safety factor 1.25: GCI = 1.25 |f3 - f2| / ((s2/s3)^p - 1).
- Oscillating (e21 and e32 of opposite signs), an order outside the range, or two levels
  only: no order and no extrapolation (Richardson's premise, one power of s dominating,
  is not met, and an extrapolation would be a guess); the error bar is the spread of
  the last three (or two) levels, max - min, a band that the converged value is not
  claimed to lie in, only the discretization's own scatter.
- With four or more levels the order is also taken from the three levels before the
  last (`previous_order`): where the two agree within `ORDER_AGREEMENT` the levels are
  in the asymptotic range (`asymptotic` true); where they do not, or with three levels
  only, a power law was fitted through three points and not checked, and `asymptotic`
  is false or None. A scenario with path noise (the column's t_F, -4 % ... +4 % between
  neighbouring inputs) can fit any order through three levels: the check is what
  tells an order from noise.
- Values that do not change (|e32| at most `SETTLED` of |f3|) have settled: the
  extrapolated value is the finest and the error bar the last change.

A value that is missing on a level (the column censored before failure, say) leaves
every estimate null: a censored time is a bound, not a value.
"""

from __future__ import annotations

import math

MIN_ORDER = 0.05
MAX_ORDER = 12.0
SAFETY_FACTOR = 1.25
SETTLED = 1e-12
ORDER_AGREEMENT = 0.25


def relative_changes(values: list[float | None]) -> list[float | None]:
    """(f_{k+1} - f_k) / |f_k| for each pair of successive levels (None where either is
    missing or f_k is zero)."""
    out = []
    for a, b in zip(values[:-1], values[1:]):
        out.append(None if a is None or b is None or a == 0.0 else (b - a) / abs(a))
    return out


def _ratio(p: float, s1: float, s2: float, s3: float) -> float:
    return (s1**p - s2**p) / (s2**p - s3**p)


def observed_order(spacings: list[float], values: list[float]) -> float | None:
    """p of f = f* + C s^p through the last three levels; None when the changes are not
    monotone or no p in [MIN_ORDER, MAX_ORDER] fits (module docstring)."""
    (s1, s2, s3), (f1, f2, f3) = spacings[-3:], values[-3:]
    if not (s1 > s2 > s3 > 0.0):
        raise ValueError(f"spacings must decrease from coarse to fine, got {spacings[-3:]}")
    e21, e32 = f1 - f2, f2 - f3
    if e32 == 0.0 or e21 == 0.0 or (e21 > 0.0) != (e32 > 0.0):
        return None
    target = e21 / e32
    lo, hi = MIN_ORDER, MAX_ORDER
    # the ratio grows with p (each s^p term is weighted toward the coarsest level)
    r_lo, r_hi = _ratio(lo, s1, s2, s3), _ratio(hi, s1, s2, s3)
    if not (r_lo <= target <= r_hi):
        return None
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if _ratio(mid, s1, s2, s3) < target:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-12 * hi:
            break
    return 0.5 * (lo + hi)


def estimate(spacings: list[float], values: list[float | None]) -> dict:
    """The estimates of one sequence: relative changes, finest relative change, observed
    order, extrapolated value, error bar and how they were obtained (`method`)."""
    if len(spacings) != len(values):
        raise ValueError(f"{len(spacings)} spacings for {len(values)} values")
    if len(values) < 2:
        raise ValueError("a refinement sequence needs at least two levels")
    changes = relative_changes(values)
    out = {
        "relative_changes": changes,
        "finest_relative_change": changes[-1],
        "observed_order": None,
        "previous_order": None,
        "asymptotic": None,
        "extrapolated": None,
        "error_bar": None,
        "method": "missing value",
    }
    if any(v is None or not math.isfinite(v) for v in values):
        return out
    fine = values[-1]
    last = values[-3:]
    if abs(values[-1] - values[-2]) <= SETTLED * abs(fine):
        return dict(out, extrapolated=fine, error_bar=abs(values[-1] - values[-2]), method="settled")
    if len(values) >= 3:
        p = observed_order(spacings, values)
        if p is not None:
            s2, s3 = spacings[-2], spacings[-1]
            denom = (s2 / s3) ** p - 1.0
            prev = observed_order(spacings[:-1], values[:-1]) if len(values) >= 4 else None
            if len(values) < 4:
                asymptotic = None
            else:
                asymptotic = prev is not None and abs(prev - p) <= ORDER_AGREEMENT * p
            return dict(
                out,
                observed_order=p,
                previous_order=prev,
                asymptotic=asymptotic,
                extrapolated=fine + (fine - values[-2]) / denom,
                error_bar=SAFETY_FACTOR * abs(fine - values[-2]) / denom,
                method={None: "richardson, unchecked", True: "richardson", False: "richardson, order unstable"}[
                    asymptotic
                ],
            )
        e21, e32 = values[-3] - values[-2], values[-2] - values[-1]
        method = "oscillating" if (e21 > 0.0) != (e32 > 0.0) else "order out of range"
    else:
        method = "two levels"
    return dict(out, error_bar=max(last) - min(last), method=method)
