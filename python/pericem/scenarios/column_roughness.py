"""Path roughness of the column's times along one input, on any lattice of the horizon
series (docs/S4_SURROGATE.md, "Does the roughness fall on a finer lattice?").

S4's split (studies/surrogate_gap.py) found that log t_F of the spec's lattice has a
rough part: a move of an input by 1-3 % of its range re-draws it, so no smooth
surrogate holds it. That was measured from the S2 design, which exists only at N = 20.
This scan measures the same thing on one line through the input space, cheaply enough
to repeat on a finer lattice: the input runs over its STUDIES.md range in equal steps
at the nominal point otherwise, each lattice with its own calibrated coefficients
(`column_horizon.run_row`), and the result is the variogram of log t_F and log t_f

    gamma(k) = 1/2 mean_i (y_{i+k} - y_i)^2,

with the fraction of neighbours at lag k that differ at all. A smooth response has
gamma growing like the square of the lag (exactly 1/2 a^2 (k dx)^2 for a line); a
response that is re-drawn by every small move has gamma flat from the first lag on, at
the variance of its rough part (a single jump J among n points gives
1/2 J^2 k / (n - k)). Both are tested on synthetic data (tests/test_column_roughness.py).

    python -m pericem.scenarios.column_roughness K_Ic --points 65 --neighbours 44 --spacing 1/3
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from fractions import Fraction

import numpy as np

from ..materials import NOMINAL, MaterialInputs
from ..studies.inputs import COLUMN_INPUTS
from . import column_horizon

#: lags as fractions of the input's range, the ones docs/S4_SURROGATE.md tabulates
LAG_FRACTIONS = (1 / 64, 1 / 32, 1 / 16, 1 / 8, 1 / 4)


def input_range(name: str) -> tuple[float, float]:
    """The STUDIES.md range of one of the eleven inputs."""
    try:
        spec = COLUMN_INPUTS[name]
    except KeyError:
        raise ValueError(f"input: {name!r} unknown; allowed: {COLUMN_INPUTS.names}") from None
    return spec.lower, spec.upper


def _pairs(y, lag: int) -> tuple[np.ndarray, np.ndarray]:
    """The values lag steps apart: (y[i + lag], y[i]) for every i."""
    y = np.asarray(y, dtype=float)
    if not 1 <= lag < len(y):
        raise ValueError(f"lag: {lag} outside 1 ... {len(y) - 1} for {len(y)} values")
    return y[lag:], y[:-lag]


def variogram(y, lag: int) -> float:
    """1/2 mean (y[i + lag] - y[i])^2 over the equally spaced values y."""
    a, b = _pairs(y, lag)
    return float(0.5 * np.mean((a - b) ** 2))


def changed_fraction(y, lag: int) -> float:
    """Fraction of the pairs at that lag whose values differ at all."""
    a, b = _pairs(y, lag)
    return float(np.mean(a != b))


def scan(
    name: str,
    points: int,
    neighbours: int = 20,
    spacing: float = 0.5,
    base: MaterialInputs = NOMINAL,
    lower: float | None = None,
    upper: float | None = None,
    **options,
) -> dict:
    """Column runs at `points` equally spaced values of input `name` (its STUDIES.md
    range unless lower/upper are given), `base` otherwise, on the lattice (N, s) with its
    calibrated coefficients. Returns plain arrays: x, t_f, t_F (NaN where none), the
    criterion, bonds broken and wall time of each run."""
    lo, hi = input_range(name)
    lo = lo if lower is None else float(lower)
    hi = hi if upper is None else float(upper)
    if points < 3:
        raise ValueError(f"points: {points} must be >= 3")
    if not hi > lo:
        raise ValueError(f"upper: {hi} must exceed lower {lo}")
    xs = np.linspace(lo, hi, points)
    rows = []
    for x in xs:
        t0 = time.perf_counter()
        r = column_horizon.run_row(neighbours, spacing, material=base.with_(**{name: float(x)}), **options)
        rows.append((r["t_f"], r["t_F"], r["criterion"] or "censored", r["bonds_broken"], time.perf_counter() - t0))
    nan = float("nan")
    return {
        "input": name,
        "neighbours": neighbours,
        "spacing": spacing,
        "x": xs,
        "exact_path": options.get("linear_prediction", True) is False,
        "t_f": np.array([nan if r[0] is None else r[0] for r in rows]),
        "t_F": np.array([nan if r[1] is None else r[1] for r in rows]),
        "criterion": [r[2] for r in rows],
        "bonds_broken": np.array([r[3] for r in rows]),
        "wall_s": np.array([r[4] for r in rows]),
    }


def summary(result: dict, lag_fractions=LAG_FRACTIONS) -> list[dict]:
    """One row per lag (a fraction of the range, rounded to whole steps; lags the scan
    cannot resolve are skipped): gamma of log t_F and of log t_f, and the fraction of
    pairs whose t_F differs. Censored runs (no t_F) make gamma NaN rather than vanish."""
    n = len(result["x"])
    rows = []
    for f in lag_fractions:
        k = int(round(f * (n - 1)))
        if k < 1 or k >= n:
            continue
        rows.append(
            {
                "lag_fraction": k / (n - 1),
                "lag_steps": k,
                "gamma_log_t_F": variogram(np.log(result["t_F"]), k),
                "gamma_log_t_f": variogram(np.log(result["t_f"]), k),
                "changed_t_F": changed_fraction(result["t_F"], k),
            }
        )
    return rows


def table(result: dict, rows: list[dict]) -> str:
    head = (
        f"{result['input']} over {result['x'][0]:g} ... {result['x'][-1]:g} in {len(result['x'])} points, "
        f"N = {result['neighbours']}, s = {result['spacing']:.4g}"
        f"{', exact path' if result.get('exact_path') else ''}: mean t_F {np.nanmean(result['t_F']):.3f} yr, "
        f"log t_F range {np.nanmax(np.log(result['t_F'])) - np.nanmin(np.log(result['t_F'])):.3f}, "
        f"{int(np.sum(np.isnan(result['t_F'])))} censored, {np.mean(result['wall_s']):.1f} s per run"
    )
    out = [
        head,
        "",
        "| lag [of range] | gamma(log t_F) | sqrt [~ % of t_F] | t_F changed | gamma(log t_f) |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        g = r["gamma_log_t_F"]
        out.append(
            f"| {r['lag_fraction']:.4f} | {g:.5f} | {100 * math.sqrt(g):.1f} | {r['changed_t_F']:.2f} "
            f"| {r['gamma_log_t_f']:.1e} |"
        )
    return "\n".join(out)


def _spacing(text: str) -> float:
    try:
        v = float(Fraction(text))
    except (ValueError, ZeroDivisionError):
        raise argparse.ArgumentTypeError(f"spacing: {text!r} is not a number or a fraction like 1/3") from None
    if not v > 0:
        raise argparse.ArgumentTypeError(f"spacing: {text} must be > 0")
    return v


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m pericem.scenarios.column_roughness", description=__doc__.split("\n\n")[0]
    )
    p.add_argument("input", help="one of the eleven STUDIES.md inputs")
    p.add_argument("--points", type=int, default=65)
    p.add_argument("--neighbours", type=int, default=20)
    p.add_argument("--spacing", type=_spacing, default=0.5, help="cm; a fraction like 1/3 is allowed")
    p.add_argument(
        "--exact-path",
        action="store_true",
        help="break bonds on the exact path (a full solve after every round of breaks, no linear prediction)",
    )
    p.add_argument("--json", metavar="FILE", help="also write the scan's runs there")
    return p


def main(argv=None) -> int:
    a = build_parser().parse_args(argv)
    try:
        res = scan(a.input, a.points, a.neighbours, a.spacing, **({"linear_prediction": False} if a.exact_path else {}))
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(table(res, summary(res)))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in res.items()}, fh)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
