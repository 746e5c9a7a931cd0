"""B: the notched beam under chemical attack (SCENARIOS.md part B).

The A4 beam (80 x 10, span 64, notch a = 1 cm), nominal degradation-dependent
properties, water held at w = 1 on the points bordering the notch (within s of the slit
below its tip), loaded by centre displacement in equal increments; each increment
carries m = duration / (increments dt) transport half-step pairs (dt = 0.01 yr), so the
test duration sets the loading rate; m = 0 is the instantaneous test. The published
window is U = 0.001 cm in 80 increments; `window` extends it at the same increments
per unit displacement (and so the same rate).

Decision: displacement control, so the Newton matrix drops the initial-stress term of
compressed bonds (`drop_compressive_geometric_stiffness`): with shrinkage the degraded
zone shatters (d_alpha = 0.002 is about 25 times lambda_max) and isolated points held by
compressed bonds are locally unstable; with the exact tangent the run stopped at a
non-positive pivot after a few increments. The equilibrium equations are unchanged.
"""

from __future__ import annotations

import numpy as np

from .. import coefficients as _coefficients
from ..coupled import run_coupled
from ..materials import NOMINAL
from ..problem import disk, pin, problem, rectangle, slider_pin, slit
from . import bending

DURATIONS = (0.0, 4.0, 8.0, 16.0, 32.0, 48.0, 64.0)
SHRINKAGE = {"none": 0.0, "full": 0.002, "reduced": 0.0004}
DT = 0.01
PUBLISHED_WINDOW, PUBLISHED_INCREMENTS = 0.001, 80


def spec(duration: float, d_alpha: float, spacing: float = 0.5, window: float = PUBLISHED_WINDOW,
         no_fail_radius: float = 1.5, snapshot_every: int | None = None) -> dict:
    increments = int(round(PUBLISHED_INCREMENTS * window / PUBLISHED_WINDOW))
    m = int(round(duration / (PUBLISHED_INCREMENTS * DT)))
    x = bending.LOAD_X
    notch = slit((x, -1.0), (x, 1.0), 0.1 * spacing)
    faces = rectangle(x - spacing, -1.0, x + spacing, 1.0)  # points bordering the slit below its tip
    supports = [slider_pin(n, disk(sx, 0.0, 1.0), (sx, 0.0), (1.0, 0.0), 0.0) for n, sx in zip(("left", "right"), bending.SUPPORTS)]
    prob = problem(
        rectangle(0, 0, bending.LENGTH, bending.HEIGHT), spacing,
        supports + [pin("load", disk(x, bending.HEIGHT, 1.0), (x, bending.HEIGHT), (0.0, -1.0))],
        material=NOMINAL.with_(d_alpha=d_alpha), coefficients=_coefficients.values(), slits=[notch],
        tension_limit=True, compression_limit=True,
        solver={"drop_compressive_geometric_stiffness": True},
        no_fail=[disk(sx, 0.0, no_fail_radius) for sx in bending.SUPPORTS] + [disk(x, bending.HEIGHT, no_fail_radius)],
    )
    return {
        "problem": prob,
        "transport": {"dt": DT, "half_steps": m, "sources": [faces], "infiltration": True},
        "run": {"t_max": 1e9, "load_start": 0.0, "load_increment": window / increments, "max_cycles": increments,
                "stop_at_failure": True, "record_cycles": True, "snapshot_every_cycles": snapshot_every},
    }


def run(duration: float, d_alpha: float, **kw) -> dict:
    sp = spec(duration, d_alpha, **kw)
    r = run_coupled(sp)
    cyc = r.cycles
    force = -cyc["reactions"][:, 2, 1] if cyc else np.zeros(0)
    return {"duration": duration, "d_alpha": d_alpha, "displacement": cyc["load"] if cyc else np.zeros(0),
            "force": force, "broken": cyc["broken"] if cyc else np.zeros(0), "criterion": r.criterion,
            "stats": r.stats, "result": r, "spec": sp}


def plot_panels(runs: dict, path, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = {k: v for k, v in SHRINKAGE.items() if any(key[0] == k for key in runs)}
    fig, axes = plt.subplots(1, len(cases), figsize=(4.5 * len(cases) + 1, 3.8), sharey=True, squeeze=False)
    axes = axes[0]
    for ax, (case, da) in zip(axes, cases.items()):
        for t in DURATIONS:
            r = runs.get((case, t))
            if r is not None:
                ax.plot(r["displacement"] * 1e3, r["force"] * 1e3, lw=1, label=f"{t:g} yr")
        ax.set_title(f"shrinkage {case} (d_alpha = {da:g})")
        ax.set_xlabel("U [1e-3 cm]")
    axes[0].set_ylabel("F [MPa cm]")
    axes[-1].legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
