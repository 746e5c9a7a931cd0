"""Small builders for core problem specifications and a wrapper of the static solve.

A problem is a plain dict mirroring the core's ``ProblemSpec`` (serialized to JSON for
the binding). Builders here are functions returning dicts, in the style of small
composable helpers; nothing holds state.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from . import _core, coefficients as _coefficients
from ._results import columns
from .materials import NOMINAL, MaterialInputs


def rectangle(x0: float, y0: float, x1: float, y1: float) -> dict:
    return {"kind": "rectangle", "min": [x0, y0], "max": [x1, y1]}


def disk(cx: float, cy: float, r: float) -> dict:
    return {"kind": "disk", "centre": [cx, cy], "radius": r}


def annulus(cx: float, cy: float, r_in: float, r_out: float) -> dict:
    return {"kind": "annulus", "centre": [cx, cy], "inner": r_in, "outer": r_out}


def half_disk(cx: float, cy: float, r: float = 1.0) -> dict:
    """Support/load region: a disk on a surface point; only its part inside the body
    selects points, so it acts as the half-disk of SCENARIOS.md."""
    return disk(cx, cy, r)


def slit(a: tuple[float, float], b: tuple[float, float], width: float) -> dict:
    return {"a": list(a), "b": list(b), "width": width}


def fixed(name: str, region: dict, value=(0.0, 0.0)) -> dict:
    return {"name": name, "region": region, "kind": "fixed", "value": list(value)}


def roller(name: str, region: dict, normal, value: float = 0.0) -> dict:
    return {"name": name, "region": region, "kind": "roller", "normal": list(normal), "value": value}


def pin(name: str, region: dict, centre, displacement=(0.0, 0.0)) -> dict:
    return {"name": name, "region": region, "kind": "pin", "centre": list(centre), "displacement": list(displacement)}


def slider_pin(name: str, region: dict, centre, direction, force: float) -> dict:
    return {
        "name": name,
        "region": region,
        "kind": "slider_pin",
        "centre": list(centre),
        "direction": list(direction),
        "force": force,
    }


def problem(
    shape: dict,
    spacing: float,
    constraints: list[dict],
    *,
    neighbours: int = 20,
    material: MaterialInputs = NOMINAL,
    coefficients: dict | None = None,
    slits: list[dict] | None = None,
    state: list[dict] | None = None,
    non_mechanical: list[dict] | None = None,
    no_fail: list[dict] | None = None,
    tension_limit: bool = False,
    compression_limit: bool = False,
    solver: dict | None = None,
    breakage: dict | None = None,
    quadrature: str = "points",
    voids: list[dict] | None = None,
    horizon: float | None = None,
) -> dict:
    """A core ProblemSpec. Fracture limits are off unless asked for. `quadrature`:
    the horizon sums, "points" (the published; left out of the spec) or
    "partial_volumes" (`BodySpec::quadrature`); `voids`: disks no bond may cross
    (`BodySpec::voids`); `horizon` [cm]: the horizon as a length instead of N's
    (`BodySpec::fixed_horizon`, partial volumes only)."""
    body = {"shape": shape, "spacing": spacing, "neighbours": neighbours, "slits": slits or []}
    if quadrature != "points":
        body["quadrature"] = quadrature
    if voids:
        body["voids"] = voids
    if horizon is not None:
        body["fixed_horizon"] = float(horizon)
    return {
        "body": body,
        "material": material.engine(),
        "coefficients": coefficients or _coefficients.values(),
        "constraints": constraints,
        "state": state or [],
        "non_mechanical": non_mechanical or [],
        "no_fail": no_fail or [],
        "tension_limit": tension_limit,
        "compression_limit": compression_limit,
        "solver": solver or {},
        "breakage": breakage or {},
    }


@dataclass
class StaticResult:
    """Final fields (per point) and per-step records of a static run."""

    points: np.ndarray
    u: np.ndarray
    F: np.ndarray
    damage: np.ndarray
    c: np.ndarray
    mechanical: np.ndarray
    detached: np.ndarray
    load_factor: np.ndarray
    reactions: np.ndarray  # (steps, constraints, 2): force applied to the body
    iterations: np.ndarray
    failures: list
    constraint_names: list[str]
    info: dict = field(default_factory=dict)
    # with keep_checkpoint or resume: the state before the peak step (`solve_static`)
    checkpoint: Checkpoint | None = None

    def reaction(self, name: str) -> np.ndarray:
        """(steps, 2) force applied to the body by the named constraint."""
        return self.reactions[:, self.constraint_names.index(name), :]


@dataclass
class Checkpoint:
    """The state of a static run before the step at which its stop rule's reaction
    peaked (`solve_static(..., keep_checkpoint=True)`), with what a run resumed from it
    needs to return a whole curve: the load factors and step records before it, and the
    most breakage rounds any of those steps took (a run with a lower `max_rounds` takes
    the same steps only if none of them reached it)."""

    core: object
    load_factors: np.ndarray
    records: dict
    max_rounds: int

    def resumable(self, load_factors, max_rounds: int | None) -> bool:
        """Whether a run over `load_factors` with that breakage cap would take this
        checkpoint's steps: the same load factors before it, and no step that the cap
        would have cut short."""
        k = self.load_factors.size
        lf = np.asarray(load_factors, dtype=float)
        same = lf.size > k and np.array_equal(lf[:k], self.load_factors)
        return bool(same and (max_rounds is None or self.max_rounds <= max_rounds))


def _take(cols, k: int):
    """The first k rows of a dict of columns (nested dicts of columns included)."""
    if isinstance(cols, dict):
        return {key: _take(v, k) for key, v in cols.items()}
    return cols[:k]


def _concat(a, b):
    """Two dicts of columns, one after the other ({} stands for no rows)."""
    if len(a) == 0:
        return b
    if len(b) == 0:
        return a
    if isinstance(a, dict):
        return {key: _concat(a[key], b[key]) for key in a}
    if isinstance(a, np.ndarray) and isinstance(b, np.ndarray):
        return np.concatenate([a, b])
    return list(a) + list(b)


def _max_rounds(records: dict) -> int:
    rounds = columns(records).get("report", {}).get("rounds", [])
    return int(np.max(rounds)) if len(rounds) else 0


def solve_static(
    spec: dict,
    load_factors,
    stop_after_drop: tuple[str, int, float] | None = None,
    *,
    keep_checkpoint: bool = False,
    resume: Checkpoint | None = None,
) -> StaticResult:
    """Runs the load factors in turn. ``stop_after_drop = (constraint, component,
    fraction)`` ends the run once that reaction falls below ``fraction`` of its peak.

    With ``keep_checkpoint`` (and a stop rule) the result's ``checkpoint`` is the state
    before the peak step. With ``resume`` the run continues from such a checkpoint
    instead of from zero: ``load_factors`` is the whole run's, and must begin with the
    checkpoint's (`Checkpoint.resumable`); the steps after it are taken from the
    checkpoint's state, to the bit the steps a run from zero would take, and the result
    holds every step's record. Its ``checkpoint`` is then the later of the two."""
    stop = None
    if stop_after_drop is not None:
        name, comp, frac = stop_after_drop
        idx = [c["name"] for c in spec["constraints"]].index(name)
        stop = json.dumps({"constraint": idx, "component": comp, "fraction": frac})
    lf = [float(x) for x in load_factors]
    if resume is not None:
        if not resume.resumable(lf, None):
            raise ValueError("solve_static: load_factors must begin with the checkpoint's and go beyond them")
        d = _core.solve_static(json.dumps(spec), lf[resume.load_factors.size :], stop, resume=resume.core)
        d["steps"] = _concat(resume.records, columns(d["steps"]))
    else:
        d = _core.solve_static(json.dumps(spec), lf, stop, keep_checkpoint=keep_checkpoint)
    result = _static_result(d)
    if keep_checkpoint or resume is not None:
        core = d.get("checkpoint")
        if core is None:
            result.checkpoint = resume
        else:
            k = int(core.steps)
            prefix = _take(columns(d["steps"]), k)
            result.checkpoint = Checkpoint(core, np.asarray(lf[:k], dtype=float), prefix, _max_rounds(prefix))
    return result


def _static_result(d: dict) -> StaticResult:
    n = d["points"].size // 2
    names = list(d["constraint_names"])
    # one column per StepRecord field; none at all without steps
    steps = columns(d["steps"])
    report = steps.get("report", {})
    counts = np.zeros(0, dtype=np.uint32)
    load_factor = steps.get("load_factor", np.zeros(0))
    info = {
        "intact": d["intact"].astype(bool),
        "solves": report.get("solves", counts),
        "broken": steps.get("broken_total", counts),
        "stages_broken": [np.asarray(s).tolist() for s in report.get("broken_per_stage", [])],
    } | {
        k: d[k]
        for k in (
            "n_unknowns",
            "pattern_nnz",
            "factor_nnz",
            "n_factorizations",
            "triangular_solves",
            "evaluations",
            "hessian_evaluations",
            "bonds",
            "factorization_s",
            "solve_s",
            "assembly_s",
            "penalty_eps",
            "horizon",
            "dv",
            "wall_s",
        )
    }
    # every EquilibriumReport field per step, as columns
    info["report"] = report
    return StaticResult(
        points=d["points"].reshape(n, 2),
        u=d["u"].reshape(n, 2),
        F=d["F"].reshape(n, 2, 2),
        damage=d["damage"],
        c=d["c"],
        mechanical=d["mechanical"].astype(bool),
        detached=d["detached"].astype(bool),
        load_factor=load_factor,
        reactions=np.asarray(steps.get("reactions", []), dtype=float).reshape(load_factor.size, len(names), 2),
        iterations=report.get("newton_iterations", counts),
        failures=list(report.get("failure", [])),
        constraint_names=names,
        info=info,
    )


def build_body(
    shape: dict, spacing: float, neighbours: int = 20, slits: list[dict] | None = None, quadrature: str = "points"
) -> dict:
    spec = {"shape": shape, "spacing": spacing, "neighbours": neighbours, "slits": slits or []}
    if quadrature != "points":
        spec["quadrature"] = quadrature
    d = _core.build_body(json.dumps(spec))
    d["points"] = d["points"].reshape(-1, 2)
    d["bonds"] = d["bonds"].reshape(-1, 2).astype(np.int64)
    return d


def interior_traction(result: StaticResult, spec: dict, y_cut: float, x_window: tuple[float, float]) -> np.ndarray:
    """Traction vector across the horizontal line y = y_cut, per unit length, from the
    bond forces of pristine linear bonds crossing it within ``x_window`` (the PD force
    flux: sum of nodal bond forces w t e over crossing bonds / window length)."""
    body = build_body(spec["body"]["shape"], spec["body"]["spacing"], spec["body"]["neighbours"], spec["body"]["slits"])
    X = body["points"]
    # a cut through a row of points would miss the bonds of that row: move it off
    s = spec["body"]["spacing"]
    if np.any(np.abs(X[:, 1] - y_cut) < 1e-9 * s):
        y_cut += s / 8.0
    i, j = body["bonds"][:, 0], body["bonds"][:, 1]
    below = X[i, 1] < y_cut
    above = X[j, 1] > y_cut
    crossing = (below & above) | ((X[j, 1] < y_cut) & (X[i, 1] > y_cut))
    # crossing point of the bond's reference segment with the cut
    t = (y_cut - X[i, 1]) / np.where(crossing, X[j, 1] - X[i, 1], 1.0)
    xc = X[i, 0] + t * (X[j, 0] - X[i, 0])
    sel = crossing & (xc >= x_window[0]) & (xc < x_window[1])
    E = spec["material"]["youngs_modulus"]["pristine"]
    h = body["horizon"]
    k = spec["coefficients"]["c_k"] * E / h
    xi = X[j] - X[i] + result.u[j] - result.u[i]
    r = np.linalg.norm(xi, axis=1)
    L = np.linalg.norm(X[j] - X[i], axis=1)
    tt = k * (r / L - 1.0)
    w = body["dv"] ** 2 / body["vh"]
    # force on the part above the cut from the part below: bond pulls the upper end down
    sign = np.where(X[j, 1] > X[i, 1], -1.0, 1.0)
    f = (w * tt * sign / r)[:, None] * xi
    return -f[sel].sum(axis=0) / (x_window[1] - x_window[0])
