"""One code generator for every numeric backend: SymPy -> Python source -> numpy or CasADi.

The printer emits plain Python source that calls functions through one namespace
``np`` (``np.sin``, ``np.sign``, ``np.arctan``, ``np.abs``, ``np.where``, ...). The
same source is executed twice: with ``np`` bound to numpy (the function is then also
compilable by numba, which resolves ``np.*`` calls natively), and with ``np`` bound to
a small CasADi shim (``sign``, ``atan``, ``fabs``, ``if_else``). ``lambdify`` is not
used because its CasADi output breaks on ``sign`` and ``Piecewise``.

Common subexpressions are extracted once with ``sympy.cse``.
"""

from __future__ import annotations

import types
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import casadi
import numpy
import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

_FUNCTIONS = {
    "sin": "sin",
    "cos": "cos",
    "tan": "tan",
    "atan": "arctan",
    "atan2": "arctan2",
    "exp": "exp",
    "log": "log",
    "sqrt": "sqrt",
    "Abs": "abs",
    "sign": "sign",
    "tanh": "tanh",
}


class BackendPrinter(PythonCodePrinter):
    """Prints SymPy expressions as Python source over an abstract ``np`` namespace."""

    def _print_Function(self, expr: sp.Function) -> str:
        name = type(expr).__name__
        if name not in _FUNCTIONS:
            raise NotImplementedError(f"no backend mapping for function {name!r}")
        args = ", ".join(self._print(a) for a in expr.args)
        return f"np.{_FUNCTIONS[name]}({args})"

    _print_sin = _print_cos = _print_tan = _print_atan = _print_atan2 = _print_Function
    _print_exp = _print_log = _print_Abs = _print_sign = _print_tanh = _print_Function

    def _print_Pow(self, expr: sp.Pow, rational: bool = False) -> str:
        base, exponent = expr.args
        if exponent == sp.Rational(1, 2):
            return f"np.sqrt({self._print(base)})"
        if exponent == -sp.Rational(1, 2):
            return f"(1.0/np.sqrt({self._print(base)}))"
        if exponent.is_Integer and 0 < abs(int(exponent)) <= 4:
            factor = f"({self._print(base)})"
            product = "(" + "*".join([factor] * abs(int(exponent))) + ")"
            return product if exponent > 0 else f"(1.0/{product})"
        return f"(({self._print(base)})**({self._print(exponent)}))"

    def _print_Rational(self, expr: sp.Rational) -> str:
        return repr(float(expr))

    def _print_Integer(self, expr: sp.Integer) -> str:
        return repr(float(expr))

    def _print_Float(self, expr: sp.Float) -> str:
        return repr(float(expr))

    def _print_Pi(self, expr: sp.Expr) -> str:
        return repr(float(sp.pi))

    def _print_Exp1(self, expr: sp.Expr) -> str:
        return repr(float(sp.E))

    def _print_Piecewise(self, expr: sp.Piecewise) -> str:
        result = "np.nan"
        for value, condition in reversed(expr.args):
            if condition == sp.true:
                result = self._print(value)
            else:
                result = f"np.where({self._print(condition)}, {self._print(value)}, {result})"
        return result

    def _print_Relational(self, expr: sp.core.relational.Relational) -> str:
        return f"(({self._print(expr.lhs)}) {expr.rel_op} ({self._print(expr.rhs)}))"

    def _print_And(self, expr: sp.And) -> str:
        return "np.logical_and(" + ", ".join(self._print(a) for a in expr.args) + ")"

    def _print_Or(self, expr: sp.Or) -> str:
        return "np.logical_or(" + ", ".join(self._print(a) for a in expr.args) + ")"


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


@dataclass(frozen=True)
class GeneratedSource:
    """Python source of one function of ``arguments`` returning ``len(outputs)`` values."""

    name: str
    arguments: tuple[str, ...]
    outputs: tuple[str, ...]
    source: str


def generate_source(
    name: str,
    arguments: Sequence[sp.Symbol],
    outputs: dict[str, sp.Expr],
) -> GeneratedSource:
    """Print ``outputs`` (name -> expression) as one function of ``arguments``."""
    printer = BackendPrinter({"fully_qualified_modules": False})
    exprs = [sp.sympify(e) for e in outputs.values()]
    free = set().union(*(e.free_symbols for e in exprs))
    missing = free - set(arguments)
    if missing:
        raise ValueError(
            f"{name}: expressions depend on undeclared symbols {sorted(map(str, missing))}"
        )
    replacements, reduced = sp.cse(
        exprs, symbols=sp.numbered_symbols("_cse"), optimizations="basic"
    )
    names = [str(a) for a in arguments]
    lines = [f"def {name}({', '.join(names)}):"]
    for symbol, expr in replacements:
        lines.append(f"    {symbol} = {printer.doprint(expr)}")
    for out_name, expr in zip(outputs, reduced, strict=True):
        lines.append(f"    {out_name} = {printer.doprint(expr)}")
    lines.append(f"    return {', '.join(outputs)}" + ("," if len(outputs) == 1 else ""))
    return GeneratedSource(name, tuple(names), tuple(outputs), "\n".join(lines) + "\n")


NUMPY_MODULE_HEADER = '''"""The derived model's functions over numpy, as a module. Generated by
``python -m derivation.generate`` from the SymPy derivation; do not edit.

The same source text as ``derivation.generated_sources.SOURCES``, bound to numpy. Being a
real module file (not ``exec``), its functions can be imported without SymPy or CasADi
and compiled by numba with an on-disk cache. A test checks this file is up to date.
"""

# ruff: noqa
# fmt: off

import numpy as np
'''


def render_numpy_module(sources: dict[str, GeneratedSource], extra: str = "") -> str:
    """The text of a module defining every generated function over numpy, then ``extra``.

    Also defines ``ARGUMENTS`` and ``OUTPUTS`` (name -> argument / output names),
    ``FUNCTIONS`` (name -> function) and ``numpy_functions()`` (returns ``FUNCTIONS``).
    """
    parts = [NUMPY_MODULE_HEADER]
    for src in sources.values():
        parts.append("\n\n" + src.source)
    arguments = "".join(f"    {name!r}: {src.arguments!r},\n" for name, src in sources.items())
    outputs = "".join(f"    {name!r}: {src.outputs!r},\n" for name, src in sources.items())
    functions = "".join(f"    {name!r}: {name},\n" for name in sources)
    parts.append(f"\n\nARGUMENTS = {{\n{arguments}}}\nOUTPUTS = {{\n{outputs}}}\n")
    parts.append(f"FUNCTIONS = {{\n{functions}}}\n")
    if extra:
        parts.append("\n\n" + extra)
    parts.append(
        "\n\ndef numpy_functions():\n"
        '    """The functions by name (the same objects on every call)."""\n'
        "    return FUNCTIONS\n"
    )
    return "".join(parts)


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
