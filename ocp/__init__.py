"""Optimal rotor-speed profiles for the capsule robot.

* ``ocp.problem`` -- what: ``RotorProblem`` (frozen, validated), ``Mode``, ``Formulation``.
* ``ocp.transcription`` -- how: multi-phase Radau collocation (``Transcription``).
* ``ocp.solver`` -- ``solve`` (a new ``OcpResult`` per call), ``solve_fixed_rotor``,
  ``SolverOptions``, ``QUICK``.
* ``ocp.sequence`` -- ``solve_sequence``: one NLP per call (one mode sequence, one
  mesh, one start or warm start), a verified ``OcpResult``.
* ``ocp.pipeline`` -- ``solve``'s stages as one list (``PIPELINE``) of named functions
  of one state, run in order by ``run``; ``ocp.settings`` -- every constant of the
  stages, per stage, with its reason, and the IPOPT defaults (``IPOPT_DEFAULTS``).
* ``ocp.search`` -- the candidate search: cyclic mode sequences x starts, screened on a
  coarse mesh, grown by one phase, refined; run on worker processes.
* ``ocp.align`` -- the align stage: a verified candidate's switch times and boundary arcs
  on free phase boundaries.
* ``ocp.policy`` -- which candidate is the answer (verified, reached from rest, stable).
* ``ocp.profiles``, ``ocp.trajectory``, ``ocp.reference`` -- below the result: its own
  measures, the trajectory and guess types, the constant-speed steady state.
* ``ocp.guesses`` -- initial guesses (constant speed, pumped rotor, a previous optimum).
* ``ocp.baselines`` -- rotor feasibility, the constant-speed steady state
  (``constant_speed_steady_state``, Xp NaN at lift-off), ``best_constant_speed``.
* ``ocp.verify`` -- exact re-simulation (compiled kernel), Floquet multiplier,
  certificates; ``parameters_for``, ``NORMAL_MARGIN_TOLERANCE``.
* ``ocp.bound`` -- ``upper_bound``: a closed-form relaxation bounding Xp (or Vp) from
  above for every mode sequence; each result reports its gap to it.
* ``ocp.families`` -- ``solve_family``, ``solve_bounds_path``, ``solve_grid``,
  ``grid_dataset``.
* ``ocp.result`` -- ``OcpResult``, ``Status``, ``Verification``, ``Certificates``,
  ``Candidate``.
* ``ocp.energy`` -- the drive's energy and motor limits in the NLP; energy figures of
  an optimum by exact re-simulation.
* ``ocp.pareto`` -- ``pareto_front``: the speed-energy front by continuation
  (``capsule pareto``, ``ocp.pareto_cli``).
* ``ocp.plots``, ``ocp.cli`` -- figure, ``capsule ocp`` and its NetCDF file.
* ``ocp.uncertain``, ``ocp.robust``, ``ocp.robust_cli`` -- friction known to a range
  (``RotorProblem(mu=(0.3, 0.5))``): one program for the worst case or the mean over
  scenarios, verified over the range (``solve_robust``, ``capsule ocp --robust``).
* ``ocp.sensitivity`` -- ``dXp/dmu``, ``dXp/dbeta``, ... of an optimum (envelope theorem),
  ``OcpResult.sensitivities``.

The names a script needs import from here, each loaded on first use (so registering the
``capsule ocp`` command imports no solver)::

    from ocp import RotorProblem, solve
    result = solve(RotorProblem(w_max=2.0, u_max=3.0))
    print(result.status, result.Xp, result.verification.passed, len(result.candidates))
"""

from derivation.lazy import lazy_exports

# Public names loaded on first use: name -> module.
_LAZY = {
    "Candidate": "ocp.result",
    "Certificates": "ocp.result",
    "Formulation": "ocp.problem",
    "Mode": "ocp.problem",
    "OcpFamily": "ocp.result",
    "OcpResult": "ocp.result",
    "ParetoFront": "ocp.pareto",
    "QUICK": "ocp.solver",
    "RobustResult": "ocp.robust",
    "RobustSettings": "ocp.robust",
    "RotorProblem": "ocp.problem",
    "SolverOptions": "ocp.solver",
    "Status": "ocp.result",
    "UncertaintyError": "ocp.uncertain",
    "Verification": "ocp.result",
    "best_constant_speed": "ocp.baselines",
    "constant_speed_steady_state": "ocp.baselines",
    "pareto_front": "ocp.pareto",
    "plot_result": "ocp.plots",
    "solve": "ocp.solver",
    "solve_family": "ocp.families",
    "solve_fixed_rotor": "ocp.solver",
    "solve_grid": "ocp.families",
    "solve_robust": "ocp.robust",
    "solve_sequence": "ocp.sequence",
}


__getattr__, __dir__ = lazy_exports(__name__, globals(), _LAZY)


__all__ = sorted(_LAZY)
