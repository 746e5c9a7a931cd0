"""pericem: peridynamic chemo-mechanics of cement paste decalcification.

The Rust core (``pericem._core``) does the numerics; this package validates input,
builds scenarios, calibrates, verifies, runs studies and writes output. Everything here
returns plain NumPy arrays, dicts and pandas tables.
"""

from __future__ import annotations

__version__ = "0.1.0"
