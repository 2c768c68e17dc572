"""capsule: simulation and analysis of an inertially driven capsule robot.

Starosta & Fritzkowski, "Inertial Forces and Friction in Propulsion of a Rigid Body",
Appl. Sci. 2025, 15, 517. Equations come from ``derivation``; this package simulates
and maps them; ``ocp`` optimises the rotor speed; ``reports`` builds the PDF report.
"""

from importlib.metadata import PackageNotFoundError, version

from capsule.parameters import BASIC_DATASET, FrictionLaw, ParameterError, Parameters

try:
    __version__ = version("capsule")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"

__all__ = ["BASIC_DATASET", "FrictionLaw", "ParameterError", "Parameters", "__version__"]
