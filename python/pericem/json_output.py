"""What the command line prints: strict JSON, and a quiet exit when stdout is closed.

* Every ``--json`` output (and every command whose output is JSON) goes through
  :func:`strict_json`: standard JSON that any parser reads. A missing or undefined
  number (NaN, an infinity) is ``null``; NumPy scalars and arrays become plain numbers
  and lists; ``allow_nan=False`` makes a value that slipped through an error here, not
  a bare ``NaN`` in the reader's parser. The study store's own JSON is another format
  (store.py: it keeps NaN for censored runs, bit for bit) and does not use this.
* A reader that stops early (``pericem study status DIR | head -c1``) closes the pipe;
  :func:`exit_on_closed_stdout` is the command line's answer: no message, no traceback,
  exit status 141 (128 + SIGPIPE, what the shell reports for any tool that a closed pipe
  stops, so ``set -o pipefail`` scripts see it as they would for ``grep`` or ``cat``).
"""

from __future__ import annotations

import json
import math
import os
import sys
from typing import Any

__all__ = ["strict_json", "to_strict", "exit_on_closed_stdout", "CLOSED_STDOUT_EXIT"]

#: Exit status after the reader of stdout went away (128 + SIGPIPE).
CLOSED_STDOUT_EXIT = 141


def _scalar(obj: Any) -> Any:
    """A plain Python value for a NumPy or pandas scalar, or `obj` itself."""
    if type(obj).__module__ == "numpy" and getattr(obj, "ndim", None) == 0:
        return obj.item()
    if type(obj).__name__ in ("NAType", "NaTType"):  # pandas' missing values
        return None
    return obj


def to_strict(obj: Any) -> Any:
    """`obj` with every non-finite float as None, NumPy values as Python ones, and
    tuples and arrays as lists (dict keys are kept; JSON makes them strings)."""
    obj = _scalar(obj)
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {_scalar(k): to_strict(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_strict(v) for v in obj]
    tolist = getattr(obj, "tolist", None)
    if tolist is not None and type(obj).__module__.startswith(("numpy", "pandas")):
        return to_strict(tolist())
    return obj


def strict_json(obj: Any, **kwargs: Any) -> str:
    """``json.dumps`` of ``to_strict(obj)`` with ``allow_nan=False`` (module doc);
    other keyword arguments (``indent``, ``default``, ...) go to ``json.dumps``."""
    return json.dumps(to_strict(obj), allow_nan=False, **kwargs)


def exit_on_closed_stdout() -> int:
    """After a ``BrokenPipeError`` on stdout: point stdout at /dev/null (so Python's
    final flush at exit cannot fail again and print a traceback) and return
    ``CLOSED_STDOUT_EXIT`` for the caller to exit with."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):  # stdout without a file descriptor (captured)
        pass
    return CLOSED_STDOUT_EXIT
