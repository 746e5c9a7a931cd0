"""Coupled chemo-mechanical runs: a thin wrapper of the core's coupling driver."""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from . import _core


@dataclass
class CoupledResult:
    """QoIs and solver statistics of one coupled run; fields only if asked for."""

    t_f: float | None
    t_F: float | None
    criterion: str | None
    censored: bool
    preload_broken: int
    stats: dict
    cycles: dict = field(default_factory=dict)
    points: np.ndarray | None = None
    snapshots: list[dict] = field(default_factory=list)
    #: For a loss of positive definiteness: the soft mode's eigenvalue (relative to the
    #: point stiffness), participation (effective number of points), centre, peak point,
    #: slider share, and its shape (per point) when fields were asked for.
    failure_mode: dict | None = None


def run_coupled(spec: dict) -> CoupledResult:
    d = _core.run_coupled(json.dumps(spec))
    stats = {
        k: d[k]
        for k in (
            "cycles",
            "solves",
            "skipped_solves",
            "newton_iterations",
            "breakage_rounds",
            "bonds_broken",
            "factorizations",
            "pcg_iterations",
            "weak_holds",
            "local_modes",
            "stabilized_points",
            "transport_s",
            "mechanics_s",
            "wall_s",
            "evaluations",
            "hessian_evaluations",
            "assembly_s",
            "factorization_s",
            "triangular_solves",
            "solve_columns",
            "solve_s",
            "factor_nnz",
            "unknowns",
            "bonds",
        )
    }
    cycles = {}
    if "cycle_time" in d:
        nt = d["cycle_time"].size
        cycles = {
            "time": d["cycle_time"],
            "load": d["cycle_load"],
            "reactions": d["cycle_reactions"].reshape(nt, -1, 2),
            "sliders": d["cycle_sliders"].reshape(nt, -1) if d["cycle_sliders"].size else np.zeros((nt, 0)),
            "broken": d["cycle_broken"],
            # the equilibrium work of each cycle (0 where the solve was skipped)
            "rounds": d["cycle_rounds"],
            "predictions": d["cycle_predictions"],
            "solves": d["cycle_solves"],
            "newton_iterations": d["cycle_newton_iterations"],
        }
    points = d["points"].reshape(-1, 2) if "points" in d else None
    snaps = []
    for s in d.get("snapshots", []):
        snaps.append(
            {
                "label": s["label"],
                "time": s["time"],
                "u": s["u"].reshape(-1, 2),
                "w": s["w"],
                "c": s["c"],
                "intact": s["intact"].astype(bool),
            }
        )
    mode = d.get("failure_mode")
    if mode is not None and "shape" in mode:
        mode["shape"] = mode["shape"].reshape(-1, 2)
    return CoupledResult(
        d["t_f"],
        d["t_F"],
        d["criterion"],
        bool(d["censored"]),
        int(d["preload_broken"]),
        stats,
        cycles,
        points,
        snaps,
        mode,
    )
