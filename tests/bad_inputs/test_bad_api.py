"""Bad inputs through the Python API (``pericem.problem``, ``pericem.transport``,
``pericem.coupled``, ``pericem._core``): each call runs in a fresh interpreter (so an
abort or a hang of the core would show as a signal or a timeout, not pass unseen) and
must end with the exception named, the field and its range in the message, exit code 2
from the snippet's handler, no traceback, and nothing written in the working folder.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from bad_input_harness import _env, tree_state

COEFFICIENTS = {"c_k": 9.6, "c_t": 1.0, "c_c": 1.0, "c_d": 6.0}

PRELUDE = f"""
import json, math, resource, sys
from pericem import _core, coupled, problem, transport
COEFFICIENTS = {COEFFICIENTS!r}
BAR = problem.rectangle(0.0, 0.0, 8.0, 2.0)
LEFT = [problem.fixed("left", problem.rectangle(0.0, 0.0, 0.5, 2.0))]
def static(**kw):
    return problem.problem(BAR, 0.5, LEFT, coefficients=COEFFICIENTS, **kw)
def column_like(t_max):
    return {{"problem": static(), "transport": {{"dt": 0.001, "half_steps": 2}}, "run": {{"t_max": t_max}}}}
def limit_memory(extra_mb):
    size = [int(l.split()[1]) * 1024 for l in open("/proc/self/status") if l.startswith("VmSize:")][0]
    resource.setrlimit(resource.RLIMIT_AS, (size + extra_mb * 2**20, resource.RLIM_INFINITY))
"""

RUNNER = """
try:
    {call}
except (ValueError, MemoryError) as e:
    print(f"{{type(e).__name__}}: {{e}}", file=sys.stderr)
    sys.exit(2)
print("accepted")
"""


def api_refused(call: str, cwd: Path, *, says: tuple[str, ...], exc: str = "ValueError", within_s: float = 20.0):
    """Run `call` after the prelude in a subprocess and assert a clean refusal."""
    code = textwrap.dedent(PRELUDE) + textwrap.dedent(RUNNER).format(call=call)
    before = tree_state(cwd)
    t = time.perf_counter()
    p = subprocess.run(
        [sys.executable, "-"], input=code, cwd=cwd, env=_env(), capture_output=True, text=True, timeout=within_s
    )
    assert time.perf_counter() - t < within_s
    assert tree_state(cwd) == before
    # a negative code is a signal (SIGABRT from a failed Rust allocation, SIGSEGV)
    assert p.returncode == 2, (p.returncode, p.stdout, p.stderr)
    assert "Traceback" not in p.stderr and "memory allocation of" not in p.stderr, p.stderr
    line = p.stderr.strip()
    assert line.count("\n") == 0 and line.startswith(f"{exc}: "), line
    for s in says:
        assert s in line, (s, line)
    return line


CASES = {
    "build_body spacing 0": (
        "problem.build_body(BAR, 0.0)",
        ("invalid input: body.spacing: must be a finite length > 0 cm, got 0",),
    ),
    "build_body spacing negative": (
        "problem.build_body(BAR, -0.5)",
        ("body.spacing: must be a finite length > 0 cm, got -0.5",),
    ),
    "build_body 1e9 neighbours": (
        "problem.build_body(BAR, 0.5, neighbours=10**9)",
        ("body.neighbours: 1000000000 admits no horizon; allowed: 4, 8, 20",),
    ),
    "build_body spacing in the wrong unit": (
        "problem.build_body(BAR, 1e-5)",
        ("body.spacing: s = 0.00001 cm gives about", "the limit is 5e7"),
    ),
    "build_body negative radius": (
        "problem.build_body(problem.disk(0.0, 0.0, -1.0), 0.5)",
        ("body.shape.radius: must be a finite length >= 0 cm, got -1",),
    ),
    "build_body NaN in the JSON": (
        "problem.build_body(problem.disk(0.0, 0.0, float('nan')), 0.5)",
        ("specification error",),
    ),
    "solve_static NaN load factor": (
        "problem.solve_static(static(), [0.5, float('nan')])",
        ("load_factors[1]: must be finite",),
    ),
    "solve_static absurd Woodbury rank": (
        "problem.solve_static(static(solver={'low_rank_max': 10**9}), [1.0])",
        ("solver.low_rank_max: must be in [0, 1024]",),
    ),
    "solve_static negative penalty": (
        "problem.solve_static(static(solver={'penalty_beta': -1.0}), [1.0])",
        ("solver.penalty_beta: must be finite and > 0, got -1",),
    ),
    "solve_static zero normal": (
        "problem.solve_static(problem.problem(BAR, 0.5, [problem.roller('r', BAR, (0.0, 0.0))], coefficients=COEFFICIENTS), [1.0])",
        ("constraints.r.normal: must be a finite vector of non-zero length",),
    ),
    "transport dt 0": (
        "transport.run_transport(transport.spec(transport.body(BAR), dt=0.0, times=[0.1], coefficients=COEFFICIENTS))",
        ("dt: must be a finite step > 0 yr, got 0",),
    ),
    "transport dt 1e-12": (
        "transport.run_transport(transport.spec(transport.body(BAR), dt=1e-12, times=[1.0], coefficients=COEFFICIENTS))",
        ("dt: 0.000000000001 yr needs 1.000e12 steps", "the limit is 1e8"),
    ),
    "coupled t_max 1e9": (
        "coupled.run_coupled(column_like(1e9))",
        ("run.t_max: 1000000000 yr in cycles of 0.002 yr", "the limit is 1e8"),
    ),
    "coupled t_max negative": ("coupled.run_coupled(column_like(-1.0))", ("run.t_max: must be >= 0 yr, got -1",)),
    "horizon_table 1e9": (
        "_core.horizon_table(1e9)",
        ("max_h_over_s: must be a finite ratio in [0, 64], got 1000000000",),
    ),
    "quadrature_error 0": ("_core.quadrature_error([0.0])", ("h_over_s: must be a finite ratio in (0, 64], got 0",)),
    "lattice_stiffness spacing 0": (
        "_core.lattice_stiffness(20, 0.0)",
        ("spacing: must be a finite length > 0 cm, got 0",),
    ),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_python_api_refuses_bad_numbers(name, workdir):
    call, says = CASES[name]
    api_refused(call, workdir, says=says, within_s=20.0)


def test_a_body_too_large_for_the_memory_left_is_a_memory_error_not_an_abort(workdir):
    # 1.6e7 points (under the cap), 1.6e8 bonds (5 GB) with 512 MB allowed
    api_refused(
        "limit_memory(512); problem.build_body(problem.rectangle(0.0, 0.0, 2000.0, 1000.0), 0.5)",
        workdir,
        exc="MemoryError",
        says=("out of memory: could not allocate", "for the bond list"),
    )


def test_a_static_problem_whose_factor_does_not_fit_is_a_memory_error_not_an_abort(workdir):
    # an 80 x 80 cm plate: its 287 MiB factor does not fit in 290 MB (tests/test_core_guards.py)
    plate = "problem.problem(problem.rectangle(0.0, 0.0, 80.0, 80.0), 0.5, [problem.fixed('base', problem.rectangle(0.0, 0.0, 80.0, 0.5))], coefficients=COEFFICIENTS)"
    api_refused(
        f"limit_memory(290); problem.solve_static({plate}, [])",
        workdir,
        exc="MemoryError",
        says=("out of memory: could not allocate", "for the factor"),
    )
