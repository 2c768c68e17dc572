"""derivation: the single source of the model's equations (SymPy).

Lagrange's equations of the box with two counter-rotating particles and a time-varying
rotor angle, the normal reaction, the friction laws, the characteristic speeds and mass
ratios (paper, Eqs. 1-16), their checks against the paper, and the one code generator
that turns them into numpy, numba and CasADi functions. The names a script needs import
from here, each loaded on first use::

    from derivation import dimensionless_equations, run_checks
    print(dimensionless_equations().normal_reaction)
    print(all(check.passed for check in run_checks()))
"""

from derivation.lazy import lazy_exports

# Public names loaded on first use: name -> module.
_LAZY = {
    "casadi_functions": "derivation.model",
    "limit_expressions": "derivation.limits",
    "constant_speed_forces": "derivation.limits",
    "dimensional_equations": "derivation.mechanics",
    "dimensionless_equations": "derivation.mechanics",
    "format_table": "derivation.checks",
    "numpy_functions": "derivation.model",
    "run_checks": "derivation.checks",
    "typst_math": "derivation.typst",
    "write_artifacts": "derivation.artifacts",
}


__getattr__, __dir__ = lazy_exports(__name__, globals(), _LAZY)


__all__ = sorted(_LAZY)
