"""Bit-identity check for changes that must not move any result.

Runs the nominal column (QoIs, every solver count, and a SHA-256 of its fields at
t = 0.5 yr and of its per-cycle records) and the first N samples of a stored S2 design
(t_f, t_F, criterion, Newton iterations), and writes them as JSON. With --compare, it
compares with an earlier fingerprint using == and exits 1 on any difference.

    python benchmarks/fingerprint.py --out before.json            # old build
    python benchmarks/fingerprint.py --compare before.json        # new build
"""

from __future__ import annotations

import argparse
import glob
import hashlib
import json
import sys

import numpy as np

from pericem.scenarios import column
from pericem.studies.study import Study


def fingerprint(study_dir: str | None, n_samples: int) -> dict:
    r = column.run(snapshot_times=(0.5,), record_cycles=True)
    h = hashlib.sha256()
    for s in r.snapshots:
        for k in ("u", "w", "c", "intact"):
            h.update(np.asarray(s[k] if isinstance(s, dict) else getattr(s, k)).tobytes())
    h.update(json.dumps(r.cycles, sort_keys=True, default=str).encode())
    counts = {k: v for k, v in r.stats.items() if not k.endswith("_s")}
    out = {
        "nominal": {
            "t_f": r.t_f,
            "t_F": r.t_F,
            "criterion": r.criterion,
            "stats": counts,
            "fields_sha256": h.hexdigest(),
        }
    }
    if study_dir and n_samples > 0:
        study = Study.open(study_dir)
        names = study.inputs.names
        x = study.samples()[:n_samples]
        rows = []
        for row in x:
            q = column.run_qois(dict(zip(names, row)))
            rows.append([q["t_f"], q["t_F"], q["criterion"], q["newton_iterations"]])
        out["samples"] = {"study": study_dir, "rows": rows}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    found = sorted(glob.glob("data/studies/s2_*"))
    ap.add_argument("--study", default=found[0] if found else None, help="S2 study directory (its sample matrix)")
    ap.add_argument("--samples", type=int, default=32)
    ap.add_argument("--out", help="write the fingerprint here")
    ap.add_argument("--compare", help="earlier fingerprint to compare with (==)")
    ap.add_argument(
        "--work-counts",
        default="",
        help="comma-separated solver counts that the change under test is meant to alter "
        "(for example evaluations,hessian_evaluations); they are printed, not compared",
    )
    a = ap.parse_args()
    fp = fingerprint(a.study, a.samples)
    if a.out:
        with open(a.out, "w") as f:
            json.dump(fp, f)
    if a.compare:
        with open(a.compare) as f:
            old = json.load(f)
        # JSON round trip of both, so floats compare by their shortest repr (exact)
        new = json.loads(json.dumps(fp))
        for k in filter(None, a.work_counts.split(",")):
            if k not in new["nominal"]["stats"]:
                ap.error(f"--work-counts: {k!r} is not a solver count; counts: {sorted(new['nominal']['stats'])}")
            print(f"{k}: {old['nominal']['stats'].pop(k, None)} -> {new['nominal']['stats'].pop(k)}")
        same_nominal = old["nominal"] == new["nominal"]
        # the rows only: the study directory's name is provenance, not a result
        same_samples = (old.get("samples") or {}).get("rows") == (new.get("samples") or {}).get("rows")
        print(f"nominal column identical: {same_nominal}; {a.samples} S2 samples identical: {same_samples}")
        if not same_nominal:
            print(" before:", old["nominal"], "\n after: ", new["nominal"])
        return 0 if (same_nominal and same_samples) else 1
    if not a.out:
        print(json.dumps(fp))
    return 0


if __name__ == "__main__":
    sys.exit(main())
