"""The reproduction report's column section: times as the cycle grid resolves them,
a run with no breakage or failure said in words (never 'None'), and its numbers those of
the run it reports."""

from __future__ import annotations

from pericem import reproduce
from pericem.scenarios import column


def test_column_section_reports_the_runs_it_made(tmp_path):
    lines = reproduce.column_section(tmp_path, quick=True)
    text = "\n".join(lines)
    nominal = column.run()
    assert f"t_f = {nominal.t_f:.3f} yr, t_F = {nominal.t_F:.3f} yr" in text
    assert f"warning time t_F - t_f = {nominal.t_F - nominal.t_f:.3f} yr" in text
    assert "None" not in text
    small = column.run(flaw_radius=0.25)
    row = next(ln for ln in lines if ln.startswith("| flaw_radius | 0.25 |"))
    if small.t_F is None:
        assert "not by t_max" in row and "censored" in row
    else:
        assert f"{small.t_F:.3f} yr" in row
    assert "- discrete flaw (rule `radius`): 6 points, 0.750 cm^2 against the nominal half-disk 0.393 cm^2" in text
    area = column.run(flaw_selection="area")
    row = next(ln for ln in lines if ln.startswith("| flaw_selection | area |"))
    assert row.startswith("| flaw_selection | area | 3 (0.95) |") and f"{area.t_F:.3f} yr" in row
    assert (tmp_path / "C_column_fields.png").is_file()
    assert (tmp_path / "column_run" / "fields" / "column.pvd").is_file()


def test_a_missing_time_is_said_in_words():
    assert reproduce._yr(None) == "not by t_max"
    assert reproduce._yr(0.4190000000000003) == "0.419 yr"
