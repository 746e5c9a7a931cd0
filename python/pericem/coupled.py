"""Coupled chemo-mechanical runs: a thin wrapper of the core's coupling driver."""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from . import _core
from ._results import columns, rows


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
    #: The time each requested crack length (the spec's ``run.crack_lengths``) was first
    #: reached by the equivalent crack length, None where it was not.
    t_crack: list = field(default_factory=list)
    #: The first time each probe point (the spec's ``transport.probes``) reached
    #: w = 1/2, None where it did not.
    probe_wetting: list = field(default_factory=list)


def run_coupled(spec: dict) -> CoupledResult:
    # the core's CoupledOutcome, field for field (every RunStats field is in stats)
    d = _core.run_coupled(json.dumps(spec))
    cycles = {}
    c = columns(d["cycles"])
    if c:
        nt = c["time"].size
        # reactions and sliders per cycle; the other CycleRecord fields as they are
        cycles = {
            "time": c["time"],
            "load": c["load_factor"],
            "reactions": np.asarray(c["reactions"], dtype=float).reshape(nt, -1, 2),
            "sliders": np.asarray(c["sliders"], dtype=float).reshape(nt, -1),
        } | {k: v for k, v in c.items() if k not in ("time", "load_factor", "reactions", "sliders")}
    points = d["points"].reshape(-1, 2) if d["points"] is not None else None
    snaps = []
    for s in rows(d["snapshots"]):
        s["time"] = float(s["time"])
        s["u"] = s["u"].reshape(-1, 2)
        s["intact"] = s["intact"].astype(bool)
        snaps.append(s)
    mode = d["failure_mode"]
    if mode is not None and d["mode_shape"] is not None:
        mode["shape"] = d["mode_shape"].reshape(-1, 2)
    return CoupledResult(
        d["t_f"],
        d["t_failure"],
        d["criterion"],
        d["censored"],
        d["preload_broken"],
        d["stats"],
        cycles,
        points,
        snaps,
        mode,
        list(d["t_crack"]),
        list(d["probe_wetting"]),
    )
