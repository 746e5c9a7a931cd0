"""`pericem reproduce`: regenerates the verification figures and a markdown report.

The main job (``--quick``): the verification cases with their figures, and the
nominal attacked column to failure with its field pictures, its discrete flaw, and its
sensitivity to the flaw radius, the flaw selection rule and the no-fail radius. The
full mode adds the finer A3 resolutions and the column at s = 0.25.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from . import coefficients
from .output_directory import OutputDirectory
from .scenarios import bending, horizon_table, shrinkage_cylinder, tension


def beam_demo_section(out: Path, quick: bool) -> list[str]:
    from .output import SeriesWriter
    from .scenarios import beam_demo

    spacing = 1.0 if quick else 0.5
    durations = (0.0, 4.0, 48.0) if quick else beam_demo.DURATIONS
    runs = {}
    snapshot_figs = []
    lines = [
        "## B notched beam under chemical attack",
        "",
        f"s = {spacing} cm{' (quick mode: 3 durations, no-shrinkage case only; the shrinkage cases shatter the degraded zone and take minutes)' if quick else ''}; published window U = 0.001 cm in 80 increments.",
        "",
        "| shrinkage | duration [yr] | F at end of window [MPa cm] | max F [MPa cm] | bonds broken | end |",
        "|---|---|---|---|---|---|",
    ]
    cases = {"none": 0.0} if quick else beam_demo.SHRINKAGE
    for case, da in cases.items():
        for t in durations:
            snap = beam_demo.SNAPSHOT_EVERY if t in (4.0, 48.0) else None  # every 0.000125 cm (SCENARIOS.md B)
            r = beam_demo.run(t, da, spacing=spacing, snapshot_every=snap)
            runs[(case, t)] = r
            end = r["criterion"] or "window reached"
            lines.append(
                f"| {case} | {t:g} | {1e3 * r['force'][-1]:.4g} | {1e3 * r['force'].max():.4g} | {int(r['broken'][-1])} | {end} |"
            )
            res = r["result"]
            if res.snapshots:
                from .fields import damage, deformation_gradient
                from .problem import build_body

                bb = r["spec"]["problem"]["body"]
                bonds = build_body(bb["shape"], bb["spacing"], bb["neighbours"], bb["slits"])["bonds"]
                w = SeriesWriter(out / "beam_series", f"beam_{case}_{int(t)}yr")
                for snp in res.snapshots:
                    F = deformation_gradient(res.points, bonds, snp["u"])
                    dmg = damage(len(res.points), bonds, np.ones(len(bonds), bool), snp["intact"])
                    w.write(
                        snp["time"],
                        res.points,
                        {
                            "u": snp["u"],
                            "w": snp["w"],
                            "c": snp["c"],
                            "damage": dmg,
                            "F": F,
                            "F11_minus_1": F[:, 0, 0] - 1.0,
                        },
                    )
                png = f"B_snapshots_{case}_{int(t)}yr.png"
                key = beam_demo.plot_snapshots(
                    r,
                    out / png,
                    f"B snapshots: shrinkage {case} (d_alpha = {da:g}), {t:g} yr, s = {spacing}",
                    max_panels=len(res.snapshots),
                )
                snapshot_figs.append((case, t, png, key))
    beam_demo.plot_panels(
        runs, out / "B_force_displacement.png", f"B: force-displacement, window 0.001 cm, s = {spacing}"
    )
    lines += [
        "",
        "![B](B_force_displacement.png)",
        "",
        "PVD series of the 4 yr and 48 yr runs: `beam_series/*.pvd`.",
        "",
    ]
    if snapshot_figs:
        lines += [
            f"Field snapshots of w (scale 0 to 1) and F_11 - 1 (scale -1e-5 to 1e-5, saturating beyond) every "
            f"{beam_demo.SNAPSHOT_INTERVAL:g} cm of load-point displacement ({beam_demo.SNAPSHOT_EVERY} increments):",
            "",
            "| shrinkage | duration [yr] | snapshot | t [yr] | U [cm] | max w | mean w | min F11-1 | max F11-1 |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for case, t, _png, key in snapshot_figs:
            for s in key["snapshots"]:
                u = "" if s["U"] is None else f"{s['U']:.4g}"
                lines.append(
                    f"| {case} | {t:g} | {s['label']} | {s['time']:.3g} | {u} | {s['max_w']:.3g} | {s['mean_w']:.3g} | "
                    f"{s['min_f11']:.3g} | {s['max_f11']:.3g} |"
                )
        lines.append("")
        for case, t, png, _key in snapshot_figs:
            lines += [f"![B snapshots {case} {t:g} yr]({png})", ""]
    return lines


def _record_lines(records, fmt: str = ".4g") -> list[str]:
    """A verification case's records as report bullets: quantity, value, reference."""
    return [
        f"- {r.quantity}: {r.value:{fmt}}" + ("" if r.reference is None else f" (reference {r.reference:{fmt}})")
        for r in records
    ]


def _yr(t: float | None) -> str:
    """A time of the column for the report: the cycle grid is 0.001 yr, so 3 decimals;
    no time (no breakage, or no failure, by t_max) is said in words."""
    return "not by t_max" if t is None else f"{t:.3f} yr"


def column_section(out: Path, quick: bool) -> list[str]:
    from . import provenance
    from .materials import NOMINAL
    from .scenarios import column, column_figures, column_output

    spec, res = column_figures.run_with_snapshots()
    with provenance.figure_subject(provenance.column_record(NOMINAL, {}, res.stats)):
        column_figures.plot(spec, res, out / "C_column_fields.png")
    run_dir = out / "column_run"
    run_dir.mkdir()
    column_output.write_run(run_dir, spec, NOMINAL, {}, res)
    mode = res.failure_mode
    lines = [
        "## C nominal attacked column",
        "",
        f"- t_f = {_yr(res.t_f)}, t_F = {_yr(res.t_F)}, criterion: {res.criterion or 'none (censored)'}",
        f"- warning time t_F - t_f = {_yr(None if res.t_F is None or res.t_f is None else res.t_F - res.t_f)}",
        f"- bonds broken by the preload alone: {res.preload_broken}",
        _flaw_line(column.flaw_geometry()),
        (
            "- failure mode: lowest tangent eigenvalue "
            f"{mode['eigenvalue']:.3g}, {mode['participation']:.0f} points take part (participation), "
            f"centred at ({mode['centre'][0]:.2f}, {mode['centre'][1]:.2f}) cm, slider share "
            f"{mode['slider_share']:.2g}"
        )
        if mode
        else "- failure mode: none computed",
        "- ParaView series of u, w, c and damage at these snapshots: `column_run/fields/column.pvd` "
        "(labels and times in `column_run/snapshots.csv`, QoIs and all solver counts in "
        "`column_run/summary.json`)",
        "",
    ]
    st = res.stats
    lines += [
        "| cycles | solves (skipped) | Newton iterations | breakage rounds | bonds broken | "
        "factorizations | wall [s] |",
        "|---|---|---|---|---|---|---|",
        f"| {st['cycles']} | {st['solves']} ({st['skipped_solves']}) | {st['newton_iterations']} | "
        f"{st['breakage_rounds']} | {st['bonds_broken']} | {st['factorizations']} | {st['wall_s']:.2f} |",
        "",
        "![column](C_column_fields.png)",
        "",
    ]
    variants = [("flaw_radius", v) for v in (0.25, 1.0)] + [("flaw_selection", "area")]
    variants += [("no_fail_radius", v) for v in (2.0, 4.0)]
    if not quick:
        variants += [("spacing", 0.25)]
    nominal_flaw = column.flaw_geometry()
    lines += [
        "| option | value | flaw points (area / nominal) | t_f | t_F | criterion | wall [s] |",
        "|---|---|---|---|---|---|---|",
        f"| nominal | | {_flaw_cell(nominal_flaw)} | {_yr(res.t_f)} | {_yr(res.t_F)} | {res.criterion} | "
        f"{res.stats['wall_s']:.2f} |",
    ]
    for k, v in variants:
        r = column.run(**{k: v})
        lines.append(
            f"| {k} | {v} | {_flaw_cell(column.flaw_geometry(**{k: v}))} | {_yr(r.t_f)} | {_yr(r.t_F)} | "
            f"{r.criterion or 'censored'} | {r.stats['wall_s']:.2f} |"
        )
    return lines + [""]


def _flaw_cell(geo: dict) -> str:
    return f"{geo['points']} ({geo['area'] / geo['nominal_area']:.2f})"


def _flaw_line(geo: dict) -> str:
    return (
        f"- discrete flaw (rule `{geo['selection']}`): {geo['points']} points, {geo['area']:.3f} cm^2 against the "
        f'nominal half-disk {geo["nominal_area"]:.3f} cm^2 (DECISIONS.md, "The column\'s discrete flaw")'
    )


def reproduce(out: Path, quick: bool = False, overwrite: bool = False) -> int:
    """Write the figures and report.md into the folder `out` (`--out`), under the rules
    of output_directory.py: refused before any work unless `out` is new, empty, or an
    earlier pericem output and `overwrite` is given; replaced atomically."""
    target = OutputDirectory.checked(out, flag="--out", overwrite=overwrite)
    target.write(lambda tmp: _write_report(tmp, quick), "pericem reproduce")
    print(f"wrote {target.path / 'report.md'}")
    return 0


def _write_report(out: Path, quick: bool) -> None:
    """Every section's runs, figures and files, and report.md, into the folder `out`."""
    lines = ["# pericem reproduction report", ""]
    a1 = horizon_table.run()
    horizon_table.plot(a1, out / "A1_horizon.png")
    lines += (
        ["## A1 admissible horizons", "", "| N | h/s |", "|---|---|"]
        + [f"| {n} | {h:.4f} |" for n, h in a1["table"]]
        + [""]
    )
    a2 = tension.run()
    tension.plot(a2, out / "A2_tension.png")
    lines += ["## A2 tension", "", *_record_lines(tension.records(a2), ".5g"), ""]
    lines += ["| N | C1111/C1122 | E45/E0 | nu axis | nu 45 |", "|---|---|---|---|---|"]
    lines += [
        f"| {r['N']} | {r['C1111/C1122']:.3f} | {r['E_45/E_axis']:.3f} | {r['nu_axis']:.3f} | {r['nu_45']:.3f} |"
        for r in tension.anisotropy_table()
    ] + [""]
    spacings = (1.0, 0.5) if quick else (1.0, 0.5, 1 / 3, 0.25)
    a3 = {s: bending.run(s) for s in spacings}
    bending.plot(a3, out / "A3_bending_slope.png")
    lines += ["## A3 bending slope", "", "| s | slope | Timoshenko | bending-only |", "|---|---|---|---|"]
    lines += [
        f"| {s:.3g} | {r['slope']:.5g} | {r['slope_timoshenko']:.5g} | {r['slope_bending_only']:.5g} |"
        for s, r in a3.items()
    ] + [""]
    a6 = shrinkage_cylinder.run()
    shrinkage_cylinder.plot(a6, out / "A6_shrinkage.png")
    lines += [
        "## A6 shrinkage cylinder",
        "",
        f"- max relative error of u_r away from interface and surface: {a6['max_rel_error']:.4f}",
        "",
    ]
    from .scenarios import radial_diffusion, reaction_front

    a7 = radial_diffusion.run()
    radial_diffusion.plot(a7, out / "A7_radial_diffusion.png")
    lines += ["## A7 radial transient diffusion", "", *_record_lines(radial_diffusion.records(a7)), ""]
    lines += ["![A7](A7_radial_diffusion.png)", ""]
    a8 = reaction_front.run()
    reaction_front.plot(a8, out / "A8_reaction_front.png")
    lines += ["## A8 reaction-diffusion front", "", *_record_lines(reaction_front.records(a8)), ""]
    lines += ["![A8](A8_reaction_front.png)", ""]
    from .scenarios import fracture_figures

    figs = fracture_figures.make_all(out, spacings=(1.0, 0.5) if quick else (1.0, 0.5, 1 / 3, 0.25))
    lines += ["## A4 / A5 fracture", ""] + [f"![{p.stem}]({p.name})" for p in figs] + [""]
    lines += beam_demo_section(out, quick)
    lines += column_section(out, quick)
    lines += ["## Coefficients in use", "", "```", json.dumps(coefficients.load(), indent=1, default=str), "```", ""]
    (out / "report.md").write_text("\n".join(lines))
