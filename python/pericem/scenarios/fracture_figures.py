"""Figures of the fracture verification (A4, A5), as PNG files.

- `a4_curves`: force-displacement curves of the A4 resolutions on one plot, peaks
  marked, and where a run ended in a classified solver failure, the failed increment
  (its reaction is that of a non-equilibrium iterate, so it is drawn as a dotted line,
  not as a point of the curve).
- `a4_crack`: damage around the notch at the end of an A4 run (the crack path), with
  the notch and the no-fail zone of the load pin outlined. Reference configuration:
  at the end of a failed run the displacement is a failed Newton iterate.
- `a5_curves`: mean stress against mean axial strain for A5 cases (nominal, no
  compressive limit, no tensile limit), splitting onset and peak marked.
- `a5_damage`: the A5 damage field on the deformed specimen (last converged state),
  displacements magnified so that the barrelling is visible, undeformed outline dashed.
- `make_all`: runs the cases and writes every figure into a folder.

Each function takes the dicts returned by `notched_bending.run` / `compression.run`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..provenance import savefig


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def a4_curves(res_by_s: dict[float, dict], path) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for s, r in sorted(res_by_s.items(), reverse=True):
        (line,) = ax.plot(
            np.concatenate([[0.0], r["displacement"]]) * 1e3,
            np.concatenate([[0.0], r["force"]]) * 1e3,
            "-",
            lw=1.2,
            label=f"s = {s:.3g} cm: F_peak = {r['peak_force'] * 1e3:.3f} MPa cm, K_I = {r['K_I'] * 1e3:.2f} MPa cm^1/2",
        )
        ax.plot([r["peak_displacement"] * 1e3], [r["peak_force"] * 1e3], "o", color=line.get_color(), ms=4)
        if r.get("failure_displacement") is not None:
            ax.axvline(r["failure_displacement"] * 1e3, color=line.get_color(), ls=":", lw=1)
    ax.set_xlabel("centre displacement U [1e-3 cm]")
    ax.set_ylabel("force per thickness F [MPa cm]")
    ax.set_title("A4: notched three-point bending (dotted: increment that failed)", fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    savefig(fig, path, dpi=150)
    plt.close(fig)
    return Path(path)


def a4_crack(res: dict, path, half_width: float = 6.0) -> Path:
    from . import bending
    from .notched_bending import NOTCH_DEPTH

    plt = _plt()
    r = res["result"]
    p = r.points
    sel = np.abs(p[:, 0] - bending.LOAD_X) < half_width
    fig, ax = plt.subplots(figsize=(7, 5.2))
    sc = ax.scatter(
        p[sel, 0], p[sel, 1], c=r.damage[sel], s=max(2.0, 40 * res["spacing"] ** 2), cmap="inferno_r", vmin=0, vmax=0.6
    )
    fig.colorbar(sc, ax=ax, label="damage", shrink=0.8)
    ax.plot([bending.LOAD_X, bending.LOAD_X], [0, NOTCH_DEPTH], "c-", lw=2, label="notch")
    rad = res.get("no_fail_radius", 1.5)
    t = np.linspace(np.pi, 2 * np.pi, 60)
    ax.plot(
        bending.LOAD_X + rad * np.cos(t),
        bending.HEIGHT + rad * np.sin(t),
        "g--",
        lw=1,
        label=f"no-fail zone r = {rad:g}",
    )
    ax.set_aspect("equal")
    ax.set_xlim(bending.LOAD_X - half_width, bending.LOAD_X + half_width)
    ax.set_ylim(-0.3, bending.HEIGHT + 0.3)
    end = res.get("failure") or "stop rule after the drop"
    ax.set_title(f"A4 crack path, s = {res['spacing']:.3g} cm, end of run ({end})", fontsize=10)
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    savefig(fig, path, dpi=150)
    plt.close(fig)
    return Path(path)


def a5_curves(results: dict[str, dict], path) -> Path:
    from .compression import HEIGHT, LAYER

    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    free_length = HEIGHT - 2 * LAYER
    for i, (label, r) in enumerate(results.items()):
        strain = r["displacement"] / free_length
        # the first case is drawn wide underneath: the others coincide with it up to its peak
        (line,) = ax.plot(
            strain * 1e3,
            r["mean_stress"] * 1e3,
            "-",
            lw=3.0 if i == 0 else 1.1,
            alpha=0.6 if i == 0 else 1.0,
            label=f"{label}: peak {r['peak_stress'] * 1e3:.1f} MPa",
            zorder=1 if i == 0 else 2,
        )
        if r["splitting_onset"]:
            o = r["splitting_onset"]
            ax.plot([o["displacement"] / free_length * 1e3], [o["stress"] * 1e3], "v", color=line.get_color(), ms=5)
    ax.axhline(
        results[next(iter(results))]["sigma_c_target"] * 1e3, color="k", ls="--", lw=0.8, label="sigma_c = 35 MPa"
    )
    ax.set_xlabel("top displacement / free height [1e-3]")
    ax.set_ylabel("mean stress [MPa]")
    ax.set_title("A5: compression 4 x 8 (triangles: first bond broken)", fontsize=10)
    ax.legend(fontsize=7)
    fig.tight_layout()
    savefig(fig, path, dpi=150)
    plt.close(fig)
    return Path(path)


def a5_damage(res: dict, path, magnify: float | None = None) -> Path:
    from .compression import HEIGHT, WIDTH, converged_state

    plt = _plt()
    r = converged_state(res)
    p, u = r.points, r.u
    if magnify is None:
        bulge = np.abs(u[:, 0] - np.median(u[:, 0])).max()
        magnify = 0.08 * WIDTH / bulge if bulge > 0 else 1.0
    x = p + magnify * u
    fig, ax = plt.subplots(figsize=(4.2, 6.4))
    sc = ax.scatter(
        x[:, 0], x[:, 1], c=r.damage, s=max(2.0, 60 * res["spacing"] ** 2), cmap="inferno_r", vmin=0, vmax=0.6
    )
    ax.plot([0, WIDTH, WIDTH, 0, 0], [0, 0, HEIGHT, HEIGHT, 0], "k--", lw=0.7)
    fig.colorbar(sc, ax=ax, label="damage", shrink=0.8)
    ax.set_aspect("equal")
    ax.set_title(
        f"A5 damage, s = {res['spacing']:g} cm, U = {r.load_factor[-1] * 1e3:.2f}e-3 cm\n"
        f"displacements x {magnify:.0f} (dashed: undeformed)",
        fontsize=9,
    )
    fig.tight_layout()
    savefig(fig, path, dpi=150)
    plt.close(fig)
    return Path(path)


def make_all(outdir, spacings=(1.0, 0.5), a5_spacing: float = 0.5, refine: int = 1) -> list[Path]:
    """Runs A4 at `spacings` and A5 (nominal, no compressive limit, no tensile limit)
    and writes the figures; returns their paths."""
    from . import compression, notched_bending

    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    a4 = {s: notched_bending.run(s, refine=refine) for s in spacings}
    finest = a4[min(a4)]
    a5 = {
        "nominal C_c": compression.run(a5_spacing),
        "no compressive limit": compression.run(a5_spacing, compression_limit=False),
        "no tensile limit (no splitting)": compression.run(a5_spacing, tension_limit=False),
    }
    return [
        a4_curves(a4, out / "a4_curves.png"),
        a4_crack(finest, out / "a4_crack.png"),
        a5_curves(a5, out / "a5_curves.png"),
        a5_damage(a5["nominal C_c"], out / "a5_damage.png"),
        a5_damage(a5["no compressive limit"], out / "a5_damage_no_compressive_limit.png"),
    ]
