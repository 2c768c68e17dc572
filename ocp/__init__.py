"""Optimal rotor-speed profiles for the capsule robot (issue 5).

* ``ocp.problem`` -- what: ``RotorProblem`` (frozen, validated), ``Mode``, ``Formulation``.
* ``ocp.transcription`` -- how: multi-phase Radau collocation (``Transcription``).
* ``ocp.solve`` -- solving: ``solve``, ``solve_fixed_rotor``, ``solve_family``,
  ``solve_bounds_path``, ``solve_grid``, ``grid_dataset``; ``SolverOptions``, ``QUICK``;
  references ``constant_speed_steady_state`` (Xp NaN at lift-off), ``best_constant_speed``
  (largest admissible constant-speed Vp); ``decide_rotor_feasibility``.
* ``ocp.result`` -- ``OcpResult`` with ``Status`` and ``Verification``.
* ``ocp.verify`` -- exact re-simulation of an optimum; ``parameters_for``, ``LIFT_OFF_TOLERANCE``.
* ``ocp.plots``, ``ocp.cli`` -- figure, ``capsule ocp`` and its NetCDF file.

Example::

    from ocp.problem import RotorProblem
    from ocp.solve import solve
    result = solve(RotorProblem(w_max=2.0, u_max=3.0))
    print(result.status, result.Xp, result.verification.passed)
"""
