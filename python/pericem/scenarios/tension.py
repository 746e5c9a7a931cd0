"""A2: plane-strain tension of a 4 x 8 specimen.

Bottom edge on rollers (u_y = 0), top edge displaced upward uniformly, one point group
at the bottom centre held horizontally (rigid motion), sides free. The interior
modulus E_yy = sigma_yy / eps_yy and in-plane Poisson ratio nu = -eps_xx / eps_yy are
measured in the central region: strain from the non-local deformation gradient (P8),
stress from the bond-force flux across a horizontal cut inside that region. Reference 1
is the exact homogeneous response of the lattice (its tensor C_ijkl); reference 2 the
isotropic plane-strain continuum, reported, not forced.
"""

from __future__ import annotations

import numpy as np

from .. import _core, coefficients as _coefficients
from ..materials import NOMINAL, pristine_only
from ..problem import disk, interior_traction, problem, rectangle, roller, solve_static
from ..provenance import savefig
from . import geometry
from .record import Record, relative, report

WIDTH, HEIGHT = geometry.TENSION_WIDTH, geometry.TENSION_HEIGHT


def lattice_moduli(neighbours: int, spacing: float, k: float) -> dict:
    """Uniaxial moduli and Poisson ratios of the lattice's exact homogeneous tensor,
    along a lattice axis and along 45 degrees (plane strain, in-plane)."""
    c1111, c1122, c2222, _, _ = (np.array(_core.lattice_stiffness(neighbours, spacing)) * k).tolist()
    C = np.array([[c1111, c1122, 0.0], [c1122, c2222, 0.0], [0.0, 0.0, c1122]])  # Voigt, C1212 = C1122
    S = np.linalg.inv(C)

    def along(theta: float) -> tuple[float, float]:
        c, s = np.cos(theta), np.sin(theta)
        inv_e = S[0, 0] * c**4 + (2 * S[0, 1] + S[2, 2]) * c**2 * s**2 + S[1, 1] * s**4
        e = 1.0 / inv_e
        nu = -(S[0, 1] * (c**4 + s**4) + (S[0, 0] + S[1, 1] - S[2, 2]) * c**2 * s**2) * e
        return e, nu

    e0, nu0 = along(0.0)
    e45, nu45 = along(np.pi / 4)
    return {
        "C1111": c1111,
        "C1122": c1122,
        "ratio": c1111 / c1122,
        "E_axis": e0,
        "nu_axis": nu0,
        "E_45": e45,
        "nu_45": nu45,
    }


def run(
    spacing: float = 0.5,
    neighbours: int = 20,
    strain: float = 1e-4,
    penalty_beta: float = 1e3,
    coefficients: dict | None = None,
) -> dict:
    coeffs = coefficients or _coefficients.values()
    layer = 0.6  # penalty layers: the points within 0.6 cm of the loaded edges
    spec = problem(
        rectangle(0, 0, WIDTH, HEIGHT),
        spacing,
        [
            roller("bottom", rectangle(-1, -1, WIDTH + 1, layer), (0, 1)),
            roller("top", rectangle(-1, HEIGHT - layer, WIDTH + 1, HEIGHT + 1), (0, 1), strain * HEIGHT),
            roller("hold_x", disk(WIDTH / 2, 0.0, 0.3 * spacing / 0.5), (1, 0)),
        ],
        neighbours=neighbours,
        material=pristine_only(NOMINAL),
        coefficients=coeffs,
        solver={"penalty_beta": penalty_beta},
    )
    res = solve_static(spec, [1.0])
    if res.failures[0] is not None:
        raise RuntimeError(f"A2 tension solve failed: {res.failures[0]}")
    x = res.points
    central = (np.abs(x[:, 0] - WIDTH / 2) < 0.6) & (np.abs(x[:, 1] - HEIGHT / 2) < 1.0)
    e11 = float((res.F[central, 0, 0] - 1).mean())
    e22 = float((res.F[central, 1, 1] - 1).mean())
    t = interior_traction(res, spec, HEIGHT / 2, (WIDTH / 2 - 1.0, WIDTH / 2 + 1.0))
    mean_stress = float(res.reaction("top")[0, 1] / WIDTH)
    surface = (np.abs(x[:, 0]) < 1e-9) & (np.abs(x[:, 1] - HEIGHT / 2) < 1.0)
    e = NOMINAL.E
    k = coeffs["c_k"] * e / res.info["horizon"]
    lat = lattice_moduli(neighbours, spacing, k)
    return {
        "E_interior": float(t[1] / e22),
        "nu_interior": -e11 / e22,
        "E_from_reaction": mean_stress / e22,
        "interior_stress": float(t[1]),
        "mean_stress": mean_stress,
        "surface_eps_xx_ratio": float((res.F[surface, 0, 0] - 1).mean() / e11),
        "lattice": lat,
        "E_iso": e / (1 - 0.25**2),
        "nu_iso": 0.25 / 0.75,
        "iterations": int(res.iterations[0]),
        "result": res,
        "spec": spec,
    }


def anisotropy_table(neighbour_counts=(8, 20, 36, 44, 56, 80)) -> list[dict]:
    """Lattice anisotropy against N, per unit k (ratios only)."""
    rows = []
    for n in neighbour_counts:
        m = lattice_moduli(n, 0.5, 1.0)
        rows.append(
            {
                "N": n,
                "C1111/C1122": m["ratio"],
                "E_45/E_axis": m["E_45"] / m["E_axis"],
                "nu_axis": m["nu_axis"],
                "nu_45": m["nu_45"],
            }
        )
    return rows


def records(res: dict) -> list[Record]:
    lat = res["lattice"]
    out = [
        relative("A2", "interior E_yy vs lattice tensor [GPa]", res["E_interior"], lat["E_axis"], 0.01),
        relative("A2", "interior nu vs lattice tensor", res["nu_interior"], lat["nu_axis"], 0.01),
        relative(
            "A2",
            "interior E_yy vs isotropic E/(1-nu^2) [GPa]",
            res["E_interior"],
            res["E_iso"],
            None,
            "reported: lattice anisotropy and C_k",
        ),
        relative(
            "A2",
            "interior nu vs isotropic nu/(1-nu)",
            res["nu_interior"],
            res["nu_iso"],
            None,
            "reported: lattice anisotropy",
        ),
        report("A2", "lattice C1111/C1122", lat["ratio"], "isotropic: 3"),
        report("A2", "lattice E_45/E_axis", lat["E_45"] / lat["E_axis"], "isotropic: 1"),
        report("A2", "lattice nu along 45 deg", lat["nu_45"]),
        report(
            "A2",
            "mean stress (reaction/width) / interior stress",
            res["mean_stress"] / res["interior_stress"],
            "surface-layer softening",
        ),
        report("A2", "free-surface eps_xx / interior eps_xx", res["surface_eps_xx_ratio"]),
    ]
    return out


def plot(res: dict, path) -> None:
    """Axial strain field and the lateral/axial strain ratio against the lattice value."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r = res["result"]
    e22 = r.F[:, 1, 1] - 1.0
    ratio = -(r.F[:, 0, 0] - 1.0) / np.where(np.abs(e22) > 0, e22, np.nan)
    fig, axes = plt.subplots(1, 2, figsize=(7, 4.5))
    for ax, v, title, lim in (
        (axes[0], e22 * 1e4, "eps_yy [1e-4]", None),
        (axes[1], ratio, "-eps_xx / eps_yy", (0.25, 0.45)),
    ):
        sc = ax.scatter(
            r.points[:, 0],
            r.points[:, 1],
            c=v,
            s=8,
            cmap="viridis",
            vmin=None if lim is None else lim[0],
            vmax=None if lim is None else lim[1],
        )
        ax.set_aspect("equal")
        ax.set_title(title, fontsize=9)
        fig.colorbar(sc, ax=ax, shrink=0.8)
    fig.suptitle(
        f"A2 tension: interior nu = {res['nu_interior']:.4f} (lattice {res['lattice']['nu_axis']:.4f}, isotropic 1/3)",
        fontsize=9,
    )
    fig.tight_layout()
    savefig(fig, path, dpi=150)
    plt.close(fig)
