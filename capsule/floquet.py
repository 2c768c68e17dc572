"""The Floquet multiplier ``P'(V*)`` of a simulation's steady state (dimensionless).

``P: V(0) -> V(tau_p)`` is the once-per-period velocity map at constant rotor speed; at
its fixed point ``V*`` its derivative decides stability (``< 1``: the orbit attracts;
``capsule.steady_state`` proves ``P' >= 0``). The exact solver's is the compiled map's
own derivative (closed-form Coulomb arcs, variational equations along Stribeck arcs,
saltation factors at reversals; 0 when the orbit sticks); the smoothed solver's a central
difference of its own period map (the smoothed law is smooth). Imports the kernels and
solvers only, so ``capsule.simulation`` and ``capsule.steady_state`` can both use it.
"""

from __future__ import annotations

import numpy as np


def floquet_multiplier_at(params, rotor, solver: str, v_star: float) -> float | None:
    """``P'(V*)`` of ``solver``'s period map (``"exact"`` or ``"smoothed"``) at ``V*``.

    ``params``: the ``capsule.Parameters`` (their model); ``rotor``: the rotor profile,
    ``None`` for a rotor program that is not a constant speed (no multiplier then);
    ``v_star``: the fixed point, units ``r omega0``.
    """
    from capsule.rotor import ConstantSpeed

    if not isinstance(rotor, ConstantSpeed):
        return None
    model = params.model
    if solver == "exact":
        from capsule.kernels import exact, orbit

        q = np.asarray(model.friction, dtype=float)
        p = exact.make_parameters(float(rotor.omega), model.law.code, q, model.beta, rotor.alpha0)
        _, _, derivative, _, failed = orbit.period_orbit(p, 0.0, float(v_star), np.empty((64, 4)))
        return None if failed else float(derivative)
    from capsule.solvers.drive import Drive
    from capsule.solvers.smoothed import SmoothedSolver

    engine = SmoothedSolver(Drive(model, rotor))
    step = 1e-5 * max(1.0, abs(v_star))
    up = engine.period_map(v_star + step)[0]
    down = engine.period_map(v_star - step)[0]
    return float((up - down) / (2.0 * step))
