"""Model registry: a model name resolves to a module-level callable.

A model is ``f(inputs: dict[str, float], options: dict) -> dict[str, float | str | bool]``.

Decisions
---------
* The registry is an immutable mapping from name to :class:`ModelSpec`; a spec names its
  callable by ``"module:function"`` instead of holding a function object.  Dask workers
  therefore import the model by name (no closures, nothing pickled by value) and a model
  whose module is missing (``column`` before ``pericem.scenarios.column`` exists) costs
  nothing until it is used.
* Each spec carries its default input table, its output names and an option schema, so
  ``pericem study create`` can reject an unknown option or an out-of-range value before
  anything is written.  The column's schema is the deck's fields (``pericem.deck``):
  one definition of its options, ranges and ``--set`` syntax.
* Models must be deterministic functions of (inputs, options): that is what makes study
  results independent of worker count and completion order.

Registered models
-----------------
``column``
    The attacked column of SCENARIOS.md part C: ``pericem.scenarios.column.run_qois``.
    Inputs are the 11 inputs of STUDIES.md **in the table units** (GPa, MPa cm^1/2, MPa,
    cm^2/yr, 1/yr); the column module converts them.  Outputs: ``t_f``, ``t_F`` (years),
    ``criterion`` (str) and ``censored`` (bool).  Options are the column deck's
    (``[lattice]`` and ``[column]``), each read and checked by its deck field, the
    same check as the deck's and ``pericem run column --set``'s; the combination
    (the spacing divides the column, the run fits the machine) is checked by
    ``pericem.scenarios.column.configuration`` where the column can be imported.
    ``t_max`` (years, default 10) is also read by the censoring rule of the analysis.
``toy_column``
    NOT physics.  A cheap analytic stand-in with the column's inputs and outputs
    (including censoring beyond ``t_max``) so the whole S1-S4 pipeline, figures and CLI
    can be exercised without the solver.  ``t_f`` is roughly proportional to ``1/D``
    like the known sensitivity of SCENARIOS.md.
``ishigami``
    ``sin x1 + a sin^2 x2 + b x3^4 sin x1`` on ``[-pi, pi]^3`` (a = 7, b = 0.1); its
    Sobol indices are known in closed form.
``linear``
    ``y = sum_i c_i x_i`` with ``c_i = i`` on ``[0, 1]^4``.  Test hooks: ``sleep``
    (seconds per run), ``log_file`` (append one line per execution), and failure
    injection ``fail_x1_above`` (raise when ``x1`` exceeds it) which, if
    ``fail_if_exists`` is set, only fires while that file exists (a transient failure
    that ``--retry-failed`` can then fix).
"""

from __future__ import annotations

import importlib
import json
import math
import os
import time
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Callable, Mapping

from .inputs import COLUMN_INPUTS, InputSpec, InputTable

__all__ = [
    "ModelSpec",
    "OptionSpec",
    "ModelUnavailableError",
    "MODELS",
    "get_model",
    "load_model",
    "model_names",
    "ishigami",
    "linear",
    "toy_column",
    "column",
]

ModelFn = Callable[[dict[str, float], dict[str, Any]], dict[str, Any]]


class ModelUnavailableError(RuntimeError):
    """The model's implementation cannot be imported here."""


@dataclass(frozen=True)
class OptionSpec:
    """One model option: type, default and allowed range, for validation and help.

    With ``field`` (a ``pericem.deck.Field``: the column's options) that field is the
    check and the parser, so ``study create --set`` reads and checks an option exactly
    as the deck and ``pericem run column --set`` do."""

    name: str
    kind: type
    default: Any = None
    minimum: float | None = None
    maximum: float | None = None
    help: str = ""
    field: Any = None

    def allowed(self) -> str:
        """Human-readable allowed range (used in error messages)."""
        if self.field is not None:
            return self.field.allowed()
        kind = {float: "a number", int: "an integer", str: "a string", bool: "true/false"}[self.kind]
        lo = "" if self.minimum is None else f" >= {self.minimum:g}"
        hi = "" if self.maximum is None else f" <= {self.maximum:g}"
        both = " and".join(p for p in (lo, hi) if p)
        return kind + both

    def parse(self, text: str) -> Any:
        """The value of ``--set name=text`` by the field's syntax (``Field.parse``), or
        None where the option has no field (the caller reads it as JSON)."""
        return None if self.field is None else self.field.parse(self.name, text)

    def validate(self, value: Any) -> Any:
        """Coerce ``value`` to the option type or raise ``ValueError`` naming the option."""
        if self.field is not None:
            return self.field.check(self.name, value)
        bad = ValueError(f"option {self.name}: must be {self.allowed()} (got {value!r})")
        if self.kind is bool:
            if not isinstance(value, bool):
                raise bad
            return value
        if self.kind is str:
            if not isinstance(value, str):
                raise bad
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise bad
        if self.kind is int and (not float(value).is_integer()):
            raise bad
        v = self.kind(value)
        if not math.isfinite(float(v)):
            raise bad
        if self.minimum is not None and v < self.minimum:
            raise bad
        if self.maximum is not None and v > self.maximum:
            raise bad
        return v


def _deck_options() -> tuple[OptionSpec, ...]:
    """The column's options as the deck defines them (``deck.LATTICE_FIELDS`` and
    ``deck.COLUMN_FIELDS``: type, range, unit, default), each checked by its field."""
    from ..deck import COLUMN_FIELDS, LATTICE_FIELDS

    return tuple(
        OptionSpec(name, f.kind, f.default, f.lo, f.hi, f"column option ({f.allowed()})", field=f)
        for name, f in {**LATTICE_FIELDS, **COLUMN_FIELDS}.items()
    )


@dataclass(frozen=True)
class ModelSpec:
    """A registered model.

    ``target`` is ``"module:function"``; ``qois`` are the float outputs to analyse;
    ``open_options`` lets unknown options pass through (no registered model uses it
    now: the column's options are the deck's fields).
    """

    name: str
    target: str
    inputs: InputTable
    outputs: tuple[str, ...]
    qois: tuple[str, ...]
    options: tuple[OptionSpec, ...] = ()
    open_options: bool = False
    description: str = ""
    censoring: bool = field(default=False)
    requires: tuple[str, ...] = ()
    #: ``"module:function"``, options -> a JSON-able dict of what the options make of the
    #: model that the inputs do not vary (the column's discrete flaw); reported beside
    #: the analysis (``pericem study analyze``)
    configuration: str | None = None

    def check_available(self) -> None:
        """Import the model and the modules it needs, or raise :class:`ModelUnavailableError`.

        Called by the coordinator before submitting anything, so a missing solver is one
        clear error instead of every sample failing with the same message.
        """
        self.load()
        for requirement in self.requires:
            module_name, _, attr = requirement.partition(":")
            what = f"{module_name}.{attr}" if attr else module_name
            try:
                module = importlib.import_module(module_name)
            except ImportError as exc:
                raise ModelUnavailableError(
                    f"model {self.name!r} needs {what}, which cannot be imported ({exc}); "
                    "build/install that part of pericem (here and on the workers)"
                ) from exc
            if attr and not hasattr(module, attr):
                raise ModelUnavailableError(f"model {self.name!r} needs {what}, which {module_name} does not define")

    def describe(self, options: Mapping[str, Any]) -> dict[str, Any] | None:
        """The model's configuration under ``options`` (``configuration``), or None: also
        where the model's module cannot be imported here (a coordinator may create and
        analyse a study without the solver; the run then reports the missing module).
        Bad options raise ``ValueError``."""
        if self.configuration is None:
            return None
        module_name, _, attr = self.configuration.partition(":")
        try:
            module = importlib.import_module(module_name)
        except ImportError:
            return None
        return dict(getattr(module, attr)(dict(options)))

    def option(self, name: str) -> OptionSpec | None:
        for o in self.options:
            if o.name == name:
                return o
        return None

    def validate_options(self, options: Mapping[str, Any]) -> dict[str, Any]:
        """Check ``options`` against the schema; return a plain dict (JSON-able)."""
        out: dict[str, Any] = {}
        for key, value in options.items():
            spec = self.option(key)
            if spec is None:
                if not self.open_options:
                    known = ", ".join(o.name for o in self.options) or "none"
                    raise ValueError(f"option {key}: not an option of model {self.name} (allowed: {known})")
                json.dumps(value)  # must be storable in the definition file
                out[key] = value
            else:
                out[key] = spec.validate(value)
        self.describe(out)  # a model that knows its configuration checks the whole set
        return out

    def load(self) -> ModelFn:
        """Import and return the callable (on whichever process calls it)."""
        module_name, _, attr = self.target.partition(":")
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:
            raise ModelUnavailableError(
                f"model {self.name!r} needs {self.target}, but {module_name} cannot be "
                f"imported here ({exc}); is that part of pericem built/installed on this "
                f"machine and on the workers?"
            ) from exc
        try:
            fn = getattr(module, attr)
        except AttributeError as exc:
            raise ModelUnavailableError(f"model {self.name!r}: {module_name} has no function {attr!r}") from exc
        return fn


# ---------------------------------------------------------------------------------------
# Model implementations (module-level so that workers import them by name).
# ---------------------------------------------------------------------------------------

ISHIGAMI_INPUTS = InputTable(tuple(InputSpec(f"x{i}", -math.pi, math.pi, "-", "Ishigami input") for i in (1, 2, 3)))

LINEAR_INPUTS = InputTable(tuple(InputSpec(f"x{i}", 0.0, 1.0, "-", f"linear input, weight {i}") for i in (1, 2, 3, 4)))


def ishigami(inputs: dict[str, float], options: dict[str, Any]) -> dict[str, float]:
    """Ishigami function ``sin x1 + a sin^2 x2 + b x3^4 sin x1`` (a, b from options)."""
    a = float(options.get("a", 7.0))
    b = float(options.get("b", 0.1))
    x1, x2, x3 = inputs["x1"], inputs["x2"], inputs["x3"]
    s1 = math.sin(x1)
    return {"y": s1 + a * math.sin(x2) ** 2 + b * x3**4 * s1}


def _log_execution(path: str, inputs: dict[str, float]) -> None:
    """Append one line per execution (O_APPEND keeps concurrent small writes whole)."""
    line = json.dumps({"inputs": inputs, "pid": os.getpid()}, sort_keys=True) + "\n"
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, line.encode())
    finally:
        os.close(fd)


def linear(inputs: dict[str, float], options: dict[str, Any]) -> dict[str, float]:
    """``y = sum_i i * x_i`` over the inputs in table order, with test hooks.

    Hooks (all optional): ``sleep`` seconds per run; ``log_file`` gets one line per
    execution (to count recomputation); ``fail_x1_above`` raises ``RuntimeError`` for
    samples with ``x1`` above it, only while ``fail_if_exists`` exists when that is set.
    """
    log_file = options.get("log_file")
    if log_file:
        _log_execution(str(log_file), inputs)
    sleep = float(options.get("sleep", 0.0))
    if sleep > 0:
        time.sleep(sleep)
    threshold = options.get("fail_x1_above")
    if threshold is not None and inputs["x1"] > float(threshold):
        marker = options.get("fail_if_exists")
        if not marker or os.path.exists(str(marker)):
            raise RuntimeError(f"injected failure: x1={inputs['x1']!r} > {threshold}")
    y = math.fsum(i * v for i, v in enumerate(inputs.values(), start=1))
    return {"y": y}


def toy_column(inputs: dict[str, float], options: dict[str, Any]) -> dict[str, Any]:
    """Analytic stand-in for the column (NOT physics; see module docstring).

    ``t_f = 0.1/D * (K_Ic/2.75)^2 * (30/E)^0.5`` years; ``t_F = t_f (1 + sigma_c/30)
    + 0.3 (30/K) + 50 (d_alpha - 0.002)``; censored (``t_F`` = NaN) if ``t_F > t_max``,
    and ``t_f`` NaN as well if even ``t_f > t_max``.
    """
    t_max = float(options.get("t_max", 10.0))
    t_f = 0.1 / inputs["D"] * (inputs["K_Ic"] / 2.75) ** 2 * math.sqrt(30.0 / inputs["E"])
    t_F = t_f * (1.0 + inputs["sigma_c"] / 30.0) + 0.3 * (30.0 / inputs["K"]) + 50.0 * (inputs["d_alpha"] - 0.002)
    criterion = "tangent" if inputs["dE"] < -19.0 else "newton"
    if t_F > t_max:
        return {
            "t_f": t_f if t_f <= t_max else math.nan,
            "t_F": math.nan,
            "criterion": "censored",
            "censored": True,
        }
    return {"t_f": t_f, "t_F": t_F, "criterion": criterion, "censored": False}


def column(inputs: dict[str, float], options: dict[str, Any]) -> dict[str, Any]:
    """The real column: ``pericem.scenarios.column.run_qois``, imported on first use."""
    try:
        mod = importlib.import_module("pericem.scenarios.column")
    except ImportError as exc:
        raise ModelUnavailableError(
            "model 'column' needs pericem.scenarios.column.run_qois, which cannot be "
            f"imported ({exc}). Build/install pericem with its scenarios module, or use "
            "model 'toy_column' to exercise the study pipeline."
        ) from exc
    run_qois = getattr(mod, "run_qois", None)
    if run_qois is None:
        raise ModelUnavailableError("pericem.scenarios.column has no run_qois(inputs, options)")
    return dict(run_qois(dict(inputs), dict(options)))


_T_MAX = OptionSpec("t_max", float, 10.0, 1e-9, None, "censoring time [yr]")

MODELS: Mapping[str, ModelSpec] = MappingProxyType(
    {
        "column": ModelSpec(
            name="column",
            target="pericem.studies.models:column",
            inputs=COLUMN_INPUTS,
            outputs=("t_f", "t_F", "criterion", "censored"),
            qois=("t_f", "t_F"),
            options=_deck_options(),
            censoring=True,
            requires=("pericem.scenarios.column:run_qois",),
            configuration="pericem.scenarios.column:configuration",
            description="attacked column, SCENARIOS.md part C",
        ),
        "toy_column": ModelSpec(
            name="toy_column",
            target="pericem.studies.models:toy_column",
            inputs=COLUMN_INPUTS,
            outputs=("t_f", "t_F", "criterion", "censored"),
            qois=("t_f", "t_F"),
            options=(_T_MAX,),
            censoring=True,
            description="analytic stand-in with the column's inputs/outputs (not physics)",
        ),
        "ishigami": ModelSpec(
            name="ishigami",
            target="pericem.studies.models:ishigami",
            inputs=ISHIGAMI_INPUTS,
            outputs=("y",),
            qois=("y",),
            options=(
                OptionSpec("a", float, 7.0, help="Ishigami a"),
                OptionSpec("b", float, 0.1, help="Ishigami b"),
            ),
            description="Ishigami test function",
        ),
        "linear": ModelSpec(
            name="linear",
            target="pericem.studies.models:linear",
            inputs=LINEAR_INPUTS,
            outputs=("y",),
            qois=("y",),
            options=(
                OptionSpec("sleep", float, 0.0, 0.0, 3600.0, "seconds per run"),
                OptionSpec("log_file", str, None, help="append a line per execution"),
                OptionSpec("fail_x1_above", float, None, help="raise when x1 exceeds this"),
                OptionSpec("fail_if_exists", str, None, help="fail only while this exists"),
            ),
            description="cheap weighted sum with test hooks",
        ),
    }
)


def model_names() -> list[str]:
    return sorted(MODELS)


def get_model(name: str) -> ModelSpec:
    """The :class:`ModelSpec` registered as ``name`` (``KeyError`` naming the choices)."""
    try:
        return MODELS[name]
    except KeyError:
        raise KeyError(f"unknown model {name!r}; registered: {', '.join(model_names())}") from None


def load_model(name: str) -> ModelFn:
    """Resolve ``name`` to its callable on the calling process."""
    return get_model(name).load()
