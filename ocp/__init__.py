"""Optimal rotor-speed profiles for the capsule robot.

* ``ocp.problem`` -- what: ``RotorProblem`` (frozen, validated), ``Mode``, ``Formulation``.
* ``ocp.transcription`` -- how: multi-phase Radau collocation (``Transcription``).
* ``ocp.solve`` -- ``solve`` (a new ``OcpResult`` per call), ``solve_fixed_rotor``,
  ``SolverOptions``, ``QUICK``.
* ``ocp.search`` -- the candidate search: cyclic mode sequences x starts, screened on a
  coarse mesh, grown by one phase, refined; run on worker processes.
* ``ocp.policy`` -- which candidate is the answer (verified, reached from rest, stable).
* ``ocp.guesses`` -- initial guesses (constant speed, pumped rotor, a previous optimum).
* ``ocp.baselines`` -- rotor feasibility, the constant-speed steady state
  (``constant_speed_steady_state``, Xp NaN at lift-off), ``best_constant_speed``.
* ``ocp.verify`` -- exact re-simulation (compiled kernel), Floquet multiplier,
  certificates; ``parameters_for``, ``LIFT_OFF_TOLERANCE``.
* ``ocp.families`` -- ``solve_family``, ``solve_bounds_path``, ``solve_grid``,
  ``grid_dataset``.
* ``ocp.result`` -- ``OcpResult``, ``Status``, ``Verification``, ``Certificates``,
  ``Candidate``.
* ``ocp.plots``, ``ocp.cli`` -- figure, ``capsule ocp`` and its NetCDF file.

Example::

    from ocp.problem import RotorProblem
    from ocp.solve import solve
    result = solve(RotorProblem(w_max=2.0, u_max=3.0))
    print(result.status, result.Xp, result.verification.passed, len(result.candidates))
"""
