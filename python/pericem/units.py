"""Unit conversion at the edge (MODEL.md section 0).

Inside the engine: length cm, time yr, stress GPa; toughness GPa cm^1/2. Input decks and
study tables use the material-table units (MPa, MPa cm^1/2); they are converted here,
once, and nowhere else.
"""

from __future__ import annotations

MPA_TO_GPA = 1.0e-3


def mpa_to_gpa(value_mpa: float) -> float:
    """Stress or toughness from MPa (or MPa cm^1/2) to GPa (or GPa cm^1/2)."""
    return value_mpa * MPA_TO_GPA
