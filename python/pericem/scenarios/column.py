"""C: the attacked column (SCENARIOS.md part C), the uncertainty-quantification model.

A 4 x 24 column, pinned at the bottom (half-disk at (2, 0)) and pinned on a vertical
slider at the top (half-disk at (2, 24)) under the constant compressive force
P = 0.1 sigma_c(nominal) * width. Water enters through a permeable, non-mechanical,
non-reacting flaw: the points within `flaw_radius` of (4, 12) (`flaw_selection =
"radius"`, the spec's rule and the default), or the whole distance shells about (4, 12)
whose volume is closest to the nominal half-disk pi flaw_radius^2 / 2
(`flaw_selection = "area"`; DECISIONS.md, "The column's discrete flaw"). Bonds with an end within
`no_fail_radius` of the support/load points never break. dt = 0.001 yr, a solve every 2
transport steps (m = 2 half-step pairs per cycle, cycles of 0.002 yr).

Options beyond the spec's, for the refinement study (docs/CONVERGENCE.md; the defaults
are the published model, bit for bit): `quadrature = "partial_volumes"`, `flaw_void`
(the flaw is a hole no bond crosses), `flaw_source = "region"` (the flaw's disk, clipped
by the body, is the water source as a region: each paste point receives the water of
its part inside the horizon, `source_regions.rs`; `"cut_cells"`: the same, and the paste
points beside the disk own the paste between their cells and the disk, `cut_cells.rs`)
and `infiltration_damage` (the damage
at which fracture exposes a point; the published 1/2), `flaw_alignment` (a paste point
on the flaw's edge) and `reaction_trigger = "cell"` (the wet share of each point's cell
reacts, `cell_trigger.rs`).

Returns t_f (first bond breakage), t_F (no force-controlled equilibrium: Newton failure,
loss of positive definiteness, or slider runaway; the criterion is recorded), a
censoring flag at t_max, and solver statistics. Material inputs in table units.
"""

from __future__ import annotations

import math

from .. import coefficients as _coefficients, resources
from ..coupled import CoupledResult, run_coupled
from ..deck import COLUMN_DEFAULTS, COLUMN_FIELDS, LATTICE_FIELDS, check_spacing_divides
from ..materials import NOMINAL, MaterialInputs
from ..problem import build_body, disk, pin, problem, rectangle, slider_pin
from . import geometry

WIDTH, HEIGHT = geometry.COLUMN_WIDTH, geometry.COLUMN_HEIGHT
FLAW_CENTRE = (WIDTH, HEIGHT / 2)
BOTTOM, TOP = (WIDTH / 2, 0.0), (WIDTH / 2, HEIGHT)

#: every option and its default: the deck's fields (`deck.LATTICE_FIELDS`,
#: `deck.COLUMN_FIELDS`), which also check them (`check_options`)
FIELDS = {**LATTICE_FIELDS, **COLUMN_FIELDS}
DEFAULTS = COLUMN_DEFAULTS


FLAW_SELECTIONS = COLUMN_FIELDS["flaw_selection"].choices


def nominal_force() -> float:
    """P = 0.1 sigma_c(nominal) * width [GPa cm], fixed for every sample."""
    return 0.1 * NOMINAL.sigma_c * 1e-3 * WIDTH


def _unknown(options: dict) -> None:
    unknown = set(options) - set(DEFAULTS)
    if unknown:
        raise ValueError(f"column option(s) {sorted(unknown)} unknown; allowed: {sorted(DEFAULTS)}")


def check_options(options: dict) -> dict:
    """All the column's options (`DEFAULTS` under `options`), each given one checked by
    its deck field (type and range; the one check of the deck, `run column --set` and
    `study create --set`), then together: the converged prediction needs the linear
    one; the spacing divides the 4 x 24 column (else the lattice ends short of its
    edges, `deck.check_spacing_divides`); the run fits the machine's memory and the
    time budget (`resources.check`, estimated before any lattice is built). Raises
    ValueError naming the option."""
    _unknown(options)
    o = {**DEFAULTS, **{k: FIELDS[k].check(k, v) for k, v in options.items()}}
    if o["converged_prediction"] and not o["linear_prediction"]:
        raise ValueError("converged_prediction: iterates the linear prediction; it needs linear_prediction = true")
    if o["horizon"] and o["quadrature"] != "partial_volumes":
        raise ValueError("horizon: a horizon given as a length needs quadrature = 'partial_volumes'")
    if o["horizon"] and not (o["spacing"] <= o["horizon"] <= 8 * o["spacing"]):
        raise ValueError(
            f"horizon: must be 1 to 8 spacings ({o['spacing']:g} to {8 * o['spacing']:g} cm), got {o['horizon']:g}"
        )
    if o["flaw_source"] == "cut_cells" and o["flaw_void"]:
        raise ValueError(
            "flaw_source: 'cut_cells' makes the disk water beside the paste; it cannot be a void (flaw_void)"
        )
    if o["flaw_alignment"] and o["flaw_selection"] != "radius":
        raise ValueError("flaw_alignment: moves the spec's disk; it needs flaw_selection = 'radius'")
    check_spacing_divides("spacing", o["spacing"], (WIDTH, HEIGHT), f"the {WIDTH:g} x {HEIGHT:g} cm column")
    need = resources.column_estimate(WIDTH, HEIGHT, o["spacing"], o["neighbours"], o["t_max"], o["dt"], o["half_steps"])
    resources.check(need, f"the column run (N = {o['neighbours']}, s = {o['spacing']:g} cm)")
    return o


def spec(
    material: MaterialInputs = NOMINAL,
    snapshot_times=(),
    record_cycles: bool = False,
    *,
    keep_fields: bool = False,
    snapshot_every_cycles: int | None = None,
    crack_lengths=(),
    coefficients: dict | None = None,
    **options,
) -> dict:
    """The core's run spec. Fields are kept at `snapshot_times`, every
    `snapshot_every_cycles` cycles, and with `keep_fields` (or either of the others) at
    the events: first breakage, the last equilibrium and the failure state; with
    `keep_fields` also the final state of a censored run. The options and the material
    are checked first (`check_options`, `MaterialInputs.check_degradation`), before
    any lattice is built. `crack_lengths` [cm]: also the time the equivalent crack
    length first reaches each (`CoupledResult.t_crack`; docs/CONVERGENCE.md).
    `coefficients` (C_k, C_t, C_c, C_d): these instead of the calibrated file of N (a
    lattice with no calibration, e.g. bulk-consistent values in a refinement study)."""
    o = check_options(options)
    material.check_degradation()
    centre = (
        aligned_flaw_centre(o["spacing"], o["flaw_radius"], o["neighbours"]) if o["flaw_alignment"] else FLAW_CENTRE
    )
    flaw = flaw_region(o["spacing"], o["flaw_radius"], o["flaw_selection"], o["neighbours"], centre)
    prob = problem(
        rectangle(0, 0, WIDTH, HEIGHT),
        o["spacing"],
        [
            pin("bottom", disk(*BOTTOM, 1.0), BOTTOM),
            slider_pin("top", disk(*TOP, 1.0), TOP, (0.0, -1.0), o["load_scale"] * nominal_force()),
        ],
        neighbours=o["neighbours"],
        material=material,
        coefficients=_coefficients.values(neighbours=o["neighbours"]) if coefficients is None else dict(coefficients),
        non_mechanical=[flaw],
        no_fail=[disk(*BOTTOM, o["no_fail_radius"]), disk(*TOP, o["no_fail_radius"])],
        tension_limit=True,
        compression_limit=True,
        quadrature=o["quadrature"],
        voids=[disk(*centre, o["flaw_radius"])] if o["flaw_void"] else None,
        horizon=o["horizon"] or None,
    )
    if not o["linear_prediction"]:
        # the exact path: a full solve after every round of breaks (DECISIONS.md)
        prob["breakage"] = {**prob["breakage"], "linear_prediction": False}
    if o["converged_prediction"]:
        # each prediction iterated to equilibrium by chord steps (DECISIONS.md)
        prob["breakage"] = {**prob["breakage"], "converged_prediction": True}
    run_options = {
        "t_max": o["t_max"],
        "slider_bound": o["slider_bound"],
        "snapshot_times": list(snapshot_times),
        "record_cycles": record_cycles,
        "crack_lengths": [float(x) for x in crack_lengths],
    }
    if keep_fields:
        run_options["keep_fields"] = True
    if snapshot_every_cycles is not None:
        run_options["snapshot_every_cycles"] = int(snapshot_every_cycles)
    return {
        "problem": prob,
        "transport": {
            "dt": o["dt"],
            "half_steps": o["half_steps"],
            "sources": [flaw] if o["water_source"] else [],
            "non_reacting": [flaw],
            "infiltration": True,
            "subcycle": bool(o["subcycle"]),
        }
        | ({"sources_as_regions": True} if o["flaw_source"] in ("region", "cut_cells") else {})
        | ({"cut_cells": True} if o["flaw_source"] == "cut_cells" else {})
        | ({"infiltration_damage": o["infiltration_damage"]} if o["infiltration_damage"] != 0.5 else {})
        | ({"cell_trigger": True} if o["reaction_trigger"] == "cell" else {})
        | ({"probes": edge_probe_points(centre, o["flaw_radius"], o["edge_probes"])} if o["edge_probes"] else {}),
        "run": run_options,
    }


def edge_probe_points(centre, radius: float, count: int) -> list[list[float]]:
    """`count` probe points on the flaw's edge inside the column, at the midpoints of
    `count` equal angles of the half circle from the corner below the flaw (angle
    -90 deg, on the surface) through the innermost point (0 deg) to the corner above
    (+90 deg); radius (1 + 1e-9) r, on the paste side. A probe takes water from the
    field by the model's own sum and gives none (`discretization/probes.rs`), so it
    measures when the paste at the edge wets whatever lattice points lie near it."""
    out = []
    for k in range(count):
        a = math.radians(-90.0 + 180.0 * (k + 0.5) / count)
        rr = radius * (1.0 + 1e-9)
        out.append([centre[0] - rr * math.cos(a), centre[1] + rr * math.sin(a)])
    return out


def edge_probe_angles(count: int) -> list[float]:
    """The angles [deg] of `edge_probe_points` (0: the innermost point of the rim)."""
    return [-90.0 + 180.0 * (k + 0.5) / count for k in range(count)]


def _lattice(spacing: float, neighbours: int) -> dict:
    """The column's lattice (points, point volume, ...), as the core builds it."""
    return build_body(rectangle(0, 0, WIDTH, HEIGHT), spacing, neighbours)


def _distances_to_flaw_centre(spacing: float, neighbours: int):
    import numpy as np

    X = _lattice(spacing, neighbours)
    return np.hypot(X["points"][:, 0] - FLAW_CENTRE[0], X["points"][:, 1] - FLAW_CENTRE[1]), X["dv"]


def _shells(d, scale: float):
    """Distinct distances (to a relative 1e-9 of the spacing, the region test's
    tolerance) and the number of points within each, cumulative."""
    import numpy as np

    order = np.sort(d)
    starts = np.concatenate(([0], np.flatnonzero(np.diff(order) > 1e-9 * scale) + 1))
    return order[starts], np.concatenate((starts[1:], [len(order)]))


def area_matched_radius(spacing: float, flaw_radius: float, neighbours: int = 20) -> float:
    """The flaw radius of `flaw_selection = "area"`: of the disks about (4, 12) that take
    whole distance shells of lattice points (so the flaw keeps the lattice's mirror
    symmetry about y = 12), the one whose points' volume is closest to the nominal
    half-disk pi flaw_radius^2 / 2 (a tie goes to the smaller), returned halfway between
    its last shell and the next, so that no point lies on the circle."""
    return _area_matched_radius(*_distances_to_flaw_centre(spacing, neighbours), spacing, flaw_radius)


def _area_matched_radius(d, dv: float, spacing: float, flaw_radius: float) -> float:
    import numpy as np

    if not (0 < flaw_radius <= WIDTH):
        raise ValueError(f"flaw_radius: must be in (0, {WIDTH:g}] for flaw_selection = 'area', got {flaw_radius!r}")
    radii, counts = _shells(d, spacing)
    nominal = math.pi * flaw_radius**2 / 2.0
    k = int(np.argmin(np.abs(counts * dv - nominal)))  # first minimum: the smaller on a tie
    return float(0.5 * (radii[k] + radii[k + 1]))


def _check_selection(selection: str) -> None:
    if selection not in FLAW_SELECTIONS:
        raise ValueError(f"flaw_selection: {selection!r} not allowed; allowed: {', '.join(FLAW_SELECTIONS)}")


def flaw_region(
    spacing: float, flaw_radius: float, selection: str = "radius", neighbours: int = 20, centre=FLAW_CENTRE
) -> dict:
    """The flaw's region for the core: the spec's disk of `flaw_radius`, or (`"area"`)
    the disk of `area_matched_radius`, about `centre` (default (4, 12))."""
    _check_selection(selection)
    if selection == "area":
        return disk(*centre, area_matched_radius(spacing, flaw_radius, neighbours))
    return disk(*centre, flaw_radius)


#: the gap between the flaw's edge and the paste point on it under `flaw_alignment`, in
#: spacings: outside the region test's tolerance (1e-9 s), so the point stays paste
EDGE_GAP = 1e-6


def aligned_flaw_centre(spacing: float, flaw_radius: float, neighbours: int = 20) -> tuple[float, float]:
    """The flaw centre of `flaw_alignment`: (4, 12 + dy) with the smallest |dy| that puts
    a lattice point at distance flaw_radius + EDGE_GAP s, i.e. a paste point on the
    flaw's edge. Why: the first paste point to wet, and so t_f and everything after it,
    follows that point's distance from the source's edge (docs/CONVERGENCE.md, "What
    sets t_f"); with the spec's fixed centre the distance is whatever the lattice
    gives (0.207, 0.027, 0.030, 0.010 cm at N = 20, 44, 80, 120), here it is the same
    (zero, to 1e-6 s) on every lattice, at the cost of moving the flaw by at most about
    half a row along the surface, a shift that vanishes with s."""
    import numpy as np

    X = _lattice(spacing, neighbours)["points"]
    r = flaw_radius + EDGE_GAP * spacing
    dx = X[:, 0] - FLAW_CENTRE[0]
    near = np.abs(dx) < r
    half = np.sqrt(r * r - dx[near] ** 2)
    dy = np.concatenate((X[near, 1] - FLAW_CENTRE[1] - half, X[near, 1] - FLAW_CENTRE[1] + half))
    return (FLAW_CENTRE[0], FLAW_CENTRE[1] + float(dy[np.argmin(np.abs(dy))]))


def flaw_geometry(**options) -> dict:
    """The discrete flaw of a column configuration: the selection rule, the radius the
    region test uses, its point count and volume [cm^2], and the nominal half-disk.
    Reported beside every single-run result (`pericem run column`). One body build,
    after `check_options`."""
    o = check_options(options)
    d, dv = _distances_to_flaw_centre(o["spacing"], o["neighbours"])
    radius = (
        _area_matched_radius(d, dv, o["spacing"], o["flaw_radius"])
        if o["flaw_selection"] == "area"
        else o["flaw_radius"]
    )
    points = int((d <= radius + 1e-9 * o["spacing"]).sum())
    return {
        "selection": o["flaw_selection"],
        "radius": radius,
        "points": points,
        "area": points * float(dv),
        "nominal_area": math.pi * o["flaw_radius"] ** 2 / 2.0,
    }


def configuration(options: dict) -> dict:
    """What a study's column options make of the column, the same for every sample:
    its discrete flaw (`flaw_geometry`). Builds the run spec first, so an unknown or
    out-of-range option raises here (at study creation) with the field named, not in
    every sample."""
    spec(NOMINAL, **options)
    return {"flaw": flaw_geometry(**options)}


def run(material: MaterialInputs = NOMINAL, snapshot_times=(), record_cycles: bool = False, **options) -> CoupledResult:
    """One column run (options as `spec`'s, `keep_fields` and `snapshot_every_cycles`
    included)."""
    return run_coupled(spec(material, snapshot_times, record_cycles, **options))


def run_qois(inputs: dict, options: dict | None = None) -> dict:
    """Study entry point: the 11 STUDIES.md inputs (table units) -> QoIs.

    A censored run returns t_F = NaN with censored = True (no invented time)."""
    m = NOMINAL.with_(**{k: float(v) for k, v in inputs.items()})
    r = run(m, **(options or {}))
    return {
        "t_f": math.nan if r.t_f is None else float(r.t_f),
        "t_F": math.nan if r.t_F is None else float(r.t_F),
        "criterion": r.criterion or "censored",
        "censored": bool(r.censored),
        "cycles": int(r.stats["cycles"]),
        "newton_iterations": int(r.stats["newton_iterations"]),
    }


def schedule_sensitivity(schedules=None, **options) -> list[dict]:
    """The nominal column under each breakage schedule (default: the A4 box corners of
    `notched_bending.SCHEDULES`, plus the default without linear prediction, the exact
    solve-every-round path). One row per schedule: t_f, t_F, criterion, bonds broken,
    the failure mode's participation (effective number of points) and wall time."""
    from .notched_bending import SCHEDULES

    if schedules is None:
        schedules = [dict(s) for s in SCHEDULES] + [dict(SCHEDULES[0], linear_prediction=False)]
    rows = []
    for sch in schedules:
        sp = spec(NOMINAL, **options)
        sp["problem"]["breakage"] = dict(sch)
        r = run_coupled(sp)
        rows.append(
            {
                "schedule": dict(sch),
                "t_f": r.t_f,
                "t_F": r.t_F,
                "criterion": r.criterion,
                "bonds_broken": int(r.stats["bonds_broken"]),
                "mode_points": None if r.failure_mode is None else float(r.failure_mode["participation"]),
                "local_modes": int(r.stats["local_modes"]),
                "wall_s": float(r.stats["wall_s"]),
            }
        )
    return rows
