"""The generated model functions bound to numpy and CasADi, without SymPy.

``derivation.codegen`` prints every function of the model from the SymPy derivation
into ``derivation.generated_sources`` (plain Python source calling ``np.*``). Binding
that source needs only numpy or CasADi, so the numerical layers (the simulators, the
optimal control) load the model's functions from here and never import SymPy;
``derivation.model`` and ``derivation.codegen`` re-export these names.
"""

from __future__ import annotations

import types
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import casadi
import numpy


@dataclass(frozen=True)
class GeneratedSource:
    """Python source of one function of ``arguments`` returning ``len(outputs)`` values."""

    name: str
    arguments: tuple[str, ...]
    outputs: tuple[str, ...]
    source: str


def _casadi_namespace() -> types.SimpleNamespace:
    return types.SimpleNamespace(
        sin=casadi.sin,
        cos=casadi.cos,
        tan=casadi.tan,
        arctan=casadi.atan,
        arctan2=casadi.atan2,
        exp=casadi.exp,
        log=casadi.log,
        sqrt=casadi.sqrt,
        abs=casadi.fabs,
        sign=casadi.sign,
        tanh=casadi.tanh,
        where=casadi.if_else,
        logical_and=casadi.logic_and,
        logical_or=casadi.logic_or,
        nan=float("nan"),
    )


def _compile(generated: GeneratedSource, namespace: object) -> Callable:
    scope: dict[str, object] = {"np": namespace}
    exec(compile(generated.source, f"<generated {generated.name}>", "exec"), scope)
    return scope[generated.name]  # type: ignore[return-value]


def numpy_function(generated: GeneratedSource) -> Callable:
    """The generated source bound to numpy; numba can ``njit`` the result as it is."""
    return _compile(generated, numpy)


def casadi_function(generated: GeneratedSource) -> casadi.Function:
    """The generated source bound to CasADi, as a named-input ``casadi.Function`` (SX)."""
    python_function = _compile(generated, _casadi_namespace())
    inputs = [casadi.SX.sym(a) for a in generated.arguments]
    outputs = [casadi.SX(o) for o in python_function(*inputs)]
    # CasADi refuses consecutive underscores in names: law__function -> law_function.
    return casadi.Function(
        generated.name.replace("__", "_"),
        inputs,
        outputs,
        list(generated.arguments),
        list(generated.outputs),
    )


@cache
def model_sources() -> dict[str, GeneratedSource]:
    """Every function of the model, as printed from the derivation (loaded from the cache)."""
    from derivation.generated_sources import SOURCES

    return {
        name: GeneratedSource(name, tuple(arguments), tuple(outputs), source)
        for name, (arguments, outputs, source) in SOURCES.items()
    }


@cache
def numpy_functions() -> dict[str, Callable]:
    """The model's functions over numpy (scalars or arrays); numba-compilable."""
    return {name: numpy_function(src) for name, src in model_sources().items()}


@cache
def casadi_functions() -> dict[str, casadi.Function]:
    """The model's functions as named-input ``casadi.Function`` objects."""
    return {name: casadi_function(src) for name, src in model_sources().items()}
