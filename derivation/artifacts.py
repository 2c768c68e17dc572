"""Write the derivation's artifacts: a LaTeX document of the equations and a JSON file.

Both are deterministic: two runs give byte-identical files.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import sympy as sp
from sympy.printing.repr import ReprPrinter

from derivation import friction
from derivation.checks import Check, run_checks
from derivation.limits import CharacteristicLimits, constant_speed_forces, limit_expressions
from derivation.mechanics import dimensional_equations, dimensionless_equations, friction_force
from derivation.model import model_sources


def equations() -> dict[str, sp.Expr]:
    """The derived equations by name, for documents and JSON."""
    dim = dimensional_equations()
    eqs = dimensionless_equations()
    lim = limit_expressions()
    return {
        "dimensional_acceleration": dim.acceleration,
        "dimensional_normal_reaction": dim.normal_reaction,
        "propelling_force": eqs.propelling_force,
        "normal_reaction": eqs.normal_reaction,
        "acceleration": eqs.acceleration,
        "friction_coulomb": friction.COULOMB.kinetic,
        "friction_smoothed_coulomb": friction.COULOMB.smoothed,
        "friction_smoothed_stribeck": friction.STRIBECK.smoothed,
        **{f"limit_{name}": expr for name, expr in lim.as_dict().items()},
    }


_TITLES = {
    "dimensional_acceleration": r"Box acceleration $\ddot x$ (Lagrange, SI)",
    "dimensional_normal_reaction": r"Normal reaction $N$ (SI)",
    "propelling_force": r"Propelling force $\hat F_X = F_x/(Mg)$, Eq.~(9a) with $\alpha''$",
    "normal_reaction": r"Normal reaction $\hat N = N/(Mg)$, Eq.~(9b) with $\alpha''$",
    "acceleration": r"Equation of motion $X''$, Eq.~(7) with friction $T$",
    "friction_coulomb": r"Coulomb friction, Eq.~(13)",
    "friction_smoothed_coulomb": r"Smoothed Coulomb friction, Eq.~(14)",
    "friction_smoothed_stribeck": r"Smoothed Stribeck friction, Eq.~(15)",
}


def latex_document(checks: list[Check]) -> str:
    lines = [
        r"\documentclass{article}",
        r"\usepackage{amsmath}",
        r"\begin{document}",
        r"\section*{Derived equations of the capsule model}",
        r"Primes are derivatives in $\tau$; $T$ is the friction force over $Mg$.",
    ]
    for name, expr in equations().items():
        title = _TITLES.get(name, name.replace("limit_", "Limit ").replace("_", r"\_"))
        lines += [
            rf"\paragraph{{{title}}}",
            r"\begin{equation*}",
            sp.latex(expr),
            r"\end{equation*}",
        ]
    lines += [r"\section*{Checks against the paper}", r"\begin{tabular}{lll}"]
    for c in checks:
        lines.append(rf"{c.name.replace('_', ' ')} & {'pass' if c.passed else 'FAIL'} \\")
    lines += [r"\end{tabular}", r"\end{document}", ""]
    return "\n".join(lines)


def write_artifacts(out_dir: Path, provenance: dict[str, object] | None = None) -> list[Check]:
    """Write ``equations.tex`` and ``derivation.json`` to ``out_dir``; return the checks.

    ``provenance`` (package version, git commit, ...) is recorded in the JSON.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    checks = run_checks()
    (out_dir / "equations.tex").write_text(latex_document(checks))
    data = {
        "model": "Starosta & Fritzkowski (2025), two counter-rotating particles, general alpha(tau)",
        "symbols": {
            "alpha, alpha_d, alpha_dd": "rotor angle and its first two tau-derivatives",
            "V": "dimensionless velocity X'",
            str(friction_force): "friction force / (M g)",
        },
        "equations": {name: sp.srepr(expr) for name, expr in equations().items()},
        "equations_text": {name: str(expr) for name, expr in equations().items()},
        "generated_sources": {name: src.source for name, src in model_sources().items()},
        "checks": [c.__dict__ for c in checks],
        "provenance": provenance or {},
    }
    text = json.dumps(data, indent=2, sort_keys=True, allow_nan=False)
    (out_dir / "derivation.json").write_text(text + "\n")
    return checks


# --- the stored derivation --------------------------------------------------------

STORED_MODULE = Path(__file__).with_name("generated_expressions.py")


class _Repr(ReprPrinter):
    """``srepr`` that keeps an undefined function's assumptions (``alpha(t)`` is real):
    SymPy's own drops them, and the rebuilt expression would then not equal the derived."""

    def _print_UndefinedFunction(self, function) -> str:
        given = getattr(function, "_explicit_class_assumptions", {})
        keywords = "".join(f", {key}={value!r}" for key, value in sorted(given.items()))
        return f"Function({function.__name__!r}{keywords})"


def render_stored_module() -> str:
    """The text of ``generated_expressions.py``: the derived equations, the characteristic
    limits, the constant-speed forces (each as SymPy's ``srepr``, which is Python that
    rebuilds the expression) and the checks against the paper, from a fresh derivation."""
    fx, normal = constant_speed_forces()
    groups = {
        "EQUATIONS": equations(),
        "LIMITS": limit_expressions().as_dict(),
        "CONSTANT_SPEED_FORCES": {"propelling_force": fx, "normal_reaction": normal},
    }
    printer = _Repr()
    texts = {g: {n: printer.doprint(e) for n, e in exprs.items()} for g, exprs in groups.items()}
    names = sorted(
        {
            name
            for exprs in texts.values()
            for text in exprs.values()
            for name in re.findall(r"\b([A-Za-z_]\w*)\b(?!=)", re.sub(r"'[^']*'", "", text))
            if name not in ("True", "False", "None")
        }
    )
    lines = [
        '"""Generated by ``python -m derivation.generate`` from the SymPy derivation; do not edit.',
        "",
        "The derived expressions (``derivation.artifacts.stored_derivation``) and the checks",
        "against the paper, so that documents need not re-derive them; a test re-derives",
        "everything and checks this file is up to date.",
        '"""',
        "",
        f"from sympy import {', '.join(names)}",
        "",
    ]
    for group, exprs in texts.items():
        lines.append(f"{group} = {{")
        lines += [f"    {name!r}: {text}," for name, text in exprs.items()]
        lines += ["}", ""]
    lines.append("CHECKS = [")
    lines += [f"    {tuple(check.__dict__.values())!r}," for check in run_checks()]
    lines += ["]", ""]
    return "\n".join(lines)


@dataclass(frozen=True)
class StoredDerivation:
    """What the derivation gives documents, as stored by ``python -m derivation.generate``."""

    equations: dict[str, sp.Expr]  # as ``equations()``
    limits: CharacteristicLimits  # as ``limit_expressions()``
    constant_speed_forces: tuple[sp.Expr, sp.Expr]  # as ``constant_speed_forces()``
    checks: list[Check]  # as ``run_checks()``


def stored_derivation() -> StoredDerivation:
    """The derivation's results read from ``generated_expressions.py``, many times faster
    than deriving them (``benchmarks/bench_startup.py`` times both). Equal to a fresh
    derivation (tested)."""
    from derivation import generated_expressions as stored

    forces = stored.CONSTANT_SPEED_FORCES
    return StoredDerivation(
        equations=dict(stored.EQUATIONS),
        limits=CharacteristicLimits(**stored.LIMITS),
        constant_speed_forces=(forces["propelling_force"], forces["normal_reaction"]),
        checks=[Check(*row) for row in stored.CHECKS],
    )
