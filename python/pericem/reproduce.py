"""`pericem reproduce`: regenerates the verification figures and a markdown report.

Until the column scenario exists, the main job is the verification suite (A1, A2, A3,
A6) with its figures and coefficient report.
"""

from __future__ import annotations

import json
from pathlib import Path

from . import coefficients
from .scenarios import bending, horizon_table, shrinkage_cylinder, tension


def reproduce(out: Path, quick: bool = False) -> int:
    out.mkdir(parents=True, exist_ok=True)
    lines = ["# pericem reproduction report", ""]
    a1 = horizon_table.run()
    horizon_table.plot(a1, out / "A1_horizon.png")
    lines += ["## A1 admissible horizons", "", "| N | h/s |", "|---|---|"] + [f"| {n} | {h:.4f} |" for n, h in a1["table"]] + [""]
    a2 = tension.run()
    lines += ["## A2 tension", ""] + [f"- {r.quantity}: {r.value:.5g}" + ("" if r.reference is None else f" (reference {r.reference:.5g})") for r in tension.records(a2)] + [""]
    lines += ["| N | C1111/C1122 | E45/E0 | nu axis | nu 45 |", "|---|---|---|---|---|"]
    lines += [f"| {r['N']} | {r['C1111/C1122']:.3f} | {r['E_45/E_axis']:.3f} | {r['nu_axis']:.3f} | {r['nu_45']:.3f} |" for r in tension.anisotropy_table()] + [""]
    spacings = (1.0, 0.5) if quick else (1.0, 0.5, 1 / 3, 0.25)
    a3 = {s: bending.run(s) for s in spacings}
    lines += ["## A3 bending slope", "", "| s | slope | Timoshenko | bending-only |", "|---|---|---|---|"]
    lines += [f"| {s:.3g} | {r['slope']:.5g} | {r['slope_timoshenko']:.5g} | {r['slope_bending_only']:.5g} |" for s, r in a3.items()] + [""]
    a6 = shrinkage_cylinder.run()
    shrinkage_cylinder.plot(a6, out / "A6_shrinkage.png")
    lines += ["## A6 shrinkage cylinder", "", f"- max relative error of u_r away from interface and surface: {a6['max_rel_error']:.4f}", ""]
    lines += ["## Coefficients in use", "", "```", json.dumps(coefficients.load(), indent=1, default=str), "```", ""]
    (out / "report.md").write_text("\n".join(lines))
    print(f"wrote {out / 'report.md'}")
    return 0
