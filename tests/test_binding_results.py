"""The binding's result dicts against the Rust structs they are converted from by serde
(crates/pericem-py/src/to_python.rs). The structs' fields are read from the Rust source,
so a field added to a result struct is expected here, and reaches Python, without an
edit of the binding or of this test: each dict has exactly the struct's fields as keys
(`#[serde(skip)]`, `rename` and `flatten` applied), and each value has the type that
the field's Rust type converts to: an integer a Python int, a float a float, an
`Option` None or the value, a fixed-size array a tuple, a numeric `Vec` a flat NumPy
array (float64, uint32 for unsigned counts, uint8 for bools), a `Vec` of structs a dict
of columns, any other `Vec` a list."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from pericem import _core
from pericem.coupled import run_coupled
from pericem.problem import solve_static
from pericem.scenarios import column, compression

ROOT = Path(__file__).resolve().parents[1]
SOURCES = [
    "crates/pericem-core/src/drivers/coupled.rs",
    "crates/pericem-core/src/drivers/static_load.rs",
    "crates/pericem-core/src/drivers/transport_only.rs",
    "crates/pericem-py/src/transport_api.rs",
    "crates/pericem-core/src/solvers/breakage.rs",
    "crates/pericem-core/src/solvers/stability.rs",
    "crates/pericem-core/src/solvers/soft_mode.rs",
    "crates/pericem-core/src/solvers/mechanics.rs",
    "crates/pericem-py/src/lib.rs",
    "crates/pericem-py/src/timings.rs",
]
# fixed-size arrays behind type aliases of the core
ALIASES = {"P2": "[f64; 2]"}
UNSIGNED = {"usize", "u64", "u32", "u16", "u8"}
SIGNED = {"isize", "i64", "i32", "i16", "i8"}
FLOATS = {"f64", "f32"}
# the NumPy dtype of a numeric Vec's array, by the element kind
DTYPES = {"float": np.float64, "unsigned": np.uint32, "signed": np.int64, "bool": np.uint8}

STRUCT = re.compile(r"^(?:pub(?:\([^)]*\))? )?struct (\w+)(?:<[^>]*>)? \{\n(.*?)^\}", re.M | re.S)
ENUM = re.compile(r"^pub enum (\w+)", re.M)
FIELD = re.compile(r"^\s*(?:pub(?:\([^)]*\))? )?(\w+): (.+),$")


def _parse():
    structs, enums = {}, set()
    for rel in SOURCES:
        text = (ROOT / rel).read_text()
        enums.update(ENUM.findall(text))
        for name, body in STRUCT.findall(text):
            fields, attrs = [], []
            for line in body.splitlines():
                s = line.strip()
                if s.startswith("#[serde("):
                    attrs.append(s)
                elif m := FIELD.match(line):
                    fields.append((m.group(1), m.group(2), " ".join(attrs)))
                    attrs = []
                elif s and not s.startswith("//"):
                    attrs = []
            structs[name] = fields
    return structs, enums


STRUCTS, ENUMS = _parse()


def normalize(ty: str) -> str:
    """References, lifetimes and module paths off; a slice is a Vec; `str` a String."""
    ty = re.sub(r"&('\w+ )?", "", ty.strip())
    ty = re.sub(r"\b\w+::", "", ty)
    if ty.startswith("[") and ";" not in ty:
        ty = f"Vec<{ty[1:-1]}>"
    ty = ALIASES.get(ty, ty)
    return "String" if ty == "str" else ty


def inner(ty: str, outer: str) -> str | None:
    return ty[len(outer) + 1 : -1] if ty.startswith(outer + "<") and ty.endswith(">") else None


def array(ty: str) -> tuple[str, int] | None:
    """`[T; N]` as (T, N)."""
    m = re.fullmatch(r"\[(.+); (\d+)\]", ty)
    return (m.group(1), int(m.group(2))) if m else None


def keys(name: str) -> dict[str, str]:
    """Dict key -> Rust type of a struct's serialized fields."""
    out = {}
    for field, ty, attrs in STRUCTS[name]:
        if "skip" in attrs:
            continue
        if "flatten" in attrs:
            out |= keys(normalize(ty))
            continue
        m = re.search(r'rename = "(\w+)"', attrs)
        out[m.group(1) if m else field] = normalize(ty)
    assert out, f"no fields parsed for {name}"
    return out


def numeric(ty: str) -> tuple[str, int] | None:
    """(kind, values per element) of a type that flattens into a numeric array."""
    ty = normalize(ty)
    if ty in FLOATS:
        return "float", 1
    if ty in UNSIGNED:
        return "unsigned", 1
    if ty in SIGNED:
        return "signed", 1
    if ty == "bool":
        return "bool", 1
    if a := array(ty):
        e = numeric(a[0])
        return (e[0], e[1] * a[1]) if e else None
    return None


def check_value(ty: str, v, where: str) -> None:
    ty = normalize(ty)
    if (t := inner(ty, "Option")) is not None:
        if v is not None:
            check_value(t, v, where)
    elif ty in UNSIGNED | SIGNED:
        assert type(v) is int, (where, ty, type(v))
    elif ty in FLOATS:
        assert type(v) is float, (where, ty, type(v))
    elif ty == "bool":
        assert type(v) is bool, (where, ty, type(v))
    elif ty == "String" or ty in ENUMS:
        assert type(v) is str, (where, ty, type(v))
    elif ty in STRUCTS:
        check_struct(ty, v, where)
    elif a := array(ty):
        assert type(v) is tuple and len(v) == a[1], (where, ty, v)
        for k, e in enumerate(v):
            check_value(a[0], e, f"{where}[{k}]")
    elif (t := inner(ty, "Vec")) is not None:
        check_seq(t, v, where)
    else:
        raise AssertionError(f"{where}: no rule for the Rust type {ty}")


def check_seq(elem: str, v, where: str, rows: int | None = None) -> None:
    """A sequence of `elem` (of `rows` elements when given): an empty float64 array when
    it is empty, whatever its element type."""
    elem = normalize(elem)
    if isinstance(v, np.ndarray) and v.size == 0 and v.dtype == np.float64 and v.ndim == 1:
        assert rows in (None, 0), (where, rows)
        return
    if num := numeric(elem):
        kind, width = num
        assert isinstance(v, np.ndarray) and v.ndim == 1, (where, elem, type(v))
        assert v.dtype == DTYPES[kind], (where, elem, v.dtype)
        assert v.size % width == 0 and (rows is None or v.size == rows * width), (where, v.size, width, rows)
    elif elem in STRUCTS:
        check_columns(elem, v, where, rows)
    else:
        assert type(v) is list and (rows is None or len(v) == rows), (where, elem, type(v))
        for k, e in enumerate(v):
            check_value(elem, e, f"{where}[{k}]")


def check_struct(name: str, d, where: str) -> None:
    want = keys(name)
    assert type(d) is dict and set(d) == set(want), (where, name, set(d) ^ set(want))
    for k, ty in want.items():
        check_value(ty, d[k], f"{where}.{k}")


def check_columns(name: str, cols, where: str, rows: int | None = None) -> None:
    """Records of struct `name` as columns, each of the same length."""
    want = keys(name)
    assert type(cols) is dict and set(cols) == set(want), (where, name, set(cols) ^ set(want))
    if rows is None:
        k, ty = next(iter(want.items()))
        c = cols[k]
        rows = len(c) if not numeric(ty) else c.size // numeric(ty)[1]
    assert rows > 0, where
    for k, ty in want.items():
        check_seq(ty, cols[k], f"{where}.{k}", rows)


def test_the_parser_reads_the_result_structs():
    """Guards the reference itself: the structs and their skip / flatten / rename."""
    assert {"cycles", "wall_s", "newton_iterations", "solve_columns"} <= set(keys("RunStats"))
    assert "shape" not in keys("SoftMode")  # #[serde(skip)]
    assert {"t_failure", "stats", "points", "mode_shape"} <= set(keys("CoupledOut"))  # flattened
    assert "F" in keys("StaticOutcome")  # renamed
    assert numeric("P2") == ("float", 2) and numeric("[[f64; 2]; 2]") == ("float", 4)


@pytest.fixture(scope="module")
def nominal_with_records():
    spec = column.spec(snapshot_times=(0.25, 0.5), record_cycles=True)
    return spec, _core.run_coupled(json.dumps(spec))


def test_run_coupled_gives_every_field_of_the_coupled_outcome(nominal_with_records):
    _, d = nominal_with_records
    # the nominal column fails by a soft mode, with records and snapshots: every
    # struct of the outcome is filled
    assert d["failure_mode"] is not None and d["mode_shape"] is not None
    assert isinstance(d["cycles"], dict) and isinstance(d["snapshots"], dict)
    check_struct("CoupledOut", d, "run_coupled")
    n = d["points"].size // 2
    assert d["mode_shape"].size == 2 * n
    assert all(u.size == 2 * n for u in d["snapshots"]["u"])


def test_run_coupled_without_records_gives_empty_sequences():
    d = _core.run_coupled(json.dumps(column.spec(t_max=0.05)))
    check_struct("CoupledOut", d, "run_coupled")
    for k in ("cycles", "snapshots"):
        assert isinstance(d[k], np.ndarray) and d[k].size == 0, k
    assert d["points"] is None and d["mode_shape"] is None


def test_the_coupled_result_carries_every_statistic_and_cycle_field(nominal_with_records):
    """Python's CoupledResult: stats is RunStats, field for field; cycles has every
    CycleRecord field (`load_factor` as `load`, reactions and sliders per cycle)."""
    spec, _ = nominal_with_records
    r = run_coupled(spec)
    assert set(r.stats) == set(keys("RunStats"))
    want = set(keys("CycleRecord")) - {"load_factor"} | {"load"}
    assert set(r.cycles) == want
    nt = r.cycles["time"].size
    assert r.cycles["reactions"].shape == (nt, len(spec["problem"]["constraints"]), 2)
    assert r.cycles["sliders"].shape[0] == nt and r.cycles["broken"].dtype == np.uint32
    assert [set(s) for s in r.snapshots] == [set(keys("Snapshot"))] * len(r.snapshots)
    assert all(s["intact"].dtype == bool and type(s["time"]) is float for s in r.snapshots)
    assert set(r.failure_mode) == set(keys("SoftMode")) | {"shape"}
    assert r.failure_mode["shape"].shape == r.points.shape


@pytest.fixture(scope="module")
def splitting():
    spec = compression.spec(0.5)
    steps = list(np.round(np.arange(1, 17) * 1e-4, 12))  # past splitting (about 1.4e-3 cm)
    return spec, steps, _core.solve_static(json.dumps(spec), steps, None)


def test_solve_static_gives_every_field_of_the_step_records(splitting):
    spec, steps, d = splitting
    check_struct("StaticOutcome", d, "solve_static")
    assert isinstance(d["steps"], dict) and d["steps"]["load_factor"].size == len(steps)
    assert d["steps"]["broken_total"][-1] > 0  # the records saw breakage
    n = d["points"].size // 2
    assert d["F"].size == 4 * n and d["intact"].dtype == np.uint8


def test_the_static_result_carries_every_report_field(splitting):
    spec, steps, _ = splitting
    r = solve_static(spec, steps)
    assert set(r.info["report"]) == set(keys("EquilibriumReport"))
    assert r.reactions.shape == (len(steps), len(r.constraint_names), 2)
    assert r.iterations.dtype == np.uint32 and r.info["broken"].dtype == np.uint32
    assert all(type(s) is list for s in r.info["stages_broken"])
    assert r.failures == [None] * len(steps)


def test_solve_static_without_load_steps_gives_empty_records(splitting):
    spec, _, _ = splitting
    check_struct("StaticOutcome", _core.solve_static(json.dumps(spec), [], None), "solve_static")
    r = solve_static(spec, [])
    assert r.reactions.shape == (0, len(r.constraint_names), 2) and r.failures == []
    assert r.iterations.dtype == np.uint32 and r.info["stages_broken"] == []


def test_build_body_gives_points_bonds_and_constants():
    d = _core.build_body(json.dumps(column.spec()["problem"]["body"]))
    check_struct("BodyOut", d, "build_body")
    assert d["bonds"].max() < d["points"].size // 2


def test_run_transport_gives_every_outcome_field_and_the_times():
    from pericem.problem import rectangle
    from pericem.transport import body, source, spec

    s = spec(
        body(rectangle(0, 0, 2, 1)), sources=[source(rectangle(-0.1, -0.1, 0.1, 1.1))], dt=1e-3, times=[0.01, 0.02]
    )
    d = _core.run_transport(json.dumps(s))
    check_struct("TransportOut", d, "run_transport")
    assert d["w"].size == 2 * d["held"].size and list(d["times"]) == [0.01, 0.02]


def test_the_timing_helpers_give_every_field():
    problem = json.dumps(column.spec()["problem"])
    d = _core.newton_iteration_timings(problem, 1.0, 2)
    check_struct("NewtonTimings", d, "newton_iteration_timings")
    assert d["assembly_s"].size == 2 and d["col_ptr"].dtype == np.int64
    d = _core.linear_kernel_timings(problem, 1.0, 2)
    check_struct("KernelTimings", d, "linear_kernel_timings")
    assert d["solve_faer_s"].size == 2
