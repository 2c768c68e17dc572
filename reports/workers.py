"""What the report's background workers load once, before any of them starts.

The workers are forked from one server process (``multiprocessing``'s forkserver, itself
started fresh, never forked from the build's process), which imports this module first:
the libraries every job imports (matplotlib, SciPy, CasADi, SymPy through the derivation,
xarray, numba) and the compiled kernels the jobs load from numba's cache without running
a parallel one. Each worker then starts with them in its memory instead of importing and
loading them again; the jobs compute exactly what they computed in a fresh process.

No parallel kernel is run here (``capsule.kernels.points`` is only imported): a thread
pool in the server would be inherited, half-dead, by every forked worker. (The one thread
the server starts, watching the build's process, is not inherited: it only reads the
parent's id.)
"""

from __future__ import annotations

import importlib
import os

MODULES = (
    "numpy",
    "scipy.integrate",
    "scipy.optimize",
    "casadi",
    "matplotlib.figure",
    "matplotlib.pyplot",
    "xarray",
    "derivation.model",
    "capsule.simulation",
    "capsule.solvers.exact",
    "capsule.kernels",
    "capsule.kernels.points",
    "capsule.kernels.rotor_program",
    "capsule.kernels.slip_rhs",
    "capsule.maps",
    "capsule.sweep",
    "capsule.design",
    "capsule.atlas",
    "capsule.continuation",
    "ocp.solver",
    "ocp.search",
    "ocp.align",
    "ocp.policy",
    "ocp.verify",
    "ocp.baselines",
    "ocp.bound",
    "ocp.energy",
    "ocp.pareto",
    "reports.sections",
    "reports.sections.energy",
    "reports.sections.maps",
    "reports.sections.optimal_control",
    "reports.sections.steady_atlas",
)


def _load_modules() -> None:
    for name in MODULES:
        try:
            importlib.import_module(name)
        except Exception:  # a job importing it raises the error where it is reported
            pass


def _load_kernels() -> None:
    """Load the serial kernels from numba's cache (the rotor-program re-simulation of the
    OCP verification, the compiled slip acceleration of the exact solver) and the model's
    CasADi functions, as the jobs would on first use."""
    import numpy as np

    from capsule.kernels import slip_rhs
    from capsule.parameters import BASIC_DATASET
    from derivation.model import casadi_functions, numpy_functions
    from ocp.problem import RotorProblem
    from ocp.verify import run_kernel

    casadi_functions()
    numpy_functions()
    for physics in (BASIC_DATASET, BASIC_DATASET.replace(friction="stribeck", delta=2.0)):
        problem = RotorProblem.from_parameters(physics)
        run_kernel(problem, np.array([0.0, problem.T]), np.array([0.0]), 0.0, 1.7, 0.0, 2)
        model = problem.model
        q = np.asarray(model.friction, dtype=float)
        law, beta = model.law.code, float(model.beta)
        slip_rhs.constant_speed(0.0, 0.0, 1, 1.7, 0.0, law, q, beta, 1.0)
        knots, zero = np.array([0.0, problem.T]), np.zeros(1)
        slip_rhs.program(0.0, 0.0, 1, knots, zero, zero, zero + 1.7, 6.28, law, q, beta, 1.0)


def preload() -> None:
    """Import the jobs' modules and load their serial kernels (errors are left to the jobs)."""
    _load_modules()
    try:
        _load_kernels()
    except Exception:
        pass


def watch_the_build() -> None:
    """In the worker server: die with the process that started it (even after its SIGKILL).

    The server's workers watch the server in turn (their initializer), so none of them
    lives on with parent 1 holding the caller's pipes. The variable is set only while the
    build starts the server, and removed here so that the workers do not inherit it.
    """
    from reports.sections import WATCH_PARENT_ENV

    parent = os.environ.pop(WATCH_PARENT_ENV, "")
    if parent.isdigit():
        from capsule.lifecycle import watch_parent

        watch_parent(int(parent))


watch_the_build()
preload()
