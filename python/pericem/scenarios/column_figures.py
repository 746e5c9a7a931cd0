"""Pictures of the attacked column: damage, water w and solid state c at first
breakage, in between, and at total failure (deformation magnified)."""

from __future__ import annotations

import numpy as np

from ..fields import damage
from ..provenance import savefig
from . import column
from .column_output import mechanical_bonds


def damage_from_intact(spec: dict, intact: np.ndarray) -> np.ndarray:
    X, bonds, mech_bond = mechanical_bonds(spec)
    return damage(len(X), bonds, mech_bond, intact)


def run_with_snapshots(**options):
    """Nominal run twice: once for t_f and t_F, once with snapshots around the collapse.

    The second run keeps the first breakage, two times before collapse (t_F - 0.02 and
    t_F - 0.006 yr, on the 0.002 yr solve grid, where they fall after t_f) and the last
    equilibrium before t_F: the damage field at three times around collapse, as
    SCENARIOS.md C's picture shows it."""
    first = column.run(**options)
    times = []
    if first.t_f is not None and first.t_F is not None:
        times = [round(first.t_F - d, 3) for d in (0.02, 0.006) if first.t_F - d > first.t_f]
    spec = column.spec(snapshot_times=times, **options)
    from ..coupled import run_coupled

    return spec, run_coupled(spec)


def plot(spec: dict, result, path, magnify: float = 200.0) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    order = {"first_breakage": 0, "last_equilibrium": 2, "failure": 3}
    snaps = sorted(result.snapshots, key=lambda s: (s["time"], order.get(s["label"], 1)))
    snaps = [s for s in snaps if s["label"] != "failure"] or snaps
    fig, axes = plt.subplots(3, len(snaps), figsize=(2.0 * len(snaps) + 1, 9), squeeze=False)
    X = result.points
    for k, s in enumerate(snaps):
        x = X + magnify * s["u"]
        fields = (("damage", damage_from_intact(spec, s["intact"]), 0, 0.5), ("w", s["w"], 0, 1), ("c", s["c"], 0, 1))
        for row, (name, v, lo, hi) in enumerate(fields):
            ax = axes[row][k]
            sc = ax.scatter(
                x[:, 0], x[:, 1], c=v, s=4, vmin=lo, vmax=hi, cmap="viridis" if name != "damage" else "inferno_r"
            )
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            if row == 0:
                label = "snapshot" if s["label"].startswith("t=") else s["label"].replace("_", " ")
                ax.set_title(f"{label}\nt = {s['time']:.3f} yr", fontsize=8)
            if k == 0:
                ax.set_ylabel(name)
            if k == len(snaps) - 1:
                fig.colorbar(sc, ax=ax, shrink=0.6)
    fig.suptitle(
        f"column: t_f = {result.t_f:.3f} yr, t_F = {result.t_F:.3f} yr ({result.criterion}); u x {magnify:g}",
        fontsize=9,
    )
    savefig(fig, path, dpi=150)
    plt.close(fig)
