"""Helpers for the result dicts of the Rust core (see crates/pericem-py/src/to_python.rs):
structs arrive as dicts, numeric vectors as flat NumPy arrays, a sequence of records as
a dict of columns (one entry per field of the record struct)."""

from __future__ import annotations


def columns(records) -> dict:
    """The columns of a sequence of records; {} when there are none (an empty sequence
    arrives as an empty array: serde does not tell the element type of an empty one)."""
    return records if isinstance(records, dict) else {}


def rows(records) -> list[dict]:
    """A sequence of records as one dict per record."""
    cols = columns(records)
    n = len(next(iter(cols.values()))) if cols else 0
    return [{k: v[i] for k, v in cols.items()} for i in range(n)]
