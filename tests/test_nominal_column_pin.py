"""The published configuration, pinned: the nominal attacked column (N = 20, s = 0.5,
the spec's flaw rule and readings) must give these numbers bit for bit.

Where they come from: the nominal run reported in docs/COLUMN.md and README (t_f =
0.419 yr, t_F = 0.525 yr, Newton no longer converging under the constant load), as
recorded by `benchmarks/fingerprint.py --out` on the build that produced the S2 study's
rows, and unchanged since (`fingerprint.py --compare` before each change that must not
move a result). A change that moves any of them changes the published model's
reproduction and must say so: rerun the fingerprint, and update this pin only with the
reason in the commit."""

from __future__ import annotations

from pericem.coupled import run_coupled
from pericem.scenarios import column

PINNED = {
    "t_f": 0.4190000000000003,
    "t_F": 0.5249999999999976,
    "criterion": "no_convergence",
    "stats": {
        "cycles": 263,
        "solves": 135,
        "skipped_solves": 205,
        "newton_iterations": 230,
        "breakage_rounds": 447,
        "bonds_broken": 717,
        "factorizations": 88,
        "pcg_iterations": 566,
        "unknowns": 1639,
        "bonds": 7346,
        "factor_nnz": 87252,
    },
}


def test_the_nominal_column_is_the_published_run_bit_for_bit():
    r = run_coupled(column.spec())
    assert (r.t_f, r.t_F, r.criterion) == (PINNED["t_f"], PINNED["t_F"], PINNED["criterion"])
    assert {k: r.stats[k] for k in PINNED["stats"]} == PINNED["stats"]
    assert not r.censored
