"""Uncertain inputs of a study, as a typed, immutable table.

Decisions
---------
* Every input is independent and uniform on ``[lower, upper]`` (STUDIES.md: only the
  bounds are known, so the maximum-entropy law is the uniform one).  The table therefore
  only stores bounds; there is no distribution field to get wrong.
* Values inside the studies subsystem are always in the *table units* below (GPa,
  MPa cm^1/2, MPa, cm^2/yr, 1/yr).  The column model (``pericem.scenarios.column``)
  converts them to whatever its solver wants.  Keeping the study in the published units
  makes sample matrices, exports and figures directly comparable with the paper.
* Tables are tuples of frozen dataclasses: hashable, comparable and impossible to mutate
  by accident (the package keeps no global mutable state).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Iterator, Mapping, Sequence

import numpy as np

__all__ = [
    "InputSpec",
    "InputTable",
    "COLUMN_INPUTS",
]


@dataclass(frozen=True)
class InputSpec:
    """One uniform input: ``name`` on ``[lower, upper]`` in ``unit``."""

    name: str
    lower: float
    upper: float
    unit: str
    description: str = ""

    def __post_init__(self) -> None:
        if not self.name or not self.name.replace("_", "a").isalnum():
            raise ValueError(f"input name {self.name!r} must be a non-empty identifier")
        lo, hi = float(self.lower), float(self.upper)
        if not (math.isfinite(lo) and math.isfinite(hi)) or not lo < hi:
            raise ValueError(
                f"input {self.name}: bounds must be finite with lower < upper (got [{self.lower}, {self.upper}])"
            )

    @property
    def mid(self) -> float:
        """Mid-point of the range (the nominal value of the OAT design)."""
        return 0.5 * (self.lower + self.upper)

    @property
    def width(self) -> float:
        return self.upper - self.lower

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "lower": self.lower,
            "upper": self.upper,
            "unit": self.unit,
            "description": self.description,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "InputSpec":
        return cls(
            name=str(data["name"]),
            lower=float(data["lower"]),
            upper=float(data["upper"]),
            unit=str(data.get("unit", "")),
            description=str(data.get("description", "")),
        )


@dataclass(frozen=True)
class InputTable:
    """An ordered, immutable collection of :class:`InputSpec`.

    The order is the column order of every sample matrix of a study.
    """

    specs: tuple[InputSpec, ...]

    def __post_init__(self) -> None:
        names = [s.name for s in self.specs]
        if len(set(names)) != len(names):
            raise ValueError(f"duplicate input names in {names}")
        if not names:
            raise ValueError("an input table needs at least one input")

    @classmethod
    def of(cls, specs: Iterable[InputSpec]) -> "InputTable":
        return cls(tuple(specs))

    def __len__(self) -> int:
        return len(self.specs)

    def __iter__(self) -> Iterator[InputSpec]:
        return iter(self.specs)

    def __getitem__(self, key: int | str) -> InputSpec:
        if isinstance(key, str):
            for s in self.specs:
                if s.name == key:
                    return s
            raise KeyError(f"no input named {key!r}; inputs are {self.names}")
        return self.specs[key]

    @property
    def names(self) -> list[str]:
        return [s.name for s in self.specs]

    @property
    def lower(self) -> np.ndarray:
        return np.array([s.lower for s in self.specs], dtype=float)

    @property
    def upper(self) -> np.ndarray:
        return np.array([s.upper for s in self.specs], dtype=float)

    @property
    def mid(self) -> np.ndarray:
        return np.array([s.mid for s in self.specs], dtype=float)

    def bounds(self) -> list[list[float]]:
        return [[s.lower, s.upper] for s in self.specs]

    def salib_problem(self) -> dict[str, Any]:
        """A fresh SALib problem dict (fresh because SALib mutates the dict it is given)."""
        return {"num_vars": len(self), "names": self.names, "bounds": self.bounds()}

    def scale(self, unit_points: np.ndarray) -> np.ndarray:
        """Map points of the unit hypercube to the table ranges (column-wise affine)."""
        u = np.asarray(unit_points, dtype=float)
        return self.lower + u * (self.upper - self.lower)

    def to_unit(self, points: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`scale`."""
        x = np.asarray(points, dtype=float)
        return (x - self.lower) / (self.upper - self.lower)

    def row_dict(self, row: Sequence[float]) -> dict[str, float]:
        """One sample row as ``{name: python float}`` (exact float64 values)."""
        if len(row) != len(self):
            raise ValueError(f"row has {len(row)} values, table has {len(self)} inputs")
        return {s.name: float(v) for s, v in zip(self.specs, row)}

    def to_list(self) -> list[dict[str, Any]]:
        return [s.to_dict() for s in self.specs]

    @classmethod
    def from_list(cls, data: Iterable[Mapping[str, Any]]) -> "InputTable":
        return cls(tuple(InputSpec.from_dict(d) for d in data))

    def markdown(self) -> str:
        """The table as Markdown (for reports and ``status``)."""
        lines = ["| input | lower | upper | unit |", "|---|---|---|---|"]
        lines += [f"| {s.name} | {s.lower:g} | {s.upper:g} | {s.unit} |" for s in self.specs]
        return "\n".join(lines)


#: The eleven inputs of STUDIES.md (pristine value and change on degradation of each
#: material property).  Units are the table units of the spec; the column model converts.
COLUMN_INPUTS = InputTable(
    (
        InputSpec("E", 23.0, 34.0, "GPa", "Young's modulus, pristine"),
        InputSpec("dE", -20.0, -18.0, "GPa", "change of E on full degradation"),
        InputSpec("K_Ic", 2.5, 3.0, "MPa cm^1/2", "fracture toughness, pristine"),
        InputSpec("dK_Ic", -0.8, -0.7, "MPa cm^1/2", "change of K_Ic on degradation"),
        InputSpec("sigma_c", 30.0, 41.0, "MPa", "compressive strength, pristine"),
        InputSpec("dsigma_c", -9.0, -8.0, "MPa", "change of sigma_c on degradation"),
        InputSpec("D", 0.026, 3.7, "cm^2/yr", "water diffusivity, pristine"),
        InputSpec("dD", 5.8, 24.8, "cm^2/yr", "change of D on degradation"),
        InputSpec("K", 18.0, 33.0, "1/yr", "reaction rate, pristine"),
        InputSpec("dK", 29.0, 33.0, "1/yr", "change of K on degradation"),
        InputSpec("d_alpha", 0.0018, 0.0022, "-", "radial shrinkage strain on full degradation"),
    )
)
