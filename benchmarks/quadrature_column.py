"""The column at the fixed horizon (N = 20, 44, 80, 120 at s = 1/2 ... 1/5) with point and
with partial-volume quadrature, both with bulk-consistent coefficients (C_k = 9.6 / r1111
and C_d = 6 / r_g from `_core.horizon_moments`, C_t = C_c = 1), so that the two differ in
the quadrature only (docs/CONVERGENCE.md, "Candidates"). One JSON line per run.

    python benchmarks/quadrature_column.py [--levels 20:1/2,44:1/3] [--quadratures points] [--flaw-void]
        [--d-factors 0.99,0.995,1,1.005,1.01] [--no-infiltration] [--infiltration-damage 0.5,0.3]
        [--flaw-source region] [--flaw-alignment] [--reaction-trigger cell] > rows.jsonl
"""

from __future__ import annotations

import argparse
import json

from pericem.converge import bulk_coefficients, parse_levels
from pericem.coupled import run_coupled
from pericem.materials import NOMINAL
from pericem.scenarios import column


def run(
    n: int,
    s: float,
    quadrature: str,
    flaw_void: bool,
    d_factor: float,
    infiltration: bool = True,
    infiltration_damage: float = 0.5,
    flaw_source: str = "points",
    flaw_alignment: bool = False,
    reaction_trigger: str = "point",
) -> dict:
    coeffs = bulk_coefficients(n, s, quadrature)
    sp = column.spec(
        NOMINAL.with_(D=NOMINAL.D * d_factor),
        neighbours=n,
        spacing=s,
        subcycle=True,
        quadrature=quadrature,
        flaw_void=flaw_void,
        flaw_source=flaw_source,
        flaw_alignment=flaw_alignment,
        reaction_trigger=reaction_trigger,
        infiltration_damage=infiltration_damage,
        crack_lengths=(0.5, 1.0, 2.0),
        coefficients=coeffs,
    )
    sp["transport"]["infiltration"] = infiltration
    r = run_coupled(sp)
    return {
        "N": n,
        "s": s,
        "quadrature": quadrature,
        "flaw_void": flaw_void,
        "flaw_source": flaw_source,
        "flaw_alignment": flaw_alignment,
        "reaction_trigger": reaction_trigger,
        "D_factor": d_factor,
        "infiltration": infiltration,
        "infiltration_damage": infiltration_damage,
        "coefficients": coeffs,
        "t_f": r.t_f,
        "t_crack": r.t_crack,
        "t_F": r.t_F,
        "criterion": r.criterion,
        "mode_area": None if r.failure_mode is None else r.failure_mode["participation"] * s * s / 2,
        "bonds": r.stats["bonds"],
        "broken": r.stats["bonds_broken"],
        "wall_s": r.stats["wall_s"],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", default="20:1/2,44:1/3,80:1/4,120:1/5")
    ap.add_argument("--quadratures", default="points,partial_volumes")
    ap.add_argument("--flaw-void", action="store_true", help="no bond crosses the flaw's disk (option flaw_void)")
    ap.add_argument("--d-factors", default="1", help="D times each factor, one run each (path noise): 0.99,1,1.01")
    ap.add_argument(
        "--no-infiltration", action="store_true", help="no fracture-driven infiltration (transport.infiltration)"
    )
    ap.add_argument(
        "--infiltration-damage",
        default="0.5",
        help="the damage at which a point is exposed (transport.infiltration_damage), one run each: 0.5,0.3",
    )
    ap.add_argument("--flaw-source", default="points", choices=("points", "region"), help="the column's flaw_source")
    ap.add_argument("--flaw-alignment", action="store_true", help="a paste point on the flaw's edge (flaw_alignment)")
    ap.add_argument(
        "--reaction-trigger", default="point", choices=("point", "cell"), help="the column's reaction_trigger"
    )
    a = ap.parse_args()
    for n, s in parse_levels(a.levels):
        for q in a.quadratures.split(","):
            for f in a.d_factors.split(","):
                for dmg in a.infiltration_damage.split(","):
                    row = run(
                        n,
                        s,
                        q,
                        a.flaw_void,
                        float(f),
                        not a.no_infiltration,
                        float(dmg),
                        a.flaw_source,
                        a.flaw_alignment,
                        a.reaction_trigger,
                    )
                    print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
