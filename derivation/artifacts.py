"""Write the derivation's artifacts: a LaTeX document of the equations and a JSON file.

Both are deterministic: two runs give byte-identical files.
"""

from __future__ import annotations

import json
from pathlib import Path

import sympy as sp

from derivation import friction
from derivation.checks import Check, run_checks
from derivation.limits import characteristic_limits
from derivation.mechanics import dimensional_equations, dimensionless_equations, friction_force
from derivation.model import model_sources


def equations() -> dict[str, sp.Expr]:
    """The derived equations by name, for documents and JSON."""
    dim = dimensional_equations()
    eqs = dimensionless_equations()
    lim = characteristic_limits()
    return {
        "dimensional_acceleration": dim.acceleration,
        "dimensional_normal_reaction": dim.normal_reaction,
        "propelling_force": eqs.propelling_force,
        "normal_reaction": eqs.normal_reaction,
        "acceleration": eqs.acceleration,
        "friction_coulomb": friction.coulomb(),
        "friction_smoothed_coulomb": friction.smoothed_coulomb(),
        "friction_smoothed_stribeck": friction.smoothed_stribeck(),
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
