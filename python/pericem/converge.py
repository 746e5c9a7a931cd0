"""`pericem converge`: a refinement study of one scenario, level by level, with the
discretization-error estimates of every quantity of interest (`convergence.estimate`).

Two sequences (docs/CONVERGENCE.md):

- ``horizon`` (the main one): the horizon h held as a material length (~0.89 cm) while
  m = h / s grows, N = 20, 44, 80 (120) at s = 1/2, 1/3, 1/4 (1/5). Each level uses the
  coefficients calibrated on it (the packaged ``coefficients_n{N}.toml``, or the user's
  file of N; `coefficients.values`), and the coefficients themselves are QoIs.
- ``ratio``: m (the neighbour count N = 20) held, the horizon shrinking with s,
  s = 1/2, 1/3, 1/4, all with N = 20's coefficients.

The error model is f(s) = f* + C s^p in the spacing s in both: at a fixed horizon s is
h/m up to the level's small horizon differences (0.874-0.892 cm, recorded per level).

QoIs by scenario: the column (t_f, the first cracking times t_crack as cracks of 0.5,
1 and 2 cm, `drivers/first_crack.rs`, t_edge_wet, the first time the paste on the
flaw's edge reaches w = 1/2, by `EDGE_PROBES` probe points on the edge, t_F, t_F -
t_f, the failure mode's area: its participation in points times the point volume dV = s^2 / 2 (the close-packed lattice,
unit thickness), a measure of how much of the column moves in the failing mode that
does not carry the lattice's point count, and the failure criterion, categorical); A4
bending (the peak force and K_I at the peak); A5 compression (the peak mean stress);
A7 diffusion (its error, the largest judged |w - exact| over the compared times).

Options (`--set`; the column, and `quadrature` for bending): any column option (docs/CONVERGENCE.md's
candidates: `quadrature`, `flaw_source` (points, region, cut_cells), `flaw_alignment`,
`infiltration_damage`, `reaction_trigger`, `horizon` (one horizon on every level), ...)
applied at every level. Coefficients (`--coefficients`):
``calibrated`` (each level's file, the default) or ``bulk``, the bulk-consistent values
of each level's lattice and quadrature, C_k = 9.6 / r1111 and C_d = 6 / r_g from the
horizon moments (`_core.horizon_moments`) with C_t = C_c = 1, which need no
calibration, so that any admissible N runs and the levels differ in the lattice only.

A level that cannot run (no coefficient file for its N, a spacing that does not divide
the body, an option out of range) is refused before any level runs: the whole study is
checked first.
"""

from __future__ import annotations

import math
import time
from fractions import Fraction

from . import coefficients as _coefficients
from .convergence import estimate

SCENARIOS = ("column", "bending", "compression", "diffusion")
SEQUENCES = ("horizon", "ratio")
DEFAULT_LEVELS = {
    "horizon": ((20, 0.5), (44, 1.0 / 3.0), (80, 0.25)),
    "ratio": ((20, 0.5), (20, 1.0 / 3.0), (20, 0.25)),
}
COEFFICIENTS = ("c_k", "c_t", "c_c", "c_d")
COEFFICIENT_MODES = ("calibrated", "bulk")
#: the options bending (A4) takes, with their values
BENDING_OPTIONS = {"quadrature": ("points", "partial_volumes")}
#: the column's first cracking as cracks of these lengths [cm] (`CoupledResult.t_crack`):
#: the flaw's radius, twice it and half the column's width
CRACK_LENGTHS = (0.5, 1.0, 2.0)
#: probe points on the column's flaw edge (2 deg apart) for t_edge_wet, unless the
#: options set `edge_probes`; probes change no other QoI (`tests/probes.rs`)
EDGE_PROBES = 90
#: unit of each QoI, for the table and the figure
UNITS = {
    "t_f": "yr",
    "t_F": "yr",
    "warning_time": "yr",
    "t_edge_wet": "yr",
    "failure_mode_area": "cm^2",
    "criterion": "",
    "peak_force": "GPa cm",
    "K_I": "GPa cm^1/2",
    "peak_stress": "GPa",
    "error": "",
    **{c: "" for c in COEFFICIENTS},
    **{f"t_crack_{x:g}cm": "yr" for x in CRACK_LENGTHS},
}


def parse_levels(raw: str) -> list[tuple[int, float]]:
    """``N:s,N:s,...`` with s a decimal or a fraction (``44:1/3``), coarse to fine.
    Raises ValueError naming ``--levels`` and what is allowed."""
    from .deck import LATTICE_FIELDS, DeckError

    levels = []
    for item in raw.split(","):
        n_txt, sep, s_txt = item.strip().partition(":")
        if not sep:
            raise ValueError(f"--levels: {item!r} is not N:s (e.g. 44:1/3)")
        try:
            n = int(n_txt)
            s = float(Fraction(s_txt.strip()))
        except (ValueError, ZeroDivisionError):
            raise ValueError(f"--levels: {item!r}: N must be an integer and s a number or a fraction") from None
        try:
            LATTICE_FIELDS["neighbours"].check("--levels neighbours", n)
            LATTICE_FIELDS["spacing"].check("--levels spacing", s)
        except DeckError as e:
            raise ValueError(str(e)) from None
        levels.append((n, s))
    check_levels(levels)
    return levels


def check_levels(levels) -> None:
    if len(levels) < 2:
        raise ValueError(f"--levels: a refinement study needs at least two levels, got {len(levels)}")
    spacings = [s for _, s in levels]
    if any(b >= a for a, b in zip(spacings[:-1], spacings[1:])):
        raise ValueError(f"--levels: spacings must decrease from coarse to fine, got {spacings}")


def horizon(neighbours: int, spacing: float) -> float:
    from .scenarios.column_horizon import horizon as _h

    return _h(neighbours, spacing)


def bulk_coefficients(
    neighbours: int, spacing: float, quadrature: str = "points", fixed_horizon: float | None = None
) -> dict:
    """The bulk-consistent coefficients of a lattice (module docs): C_k and C_d that give
    an interior point the continuum's stiffness C1111 and diffusivity under the
    lattice's own horizon sums, C_t = C_c = 1. `fixed_horizon` [cm]: the horizon as a
    length (the column's `horizon` option) instead of N's."""
    from . import _core

    m = (fixed_horizon or horizon(neighbours, spacing)) / spacing
    r1111, _, rg = _core.horizon_moments(m, 1.0, quadrature == "partial_volumes")
    return {"c_k": 9.6 / r1111, "c_t": 1.0, "c_c": 1.0, "c_d": 6.0 / rg}


def check_study(
    scenario: str, sequence: str, levels, options: dict | None = None, coefficients: str = "calibrated"
) -> None:
    """Every level's inputs before any run: the scenario and sequence names, the levels,
    the coefficient file of each N (`coefficients.values` refuses a missing one for
    N != 20, naming the command that makes it; none with ``bulk``), the column's
    spacing rule and its options."""
    if scenario not in SCENARIOS:
        raise ValueError(f"scenario: {scenario!r} unknown; allowed: {', '.join(SCENARIOS)}")
    if sequence not in SEQUENCES:
        raise ValueError(f"--sequence: {sequence!r} unknown; allowed: {', '.join(SEQUENCES)}")
    if coefficients not in COEFFICIENT_MODES:
        raise ValueError(f"--coefficients: {coefficients!r} unknown; allowed: {', '.join(COEFFICIENT_MODES)}")
    if scenario not in ("column", "bending") and (options or coefficients != "calibrated"):
        raise ValueError("--set and --coefficients: only the column and bending scenarios take them")
    if scenario == "bending":
        unknown = set(options or {}) - set(BENDING_OPTIONS)
        if unknown:
            raise ValueError(f"--set {sorted(unknown)[0]}: bending takes {', '.join(BENDING_OPTIONS)} only")
        q = (options or {}).get("quadrature", "points")
        if q not in BENDING_OPTIONS["quadrature"]:
            raise ValueError(
                f"--set quadrature: {q!r} not allowed; allowed: {', '.join(BENDING_OPTIONS['quadrature'])}"
            )
    if options and ({"neighbours", "spacing"} & set(options)):
        raise ValueError("--set: neighbours and spacing are the levels' (--levels), not options")
    check_levels(levels)
    for n, s in levels:
        if coefficients == "calibrated":
            _coefficients.values(neighbours=n)
        if scenario == "column":
            from .scenarios import column

            column.check_options({**(options or {}), "neighbours": n, "spacing": s, "subcycle": True})


def crack_qoi(length: float) -> str:
    return f"t_crack_{length:g}cm"


def column_level(
    neighbours: int, spacing: float, options: dict | None = None, coefficients: str = "calibrated"
) -> dict:
    from .scenarios.column_horizon import run_row

    options = dict(options or {})
    bulk = (
        bulk_coefficients(neighbours, spacing, options.get("quadrature", "points"), options.get("horizon"))
        if coefficients == "bulk"
        else None
    )
    options.setdefault("edge_probes", EDGE_PROBES)
    r = run_row(neighbours, spacing, coefficients=bulk, crack_lengths=CRACK_LENGTHS, **options)
    t_f, t_F = r["t_f"], r["t_F"]
    wet = [t for t in r["probe_wetting"] if t is not None]
    return {
        "t_f": t_f,
        **{crack_qoi(x): t for x, t in zip(CRACK_LENGTHS, r["t_crack"])},
        "t_edge_wet": min(wet) if wet else None,
        "t_F": t_F,
        "warning_time": None if t_f is None or t_F is None else t_F - t_f,
        "failure_mode_area": None if r["mode_points"] is None else r["mode_points"] * spacing**2 / 2.0,
        "criterion": r["criterion"] or "censored",
        "_wall_s": r["wall_s"],
        "_coefficients": r["coefficients"],
    }


def bending_level(
    neighbours: int, spacing: float, options: dict | None = None, coefficients: str = "calibrated"
) -> dict:
    from .scenarios import notched_bending

    quadrature = (options or {}).get("quadrature", "points")
    coeffs = (
        bulk_coefficients(neighbours, spacing, quadrature)
        if coefficients == "bulk"
        else _coefficients.values(neighbours=neighbours)
    )
    r = notched_bending.run(spacing, coefficients=coeffs, neighbours=neighbours, quadrature=quadrature)
    return {
        "peak_force": r["peak_force"],
        "K_I": r["K_I"],
        "_wall_s": r["wall_s"],
        "_coefficients": {c: coeffs[c] for c in COEFFICIENTS},
    }


def compression_level(neighbours: int, spacing: float) -> dict:
    from .scenarios import compression

    r = compression.run(spacing, coefficients=_coefficients.values(neighbours=neighbours), neighbours=neighbours)
    return {"peak_stress": r["peak_stress"], "_wall_s": r["wall_s"]}


def diffusion_level(neighbours: int, spacing: float) -> dict:
    from .scenarios import radial_diffusion

    t0 = time.perf_counter()
    err = radial_diffusion.error(_coefficients.values(neighbours=neighbours)["c_d"], spacing, neighbours)
    return {"error": err, "_wall_s": time.perf_counter() - t0}


RUNNERS = {
    "column": column_level,
    "bending": bending_level,
    "compression": compression_level,
    "diffusion": diffusion_level,
}


def records(scenario: str, sequence: str, levels, values: list[dict], fixed_horizon: float | None = None) -> list[dict]:
    """One record per (scenario, QoI) from the per-level values (`values[k]` of level k):
    the levels with their value and the estimates (`convergence.estimate`). A
    categorical QoI (the column's criterion) gets its levels and whether the last two
    agree, no numbers."""
    spacings = [s for _, s in levels]
    names = [k for k in values[0] if not k.startswith("_")]
    out = []
    for q in names:
        vals = [v[q] for v in values]
        rec = {
            "scenario": scenario,
            "sequence": sequence,
            "qoi": q,
            "unit": UNITS.get(q, ""),
            "levels": [
                {"neighbours": n, "spacing": s, "horizon": fixed_horizon or horizon(n, s), "value": v}
                for (n, s), v in zip(levels, vals)
            ],
        }
        if any(isinstance(v, str) for v in vals):
            rec.update(
                finest_relative_change=None,
                observed_order=None,
                previous_order=None,
                asymptotic=None,
                extrapolated=None,
                error_bar=None,
                method="categorical",
                settled=vals[-1] == vals[-2],
            )
        else:
            rec.update(estimate(spacings, [None if v is None else float(v) for v in vals]))
        out.append(rec)
    return out


def run(
    scenario: str,
    sequence: str = "horizon",
    levels=None,
    progress=None,
    options: dict | None = None,
    coefficients: str = "calibrated",
) -> dict:
    """The study: every level run in order (coarse first), then the records. With the
    ``horizon`` sequence the coefficients of each level are QoIs too (scenario
    ``coefficients``: the calibrated ones, or the bulk ones that ran). `options` and
    `coefficients`: the column's (module docs). `progress(k, level, values)` is called
    after each level."""
    levels = list(levels or DEFAULT_LEVELS[sequence])
    check_study(scenario, sequence, levels, options, coefficients)
    values = []
    for k, (n, s) in enumerate(levels):
        if scenario == "column":
            v = column_level(n, s, options, coefficients)
        elif scenario == "bending":
            v = bending_level(n, s, options, coefficients)
        else:
            v = RUNNERS[scenario](n, s)
        values.append(v)
        if progress is not None:
            progress(k, (n, s), v)
    fixed = (options or {}).get("horizon") or None
    recs = records(scenario, sequence, levels, values, fixed)
    if sequence == "horizon":
        if coefficients == "bulk":
            coeffs = [{c: v["_coefficients"][c] for c in COEFFICIENTS} for v in values]
        else:
            files = {n: _coefficients.values(neighbours=n) for n, _ in levels}  # one read per N
            coeffs = [{c: files[n][c] for c in COEFFICIENTS} for n, _ in levels]
        recs += records("coefficients", sequence, levels, coeffs, fixed)
    return {
        "scenario": scenario,
        "sequence": sequence,
        "options": dict(options or {}),
        "coefficients": coefficients,
        "levels": [
            {"neighbours": n, "spacing": s, "horizon": fixed or horizon(n, s), "wall_s": v["_wall_s"]}
            for (n, s), v in zip(levels, values)
        ],
        "records": recs,
    }


def _fmt(v, digits: int = 4) -> str:
    if v is None:
        return "-"
    if isinstance(v, str):
        return v
    if isinstance(v, bool):
        return str(v).lower()
    if not math.isfinite(v):
        return str(v)
    return f"{v:.{digits}g}"


def table(study: dict) -> str:
    """The report as markdown: one row per QoI, the value per level, the finest relative
    change, the observed order, the extrapolated value and its error bar."""
    lv = study["levels"]
    head = " | ".join(f"N {x['neighbours']}, s {x['spacing']:.4g}" for x in lv)
    horizons = ", ".join(f"{x['horizon']:.3f}" for x in lv)
    out = [
        f"{study['scenario']}, sequence {study['sequence']} (h = {horizons} cm)",
        "",
        f"| scenario | QoI | {head} | finest change | order | order before | extrapolated | error bar | method |",
        "|---|---|" + "---|" * len(lv) + "---|---|---|---|---|---|",
    ]
    for r in study["records"]:
        vals = " | ".join(_fmt(x["value"]) for x in r["levels"])
        ch = r["finest_relative_change"]
        unit = f" [{r['unit']}]" if r["unit"] else ""
        out.append(
            f"| {r['scenario']} | {r['qoi']}{unit} | {vals} "
            f"| {'-' if ch is None else f'{ch:+.2%}'} | {_fmt(r['observed_order'], 3)} "
            f"| {_fmt(r['previous_order'], 3)} "
            f"| {_fmt(r['extrapolated'])} | {_fmt(r['error_bar'], 2)} | {r['method']} |"
        )
    return "\n".join(out)


def plot(study: dict, path) -> None:
    """One panel per numeric QoI: the value against the spacing, with the extrapolated
    value and its error bar at s = 0 where there is one."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    recs = [r for r in study["records"] if r["method"] != "categorical"]
    cols = min(3, len(recs))
    rows = math.ceil(len(recs) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    for ax, r in zip(axes.flat, recs):
        pts = [(x["spacing"], x["value"]) for x in r["levels"] if x["value"] is not None]
        if pts:
            ax.plot(*zip(*pts), "o-", label="levels")
            for (s, v), x in zip(pts, r["levels"]):
                ax.annotate(f"N={x['neighbours']}", (s, v), fontsize=7, xytext=(3, 3), textcoords="offset points")
        if r["extrapolated"] is not None:
            ax.errorbar(
                [0.0],
                [r["extrapolated"]],
                yerr=[r["error_bar"] or 0.0],
                fmt="s",
                color="C3",
                capsize=4,
                label=f"extrapolated (p = {_fmt(r['observed_order'], 3)})",
            )
        elif r["error_bar"] is not None and pts:
            last = [v for _, v in pts[-3:]]  # the spread the error bar is
            ax.axhspan(min(last), max(last), color="C1", alpha=0.15, label=f"spread of the finest ({r['method']})")
        ax.set_xlim(left=-0.02)
        ax.set_xlabel("spacing s [cm]")
        ax.set_title(f"{r['scenario']}: {r['qoi']}" + (f" [{r['unit']}]" if r["unit"] else ""), fontsize=9)
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[len(recs) :]:
        ax.set_visible(False)
    fig.suptitle(f"pericem converge {study['scenario']} --sequence {study['sequence']}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
