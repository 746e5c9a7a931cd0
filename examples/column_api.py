"""The column from Python: QoIs in memory, one input changed at a time.

    python examples/column_api.py

A run returns t_f (first bond breakage), t_F (failure under the constant force), the
criterion that fired and the solver statistics; no field is copied unless asked for
(`snapshot_times=...` or `keep_fields=True`)."""

from pericem.materials import NOMINAL
from pericem.scenarios import column


def main() -> None:
    rows = []
    for label, material in (
        ("nominal", NOMINAL),
        ("D x 1.5", NOMINAL.with_(D=1.5 * NOMINAL.D)),
        ("K_Ic x 1.5", NOMINAL.with_(K_Ic=1.5 * NOMINAL.K_Ic)),
    ):
        r = column.run(material)
        rows.append((label, r.t_f, r.t_F, r.criterion, r.stats["wall_s"]))
        print(
            f"{label:>10}: t_f = {r.t_f:.3f} yr, t_F = {r.t_F:.3f} yr, warning {r.t_F - r.t_f:.3f} yr, "
            f"{r.criterion}, {r.stats['wall_s']:.2f} s"
        )
    nominal, faster, tougher = rows
    # the physics the studies quantify: faster diffusion brings cracking and failure forward
    assert faster[1] < nominal[1] and faster[2] < nominal[2]
    print("faster diffusion: earlier first breakage and earlier failure")


if __name__ == "__main__":
    main()
