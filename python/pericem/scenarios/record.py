"""Verification record: one compared quantity with its reference and tolerance."""

from __future__ import annotations

from dataclasses import asdict, dataclass


@dataclass
class Record:
    case: str
    quantity: str
    value: float
    reference: float | None
    tolerance: float | None  # relative unless the quantity name says "abs"
    passed: bool | None  # None: reported, not judged
    note: str = ""

    def as_dict(self) -> dict:
        return asdict(self)


def relative(case: str, quantity: str, value: float, reference: float, tol: float | None, note: str = "") -> Record:
    err = abs(value - reference) / abs(reference)
    return Record(case, quantity, float(value), float(reference), tol, None if tol is None else bool(err <= tol), note)


def report(case: str, quantity: str, value: float, note: str = "", reference: float | None = None) -> Record:
    return Record(case, quantity, float(value), None if reference is None else float(reference), None, None, note)
