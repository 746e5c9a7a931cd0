"""Benchmark: cost of the explicit transport step (P9) per bond, against the machine's
memory bandwidth measured in the same run (a large NumPy array copy).

The step streams, per bond, i and j (2 x u32), kappa and the current length (2 x f64)
and gathers w_i, w_j (2 x f64) and scatters two flux updates (2 x f64 read-modify-write):
about 8 + 16 + 16 + 32 = 72 bytes per bond, a lower bound assuming no cache reuse of w.
Fraction of the bandwidth bound = (72 bytes x bonds x steps / time) / bandwidth.

    python benchmarks/bench_transport.py [--size 40] [--steps 2000] [--repeats 5]
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np

from pericem.problem import rectangle
from pericem.transport import body, run_transport, source, spec, stable_dt

BYTES_PER_BOND = 72


def bandwidth_gbs(n_bytes: int = 400_000_000, repeats: int = 5) -> float:
    a = np.ones(n_bytes // 8)
    b = np.empty_like(a)
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        np.copyto(b, a)
        ts.append(time.perf_counter() - t)
    return 2 * a.nbytes / np.median(ts) / 1e9  # read + write


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=float, default=40.0, help="square side [cm] at s = 0.5")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    L = a.size
    b = body(rectangle(0, 0, L, L), 0.5)
    base = spec(b, dt=1.0, times=[0.0], sources=[source(rectangle(-1, -1, 1, L + 1))])
    dt = 0.9 * stable_dt(base)
    sp = spec(b, dt=dt, times=[a.steps * dt], sources=[source(rectangle(-1, -1, 1, L + 1))])
    walls = []
    for _ in range(a.repeats):
        r = run_transport(sp)
        walls.append(r.wall_s)
    from pericem.problem import build_body

    nb = len(build_body(rectangle(0, 0, L, L), 0.5)["bonds"])
    steps = int(np.sum(r.steps))
    t = float(np.median(walls))
    ns_per_bond = t / (steps * nb) * 1e9
    bw = bandwidth_gbs()
    achieved = BYTES_PER_BOND * nb * steps / t / 1e9
    res = {
        "points": int(r.points.shape[0]),
        "bonds": nb,
        "steps": steps,
        "median_wall_s": t,
        "ns_per_bond_step": ns_per_bond,
        "copy_bandwidth_GBs": bw,
        "implied_traffic_GBs": achieved,
        "fraction_of_bandwidth_bound": achieved / bw,
        "machine": f"{platform.machine()} {platform.system()}",
        "date": time.strftime("%Y-%m-%d"),
    }
    print(json.dumps(res, indent=1))
    print(
        f"\n{ns_per_bond:.2f} ns per bond-step; {achieved:.1f} GB/s implied vs {bw:.1f} GB/s copy bandwidth "
        f"({100 * achieved / bw:.0f} % of the bound)"
    )


if __name__ == "__main__":
    main()
