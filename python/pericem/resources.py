"""A run's size, memory and time, estimated from its lattice before any is built.

A lattice of spacing s has two points per s x s cell (discretization/lattice.rs), so a
W x H rectangle holds ((2W/s + 1)(2H/s + 1) + 1) / 2 points when s divides it. The
horizon holds N neighbours, so h = s sqrt(N / (2 pi)) (discretization/horizon.rs:
pi h^2 * 2/s^2 = N), and a point within h of the boundary misses the neighbours
outside: of the N/2 bonds per point a fraction (2 / (3 pi)) h P / A is lost (P the
perimeter, A the area; the continuum count of pairs within h in a rectangle). The
stiffness is factored in a band ordering along the body's long axis (solvers/mechanics.rs,
solvers/linalg/envelope.rs): every row of the factor reaches back over the unknowns of a strip
h high across the short side w, so the factor holds about
ENVELOPE_FILL * unknowns * 4 w m / s entries (m = h/s, 2 unknowns a point).

Measured (2-core AMD EPYC VM, 2026-12-22, the core built that day; the column to
failure with subcycle = true; memory: the peak RSS (VmHWM) over the run less the peak
before it; bonds and factor entries from the run's stats):

    N    s      bonds    factor entries  memory    wall   factorizations
    20   0.5     7,346       87,252       6.6 MB   0.44 s      88
    44   1/3    35,676      459,534      26.7 MB   9.0 s      505
    20   0.25   30,050      641,495      32.5 MB   3.2 s      205
    80   0.25  113,758    1,451,319      77.4 MB  58.4 s      694
    20   0.125 121,538    4,903,367     164.3 MB  44.7 s      216

and to t = 0.1 yr only (fewer broken bonds, so less memory): N = 120, s = 0.2: 264,962
bonds, 3,216,889 entries, 152.5 MB; N = 80, s = 0.25: 70.0 MB; N = 20, s = 0.1: 190,322
bonds, 8,755,123 entries, 191.8 MB, 47 s. The predicted bonds are within 3 % of these
and the factor entries within 15 % (the band ordering's fill is 0.79 to 1.00 of the
envelope estimate). Memory, a least-squares fit to the five runs to failure: 18 bytes
a factor entry (fitted with faer's factor storage allocated beside the envelope factor;
the solver now allocates only the backend it uses, so this term errs high),
400 bytes a bond and 1,500 bytes an unknown (work vectors and the low-rank columns of
the broken bonds). From the predicted sizes this gives 0.97-1.04 of the measured
memory of the runs to failure and 1.07-1.57 of the shorter runs.
Time: a factorization with its Newton solves and assembly costs 0.23 ns per unknowns *
bandwidth^2 plus 0.25 us a bond (0.63-1.5x of the measured time per factorization), and
a run to failure takes about 10 N factorizations (88-694 measured: within 2.3x); the
transport costs 8 ns a bond and cycle up to t_max. So the time is an estimate of a run
that fails like the nominal one, good to a factor of about 2-3, and the memory to
about 1.5.

Limits: a run is refused when its memory estimate exceeds the memory available
(MemAvailable of /proc/meminfo, or PERICEM_MEMORY_BUDGET_MB where set, which may
raise or lower it), or when PERICEM_TIME_BUDGET_S is set and its time estimate
exceeds it. There is no time limit by default.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from .scenarios import geometry

#: bytes per entry of the factor, per bond and per unknown (fitted, see above)
BYTES_PER_FACTOR_ENTRY = 18.0
BYTES_PER_BOND = 400.0
BYTES_PER_UNKNOWN = 1500.0
#: measured factor entries / envelope estimate (0.79-1.00)
ENVELOPE_FILL = 0.9
#: seconds per unknowns * bandwidth^2 of a factorization, and per bond and factorization
SECONDS_PER_FACTOR_UNIT = 0.23e-9
SECONDS_PER_BOND_FACTORIZATION = 0.25e-6
#: seconds per bond and coupling cycle of the transport
SECONDS_PER_BOND_CYCLE = 8e-9
#: factorizations of a run to failure per neighbour of the horizon
FACTORIZATIONS_PER_NEIGHBOUR = 10

MEMORY_ENV = "PERICEM_MEMORY_BUDGET_MB"
TIME_ENV = "PERICEM_TIME_BUDGET_S"


class ResourceError(ValueError):
    """A run that would not fit the machine's memory or the time budget (exit 2)."""


@dataclass(frozen=True)
class Estimate:
    """What a run needs: its lattice's points, bonds, unknowns and factor entries, and
    the memory [bytes] and time [s] these take (module docstring for the constants)."""

    points: int
    bonds: int
    unknowns: int
    factor_entries: int
    memory_bytes: float
    seconds: float

    def describe(self) -> str:
        """One line: the sizes and the estimates."""
        return (
            f"{self.points:,} points, {self.bonds:,} bonds, {self.factor_entries:,} factor entries: "
            f"about {_bytes(self.memory_bytes)} and {_seconds(self.seconds)}"
        )


def _bytes(b: float) -> str:
    for unit, size in (("GB", 1e9), ("MB", 1e6)):
        if b >= size:
            return f"{b / size:.3g} {unit}"
    return f"{b / 1e3:.3g} kB"


def _seconds(t: float) -> str:
    for unit, size in (("days", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if t >= size:
            return f"{t / size:.3g} {unit}"
    return f"{t:.3g} s"


def rectangle_points(width: float, height: float, spacing: float) -> int:
    """Points of the two-points-per-cell lattice of a `width` x `height` rectangle
    whose sides `spacing` divides (exact; discretization/lattice.rs)."""
    a, b = round(2 * width / spacing) + 1, round(2 * height / spacing) + 1
    return (a * b + 1) // 2


def horizon_ratio(neighbours: int) -> float:
    """m = h / s of an N-neighbour horizon: pi m^2 s^2 * 2 / s^2 = N (discretization/horizon.rs)."""
    return math.sqrt(neighbours / (2.0 * math.pi))


def estimate(
    points: int,
    area: float,
    perimeter: float,
    short_side: float,
    spacing: float,
    neighbours: int,
    *,
    factorizations: float,
    cycles: float = 0.0,
) -> Estimate:
    """The estimate for a body of `points` lattice points, `area` [cm^2], `perimeter`
    [cm] and band width `short_side` [cm] (the side across the band ordering), with
    `factorizations` of the stiffness and `cycles` transport cycles."""
    m = horizon_ratio(neighbours)
    h = m * spacing
    bonds = int(points * neighbours / 2 * max(0.0, 1.0 - 2.0 / (3.0 * math.pi) * h * perimeter / area))
    unknowns = 2 * points
    bandwidth = min(unknowns, ENVELOPE_FILL * 4.0 * short_side * m / spacing)
    entries = int(unknowns * bandwidth)
    memory = BYTES_PER_FACTOR_ENTRY * entries + BYTES_PER_BOND * bonds + BYTES_PER_UNKNOWN * unknowns
    seconds = (
        factorizations * (SECONDS_PER_FACTOR_UNIT * unknowns * bandwidth**2 + SECONDS_PER_BOND_FACTORIZATION * bonds)
        + SECONDS_PER_BOND_CYCLE * bonds * cycles
    )
    return Estimate(points, bonds, unknowns, entries, memory, seconds)


def rectangle_estimate(
    width: float, height: float, spacing: float, neighbours: int, *, factorizations: float, cycles: float = 0.0
) -> Estimate:
    """`estimate` for a `width` x `height` rectangle."""
    return estimate(
        rectangle_points(width, height, spacing),
        width * height,
        2.0 * (width + height),
        min(width, height),
        spacing,
        neighbours,
        factorizations=factorizations,
        cycles=cycles,
    )


def column_estimate(
    width: float, height: float, spacing: float, neighbours: int, t_max: float, dt: float, half_steps: int
) -> Estimate:
    """A column run to failure (FACTORIZATIONS_PER_NEIGHBOUR * N factorizations) with
    its transport up to t_max (t_max / (dt * half_steps) cycles)."""
    return rectangle_estimate(
        width,
        height,
        spacing,
        neighbours,
        factorizations=FACTORIZATIONS_PER_NEIGHBOUR * neighbours,
        cycles=t_max / (dt * half_steps),
    )


def verification_estimate(scenario: str, spacing: float, neighbours: int) -> Estimate:
    """A verification run (static: a few factorizations) of `scenario`'s body."""
    if scenario == "shrinkage_cylinder":
        R_OUT = geometry.CYLINDER_R_OUT
        area = math.pi * R_OUT**2
        points = int(2.0 * area / spacing**2)
        # the band runs across chords whose mean length is pi R / 2
        return estimate(points, area, 2 * math.pi * R_OUT, math.pi * R_OUT / 2, spacing, neighbours, factorizations=3)
    if scenario == "tension":
        WIDTH, HEIGHT = geometry.TENSION_WIDTH, geometry.TENSION_HEIGHT
    else:
        WIDTH, HEIGHT = geometry.BEAM_LENGTH, geometry.BEAM_HEIGHT
    return rectangle_estimate(WIDTH, HEIGHT, spacing, neighbours, factorizations=3)


def _env_number(name: str) -> float | None:
    raw = os.environ.get(name)
    if raw is None or raw.strip() == "":
        return None
    try:
        v = float(raw)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and v > 0):
        raise ResourceError(f"${name}: {raw!r} is not a positive number")
    return v


def available_memory_bytes() -> float | None:
    """The memory a run may take: PERICEM_MEMORY_BUDGET_MB where set, else the
    kernel's MemAvailable (None where neither is known)."""
    mb = _env_number(MEMORY_ENV)
    if mb is not None:
        return mb * 1e6
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def time_budget_s() -> float | None:
    """PERICEM_TIME_BUDGET_S, or None (no time limit, the default)."""
    return _env_number(TIME_ENV)


def check(est: Estimate, what: str = "the run") -> Estimate:
    """Raise ResourceError, with the estimate in the message, when `est` exceeds the
    memory available or the time budget; else return it."""
    memory = available_memory_bytes()
    if memory is not None and est.memory_bytes > memory:
        limit = (
            f"${MEMORY_ENV} = {_bytes(memory)}"
            if os.environ.get(MEMORY_ENV, "").strip()
            else f"the {_bytes(memory)} available on this machine"
        )
        raise ResourceError(
            f"{what} needs about {_bytes(est.memory_bytes)} of memory, more than {limit} "
            f"({est.describe()}); use a coarser spacing or fewer neighbours"
        )
    budget = time_budget_s()
    if budget is not None and est.seconds > budget:
        raise ResourceError(
            f"{what} would take about {_seconds(est.seconds)}, more than ${TIME_ENV} = {budget:g} s "
            f"({est.describe()}); use a coarser spacing, fewer neighbours, or a larger budget"
        )
    return est
