"""One generator, two printers, one equality test: SymPy, numpy, CasADi and numba agree.

Reference: SymPy's own exact evaluation of the derived expressions (``evalf``) at random
points. Tolerance 1e-12 relative (pydy's ``test_cse_same_numerical_results`` pattern).
"""

from __future__ import annotations

import numba
import numpy as np
import pytest
import sympy as sp

from derivation.codegen import (
    casadi_function,
    generate_source,
    numpy_function,
)
from derivation.model import (
    casadi_functions,
    derive_sources,
    numpy_functions,
    numpy_module_text,
)

RNG_SEED = 20250107
POINTS = 200

# Physically meaningful sampling ranges for each argument.
RANGES = {
    "V": (-2.0, 2.0),
    "alpha": (-7.0, 7.0),
    "alpha_d": (0.0, 3.0),
    "alpha_dd": (-5.0, 5.0),
    "mu": (0.0, 1.0),
    "beta": (0.05, 1.5),
    "eta": (1.0, 1e4),
    "delta": (0.0, 3.0),
    "slip": (-1.0, 1.0),
    "tau": (0.0, 20.0),
    "tau0": (0.0, 20.0),
    "X0": (-5.0, 5.0),
    "V0": (-1.0, 1.0),
    "Omega": (0.5, 2.5),
    "alpha0": (-3.2, 3.2),
    "Xdd": (-3.0, 3.0),
    "T": (-1.5, 1.5),
    "iota": (0.0, 0.5),
    "mu_static": (0.0, 1.5),
    "N": (0.0, 2.0),
}


def _sample(arguments: tuple[str, ...], rng: np.random.Generator) -> dict[str, np.ndarray]:
    sample = {a: rng.uniform(*RANGES[a], size=POINTS) for a in arguments}
    if "slip" in sample:
        sample["slip"] = np.where(sample["slip"] < 0, -1.0, 1.0)
    return sample


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(derive_sources()))
def test_numpy_casadi_sympy_agree(name: str) -> None:
    src = derive_sources()[name]
    rng = np.random.default_rng(RNG_SEED)
    sample = _sample(src.arguments, rng)
    if name == "limits":  # keep every limit real and positive: mu < 1, large Omega
        sample["mu"] = rng.uniform(0.01, 0.9, POINTS)
        sample["Omega"] = rng.uniform(1.8, 2.5, POINTS)
    args = [sample[a] for a in src.arguments]
    numpy_out = np.array(numpy_functions()[name](*args), dtype=float)
    f = casadi_functions()[name]
    casadi_out = np.array([_floats(f(*[a[i] for a in args])) for i in range(POINTS)], dtype=float).T
    exprs = _reference_expressions(name)
    symbols = [sp.Symbol(a) for a in src.arguments]
    for out_index, expr in enumerate(exprs):
        plain = expr.xreplace({s: sp.Symbol(s.name) for s in expr.free_symbols})
        for i in range(0, POINTS, 1 if "__" not in name else 8):
            point = {s: sp.Float(a[i], 30) for s, a in zip(symbols, args, strict=True)}
            exact = float(plain.evalf(30, subs=point))
            scale = max(1.0, abs(exact))
            assert abs(numpy_out[out_index, i] - exact) <= 1e-12 * scale, (name, out_index, i)
            assert abs(casadi_out[out_index, i] - exact) <= 1e-12 * scale, (name, out_index, i)


def _floats(out) -> list[float]:
    """A CasADi call's outputs as floats (one output comes back bare, not in a tuple)."""
    return [float(v) for v in (out if isinstance(out, tuple | list) else (out,))]


def _reference_expressions(name: str) -> list[sp.Expr]:
    """The derived SymPy expressions behind each generated function."""
    from derivation import friction
    from derivation.limits import limit_expressions
    from derivation.mechanics import V, dimensionless_equations, friction_force
    from derivation.model import LIMIT_NAMES, coulomb_arc_expressions, slip

    eqs = dimensionless_equations()
    fx, normal = eqs.propelling_force, eqs.normal_reaction
    if name == "forces":
        return [fx, normal]
    if name == "limits":
        lim = limit_expressions().as_dict()
        return [lim[n] for n in LIMIT_NAMES]
    if name == "drive_energy":
        from derivation.drive import dimensionless_drive

        drive = dimensionless_drive()
        return [
            drive.drive_torque,
            drive.drive_power,
            drive.friction_power,
            drive.mechanical_energy,
        ]
    law_name, function = name.split("__")
    law = friction.FRICTION_LAWS[law_name]

    def in_model(expr):
        return expr.subs(friction.normal, normal)

    smoothed = eqs.acceleration.subs(friction_force, in_model(law.smoothed))
    kinetic = in_model(law.kinetic.subs(sp.sign(V), slip))
    expressions = {
        "static_bound": lambda: [law.static_bound],
        "kinetic_bound": lambda: [law.kinetic.subs(sp.sign(V), 1).subs(V, 0)],
        "slip_acceleration": lambda: [eqs.acceleration.subs(friction_force, kinetic), fx, normal],
        "smoothed_acceleration": lambda: [smoothed, fx, normal],
        "smoothed_jacobian": lambda: [smoothed, sp.diff(smoothed, V)],
        "friction_force": lambda: [in_model(law.smoothed), in_model(law.kinetic), normal],
        "coulomb_arc": lambda: list(coulomb_arc_expressions(law)),
        "relations": lambda: [e for e, _ in law.relations],
    }
    return expressions[function]()


def test_numba_compiles_generated_numpy_source() -> None:
    """The numpy binding is numba-compilable as generated and gives the same numbers."""
    rng = np.random.default_rng(RNG_SEED)
    for name in (
        "static__smoothed_acceleration",
        "stribeck__slip_acceleration",
        "coulomb__coulomb_arc",
    ):
        src = derive_sources()[name]
        sample = _sample(src.arguments, rng)
        python_f = numpy_functions()[name]
        jitted = numba.njit(python_f)
        for i in range(20):
            args = [float(sample[a][i]) for a in src.arguments]
            np.testing.assert_allclose(jitted(*args), python_f(*args), rtol=1e-14, atol=1e-14)


def test_generated_numpy_module_is_fresh() -> None:
    """``derivation/generated_numpy.py`` equals a fresh derivation (run derivation.generate)."""
    from pathlib import Path

    from derivation import generated_numpy

    assert Path(generated_numpy.__file__).read_text() == numpy_module_text()


def test_generated_numpy_module_gives_the_numbers_of_the_exec_binding() -> None:
    """The module's functions are the same source as ``numpy_functions()``: equal bits."""
    from derivation import generated_numpy

    rng = np.random.default_rng(RNG_SEED)
    module_functions = generated_numpy.numpy_functions()
    assert set(module_functions) == set(numpy_functions())
    for name, exec_function in numpy_functions().items():
        arguments = generated_numpy.ARGUMENTS[name]
        assert arguments == derive_sources()[name].arguments
        sample = _sample(arguments, rng)
        with np.errstate(all="ignore"):
            expected = np.array(exec_function(*(sample[a] for a in arguments)))
            got = np.array(module_functions[name](*(sample[a] for a in arguments)))
        assert got.shape == (len(generated_numpy.OUTPUTS[name]), POINTS)
        np.testing.assert_array_equal(got, expected)


def test_sign_abs_atan_and_piecewise_in_both_backends() -> None:
    x, y = sp.symbols("x y", real=True)
    expr = {
        "out": sp.sign(x) * sp.Abs(y) + sp.atan(x * y),
        "branch": sp.Piecewise((x**2, x < 0), (sp.sqrt(y**2 + 1), True)),
    }
    src = generate_source("probe", (x, y), expr)
    f_np = numpy_function(src)
    f_ca = casadi_function(src)
    for xv, yv in ((-1.5, 2.0), (0.0, -3.0), (2.5, 0.5)):
        exact = [float(e.subs({x: xv, y: yv})) for e in expr.values()]
        np.testing.assert_allclose(f_np(xv, yv), exact, rtol=1e-14)
        np.testing.assert_allclose([float(v) for v in f_ca(xv, yv)], exact, rtol=1e-14)


def test_undeclared_symbol_is_an_error() -> None:
    x, y = sp.symbols("x y")
    with pytest.raises(ValueError, match="undeclared symbols"):
        generate_source("bad", (x,), {"out": x + y})
