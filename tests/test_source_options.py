"""The column's water-source options for the refinement study (docs/CONVERGENCE.md):
`flaw_source` and `infiltration_damage`, checked by their fields, passed to the core
only when not the published values (so the published spec is unchanged), and refused by
the core by name when a caller bypasses the Python checks."""

import json

import pytest

from pericem import _core
from pericem.scenarios import column


def test_the_published_spec_has_none_of_the_keys():
    t = column.spec()["transport"]
    assert not {"sources_as_regions", "infiltration_damage", "cell_trigger"} & set(t)


def test_the_options_reach_the_core_spec():
    t = column.spec(flaw_source="region", infiltration_damage=0.25, reaction_trigger="cell")["transport"]
    assert t["sources_as_regions"] is True
    assert t["infiltration_damage"] == 0.25
    assert t["cell_trigger"] is True
    assert "cut_cells" not in t
    t = column.spec(flaw_source="cut_cells")["transport"]
    assert t["sources_as_regions"] is True and t["cut_cells"] is True


def test_cut_cells_cannot_make_the_flaw_a_void():
    with pytest.raises(ValueError, match="flaw_source"):
        column.check_options({"flaw_source": "cut_cells", "flaw_void": True})


def test_the_core_refuses_cut_cells_without_a_source_region():
    sp = column.spec(t_max=0.01)
    sp["transport"]["cut_cells"] = True
    with pytest.raises(Exception, match=r"transport\.cut_cells: needs sources_as_regions"):
        _core.run_coupled(json.dumps(sp))


def test_cut_cells_wet_the_paste_beside_the_flaw_sooner_than_the_region_alone():
    """With cut cells the paste points beside the flaw own the strip between their cells
    and the disk, whose water the region alone leaves out: at 0.1 yr (N = 20) the paste
    within 1 cm of the flaw's centre holds more water with cut cells, the points inside
    stay water, and the paste 3 cm away is nearly dry in both."""
    import numpy as np

    region = column.run(snapshot_times=(0.1,), flaw_source="region", t_max=0.1)
    cut = column.run(snapshot_times=(0.1,), flaw_source="cut_cells", t_max=0.1)
    x = cut.points
    d = np.hypot(x[:, 0] - 4.0, x[:, 1] - 12.0)
    near = (d > 0.5 + 1e-9) & (d < 1.0)
    w_r, w_c = region.snapshots[0]["w"], cut.snapshots[0]["w"]
    assert (w_c[d <= 0.5] == 1.0).all()
    assert w_c[near].sum() > w_r[near].sum()
    assert w_c[d > 3.0].max() < 1e-3 and w_r[d > 3.0].max() < 1e-3


@pytest.mark.parametrize(
    "options,field",
    [
        ({"flaw_source": "cells"}, "flaw_source"),
        ({"flaw_source": "cut"}, "flaw_source"),
        ({"infiltration_damage": 0.0}, "infiltration_damage"),
        ({"infiltration_damage": 1.5}, "infiltration_damage"),
        ({"reaction_trigger": "smooth"}, "reaction_trigger"),
    ],
)
def test_bad_values_name_their_field(options, field):
    with pytest.raises(ValueError, match=field):
        column.check_options(options)


@pytest.mark.parametrize("value", [0.0, -0.25, 1.01])
def test_the_core_refuses_an_infiltration_damage_outside_its_range(value):
    sp = column.spec(t_max=0.01)
    sp["transport"]["infiltration_damage"] = value
    with pytest.raises(Exception, match=r"transport\.infiltration_damage: must be in \(0, 1\]"):
        _core.run_coupled(json.dumps(sp))


def test_a_region_source_wets_the_paste_from_the_flaw():
    """With the flaw as a region the points inside stay water (w = 1) and the paste next
    to it gets wet; the same run with no source stays dry (the region is the only
    water)."""
    r = column.run(snapshot_times=(0.05,), flaw_source="region", t_max=0.05)
    w = r.snapshots[0]["w"]
    x = r.points
    inside = ((x[:, 0] - 4.0) ** 2 + (x[:, 1] - 12.0) ** 2) <= 0.25 + 1e-12
    assert (w[inside] == 1.0).all()
    near = ~inside & (((x[:, 0] - 4.0) ** 2 + (x[:, 1] - 12.0) ** 2) < 1.0)
    assert w[near].min() > 0.0
    dry = column.run(snapshot_times=(0.05,), flaw_source="region", water_source=False, t_max=0.05)
    assert dry.snapshots[0]["w"].max() == 0.0


@pytest.mark.parametrize("n,s", [(20, 0.5), (44, 1 / 3), (80, 0.25), (120, 0.2)])
def test_flaw_alignment_puts_a_paste_point_on_the_flaws_edge(n, s):
    """The aligned centre stays on the right surface, moves by at most half a spacing,
    and the nearest point outside the disk lies EDGE_GAP s from its edge (distances
    recomputed here from the lattice)."""
    import numpy as np

    from pericem.problem import build_body, rectangle

    cx, cy = column.aligned_flaw_centre(s, 0.5, n)
    assert cx == 4.0 and abs(cy - 12.0) <= 0.5 * s
    x = build_body(rectangle(0, 0, 4, 24), s, n)["points"]
    gap = np.hypot(x[:, 0] - cx, x[:, 1] - cy) - 0.5
    outside = gap[gap > 1e-9 * s]
    assert abs(outside.min() - column.EDGE_GAP * s) < 1e-9 * s
    sp = column.spec(neighbours=n, spacing=s, flaw_alignment=True)
    assert sp["transport"]["sources"][0]["centre"] == [cx, cy]


def test_flaw_alignment_needs_the_radius_selection():
    with pytest.raises(ValueError, match="flaw_alignment"):
        column.check_options({"flaw_alignment": True, "flaw_selection": "area"})


def test_the_cell_trigger_reacts_the_paste_next_to_the_flaw_first():
    """A cell reacts once its face is wet, a point once its centre is: at 0.3 yr (N = 20,
    partial volumes) the paste next to the flaw has started dissolving under the cell
    trigger and not yet under the point trigger (its first point wets at ~0.42 yr), and
    nowhere else."""
    kw = {"quadrature": "partial_volumes", "t_max": 0.3}
    cell = column.run(snapshot_times=(0.3,), reaction_trigger="cell", **kw)
    point = column.run(snapshot_times=(0.3,), **kw)
    x = cell.points
    near = ((x[:, 0] - 4.0) ** 2 + (x[:, 1] - 12.0) ** 2) < 1.5**2
    c_cell, c_point = cell.snapshots[0]["c"], point.snapshots[0]["c"]
    assert (1 - c_cell[near]).sum() > 0.0
    assert (c_point == 1.0).all()
    assert (c_cell[~near] == 1.0).all()


def test_edge_probes_lie_on_the_flaws_edge_inside_the_column():
    import numpy as np

    p = np.array(column.edge_probe_points((4.0, 12.0), 0.5, 36))
    assert p.shape == (36, 2)
    assert np.allclose(np.hypot(p[:, 0] - 4.0, p[:, 1] - 12.0), 0.5, rtol=0, atol=1e-8)
    assert (p[:, 0] < 4.0).all()
    # symmetric about the flaw's centre line, the innermost point at 0 deg
    assert np.allclose(p[:, 1] - 12.0, -(p[::-1, 1] - 12.0))
    assert column.edge_probe_angles(2) == [-45.0, 45.0]


def test_edge_probes_record_the_edge_wetting_and_change_nothing():
    """Probes take water and give none: the run with probes has the same fields and
    events bit for bit; every probe on the edge of the region source wets, before
    the paste points do (the edge is nearer the water than any of them)."""
    import numpy as np

    kw = {"flaw_source": "region", "quadrature": "partial_volumes", "t_max": 0.45, "snapshot_times": (0.45,)}
    with_probes = column.run(edge_probes=18, **kw)
    without = column.run(**kw)
    a, b = with_probes.snapshots[0], without.snapshots[0]
    for k in ("u", "w", "c", "intact"):
        assert np.array_equal(a[k], b[k])
    assert with_probes.t_f == without.t_f
    assert without.probe_wetting == []
    wet = with_probes.probe_wetting
    assert len(wet) == 18 and all(t is not None for t in wet)
    d = np.hypot(with_probes.points[:, 0] - 4.0, with_probes.points[:, 1] - 12.0)
    paste = d > 0.5 + 1e-9
    series = column.run(snapshot_every_cycles=5, **{**kw, "snapshot_times": ()})
    first_point = next((s["time"] for s in series.snapshots if s["w"][paste].max() >= 0.5), float("inf"))
    assert min(wet) < min(first_point, 0.45)


def test_a_horizon_as_a_length_reaches_the_core_and_is_checked():
    sp = column.spec(quadrature="partial_volumes", horizon=0.89, neighbours=44, spacing=1 / 3)
    assert sp["problem"]["body"]["fixed_horizon"] == 0.89
    assert "fixed_horizon" not in column.spec()["problem"]["body"]
    with pytest.raises(ValueError, match="horizon: a horizon given as a length needs quadrature"):
        column.check_options({"horizon": 0.89})
    with pytest.raises(ValueError, match="horizon: must be 1 to 8 spacings"):
        column.check_options({"horizon": 4.5, "quadrature": "partial_volumes"})


def test_bulk_coefficients_follow_a_fixed_horizon():
    """At N's own horizon the fixed and the tuned horizon give the same coefficients;
    another horizon gives that horizon's (C_d from its own moments)."""
    from pericem import converge

    n, s = 44, 1 / 3
    tuned = converge.horizon(n, s)
    assert converge.bulk_coefficients(n, s, "partial_volumes", tuned) == converge.bulk_coefficients(
        n, s, "partial_volumes"
    )
    other = converge.bulk_coefficients(n, s, "partial_volumes", 0.95)
    assert other["c_d"] != converge.bulk_coefficients(n, s, "partial_volumes")["c_d"]


def test_the_run_summary_carries_the_edge_probes_when_asked():
    from pericem.materials import NOMINAL
    from pericem.scenarios import column_output

    opts = {"flaw_source": "region", "quadrature": "partial_volumes", "t_max": 0.4, "edge_probes": 6}
    r = column.run(**opts)
    s = column_output.summary(NOMINAL, opts, r)
    p = s["edge_probes"]
    assert p["angles"] == column.edge_probe_angles(6) and p["wetting"] == r.probe_wetting
    assert p["t_edge_wet"] == min(t for t in r.probe_wetting if t is not None)
    plain = column_output.summary(NOMINAL, {"t_max": 0.05}, column.run(t_max=0.05))
    assert "edge_probes" not in plain
