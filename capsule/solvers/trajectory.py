"""The one contract every simulation engine keeps (``capsule.simulation.simulate``).

An engine is built from a ``Drive`` and its options and offers

* ``trajectory(x0, v0, periods, window, record, samples_per_period) -> Trajectory``:
  ``periods`` rotor periods from ``(X, V) = (x0, v0)`` at ``tau = 0``;
* ``period_map(velocity) -> (V after, displacement)``: one period from phase 0;
* ``steady_tolerance`` (default of ``simulate(steady_tolerance=)``) and
  ``fixed_point_tolerance`` (of the period-map fixed point).

Failures raise ``EngineFailure``; ``simulate`` reports them as a status, never raises.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


class EngineFailure(RuntimeError):
    """An engine could not continue (reported as a result status, not raised out)."""


@dataclass(frozen=True)
class Trajectory:
    """What an engine returns: states at the period boundaries, time histories, fractions.

    ``stick``, ``forward``, ``backward``: fractions of the measured ``window`` in each
    mode (from the arcs for event-driven engines, from samples otherwise).
    """

    boundary_X: np.ndarray
    boundary_V: np.ndarray
    stick: float
    forward: float
    backward: float
    tau: np.ndarray = field(default_factory=lambda: np.empty(0))
    X: np.ndarray = field(default_factory=lambda: np.empty(0))
    V: np.ndarray = field(default_factory=lambda: np.empty(0))
    arcs: tuple = ()
