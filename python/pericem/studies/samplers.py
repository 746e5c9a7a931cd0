"""Sample designs: one-at-a-time bounds (S1), Saltelli/Sobol' (S2), Latin hypercube (S3).

Every design is a float64 matrix with one row per model run and one column per input of
an :class:`~pericem.studies.inputs.InputTable`, in table units.

Decisions
---------
* **OAT (S1)**: row 0 is the all-mid-point run; rows ``1 + 2 i`` and ``2 + 2 i`` put
  input ``i`` at its lower and upper bound with the others at their mid-points.  For the
  11 column inputs that is 22 + 1 = 23 rows.  :func:`oat_labels` names each row.
* **Sobol' (S2)**: :func:`SALib.sample.sobol.sample` with ``calc_second_order=True`` and
  scrambling, which SALib builds from ``scipy.stats.qmc.Sobol(d=2d, seed=seed)``: base
  point ``k`` gives ``A_k`` (first d columns) and ``B_k`` (last d columns) and SALib
  writes the ``2d + 2`` rows ``A_k, AB_k1..AB_kd, BA_k1..BA_kd, B_k`` contiguously.  The
  layout is therefore *keyed by base index*, and because a seeded Sobol' stream yields the
  same first N points whether N or 2N are drawn, the design of base size N is exactly the
  first ``N (2d + 2)`` rows of the design of base size 2N (checked bit for bit in the
  tests and again by :func:`extend_sobol_design` on every extension).  Doubling a study
  therefore reuses all finished runs, and any prefix ``N' (2d + 2)`` of a design is itself
  a valid Saltelli design (used by the convergence analysis).  SALib's sampler was used as
  is; no home-made Saltelli matrix was needed.
* Sobol' base sizes should be powers of two (balance properties of the sequence); other
  sizes are accepted with SALib's warning, since the published study used N = 10,000.
* **LHS (S3)**: ``scipy.stats.qmc.LatinHypercube(d, rng=seed)``; one point per stratum in
  every dimension.  Rows are in scipy's random order, so a prefix of an LHS design is a
  plain uniform random sample (not stratified), which the surrogate uses for its
  runs-needed search.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .inputs import InputTable

__all__ = [
    "SAMPLERS",
    "Design",
    "oat_design",
    "oat_labels",
    "sobol_design",
    "sobol_rows",
    "sobol_base_size",
    "sobol_prefix",
    "extend_sobol_design",
    "lhs_design",
    "make_design",
    "PrefixMismatchError",
]

SamplerName = Literal["oat", "sobol", "lhs"]
SAMPLERS: tuple[str, ...] = ("oat", "sobol", "lhs")


class PrefixMismatchError(RuntimeError):
    """An extended design does not start with the existing one (would waste finished runs)."""


@dataclass(frozen=True)
class Design:
    """A sample matrix with how it was made (``n`` is the Sobol' base size for sobol)."""

    sampler: str
    n: int
    seed: int | None
    matrix: np.ndarray

    @property
    def n_rows(self) -> int:
        return int(self.matrix.shape[0])


# Largest Sobol' base size N accepted (runs = N (2d + 2)).
MAX_SOBOL_N = 2**20


def oat_design(table: InputTable) -> np.ndarray:
    """All-mid-point row, then each input at its lower and its upper bound (2d + 1 rows)."""
    d = len(table)
    mid = table.mid
    rows = [mid.copy()]
    for i in range(d):
        for bound in (table.lower[i], table.upper[i]):
            r = mid.copy()
            r[i] = bound
            rows.append(r)
    return np.vstack(rows)


def oat_labels(table: InputTable) -> list[tuple[str | None, str]]:
    """``(input name or None, "mid" | "lower" | "upper")`` for each row of :func:`oat_design`."""
    labels: list[tuple[str | None, str]] = [(None, "mid")]
    for name in table.names:
        labels += [(name, "lower"), (name, "upper")]
    return labels


def sobol_rows(n: int, d: int) -> int:
    """Rows of a second-order Saltelli design of base size ``n``: ``n (2d + 2)``."""
    return n * (2 * d + 2)


def sobol_base_size(n_rows: int, d: int) -> int:
    """Inverse of :func:`sobol_rows` (``ValueError`` if ``n_rows`` is not a multiple)."""
    step = 2 * d + 2
    if n_rows % step:
        raise ValueError(f"{n_rows} rows is not a multiple of 2d+2 = {step}")
    return n_rows // step


def sobol_design(table: InputTable, n: int, seed: int) -> np.ndarray:
    """Saltelli design with second order, base size ``n``, scrambled Sobol' with ``seed``."""
    from SALib.sample import sobol as salib_sobol

    if n < 1:
        raise ValueError(f"Sobol' base size must be >= 1 (got {n})")
    with warnings.catch_warnings():
        # SALib warns for non powers of two; make_design/the CLI report that once.
        warnings.filterwarnings("ignore", message=".*balance properties.*")
        matrix = salib_sobol.sample(table.salib_problem(), n, calc_second_order=True, scramble=True, seed=seed)
    return np.ascontiguousarray(matrix, dtype=np.float64)


def sobol_prefix(matrix: np.ndarray, n: int, d: int) -> np.ndarray:
    """The rows of ``matrix`` forming the Saltelli design of base size ``n``."""
    rows = sobol_rows(n, d)
    if rows > matrix.shape[0]:
        raise ValueError(f"base size {n} needs {rows} rows, design has {matrix.shape[0]}")
    return matrix[:rows]


def extend_sobol_design(table: InputTable, existing: np.ndarray, n_new: int, seed: int) -> np.ndarray:
    """The design of base size ``n_new``, checked to start bit for bit with ``existing``."""
    new = sobol_design(table, n_new, seed)
    k = existing.shape[0]
    if k > new.shape[0] or not np.array_equal(new[:k], existing):
        raise PrefixMismatchError(
            "the regenerated Sobol' design does not start with the existing samples "
            "(different SALib/scipy version or seed?); refusing to extend"
        )
    return new


def lhs_design(table: InputTable, n: int, seed: int) -> np.ndarray:
    """Latin hypercube of ``n`` points (scipy, scrambled within strata, seeded)."""
    from scipy.stats import qmc  # lazy: scipy.stats costs ~1 s to import

    if n < 1:
        raise ValueError(f"LHS size must be >= 1 (got {n})")
    unit = qmc.LatinHypercube(d=len(table), rng=np.random.default_rng(seed)).random(n)
    return np.ascontiguousarray(table.scale(unit), dtype=np.float64)


def is_power_of_two(n: int) -> bool:
    return n >= 1 and (n & (n - 1)) == 0


def make_design(sampler: str, table: InputTable, n: int | None, seed: int | None) -> Design:
    """Dispatch on sampler name; ``n`` is ignored (must be None) for ``oat``."""
    if sampler == "oat":
        if n is not None:
            raise ValueError(f"n: not used by sampler oat (its size is fixed at 2d+1 = {2 * len(table) + 1})")
        m = oat_design(table)
        return Design("oat", m.shape[0], seed, m)
    if n is None or seed is None:
        raise ValueError(f"sampler {sampler} needs n and seed")
    if sampler == "sobol":
        return Design("sobol", n, seed, sobol_design(table, n, seed))
    if sampler == "lhs":
        return Design("lhs", n, seed, lhs_design(table, n, seed))
    raise ValueError(f"sampler: must be one of {', '.join(SAMPLERS)} (got {sampler!r})")
