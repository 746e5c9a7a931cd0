"""`pericem verify`: runs verification cases and collects their records."""

from __future__ import annotations

from typing import Callable

from .scenarios import (
    bending,
    compression,
    horizon_table,
    notched_bending,
    radial_diffusion,
    reaction_front,
    shrinkage_cylinder,
    tension,
)
from .scenarios.record import Record


def _a1() -> list[Record]:
    return horizon_table.records(horizon_table.run())


def _a2() -> list[Record]:
    return tension.records(tension.run())


def _a3() -> list[Record]:
    return bending.records({s: bending.run(s) for s in (1.0, 0.5, 0.25)})


def _a6() -> list[Record]:
    return shrinkage_cylinder.records(shrinkage_cylinder.run())


def _a4() -> list[Record]:
    # s = 1/3 and 0.25 take minutes: `python benchmarks/bench_fracture_curve.py` and
    # `pericem reproduce` (full mode) run the whole series
    return notched_bending.records(notched_bending.convergence_series((1.0, 0.5)))


def _a5() -> list[Record]:
    return compression.records(compression.run(0.5), compression.calibrate_c_c())


def _a7() -> list[Record]:
    return radial_diffusion.records(radial_diffusion.run())


def _a8() -> list[Record]:
    return reaction_front.records(reaction_front.run())


CASES: dict[str, Callable[[], list[Record]]] = {
    "A1": _a1,
    "A2": _a2,
    "A3": _a3,
    "A4": _a4,
    "A5": _a5,
    "A6": _a6,
    "A7": _a7,
    "A8": _a8,
}


def run(cases: list[str] | None = None) -> list[Record]:
    names = cases or list(CASES)
    bad = [c for c in names if c.upper() not in CASES]
    if bad:
        raise ValueError(f"case: unknown {bad}; allowed: {', '.join(CASES)}")
    out: list[Record] = []
    for c in names:
        out.extend(CASES[c.upper()]())
    return out


def table(records: list[Record]) -> str:
    rows = [("case", "quantity", "value", "reference", "tol", "result")]
    for r in records:
        res = "report" if r.passed is None else ("PASS" if r.passed else "FAIL")
        rows.append(
            (
                r.case,
                r.quantity,
                f"{r.value:.6g}",
                "" if r.reference is None else f"{r.reference:.6g}",
                "" if r.tolerance is None else f"{r.tolerance:g}",
                res,
            )
        )
    w = [max(len(row[i]) for row in rows) for i in range(6)]
    return "\n".join("  ".join(c.ljust(w[i]) for i, c in enumerate(row)) for row in rows)
