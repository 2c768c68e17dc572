"""capsule: simulation and analysis of an inertially driven capsule robot.

Starosta & Fritzkowski, "Inertial Forces and Friction in Propulsion of a Rigid Body",
Appl. Sci. 2025, 15, 517. Equations come from ``derivation``; this package simulates
and maps them; ``ocp`` optimises the rotor speed; ``reports`` builds the PDF report.

The names a script needs import from here (``from capsule import Parameters, simulate``);
each is loaded on first use, so importing ``capsule`` stays light::

    from capsule import Parameters, simulate
    result = simulate(Parameters(omega=1.3))  # exact stick-slip, k = 5 periods from rest
    print(result.Xp, result.regime)
"""

from importlib.metadata import PackageNotFoundError, version

from capsule.parameters import BASIC_DATASET, FrictionLaw, ParameterError, Parameters
from derivation.lazy import lazy_exports

try:
    __version__ = version("capsule")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"

# Public names loaded on first use: name -> module.
_LAZY = {
    "Atlas": "capsule.atlas",
    "Branch": "capsule.continuation",
    "ConstantSpeed": "capsule.rotor",
    "DCMotor": "capsule.motor",
    "EnergyFigures": "capsule.energy",
    "Identification": "capsule.identification",
    "KernelOptions": "capsule.kernels",
    "MotorGroups": "capsule.motor",
    "Orbit": "capsule.steady_state",
    "PiecewiseAcceleration": "capsule.rotor",
    "RobotDesign": "capsule.design",
    "SimulationResult": "capsule.simulation",
    "SweepSpec": "capsule.sweep",
    "boundary_curves": "capsule.atlas",
    "characteristic_limits": "capsule.limits",
    "coexisting_motions": "capsule.atlas",
    "continue_steady_state": "capsule.continuation",
    "grid_from_strings": "capsule.sweep",
    "identify": "capsule.identification",
    "map_figure": "capsule.maps",
    "open_sweep": "capsule.sweep",
    "plane_map": "capsule.maps",
    "plot_sweep_line": "capsule.line_sweep",
    "run_sweep": "capsule.sweep",
    "save_figure": "capsule.figures",
    "simulate": "capsule.simulation",
    "steady_orbit": "capsule.steady_state",
    "sweep_dataset": "capsule.sweep",
    "sweep_line": "capsule.line_sweep",
}


__getattr__, __dir__ = lazy_exports(__name__, globals(), _LAZY)


__all__ = [
    "BASIC_DATASET",
    "FrictionLaw",
    "ParameterError",
    "Parameters",
    "__version__",
    *sorted(_LAZY),
]
