"""One column run on disk: `summary.json`, a ParaView field series and the cycle table.

`pericem run DECK.toml` (scenario "column") and `pericem run column --out DIR` write

- ``summary.json``: the inputs (material in table units, the column's options), the
  discrete flaw (selection rule, radius used, point count and area against the nominal
  half-disk), the QoIs
  (t_f, t_F, criterion, censored), the soft mode at failure (without its shape), the
  solver statistics, the list of snapshots and ``provenance``
  (`pericem.provenance.column_record`: code version, git commit and build id, the
  coefficient file used (path, SHA-256, whether packaged, the uncalibrated
  coefficients and why), every option with the defaults, the full material,
  the lattice's N, s, h, points and bonds, and the unit of every quantity here, in the
  fields and in cycles.csv);
- ``fields/column.pvd`` with one VTU per snapshot (when fields are asked for): point
  data ``u`` (displacement), ``w`` (water), ``c`` (solid calcium state), ``damage``
  (the broken fraction of each point's mechanical bonds) and, in the failure snapshot
  of a loss of positive definiteness, ``soft_mode`` (the lowest tangent mode);
- ``snapshots.csv``: index, label (first_breakage, t=..., cycle=..., last_equilibrium,
  failure), time and VTU file of each snapshot;
- ``cycles.csv`` (on request): one row per cycle that reached equilibrium (so a
  failed run's failure cycle is not a row; its work is the run's total less the rows'):
  the cycle's end time (its equilibrium was solved half a cycle earlier, between its two
  transport halves, at the time the QoIs and snapshots use), bonds broken, breakage
  rounds, predictions, solves, Newton iterations, slider displacements.

Decisions: snapshots are written in time order, and at equal times in the order in
which the run took them (first breakage before a requested time, the last equilibrium
before the failure state), so the PVD's time steps never go backwards; `snapshots.csv`
names them because two can share a time. Fields are only copied when asked for, so a
run that writes none is the study's run, bit for bit (a test checks it).
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import numpy as np

from .. import __version__
from ..coupled import CoupledResult
from ..fields import damage
from ..json_output import strict_json
from ..materials import MaterialInputs
from ..output import SeriesWriter, write_table_csv
from ..problem import build_body

#: the order of snapshots taken at one time
_ORDER = {"first_breakage": 0, "last_equilibrium": 2, "failure": 3}


def mechanical_bonds(spec: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points, bonds and which bonds join two mechanical points (not in the flaw)."""
    b = spec["problem"]["body"]
    body = build_body(b["shape"], b["spacing"], b["neighbours"], b["slits"])
    X, bonds = body["points"], body["bonds"]
    mech = np.ones(len(X), bool)
    for r in spec["problem"]["non_mechanical"]:
        mech &= np.hypot(X[:, 0] - r["centre"][0], X[:, 1] - r["centre"][1]) > r["radius"] + 1e-9 * b["spacing"]
    return X, bonds, mech[bonds[:, 0]] & mech[bonds[:, 1]]


def ordered_snapshots(result: CoupledResult) -> list[dict]:
    return sorted(result.snapshots, key=lambda s: (s["time"], _ORDER.get(s["label"], 1)))


def summary(material: MaterialInputs, options: dict, result: CoupledResult) -> dict:
    """The run's summary; ``provenance.coefficients`` is the file it used and which of
    its coefficients are uncalibrated (`coefficients.provenance`)."""
    from .column import flaw_geometry

    mode = None
    if result.failure_mode is not None:
        mode = {k: (list(v) if isinstance(v, tuple) else v) for k, v in result.failure_mode.items() if k != "shape"}
    from ..provenance import column_record
    from .column import edge_probe_angles

    probes = {}
    if options.get("edge_probes"):
        wet = list(result.probe_wetting)
        done = [t for t in wet if t is not None]
        probes = {
            "edge_probes": {
                "angles": edge_probe_angles(int(options["edge_probes"])),
                "wetting": wet,
                "t_edge_wet": min(done) if done else None,
            }
        }
    return {
        "scenario": "column",
        "pericem_version": __version__,
        "material": asdict(material),
        "options": dict(options),
        "flaw": flaw_geometry(**options),
        "t_f": result.t_f,
        "t_F": result.t_F,
        "criterion": result.criterion,
        "censored": result.censored,
        "preload_broken": result.preload_broken,
        "failure_mode": mode,
        "stats": dict(result.stats),
        "provenance": column_record(material, options, result.stats),
    } | probes


def write_run(
    directory: Path, spec: dict, material: MaterialInputs, options: dict, result: CoupledResult, cycles: bool = False
) -> dict:
    """Write one run into `directory` (which must exist); returns the summary written."""
    directory = Path(directory)
    out = summary(material, options, result)
    snaps = ordered_snapshots(result)
    listed = []
    if snaps:
        X, bonds, mech_bond = mechanical_bonds(spec)
        if len(X) != len(result.points) or not np.array_equal(X, result.points):
            raise RuntimeError("column output: the rebuilt lattice differs from the run's points")
        series = SeriesWriter(directory / "fields", "column")
        shape = None if result.failure_mode is None else result.failure_mode.get("shape")
        for s in snaps:
            data = {"u": s["u"], "w": s["w"], "c": s["c"], "damage": damage(len(X), bonds, mech_bond, s["intact"])}
            if s["label"] == "failure" and shape is not None:
                data["soft_mode"] = shape
            vtu = series.write(s["time"], X, data)
            listed.append(
                {
                    "index": len(listed),
                    "label": s["label"],
                    "time": float(s["time"]),
                    "file": str(vtu.relative_to(directory)),
                }
            )
        write_table_csv(
            directory / "snapshots.csv", {k: [row[k] for row in listed] for k in ("index", "label", "time", "file")}
        )
    out["snapshots"] = listed
    if cycles:
        if not result.cycles:
            raise RuntimeError("column output: cycles.csv asked for, but the run did not record cycles")
        c = result.cycles
        # no load factor: the slider's force P is constant (SCENARIOS.md C)
        table = {
            "cycle_end": c["time"],
            "bonds_broken": c["broken"],
            "rounds": c["rounds"],
            "predictions": c["predictions"],
            "solves": c["solves"],
            "newton_iterations": c["newton_iterations"],
        }
        for k in range(c["sliders"].shape[1]):
            table[f"slider_{k}"] = c["sliders"][:, k]
        write_table_csv(directory / "cycles.csv", table)
    # strict JSON: a censored run's missing t_F is null, as in every --json output
    (directory / "summary.json").write_text(strict_json(out, indent=1))
    return out
