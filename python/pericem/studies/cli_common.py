"""Helpers shared by the ``pericem study`` command modules: the usage error (exit 2)
and the checks every command makes of its arguments."""

from __future__ import annotations

import json
import math
from typing import Any, Sequence

from .study import StoreDamagedError, Study, StudyError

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
    """The study at ``path`` for a command: its definition read and, with
    ``need_store``, its results store present and checked (``Study.check_store``).
    A damaged store raises ``StoreDamagedError`` (its message names the file and the
    ``restore`` command); a missing or unreadable definition, or a missing store, is a
    ``UsageError`` on DIR. Either exits 2 (``cli._guarded``)."""
    try:
        study = Study.open(path, check_store=need_store)
    except StoreDamagedError:
        raise
    except StudyError as exc:
        raise UsageError("DIR", str(exc)) from None
    except OSError as exc:
        raise UsageError("DIR", f"{exc.filename or path}: {exc.strerror or exc}") from None
    if need_store and not study.results_path.exists():
        from .archive import ARCHIVE_DIR

        hint = (
            f"; its finished runs are in {ARCHIVE_DIR}/: run `pericem study restore {path}` first"
            if (study.path / ARCHIVE_DIR).is_dir()
            else ""
        )
        raise UsageError("DIR", f"{path}: no results store ({study.results_path.name})" + hint)
    return study


def parse_set(items: Sequence[str], model: Any = None) -> dict[str, Any]:
    """``key=value`` pairs. An option that ``model`` (a ``ModelSpec``) declares with a
    deck field (the column's) is read by that field (``OptionSpec.parse``: the syntax
    of ``pericem run column --set``, so ``flaw_selection=area`` and
    ``flaw_selection="area"`` are the same); any other value is parsed as JSON
    (numbers, true/false, "strings"), falling back to the raw text so ``--set
    log_file=/tmp/x`` needs no quotes. Ranges are checked later, by
    ``ModelSpec.validate_options``."""
    out: dict[str, Any] = {}
    for item in items:
        key, eq, text = item.partition("=")
        if not eq or not key:
            raise UsageError("--set", f"expected key=value (got {item!r})")
        option = model.option(key) if model is not None else None
        if option is not None and option.field is not None:
            try:
                out[key] = option.parse(text)
            except ValueError as exc:
                raise UsageError("--set", str(exc)) from None
            continue
        try:
            value = json.loads(text)
        except json.JSONDecodeError:
            value = text
        if isinstance(value, float) and not math.isfinite(value):
            raise UsageError(f"--set {key}", "must be finite")
        out[key] = value
    return out
