"""The names a script needs import from the package tops, documented, loaded on demand."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

PACKAGES = ("capsule", "derivation", "ocp")


@pytest.mark.parametrize("package", PACKAGES)
def test_every_public_name_resolves_and_has_a_docstring(package: str) -> None:
    module = importlib.import_module(package)
    assert module.__doc__
    assert module.__all__, package
    for name in module.__all__:
        value = getattr(module, name)
        if name == "__version__" or not callable(value):
            continue
        assert (value.__doc__ or "").strip(), f"{package}.{name} has no docstring"
    with pytest.raises(AttributeError, match="no attribute 'not_a_name'"):
        module.not_a_name  # noqa: B018


@pytest.mark.slow
@pytest.mark.parametrize("package", PACKAGES)
def test_importing_a_package_top_loads_no_heavy_library(package: str) -> None:
    heavy = ("numba", "casadi", "sympy", "xarray", "dask", "matplotlib", "scipy")
    code = f"import sys, {package}; print(','.join(m for m in {heavy!r} if m in sys.modules))"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.strip() == "", out.stdout


def test_the_flat_names_are_the_modules_objects() -> None:
    import capsule
    import ocp
    from capsule.simulation import simulate
    from ocp.problem import RotorProblem

    assert capsule.simulate is simulate and ocp.RotorProblem is RotorProblem
    from capsule import Parameters  # the documented spelling works

    assert capsule.simulate(Parameters(omega=0.9)).Xp == 0.0  # below Omega1: the box rests
