"""How long breakage cascades are in the cycles a column survives, and in its failure cycle.

Runs the nominal column and ``--n`` Latin-hypercube inputs (the S3 design, seed 2) with
per-cycle records, and prints for each run the three longest cascades (breakage rounds
in one cycle's solve) among the cycles it survived, the rounds of its failure cycle
(the run's total less the recorded cycles'), and the quantiles of the rounds over all
surviving cycles with breakage. It tells whether "a cascade this long is a failure"
could end a failure cycle early without moving t_F (it cannot if some surviving cycle
needs more rounds than some failure cycle).

    python benchmarks/cascade_rounds.py [--n 30]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time

import numpy as np

from pericem.coupled import run_coupled
from pericem.scenarios import column
from pericem.scenarios.column import NOMINAL
from pericem.studies.study import Study


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=30, help="LHS inputs besides the nominal")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        st = Study.create(f"{d}/s", model="column", sampler="lhs", n=a.n, seed=2)
        names, x = st.inputs.names, st.samples()
    mats = [NOMINAL] + [NOMINAL.with_(**dict(zip(names, map(float, row)))) for row in x]
    surviving, rows = [], []
    for i, m in enumerate(mats):
        sp = column.spec(m)
        sp["run"]["record_cycles"] = True
        t = time.perf_counter()
        r = run_coupled(sp)
        wall = time.perf_counter() - t
        rounds = np.asarray(r.cycles["rounds"] if r.cycles else [], dtype=np.int64)
        final = int(r.stats["breakage_rounds"] - rounds.sum()) if not r.censored else None
        surviving.extend(rounds[rounds > 0].tolist())
        top = sorted(rounds.tolist())[-3:]
        rows.append(
            {
                "input": i,
                "t_F": r.t_F,
                "criterion": r.criterion,
                "wall_s": wall,
                "longest_surviving": top,
                "failure_cycle_rounds": final,
            }
        )
        print(
            f"{i:3d} t_F {r.t_F!s:>8.8} {r.criterion!s:22} wall {wall:5.2f} s  longest "
            f"surviving cascades {top}  failure cycle {final}"
        )
    q = np.percentile(surviving, [50, 90, 99, 100]) if surviving else []
    longest = max((max(r["longest_surviving"], default=0) for r in rows), default=0)
    shortest_final = min(
        (r["failure_cycle_rounds"] for r in rows if r["failure_cycle_rounds"] is not None), default=None
    )
    print(
        f"surviving cycles with breakage: {len(surviving)}; rounds 50/90/99/100 %: "
        f"{', '.join(f'{v:g}' for v in q)}; longest surviving cascade {longest}, "
        f"shortest failure cycle {shortest_final}"
    )
    print(
        json.dumps(
            {
                "n_inputs": len(mats),
                "date": time.strftime("%Y-%m-%d"),
                "surviving_round_quantiles": [float(v) for v in q],
                "longest_surviving": longest,
                "shortest_failure_cycle": shortest_final,
                "runs": rows,
            }
        )
    )


if __name__ == "__main__":
    main()
