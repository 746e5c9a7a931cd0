"""Helpers shared by the ``pericem study`` command modules: the usage error (exit 2)
and the checks every command makes of its arguments."""

from __future__ import annotations

import json
import math
from typing import Any, Sequence

from .study import Study, StudyError

__all__ = ["UsageError", "check_int", "open_study", "parse_set"]


class UsageError(ValueError):
    """Bad command-line input: exit code 2."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field



def check_int(field: str, value: int | None, lo: int, hi: int) -> None:
    if value is None or not lo <= value <= hi:
        raise UsageError(field, f"must be an integer in [{lo}, {hi}] (got {value})")


def open_study(path: str, need_store: bool = True) -> Study:
    try:
        study = Study.open(path)
    except (StudyError, OSError, ValueError, KeyError) as exc:
        raise UsageError("DIR", f"{path}: {exc}") from None
    if need_store and not study.results_path.exists():
        from .archive import ARCHIVE_DIR

        hint = (f"; its finished runs are in {ARCHIVE_DIR}/: run `pericem study restore "
                f"{path}` first" if (study.path / ARCHIVE_DIR).is_dir() else "")
        raise UsageError("DIR", f"{path}: no results store ({study.results_path.name})" + hint)
    return study


def parse_set(items: Sequence[str]) -> dict[str, Any]:
    """``key=value`` pairs; values parsed as JSON (numbers, true/false, "strings"),
    falling back to the raw text so ``--set log_file=/tmp/x`` needs no quotes."""
    out: dict[str, Any] = {}
    for item in items:
        key, eq, text = item.partition("=")
        if not eq or not key:
            raise UsageError("--set", f"expected key=value (got {item!r})")
        try:
            value = json.loads(text)
        except json.JSONDecodeError:
            value = text
        if isinstance(value, float) and not math.isfinite(value):
            raise UsageError(f"--set {key}", "must be finite")
        out[key] = value
    return out
