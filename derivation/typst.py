"""A SymPy -> Typst math printer, used to typeset the derived equations in the report.

``typst_math(expr)`` returns Typst *math-mode* markup (put it between ``$ ... $``).
The printer subclasses SymPy's ``StrPrinter`` and overrides what Typst writes
differently:

* products are juxtaposition (``2 N mu``); quotients are ``(num)/(den)``, which Typst
  sets as a built-up fraction and strips the parentheses of;
* ``sqrt(x)``, ``x^(p/q)``; ``sign -> op("sgn")``, ``Abs -> abs()``, ``atan -> arctan``,
  ``log -> ln``;
* the derivation's rotor-angle symbols ``alpha_d -> alpha'`` and
  ``alpha_dd -> alpha''`` (tau-derivatives); time derivatives of applied functions
  ``Derivative(alpha(t), t) -> dot(alpha)``, second -> ``dot.double(alpha)``;
* Greek names are Typst's math names (``mu``, ``Omega``; SymPy's ``lamda`` ->
  ``lambda``); ``alpha0 -> alpha_0``, ``omega_max -> omega_"max"``; other multi-letter
  names are set in italic text.
"""

from __future__ import annotations

from typing import Any, ClassVar

import sympy as sp
from sympy.core.function import AppliedUndef
from sympy.printing.conventions import split_super_sub
from sympy.printing.precedence import PRECEDENCE, precedence
from sympy.printing.str import StrPrinter

GREEK = {
    "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa",
    "lambda", "mu", "nu", "xi", "omicron", "pi", "rho", "sigma", "tau", "upsilon", "phi",
    "chi", "psi", "omega",
}  # fmt: skip
# SymPy spells lambda "lamda" (lambda is a Python keyword).
GREEK_ALIASES = {"lamda": "lambda", "Lamda": "Lambda"}

# The derivation's plain symbols for the rotor angle's tau-derivatives.
DEFAULT_SYMBOL_NAMES = {"alpha_d": "alpha'", "alpha_dd": "alpha''"}

FUNCTION_NAMES = {
    "sin": "sin",
    "cos": "cos",
    "tan": "tan",
    "cot": "cot",
    "sinh": "sinh",
    "cosh": "cosh",
    "tanh": "tanh",
    "asin": "arcsin",
    "acos": "arccos",
    "atan": "arctan",
    "log": "ln",
    "sign": 'op("sgn")',
    "Max": "max",
    "Min": "min",
}

_DOTS = {1: "dot", 2: "dot.double", 3: "dot.triple"}


def _greek(name: str) -> str | None:
    name = GREEK_ALIASES.get(name, name)
    return name if name.lower() in GREEK else None


def _name_part(name: str) -> str:
    """One name without sub/superscripts as Typst math: a letter, a Greek name or text."""
    greek = _greek(name)
    if greek is not None:
        return greek
    if len(name) == 1 or name.isdigit():
        return name
    return f'italic("{name}")'


def _script_part(script: str) -> str:
    greek = _greek(script)
    if greek is not None:
        return greek
    if len(script) == 1 or script.isdigit():
        return script
    return f'"{script}"'  # upright text, e.g. omega_"max"


def symbol_to_typst(name: str) -> str:
    """Typst math for a symbol name: ``alpha0 -> alpha_0``, ``omega_max -> omega_"max"``."""
    base, supers, subs = split_super_sub(name)
    text = _name_part(base)
    for mark, scripts in (("_", subs), ("^", supers)):
        if len(scripts) == 1:
            text += mark + _script_part(scripts[0])
        elif scripts:
            text += mark + "(" + ", ".join(_script_part(s) for s in scripts) + ")"
    return text


def _is_single_token(text: str) -> bool:
    """True if ``text`` needs no parentheses as a sub/superscript or a fraction part."""
    return text.isalnum() and (text.isdigit() or len(text) == 1 or _greek(text) is not None)


class TypstPrinter(StrPrinter):
    """Print SymPy expressions as Typst math-mode markup.

    Settings (besides ``StrPrinter``'s):
        symbol_names: ``{symbol name: Typst markup}``, overriding the default spelling
            (defaults: ``alpha_d -> alpha'``, ``alpha_dd -> alpha''``).
        function_arguments: print the arguments of undefined applied functions
            (``alpha(t)``); ``False`` prints just ``alpha``, as in mechanics texts.
    """

    printmethod = "_typst"
    _default_settings: ClassVar[dict[str, Any]] = {
        **StrPrinter._default_settings,
        "symbol_names": {},
        "function_arguments": True,
    }

    def __init__(self, settings: dict[str, Any] | None = None) -> None:
        super().__init__(settings)
        self._symbol_names = {**DEFAULT_SYMBOL_NAMES, **self._settings["symbol_names"]}

    # -- atoms -------------------------------------------------------------------------
    def _print_Symbol(self, expr: sp.Symbol) -> str:
        if expr.name in self._symbol_names:
            return self._symbol_names[expr.name]
        return symbol_to_typst(expr.name)

    _print_Dummy = _print_Symbol

    def _print_Integer(self, expr: sp.Integer) -> str:
        return str(expr.p)

    def _print_Rational(self, expr: sp.Rational) -> str:
        if expr.q == 1:
            return str(expr.p)
        sign = "-" if expr.p < 0 else ""
        return f"{sign}{abs(expr.p)}/{expr.q}"

    def _print_Float(self, expr: sp.Float) -> str:
        text = StrPrinter._print_Float(self, expr)
        if "e" in text:
            mantissa, exponent = text.split("e")
            return f"{mantissa} times 10^({int(exponent)})"
        return text

    def _print_Pi(self, expr: Any) -> str:
        return "pi"

    def _print_Exp1(self, expr: Any) -> str:
        return "e"

    def _print_ImaginaryUnit(self, expr: Any) -> str:
        return "i"

    def _print_Infinity(self, expr: Any) -> str:
        return "infinity"

    def _print_NegativeInfinity(self, expr: Any) -> str:
        return "-infinity"

    def _print_NaN(self, expr: Any) -> str:
        return '"NaN"'

    # -- products, quotients, powers ----------------------------------------------------
    def _print_product(self, factors: list[sp.Expr]) -> str:
        parts: list[str] = []
        for factor in factors:
            text = self.parenthesize(factor, PRECEDENCE["Mul"], strict=False)
            # Two numbers side by side would read as one: separate them with a dot.
            if parts and (text[0].isdigit() or text.startswith("-")) and parts[-1][-1].isdigit():
                parts.append("dot")
            parts.append(text)
        return " ".join(parts)

    def _fraction(self, numerator: sp.Expr, denominator: sp.Expr) -> str:
        num = self._print(numerator)
        den = self._print(denominator)
        num = num if _is_single_token(num) else f"({num})"
        den = den if _is_single_token(den) else f"({den})"
        return f"{num}/{den}"

    def _print_Mul(self, expr: sp.Mul) -> str:
        if expr.could_extract_minus_sign():
            positive = -expr
            text = self._print(positive)
            if precedence(positive) < PRECEDENCE["Mul"]:
                text = f"({text})"
            return f"-{text}"
        numerator, denominator = sp.fraction(expr, exact=True)
        if denominator != 1:
            return self._fraction(numerator, denominator)
        factors = list(expr.as_ordered_factors())
        return self._print_product(factors)

    def _print_Pow(self, expr: sp.Pow, rational: bool = False) -> str:
        base, exponent = expr.as_base_exp()
        if exponent.is_number and exponent.is_negative:
            positive = base if exponent == -1 else sp.Pow(base, -exponent, evaluate=False)
            return self._fraction(sp.Integer(1), positive)
        if exponent == sp.Rational(1, 2):
            return f"sqrt({self._print(base)})"
        exp_text = self._print(exponent)
        if isinstance(base, sp.Function) and not isinstance(base, AppliedUndef | sp.Abs):
            # sin(x)^2 is written sin^2(x)
            if exponent.is_Integer and exponent > 0 and base.func.__name__ in FUNCTION_NAMES:
                head, _, rest = self._print(base).partition("(")
                return f"{head}^{exp_text}({rest}"
        base_text = self.parenthesize(base, PRECEDENCE["Pow"], strict=True)
        if not _is_single_token(exp_text):
            exp_text = f"({exp_text})"
        return f"{base_text}^{exp_text}"

    # -- functions --------------------------------------------------------------------
    def _print_Function(self, expr: sp.Function) -> str:
        name = expr.func.__name__
        args = ", ".join(self._print(arg) for arg in expr.args)
        if isinstance(expr, AppliedUndef):
            head = symbol_to_typst(name)
            return f"{head}({args})" if self._settings["function_arguments"] else head
        head = FUNCTION_NAMES.get(name, f'op("{name}")')
        return f"{head}({args})"

    def _print_Abs(self, expr: sp.Abs) -> str:
        return f"abs({self._print(expr.args[0])})"

    def _print_exp(self, expr: sp.exp) -> str:
        exponent = self._print(expr.args[0])
        return f"e^{exponent}" if _is_single_token(exponent) else f"e^({exponent})"

    def _print_Derivative(self, expr: sp.Derivative) -> str:
        function = expr.expr
        if len(expr.variable_count) == 1:
            variable, count = expr.variable_count[0]
            head = self._print_Function(function) if isinstance(function, AppliedUndef) else None
            if head is not None and not self._settings["function_arguments"]:
                if variable.name == "t" and count in _DOTS:
                    return f"{_DOTS[count]}({head})"
                if count <= 3:
                    return head + "'" * count
        variables = " ".join(
            f"dif {self._print(v)}" + (f"^{n}" if n > 1 else "") for v, n in expr.variable_count
        )
        order = sum(n for _, n in expr.variable_count)
        numerator = "dif" + (f"^{order}" if order > 1 else "")
        return f"({numerator} {self.parenthesize(function, PRECEDENCE['Mul'])})/({variables})"

    # -- relations, piecewise, matrices -------------------------------------------------
    def _print_Relational(self, expr: sp.core.relational.Relational) -> str:
        operators = {"==": "=", "!=": "!=", "<": "<", "<=": "<=", ">": ">", ">=": ">="}
        return f"{self._print(expr.lhs)} {operators[expr.rel_op]} {self._print(expr.rhs)}"

    def _print_Piecewise(self, expr: sp.Piecewise) -> str:
        rows = []
        for value, condition in expr.args:
            if condition == sp.true:
                rows.append(f'{self._print(value)} & "otherwise"')
            else:
                rows.append(f'{self._print(value)} & "if" {self._print(condition)}')
        return "cases(" + ", ".join(rows) + ")"

    def _print_MatrixBase(self, expr: sp.MatrixBase) -> str:
        rows = [", ".join(self._print(v) for v in expr.row(i)) for i in range(expr.rows)]
        return "mat(" + "; ".join(rows) + ")"

    _print_ImmutableMatrix = _print_MatrixBase
    _print_MutableDenseMatrix = _print_MatrixBase
    _print_ImmutableDenseMatrix = _print_MatrixBase


def typst_math(expr: Any, **settings: Any) -> str:
    """Typst math-mode markup for a SymPy expression (without the ``$`` delimiters)."""
    return TypstPrinter(settings).doprint(sp.sympify(expr))
