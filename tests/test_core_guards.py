"""The core's entry points refuse bad numbers at once, and a failed allocation is a
Python ``MemoryError`` (issue 28).

Every ``pericem._core`` function is called with NaN, infinities, zero, negative values
and absurd counts; each must raise ``ValueError`` naming the field and its range
quickly (``horizon_table(1e9)`` used to hang holding the GIL, ``lattice_stiffness(20,
0.0)`` returned NaN). The memory cases run in a subprocess under ``RLIMIT_AS`` (so the
machine is safe): the core allocates the arrays that grow with the problem fallibly
(``crates/pericem-core/src/memory.rs``), and the process must end normally with a
``MemoryError`` that names the array and its size, never by SIGABRT.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from pericem import _core

REPO = Path(__file__).resolve().parents[1]
NAN, INF = float("nan"), float("inf")

MATERIAL = {
    "youngs_modulus": {"pristine": 30.0, "change": -19.0},
    "toughness": {"pristine": 2.8e-3, "change": -0.75e-3},
    "compressive_strength": {"pristine": 35e-3, "change": -8.5e-3},
    "diffusivity": {"pristine": 1.4, "change": 15.3},
    "reaction_rate": {"pristine": 22.0, "change": 31.0},
    "shrinkage": 0.002,
}
COEFFICIENTS = {"c_k": 9.6, "c_t": 1.0, "c_c": 1.0, "c_d": 6.0}


def rect(w: float, h: float) -> dict:
    return {"kind": "rectangle", "min": [0.0, 0.0], "max": [w, h]}


def body(w: float = 8.0, h: float = 2.0, spacing: float = 0.5, neighbours: int = 20) -> dict:
    return {"shape": rect(w, h), "spacing": spacing, "neighbours": neighbours}


def problem(**over) -> dict:
    p = {
        "body": body(),
        "material": MATERIAL,
        "coefficients": COEFFICIENTS,
        "constraints": [{"name": "left", "region": rect(0.5, 2.0), "kind": "fixed"}],
    }
    p.update(over)
    return p


def coupled(transport: dict | None = None, run: dict | None = None, **problem_over) -> dict:
    return {
        "problem": problem(**problem_over),
        "transport": transport or {"dt": 0.001, "half_steps": 2},
        "run": run or {"t_max": 0.01},
    }


def dumps(spec: dict) -> str:
    # allow_nan: Python writes NaN/Infinity, which the core's JSON parser refuses (a
    # ValueError too); finite absurd values are what a real caller can send
    return json.dumps(spec)


def refused(fn, *args, match: str, within_s: float = 2.0):
    """`fn(*args)` raises ValueError whose message matches `match`, within `within_s`."""
    t = time.perf_counter()
    with pytest.raises(ValueError, match=match):
        fn(*args)
    assert time.perf_counter() - t < within_s


# --- scalar entry points -------------------------------------------------------------


@pytest.mark.parametrize("v", [1e9, 65.0, NAN, INF, -1.0])
def test_horizon_table_refuses_unbounded_ratios_at_once(v):
    refused(_core.horizon_table, v, match=r"max_h_over_s: must be a finite ratio in \[0, 64\]")


def test_horizon_table_still_gives_the_spec_table_up_to_its_maximum():
    assert dict(_core.horizon_table(4.5))[20] == pytest.approx(1.784, abs=5e-4)
    assert _core.horizon_table(64.0)[-1][0] > 20_000
    assert _core.horizon_table(0.0) == []


@pytest.mark.parametrize("v", [0.0, -0.5, NAN, INF, 1e9])
def test_quadrature_error_refuses_non_positive_and_unbounded_ratios(v):
    refused(_core.quadrature_error, [1.0, v], match=r"h_over_s: must be a finite ratio in \(0, 64\]")


@pytest.mark.parametrize("s", [0.0, -0.5, NAN, INF])
def test_lattice_stiffness_refuses_a_bad_spacing(s):
    refused(_core.lattice_stiffness, 20, s, match=r"spacing: must be a finite length > 0 cm")


def test_lattice_stiffness_refuses_absurd_neighbour_counts():
    refused(_core.lattice_stiffness, 10**9, 0.5, match=r"neighbours: 1000000000 admits no horizon; allowed: 4, 8, 20")
    c = _core.lattice_stiffness(20, 0.5)
    assert all(math.isfinite(x) for x in c)


# --- bodies --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "over, match",
    [
        ({"spacing": 0.0}, r"body\.spacing: must be a finite length > 0 cm"),
        ({"spacing": -0.5}, r"body\.spacing: must be a finite length > 0 cm"),
        ({"spacing": 1e-6}, r"body\.spacing: s = 0\.000001 cm gives about .* lattice points .* the limit is 5e7"),
        ({"neighbours": 10**9}, r"body\.neighbours: 1000000000 admits no horizon"),
        ({"neighbours": 884, "spacing": 0.002}, r"body\.neighbours: N = 884 on about .* bonds; the limit is 1e9"),
        (
            {"shape": {"kind": "disk", "centre": [0.0, 0.0], "radius": -1.0}},
            r"body\.shape\.radius: must be a finite length >= 0 cm",
        ),
        (
            {"shape": {"kind": "rectangle", "min": [0.0, 0.0], "max": [1e300, 1.0]}},
            r"body\.spacing: s = 0\.5 cm gives about",
        ),
        ({"anchor": [1e400, 0.0]}, r"specification error|body\.anchor"),
        (
            {"slits": [{"a": [4.0, -1.0], "b": [4.0, 1.0], "width": 0.5}]},
            r"body\.slits\[0\]\.width: must be in \[0, s = 0\.5\)",
        ),
    ],
)
def test_build_body_refuses_bad_bodies_by_field(over, match):
    refused(_core.build_body, dumps(dict(body(), **over)), match=match)


def test_a_nan_in_the_json_is_refused_by_the_parser():
    refused(_core.build_body, json.dumps(dict(body(), spacing=NAN)), match=r"specification error")


# --- static problems -----------------------------------------------------------------


@pytest.mark.parametrize(
    "over, match",
    [
        ({"material": dict(MATERIAL, youngs_modulus={"pristine": 1e400})}, r"specification error|youngs_modulus"),
        (
            {"material": dict(MATERIAL, toughness={"pristine": 1e-3, "change": -5e-3})},
            r"material\.toughness: must be finite and stay > 0",
        ),
        ({"coefficients": dict(COEFFICIENTS, c_k=0.0)}, r"coefficients\.c_k: must be finite and > 0"),
        (
            {"constraints": [{"name": "left", "region": rect(0.5, 2.0), "kind": "roller", "normal": [0.0, 0.0]}]},
            r"constraints\.left\.normal: must be a finite vector of non-zero length",
        ),
        ({"state": [{"region": rect(1.0, 1.0), "c": 2.0}]}, r"state\[0\]\.c: must be in \[0, 1\]"),
        ({"solver": {"low_rank_max": 10**9}}, r"solver\.low_rank_max: must be in \[0, 1024\]"),
        ({"solver": {"max_iterations": 10**12}}, r"solver\.max_iterations: must be in \[0, 10000\]"),
        ({"solver": {"rtol": 0.0}}, r"solver\.rtol: must be in \(0, 1\]"),
        ({"solver": {"penalty_beta": -1.0}}, r"solver\.penalty_beta: must be finite and > 0"),
        ({"breakage": {"max_rounds": 10**15}}, r"breakage\.max_rounds: must be in \[0, 10000000\]"),
    ],
)
def test_solve_static_refuses_bad_problems_by_field(over, match):
    refused(_core.solve_static, dumps(problem(**over)), [1.0], None, match=match)


def test_solve_static_refuses_bad_load_factors_and_stop_rules():
    refused(_core.solve_static, dumps(problem()), [0.5, NAN], None, match=r"load_factors\[1\]: must be finite")
    rule = json.dumps({"constraint": 5, "component": 0, "fraction": 0.5})
    refused(
        _core.solve_static,
        dumps(problem()),
        [1.0],
        rule,
        match=r"stop_rule\.constraint: must be a constraint index in \[0, 1\)",
    )
    rule = json.dumps({"constraint": 0, "component": 7, "fraction": 0.5})
    refused(
        _core.solve_static, dumps(problem()), [1.0], rule, match=r"stop_rule\.component: must be 0 \(x\) or 1 \(y\)"
    )


def test_the_timing_helpers_refuse_absurd_repeats_and_load_factors():
    refused(_core.newton_iteration_timings, dumps(problem()), 1.0, 10**9, match=r"repeats: must be in \[0, 100000\]")
    refused(_core.linear_kernel_timings, dumps(problem()), INF, 1, match=r"load_factor: must be finite")


# --- coupled and transport runs --------------------------------------------------------


@pytest.mark.parametrize(
    "transport, run, match",
    [
        ({"dt": 0.0, "half_steps": 2}, None, r"transport\.dt: must be > 0 yr"),
        ({"dt": 1e-3, "half_steps": 10**12}, None, r"transport\.half_steps: must be in \[0, 1e9\]"),
        (None, {"t_max": 1e9}, r"run\.t_max: 1000000000 yr in cycles of 0\.002 yr .* the limit is 1e8"),
        (
            {"dt": 1e-3, "half_steps": 10**6},
            {"t_max": 1e7},
            r"transport\.dt: 0\.001 yr to t_max = 10000000 yr .* half steps",
        ),
        ({"dt": 1e-3, "half_steps": 0}, {"t_max": 1.0}, r"run\.max_cycles: required when transport\.half_steps = 0"),
        (None, {"t_max": -1.0}, r"run\.t_max: must be >= 0 yr"),
        (None, {"t_max": 1.0, "slider_bound": 0.0}, r"run\.slider_bound: must be finite and > 0 cm"),
        (None, {"t_max": 1.0, "snapshot_times": [0.5, -2.0]}, r"run\.snapshot_times\[1\]: must be finite and >= 0 yr"),
    ],
)
def test_run_coupled_refuses_bad_steps_and_run_lengths_before_any_work(transport, run, match):
    refused(_core.run_coupled, dumps(coupled(transport, run)), match=match)


@pytest.mark.parametrize(
    "over, match",
    [
        ({"dt": 0.0}, r"dt: must be a finite step > 0 yr"),
        ({"times": []}, r"times: must list at least one output time"),
        ({"times": [1.0, 0.5]}, r"times\[1\]: must be finite, >= 0 and non-decreasing"),
        ({"dt": 1e-12}, r"dt: 0\.000000000001 yr needs .* steps"),
        ({"coefficients": dict(COEFFICIENTS, c_d=-1.0)}, r"coefficients\.c_d: must be finite and > 0"),
        ({"body": body(spacing=0.0)}, r"body\.spacing: must be a finite length > 0 cm"),
        (
            {"sources": [{"region": {"kind": "disk", "centre": [0.0, 0.0], "radius": -2.0}}]},
            r"sources\[0\]\.region\.radius",
        ),
    ],
)
def test_run_transport_refuses_bad_specs_by_field(over, match):
    spec = {"body": body(), "material": MATERIAL, "coefficients": COEFFICIENTS, "dt": 1e-4, "times": [0.01]}
    spec.update(over)
    refused(_core.run_transport, dumps(spec), match=match)


# --- a failed allocation is a MemoryError --------------------------------------------

CHILD = """
import json, resource, sys
import numpy
from pericem import _core

def vm_size():
    for line in open("/proc/self/status"):
        if line.startswith("VmSize:"):
            return int(line.split()[1]) * 1024

resource.setrlimit(resource.RLIMIT_AS, (vm_size() + {extra_mb} * 2**20, resource.RLIM_INFINITY))
try:
    {call}
except MemoryError as e:
    print("MemoryError:", e)
    sys.exit(0)
print("no error")
sys.exit(1)
"""


def under_memory_limit(call: str, extra_mb: int) -> subprocess.CompletedProcess:
    """Runs `call` in a fresh interpreter whose address space is limited to what it
    holds after the imports plus `extra_mb`."""
    code = textwrap.dedent(CHILD).format(extra_mb=extra_mb, call=call)
    # the program on stdin: a long spec would exceed the limit of one argv string
    return subprocess.run([sys.executable, "-"], input=code, capture_output=True, text=True, timeout=60, cwd=REPO)


def assert_clean_memory_error(p: subprocess.CompletedProcess, array: str):
    # a Rust abort shows as SIGABRT (-6) with "memory allocation of ... failed"
    assert p.returncode == 0, (p.returncode, p.stdout, p.stderr)
    assert "memory allocation of" not in p.stderr, p.stderr
    line = p.stdout.strip()
    assert line.startswith("MemoryError: out of memory: could not allocate "), line
    assert f"for {array}" in line, line
    assert "use a coarser spacing or a smaller body" in line, line


def test_a_body_whose_bond_list_cannot_be_allocated_raises_memory_error():
    # 2000 x 1000 cm at s = 0.5 cm: 1.6e7 points (under the cap), 1.6e8 bonds, 5 GB;
    # the point set fits in the 512 MB allowed, the bond list does not
    spec = dumps(dict(body(2000.0, 1000.0)))
    t = time.perf_counter()
    p = under_memory_limit(f"_core.build_body({spec!r})", 512)
    assert_clean_memory_error(p, "the bond list")
    assert time.perf_counter() - t < 10


def test_a_problem_whose_factor_cannot_be_allocated_raises_memory_error():
    # an 80 x 80 cm plate at s = 0.5 cm: 103,042 unknowns, a 37.6M-entry (287 MiB)
    # supernodal factor. With 290 MB above the interpreter's own address space, the
    # body, the pattern and the symbolic analysis fit and the factor does not (on the
    # reference machine the factor fails for any allowance from about 190 to 390 MB;
    # every allowance from 10 to 650 MB ends in a MemoryError naming some array)
    spec = dumps(
        problem(body=body(80.0, 80.0), constraints=[{"name": "base", "region": rect(80.0, 0.5), "kind": "fixed"}])
    )
    t = time.perf_counter()
    p = under_memory_limit(f"_core.solve_static({spec!r}, [], None)", 290)
    assert_clean_memory_error(p, "the factor")
    assert time.perf_counter() - t < 10


def test_a_transport_run_whose_stored_fields_cannot_be_allocated_raises_memory_error():
    # 20 x 20 cm at s = 0.5 cm (3,281 points), 50,000 output times: 2 x 1.3 GB of fields
    spec = dumps(
        {
            "body": body(20.0, 20.0),
            "material": MATERIAL,
            "coefficients": COEFFICIENTS,
            "dt": 1e-4,
            "times": [1e-4 * k for k in range(1, 50_001)],
        }
    )
    p = under_memory_limit(f"_core.run_transport({spec!r})", 256)
    assert_clean_memory_error(p, "the stored fields w and c")
