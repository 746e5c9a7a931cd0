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
from ..provenance import savefig
from . import bending

DURATIONS = (0.0, 4.0, 8.0, 16.0, 32.0, 48.0, 64.0)
SHRINKAGE = {"none": 0.0, "full": 0.002, "reduced": 0.0004}
DT = 0.01
PUBLISHED_WINDOW, PUBLISHED_INCREMENTS = 0.001, 80


def spec(
    duration: float,
    d_alpha: float,
    spacing: float = 0.5,
    window: float = PUBLISHED_WINDOW,
    no_fail_radius: float = 1.5,
    snapshot_every: int | None = None,
) -> dict:
    increments = int(round(PUBLISHED_INCREMENTS * window / PUBLISHED_WINDOW))
    m = int(round(duration / (PUBLISHED_INCREMENTS * DT)))
    x = bending.LOAD_X
    notch = slit((x, -1.0), (x, 1.0), 0.1 * spacing)
    faces = rectangle(x - spacing, -1.0, x + spacing, 1.0)  # points bordering the slit below its tip
    supports = [
        slider_pin(n, disk(sx, 0.0, 1.0), (sx, 0.0), (1.0, 0.0), 0.0)
        for n, sx in zip(("left", "right"), bending.SUPPORTS)
    ]
    prob = problem(
        rectangle(0, 0, bending.LENGTH, bending.HEIGHT),
        spacing,
        supports + [pin("load", disk(x, bending.HEIGHT, 1.0), (x, bending.HEIGHT), (0.0, -1.0))],
        material=NOMINAL.with_(d_alpha=d_alpha),
        coefficients=_coefficients.values(),
        slits=[notch],
        tension_limit=True,
        compression_limit=True,
        solver={"drop_compressive_geometric_stiffness": True},
        no_fail=[disk(sx, 0.0, no_fail_radius) for sx in bending.SUPPORTS] + [disk(x, bending.HEIGHT, no_fail_radius)],
    )
    return {
        "problem": prob,
        "transport": {"dt": DT, "half_steps": m, "sources": [faces], "infiltration": True},
        "run": {
            "t_max": 1e9,
            "load_start": 0.0,
            "load_increment": window / increments,
            "max_cycles": increments,
            "stop_at_failure": True,
            "record_cycles": True,
            "snapshot_every_cycles": snapshot_every,
        },
    }


def run(duration: float, d_alpha: float, **kw) -> dict:
    sp = spec(duration, d_alpha, **kw)
    r = run_coupled(sp)
    cyc = r.cycles
    force = -cyc["reactions"][:, 2, 1] if cyc else np.zeros(0)
    return {
        "duration": duration,
        "d_alpha": d_alpha,
        "displacement": cyc["load"] if cyc else np.zeros(0),
        "force": force,
        "broken": cyc["broken"] if cyc else np.zeros(0),
        "criterion": r.criterion,
        "stats": r.stats,
        "result": r,
        "spec": sp,
    }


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
    savefig(fig, path, dpi=150)
    plt.close(fig)


# The stated interval (SCENARIOS.md B): snapshots every 0.000125 cm of load-point displacement.
# With the published 80 increments of 0.001/80 = 1.25e-5 cm, that is every 10 increments, which
# is what `snapshot_every=10` gives (checked: it matches the spec, nothing to change).
SNAPSHOT_INTERVAL = 0.000125
SNAPSHOT_EVERY = int(round(SNAPSHOT_INTERVAL / (PUBLISHED_WINDOW / PUBLISHED_INCREMENTS)))
F11_SCALE = 1e-5  # the spec's stated colour scale for F_11 - 1 (-1e-5 to 1e-5)


def _snapshot_cycle(snp: dict, run: dict) -> int | None:
    """Index into the run's cycle records of the increment a snapshot was taken at."""
    label = str(snp.get("label", ""))
    if label.startswith("cycle="):
        try:
            k = int(label.split("=", 1)[1]) - 1
        except ValueError:
            k = None
        if k is not None and 0 <= k < len(run["displacement"]):
            return k
    t = run["result"].cycles.get("time") if run["result"].cycles else None
    if t is not None and len(t):
        hits = np.flatnonzero(np.isclose(t, snp["time"], rtol=0, atol=1e-9))
        if len(hits) == 1:
            return int(hits[0])
    return None


def _segments_cross(p, q, a, b) -> np.ndarray:
    """Whether the segments p-q (arrays of endpoints) properly cross the segment a-b."""

    def orient(u, v, w):
        return (v[..., 0] - u[..., 0]) * (w[..., 1] - u[..., 1]) - (v[..., 1] - u[..., 1]) * (w[..., 0] - u[..., 0])

    a, b = np.asarray(a, float), np.asarray(b, float)
    return (orient(p, q, a) * orient(p, q, b) < 0) & (orient(a, b, p) * orient(a, b, q) < 0)


def snapshot_fields(run: dict) -> tuple[np.ndarray, list[dict]]:
    """(points, per-snapshot dicts with w, F11 - 1, the cycle index, U and F) of one run."""
    from ..fields import deformation_gradient
    from ..problem import build_body

    res = run["result"]
    bb = run["spec"]["problem"]["body"]
    bonds = build_body(bb["shape"], bb["spacing"], bb["neighbours"], bb["slits"])["bonds"]
    out = []
    for snp in res.snapshots:
        F = deformation_gradient(res.points, bonds, snp["u"])
        k = _snapshot_cycle(snp, run)
        out.append(
            {
                "label": snp.get("label", ""),
                "time": float(snp["time"]),
                "w": np.asarray(snp["w"]),
                "f11": F[:, 0, 0] - 1.0,
                "cycle": k,
                "U": None if k is None else float(run["displacement"][k]),
                "force": None if k is None else float(run["force"][k]),
            }
        )
    return res.points, out


def plot_snapshots(run: dict, path, title: str, max_panels: int = 6, f11_limit: float | None = F11_SCALE) -> dict:
    """Field snapshots of one `run(..., snapshot_every=...)`: one row per snapshot (up to
    ``max_panels``, evenly chosen, first and last always), columns w (0..1) and F_11 - 1
    (diverging, symmetric about 0, one scale for the whole figure: the spec's +-1e-5 by
    default, or +-max|F_11 - 1| over the drawn rows with ``f11_limit=None``; values beyond
    the scale saturate, the colour bar's arrows say so). Returns the key numbers per drawn
    snapshot."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.tri as mtri

    points, snaps = snapshot_fields(run)
    if not snaps:
        raise ValueError("the run has no snapshots: run it with snapshot_every")
    n = len(snaps)
    k = max(1, min(max_panels, n))
    rows = [0] if k == 1 or n == 1 else sorted(set(np.round(np.linspace(0, n - 1, k)).astype(int).tolist()))
    drawn = [snaps[i] for i in rows]
    fmax = max(float(np.abs(s["f11"]).max()) for s in drawn)
    lim = float(f11_limit) if f11_limit is not None else (fmax if fmax > 0 else 1.0)

    # triangulate the points, dropping triangles that bridge a slit (the notch)
    tri = mtri.Triangulation(points[:, 0], points[:, 1])
    t = tri.triangles
    bad = np.zeros(len(t), bool)
    for sl in run["spec"]["problem"]["body"].get("slits") or []:
        for e0, e1 in ((0, 1), (1, 2), (2, 0)):
            bad |= _segments_cross(points[t[:, e0]], points[t[:, e1]], sl["a"], sl["b"])
    tri.set_mask(bad)

    xmin, ymin = points.min(0)
    xmax, ymax = points.max(0)
    aspect = (ymax - ymin) / max(xmax - xmin, 1e-12)
    panel_w = 5.6
    fig, axes = plt.subplots(
        len(drawn),
        2,
        figsize=(2 * panel_w + 1.6, len(drawn) * (panel_w * aspect + 0.45) + 0.9),
        squeeze=False,
        layout="constrained",
    )
    for row, s in zip(axes, drawn):
        im_w = row[0].tripcolor(tri, s["w"], shading="gouraud", cmap="Blues", vmin=0.0, vmax=1.0)
        im_f = row[1].tripcolor(tri, s["f11"], shading="gouraud", cmap="RdBu_r", vmin=-lim, vmax=lim)
        lab = f"{s['label']}, t = {s['time']:.3g} yr"
        if s["U"] is not None:
            lab += f", U = {s['U']:.4g} cm, F = {1e3 * s['force']:.3g}e-3 MPa cm"
        for ax, name in zip(row, ("w", "F11 - 1")):
            ax.set_aspect("equal")
            ax.set_xlim(xmin, xmax)
            ax.set_ylim(ymin, ymax)
            ax.tick_params(labelsize=6)
            ax.set_title(f"{name}: {lab}", fontsize=7)
        row[1].text(
            0.99,
            0.95,
            f"[{s['f11'].min():.2g}, {s['f11'].max():.2g}]",
            transform=row[1].transAxes,
            ha="right",
            va="top",
            fontsize=6,
        )
    bar = {"shrink": min(1.0, 3.0 / len(drawn)) if len(drawn) > 3 else 1.0, "aspect": 12, "pad": 0.01}
    fig.colorbar(im_w, ax=axes[:, 0].tolist(), label="w", **bar)
    fig.colorbar(im_f, ax=axes[:, 1].tolist(), label="F11 - 1", extend="both" if fmax > lim else "neither", **bar)
    every = run["spec"]["run"].get("snapshot_every_cycles")
    interval = None if not every else float(run["spec"]["run"]["load_increment"]) * every
    cap = f"snapshots every {interval:.4g} cm of load-point displacement" if interval is not None else "snapshots"
    cap += f" ({len(drawn)} of {n} shown); w scale 0..1; F11 - 1 scale +-{lim:.2g}"
    if fmax > lim:
        cap += f" (saturated: max |F11 - 1| = {fmax:.2g})"
    fig.suptitle(f"{title}\n{cap}", fontsize=9)
    savefig(fig, path, dpi=130)
    plt.close(fig)
    return {
        "interval_cm": interval,
        "f11_limit": lim,
        "shown": len(drawn),
        "total": n,
        "snapshots": [
            {
                "label": s["label"],
                "time": s["time"],
                "U": s["U"],
                "max_w": float(s["w"].max()),
                "mean_w": float(s["w"].mean()),
                "min_f11": float(s["f11"].min()),
                "max_f11": float(s["f11"].max()),
            }
            for s in drawn
        ],
    }
