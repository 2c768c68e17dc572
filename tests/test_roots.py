"""capsule.solvers.roots.brentq against SciPy's brentq (an independent implementation)."""

from __future__ import annotations

import math

import pytest
from scipy.optimize import brentq as scipy_brentq

from capsule.solvers.exact import ROOT_RTOL, ROOT_XTOL
from capsule.solvers.roots import brentq


def _slip_velocity(t: float) -> float:
    """A slip velocity at constant speed: Coulomb deceleration plus the rotor's force."""
    return 0.35 - 0.6 * t + 0.4 * (math.cos(1.7 * t + 0.3) - math.cos(0.3)) / 1.7


CASES = [
    ("cubic", lambda x: x**3 - 2.0 * x - 5.0, 2.0, 3.0),
    ("quintic, reversed bracket", lambda x: (x - 0.3) ** 5 + 1e-3 * (x - 0.3), 1.0, -1.0),
    ("sine", math.sin, 3.0, 4.0),
    ("cosine on a wide bracket", lambda x: math.cos(x) - x, -2.0, 10.0),
    ("slip velocity", _slip_velocity, 0.0, 3.0),
    ("root at the bracket end", lambda x: x * (x + 2.0), 0.0, 1.0),
    ("root at the other end", lambda x: x - 1.5, -1.0, 1.5),
    ("flat-ish", lambda x: math.exp(-1.0 / (x * x)) - 1e-3, 0.05, 2.0),
    ("steep", lambda x: math.tanh(1e6 * (x - 1e-3)), -1.0, 1.0),
]


@pytest.mark.parametrize(
    ("f", "a", "b"), [case[1:] for case in CASES], ids=[case[0] for case in CASES]
)
@pytest.mark.parametrize(
    ("xtol", "rtol"), [(ROOT_XTOL, ROOT_RTOL), (2e-12, ROOT_RTOL), (1e-6, 1e-9)]
)
def test_brentq_matches_scipy(f, a, b, xtol, rtol) -> None:
    expected, info = scipy_brentq(f, a, b, xtol=xtol, rtol=rtol, maxiter=200, full_output=True)
    root = brentq(f, a, b, xtol=xtol, rtol=rtol, maxiter=200)
    assert info.converged
    assert abs(root - expected) <= 1e-12 * max(1.0, abs(expected))
    if f(a) == 0.0 or f(b) == 0.0:
        assert root in (a, b)  # returned before any iteration (SciPy reports no count)
        return
    # The same iterations (as in Brent 1973 / SciPy): the limit that SciPy needs suffices,
    # one fewer does not.
    assert brentq(f, a, b, xtol=xtol, rtol=rtol, maxiter=info.iterations) == root
    with pytest.raises(RuntimeError, match="did not converge"):
        brentq(f, a, b, xtol=xtol, rtol=rtol, maxiter=info.iterations - 1)


def test_bracket_ends_that_are_roots_are_returned() -> None:
    assert brentq(lambda x: x, 0.0, 1.0) == 0.0
    assert brentq(lambda x: x - 1.0, 0.0, 1.0) == 1.0


def test_same_sign_names_the_bracket() -> None:
    with pytest.raises(ValueError, match=r"opposite signs.*\[1\.0, 2\.0\]"):
        brentq(lambda x: x * x + 1.0, 1.0, 2.0)


def test_iteration_limit_and_tolerances() -> None:
    with pytest.raises(RuntimeError, match="after 3 iterations"):
        brentq(math.sin, 3.0, 4.0, maxiter=3)
    with pytest.raises(RuntimeError, match="after 0 iterations"):
        brentq(math.sin, 3.0, 4.0, maxiter=0)
    assert brentq(math.sin, 3.0, 4.0, maxiter=200) == pytest.approx(math.pi, abs=1e-12)
    for bad in ({"xtol": 0.0}, {"rtol": 1e-16}, {"maxiter": -1}):
        with pytest.raises(ValueError):
            brentq(math.sin, 3.0, 4.0, **bad)
    with pytest.raises(ValueError, match="NaN"):
        brentq(lambda x: math.nan if x > 3.5 else -1.0, 3.0, 4.0)
