"""Horizon (m-) convergence of the column: the horizon held at the nominal ~0.89 cm while
the lattice refines and the neighbour count grows (pi h^2 = N s^2 / 2 fixed), each
lattice with the coefficients calibrated on it (`pericem calibrate --neighbours N
--spacing s`, written to the packaged ``coefficients_n{N}.toml``).

The pairs are the admissible neighbour counts whose spacing divides the column's
4 x 24 cm (so that every lattice covers the same body) at a horizon within 2 % of the
nominal one: (20, 1/2) h = 0.892 cm, (44, 1/3) h = 0.882 cm, (80, 1/4) h = 0.892 cm,
(120, 1/5) h = 0.874 cm. Measured (docs/COLUMN.md): no convergence to within 10 % by
N = 120, but a band far narrower than the fixed-N series, with N = 20 failing earliest.

The resolution series of docs/COLUMN.md keeps N = 20, so the horizon shrinks with s;
this one keeps the horizon, so a converging model converges here to its nonlocal limit
at that horizon (Bobaru's m-convergence), with the local-mechanism limit one family of
each lattice, i.e. the same horizon disk (`SolverOptions::local_mode_points`).

    python -m pericem.scenarios.column_horizon            # the table, markdown
"""

from __future__ import annotations

import math

from .. import _core, coefficients as _coefficients
from ..coupled import run_coupled
from ..materials import NOMINAL
from . import column

SERIES = ((20, 0.5), (44, 1.0 / 3.0), (80, 0.25), (120, 0.2))


def horizon(neighbours: int, spacing: float) -> float:
    return dict(_core.horizon_table(8.0))[neighbours] * spacing


def run_row(
    neighbours: int, spacing: float, overrides: dict | None = None, coefficients: dict | None = None, **options
) -> dict:
    """One column run on the lattice (N, s) with the coefficients of N (the packaged file,
    or $PERICEM_COEFFICIENTS; refused if calibrated at another N), or with `coefficients`
    given (no file read, none counted as calibrated), each of `overrides` replacing its
    value (a sensitivity row). The transport step is subcycled where a finer lattice
    needs it (exact below the stability bound)."""
    sp = column.spec(neighbours=neighbours, spacing=spacing, subcycle=True, coefficients=coefficients, **options)
    calibrated = (
        {k: False for k in sp["problem"]["coefficients"]}
        if coefficients is not None
        else {k: bool(v.get("calibrated", False)) for k, v in _coefficients.load(None, neighbours).items()}
    )
    unknown = set(overrides or {}) - set(_coefficients.CONTINUUM)
    if unknown:
        raise ValueError(f"overrides: {sorted(unknown)} unknown; allowed: {sorted(_coefficients.CONTINUUM)}")
    for k, v in (overrides or {}).items():
        sp["problem"]["coefficients"][k] = float(v)
        calibrated[k] = False
    r = run_coupled(sp)
    return {
        "neighbours": neighbours,
        "spacing": spacing,
        "horizon": horizon(neighbours, spacing),
        "coefficients": dict(sp["problem"]["coefficients"]),
        "calibrated": calibrated,
        "t_f": r.t_f,
        "t_F": r.t_F,
        "t_crack": list(r.t_crack),
        "probe_wetting": list(r.probe_wetting),
        "criterion": r.criterion,
        "unknowns": int(r.stats["unknowns"]),
        "bonds": int(r.stats["bonds"]),
        "bonds_broken": int(r.stats["bonds_broken"]),
        "mode_points": None if r.failure_mode is None else float(r.failure_mode["participation"]),
        "local_modes": int(r.stats["local_modes"]),
        "wall_s": float(r.stats["wall_s"]),
    }


def series(pairs=SERIES, **options) -> list[dict]:
    return [run_row(n, s, **options) for n, s in pairs]


def d_perturbations(
    neighbours: int, spacing: float, factors=(0.99, 0.995, 1.0, 1.005, 1.01), overrides: dict | None = None, **options
) -> list[dict]:
    """Rows at D times each factor (nominal otherwise): how far a single run's t_F is
    from its neighbours' (path noise), against the smooth response the D law predicts
    (t_F ~ D^-0.83 from S2: -0.8 % per +1 % of D)."""
    rows = []
    for f in factors:
        r = run_row(neighbours, spacing, overrides, material=NOMINAL.with_(D=NOMINAL.D * f), **options)
        rows.append(dict(r, D_factor=f))
    return rows


def _fmt(v, digits=3) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    return f"{v:.{digits}f}"


def table(rows: list[dict]) -> str:
    out = [
        "| N | s [cm] | h [cm] | unknowns | bonds | C_k | C_t | C_c | C_d | t_f [yr] | t_F [yr] | t_F - t_f [yr] "
        "| criterion | bonds broken | failure mode [points] | local modes | wall [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        c = r["coefficients"]
        warn = None if r["t_f"] is None or r["t_F"] is None else r["t_F"] - r["t_f"]
        out.append(
            f"| {r['neighbours']} | {r['spacing']:.4g} | {r['horizon']:.3f} | {r['unknowns']:,} | {r['bonds']:,} "
            f"| {c['c_k']:.3f} | {c['c_t']:.3f} "
            f"| {c['c_c']:.3f} | {c['c_d']:.3f} | {_fmt(r['t_f'])} | {_fmt(r['t_F'])} | {_fmt(warn)} "
            f"| {r['criterion'] or 'censored'} | {r['bonds_broken']:,} | {_fmt(r['mode_points'], 0)} "
            f"| {r['local_modes']} | {r['wall_s']:.1f} |"
        )
    return "\n".join(out)


if __name__ == "__main__":
    print(table(series()))
