"""Transport-only runs (water diffusion (P9)-(P10), optional reaction (P11), no mechanics).

A run is a plain dict mirroring the core's ``TransportSpec`` (``transport_api.rs``),
serialized to JSON for the binding, in the style of ``problem.py``: small builders return
dicts, :func:`run_transport` runs one and reshapes the flat arrays into a
:class:`TransportResult`. The core refuses unknown fields, so a misspelt key is an error,
not a silent default.

Spec fields: ``body`` (BodySpec), ``material`` (the core's Material, engine units: use
``MaterialInputs.engine()``), ``coefficients`` (all four; ``coefficients.values()`` by
default), ``sources`` (``[{region, value}]``: points in the region held at ``w = value``),
``initial_w``, ``initial`` (``[{region, w}]``: other initial ``w``, applied in order),
``dt`` (largest step, yr), ``times`` (output times, yr, non-decreasing),
``reaction`` (bool), ``policy`` (``"refuse"``: a ``dt`` above the stable explicit step is a
``ValueError`` naming ``dt`` and the bound; ``"subcycle"``: equal substeps within it),
``state`` (``[{region, c}]``: initial ``c``, 1 elsewhere). Each interval between output
times is covered by the fewest equal steps ``<= dt``, so snapshots fall exactly on the
requested times.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from . import _core, coefficients as _coefficients
from .materials import NOMINAL, MaterialInputs


@dataclass
class TransportResult:
    """Snapshots of a transport run; arrays indexed ``[time, point]``."""

    points: np.ndarray  # (n, 2) reference positions [cm]
    held: np.ndarray  # (n,) bool: held (Dirichlet) points
    times: np.ndarray  # (nt,) output times [yr]
    w: np.ndarray  # (nt, n)
    c: np.ndarray  # (nt, n)
    total_water: np.ndarray  # (nt,) sum w dV at each time
    inflow: np.ndarray  # (nt,) cumulative water given by the held points since t = 0
    total_water0: float  # sum w dV at t = 0 (after the held values are set)
    stable_dt: float  # stable explicit step of the initial state [yr]
    steps: np.ndarray  # (nt,) steps taken in each interval
    substeps: np.ndarray  # (nt,) most transport substeps per step in each interval
    dv: float
    horizon: float
    wall_s: float

    def at(self, t: float) -> int:
        """Index of output time ``t`` (exact match within 1e-9 yr)."""
        k = np.nonzero(np.abs(self.times - t) < 1e-9)[0]
        if k.size == 0:
            raise KeyError(f"t = {t} is not an output time; output times: {self.times.tolist()}")
        return int(k[0])


def body(shape: dict, spacing: float = 0.5, neighbours: int = 20, anchor=None) -> dict:
    """A BodySpec (no slits). ``anchor`` defaults to the bounding-box centre (core rule)."""
    b = {"shape": shape, "spacing": spacing, "neighbours": neighbours, "slits": []}
    if anchor is not None:
        b["anchor"] = list(anchor)
    return b


def source(region: dict, value: float = 1.0) -> dict:
    """Points of ``region`` held at ``w = value`` from t = 0."""
    return {"region": region, "value": float(value)}


def initial(region: dict, w: float) -> dict:
    """Points of ``region`` start at ``w`` (instead of ``initial_w``)."""
    return {"region": region, "w": float(w)}


def state(region: dict, c: float) -> dict:
    """Points of ``region`` start at degradation state ``c`` (1 = pristine elsewhere)."""
    return {"region": region, "c": float(c)}


def spec(
    body_spec: dict,
    *,
    dt: float,
    times,
    sources: list[dict] | None = None,
    material: MaterialInputs = NOMINAL,
    coefficients: dict | None = None,
    initial_w: float = 0.0,
    initial: list[dict] | None = None,
    reaction: bool = False,
    policy: str = "refuse",
    state: list[dict] | None = None,
) -> dict:
    """A core TransportSpec; coefficients default to the calibrated file's values."""
    return {
        "body": body_spec,
        "material": material.engine(),
        "coefficients": dict(coefficients or _coefficients.values()),
        "sources": sources or [],
        "initial_w": float(initial_w),
        "initial": initial or [],
        "dt": float(dt),
        "times": [float(t) for t in times],
        "reaction": bool(reaction),
        "policy": policy,
        "state": state or [],
    }


def run_transport(spec: dict) -> TransportResult:
    """Runs a TransportSpec dict; the GIL is released during the run."""
    d = _core.run_transport(json.dumps(spec))
    times = np.asarray(d["times"], dtype=float)
    nt = times.size
    pts = np.asarray(d["points"]).reshape(-1, 2)
    n = pts.shape[0]
    return TransportResult(
        points=pts,
        held=np.asarray(d["held"]).astype(bool),
        times=times,
        w=np.asarray(d["w"]).reshape(nt, n),
        c=np.asarray(d["c"]).reshape(nt, n),
        total_water=np.asarray(d["total_water"]),
        inflow=np.asarray(d["inflow"]),
        total_water0=float(d["total_water0"]),
        stable_dt=float(d["stable_dt"]),
        steps=np.asarray(d["steps"]),
        substeps=np.asarray(d["substeps"]),
        dv=float(d["dv"]),
        horizon=float(d["horizon"]),
        wall_s=float(d["wall_s"]),
    )


def stable_dt(spec: dict) -> float:
    """The stable explicit step of ``spec``'s initial state [yr] (a run to t = 0 only)."""
    probe = dict(spec, times=[0.0], dt=1.0e30, policy="subcycle")
    return run_transport(probe).stable_dt
