"""A1: the admissible (N, h/s) table and the zeroth-order quadrature error curve."""

from __future__ import annotations

import numpy as np

from .. import _core
from ..provenance import savefig
from .record import Record

# spec's table (MODEL.md section 2) is the independent reference the computation must meet
SPEC_TABLE = [
    (4, 0.798),
    (8, 1.128),
    (20, 1.784),
    (36, 2.394),
    (44, 2.646),
    (56, 2.985),
    (60, 3.090),
    (68, 3.290),
    (80, 3.568),
    (88, 3.742),
    (96, 3.909),
    (108, 4.146),
    (120, 4.370),
]


def run(max_h_over_s: float = 4.5) -> dict:
    table = _core.horizon_table(max_h_over_s)
    h = np.linspace(0.5, 4.5, 2001)
    err = np.array(_core.quadrature_error(list(h)))
    return {"table": table, "h_over_s": h, "error": err}


def records(res: dict) -> list[Record]:
    out = []
    table = dict(res["table"])
    for n, h in SPEC_TABLE:
        got = table.get(n)
        out.append(
            Record(
                "A1",
                f"h/s for N={n}",
                float("nan") if got is None else got,
                h,
                5e-4 / h,
                got is not None and abs(got - h) <= 5e-4,
            )
        )
    out.append(
        Record(
            "A1",
            "number of admissible N up to h/s=4.5",
            len(table),
            len(SPEC_TABLE),
            0.0,
            len(table) == len(SPEC_TABLE),
        )
    )
    return out


def plot(res: dict, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(res["h_over_s"], res["error"], lw=1)
    for n, h in res["table"]:
        ax.plot([h], [0.0], "o", color="C3", ms=4)
        ax.annotate(str(n), (h, 0.0), textcoords="offset points", xytext=(0, 6), ha="center", fontsize=7)
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("h / s")
    ax.set_ylabel("(N(h) dV - pi h^2) / (pi h^2)")
    ax.set_ylim(-1, 1.5)
    ax.set_title("A1: zeroth-order quadrature error; roots (admissible N) marked")
    fig.tight_layout()
    savefig(fig, path, dpi=150)
    plt.close(fig)
