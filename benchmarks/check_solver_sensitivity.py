"""Numerical against parametric uncertainty of the column's QoIs.

Runs the nominal column and ``--n`` Latin-hypercube inputs (the S3 design, seed 2),
or with ``--from-study DIR --slowest K`` the K slowest finished runs of a column study
(the tail, where Newton struggles), under a base setting (`--base`, default: the default
solver) and under each alternative solver setting, all equally valid
(another tolerance, a shortcut switched off), interleaved in one process. For each
QoI and alternative it reports:

- how many inputs give a different value, and the largest relative change;
- the numerical variance, mean(delta^2) / 2 over the inputs (the variance of one
  run's value if the two settings are two draws of the solver's noise), against the
  parametric variance of the QoI over the same inputs. The ratio bounds how much
  solver noise can move a Sobol' index: for an index with half-width 0.05 it must be
  far below 0.05.
- the wall time of each setting (sum over the inputs), and the time ratio.

Usage::

    PYTHONPATH=python python benchmarks/check_solver_sensitivity.py --n 40 \\
        --alt '{"rtol": 1e-9}' --alt '{"rtol": 1e-7}'
    PYTHONPATH=python python benchmarks/check_solver_sensitivity.py \\
        --from-study s2 --slowest 16 --alt '{"rtol": 1e-9}'
    PYTHONPATH=python python benchmarks/check_solver_sensitivity.py \\
        --from-study s2 --first 60 --alt '{"weak_point_bonds": 0}'
    PYTHONPATH=python python benchmarks/check_solver_sensitivity.py \\
        --from-study s2 --first 200 --alt '{"breakage": {"linear_prediction": false}}'

Prints a table and one JSON line.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time

import numpy as np

from pericem.coupled import run_coupled
from pericem.scenarios import column
from pericem.scenarios.column import NOMINAL
from pericem.studies.study import Study

QOIS = ("t_f", "t_F")


def _inputs(n: int, seed: int):
    with tempfile.TemporaryDirectory() as d:
        st = Study.create(f"{d}/s", model="column", sampler="lhs", n=n, seed=seed)
        names, x = st.inputs.names, st.samples()
    return [NOMINAL] + [NOMINAL.with_(**dict(zip(names, map(float, row)))) for row in x]


def _study_inputs(path: str, slowest: int | None, first: int | None):
    """Inputs of the ``slowest`` slowest done runs of a column study (by their stored
    wall time), or of its first ``first`` samples (done or not)."""
    study = Study.open(path)
    if study.definition.model != "column":
        raise SystemExit(f"--from-study: {path} is a {study.definition.model!r} study, not column")
    if first is not None:
        names = study.inputs.names
        return [NOMINAL.with_(**dict(zip(names, map(float, x)))) for x in study.samples()[:first]]
    with study.store_readonly() as st:
        rows = [r for r in st.raw_rows() if r[1] == "done"]
    rows.sort(key=lambda r: -float(r[3]))
    if len(rows) < 2:
        raise SystemExit(f"--from-study: {path} has fewer than 2 done runs")
    return [NOMINAL.with_(**{k: float(v) for k, v in json.loads(r[7]).items()}) for r in rows[:slowest]]


def _run(material, solver: dict) -> dict:
    """One column run; a "breakage" entry of the setting goes to the breakage schedule
    (for example {"breakage": {"linear_prediction": false}}, the exact path), the rest
    to the solver."""
    solver = dict(solver)
    breakage = solver.pop("breakage", None)
    sp = column.spec(material)
    sp["problem"]["solver"] = solver
    if breakage is not None:
        sp["problem"]["breakage"] = {**sp["problem"]["breakage"], **breakage}
    t = time.perf_counter()
    r = run_coupled(sp)
    return {
        "t_f": math.nan if r.t_f is None else r.t_f,
        "t_F": math.nan if r.t_F is None else r.t_F,
        "criterion": r.criterion,
        "wall_s": time.perf_counter() - t,
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=40, help="LHS inputs besides the nominal")
    p.add_argument("--seed", type=int, default=2)
    p.add_argument("--from-study", metavar="DIR", help="take inputs from a column study")
    p.add_argument("--slowest", type=int, default=16, help="with --from-study: how many")
    p.add_argument("--first", type=int, help="with --from-study: its first FIRST samples instead")
    p.add_argument(
        "--base",
        default="{}",
        metavar="JSON",
        help="the setting the alternatives are compared with (default: the default solver); "
        'for example \'{"breakage": {"linear_prediction": false}}\', the exact path',
    )
    p.add_argument(
        "--alt",
        action="append",
        default=[],
        metavar="JSON",
        help='solver options of an alternative setting (repeatable); a "breakage" entry goes to the breakage schedule',
    )
    a = p.parse_args(argv)
    if a.n < 2 or a.slowest < 2:
        p.error("--n and --slowest must be >= 2")
    try:
        alts = [json.loads(s) for s in a.alt] or [{"rtol": 1e-9}]
        base_setting = json.loads(a.base)
    except json.JSONDecodeError as exc:
        p.error(f"--alt / --base: not JSON ({exc})")
    settings = [base_setting] + alts
    if a.first is not None and a.first < 2:
        p.error("--first must be >= 2")
    mats = _study_inputs(a.from_study, a.slowest, a.first) if a.from_study else _inputs(a.n, a.seed)
    runs = [[_run(m, s) for s in settings] for m in mats]
    report = {"n_inputs": len(mats), "date": time.strftime("%Y-%m-%d"), "alternatives": []}
    base = [r[0] for r in runs]
    t_base = sum(r["wall_s"] for r in base)
    what = (
        f"the first {len(mats)} samples of {a.from_study}"
        if a.from_study and a.first
        else f"the {len(mats)} slowest runs of {a.from_study}"
        if a.from_study
        else f"{len(mats)} inputs (nominal + {a.n} LHS, seed {a.seed})"
    )
    report["inputs"] = what
    report["base"] = base_setting
    print(f"{what}; base setting {json.dumps(base_setting)} {t_base:.1f} s")
    for k, s in enumerate(alts, start=1):
        alt = [r[k] for r in runs]
        entry = {"solver": s, "wall_s": sum(r["wall_s"] for r in alt), "qois": {}}
        entry["time_ratio"] = entry["wall_s"] / t_base
        entry["criterion_changed"] = sum(x["criterion"] != y["criterion"] for x, y in zip(base, alt))
        for q in QOIS:
            x = np.array([r[q] for r in base])
            y = np.array([r[q] for r in alt])
            both = np.isfinite(x) & np.isfinite(y)
            d = y[both] - x[both]
            var_num = float(np.mean(d**2) / 2)
            var_par = float(np.var(x[both], ddof=1))
            entry["qois"][q] = {
                "changed": int(np.sum(d != 0) + np.sum(np.isfinite(x) != np.isfinite(y))),
                "max_rel_change": float(np.max(np.abs(d) / x[both])) if d.size else 0.0,
                "numerical_variance": var_num,
                "parametric_variance": var_par,
                "ratio": var_num / var_par if var_par > 0 else math.nan,
            }
            e = entry["qois"][q]
            print(
                f"  {json.dumps(s)} {q}: {e['changed']}/{len(mats)} changed, largest "
                f"{100 * e['max_rel_change']:.1f} %, numerical / parametric variance "
                f"{e['ratio']:.2e}"
            )
        print(
            f"  {json.dumps(s)}: {entry['criterion_changed']} criteria changed; time "
            f"{entry['wall_s']:.1f} s ({entry['time_ratio']:.2f} of the base)"
        )
        report["alternatives"].append(entry)
    report["runs"] = [[{k: r[k] for k in ("t_f", "t_F", "criterion", "wall_s")} for r in row] for row in runs]
    print(json.dumps(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
