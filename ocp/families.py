"""Families and grids of rotor OCPs: continuation along a parameter or a bounds path,
and independent solves on a grid (optionally on a ``dask.distributed`` client).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from ocp.problem import RotorProblem
from ocp.result import OcpFamily, OcpResult
from ocp.solver import SolverOptions, solve

if TYPE_CHECKING:
    from capsule.model import Model
    from capsule.parameters import Parameters


def solve_family(
    problem: RotorProblem | Parameters | Model,
    name: str,
    values: Iterable[float],
    options: SolverOptions | None = None,
    progress: Callable[[OcpResult], None] | None = None,
) -> OcpFamily:
    """The optimum along one parameter (``mu``, ``beta``, ``w_max``, ...), by continuation:
    an :class:`ocp.OcpFamily` (a list of ``OcpResult`` with ``to_xarray``, ``plot``, ``summary``).

    ``problem``: the problem at the other values, or a ``capsule.Parameters`` (``Model``)
    for its physics. Each solve is warm-started from the previous solution
    (``SolverOptions.warm_first``, on by default): the previous optimum's own NLP is
    re-solved at the next value from its primal and dual solution and, when it verifies
    and its certificate passes (``ocp.pipeline.warm_certificate``: the sequences whose
    coarse value could come within ``SolverOptions.warm_margin`` of it, at first order
    in the step by the previous optimum's sensitivities, are screened again and none
    does), it is the answer without a search; otherwise the full search runs, the warm
    start one of its candidates. Where the optimum changes its mode sequence between two
    values the certificate sends that solve to the search (60 intervals, screen 20,
    grow 1, refine 1, mu 0.40 to 0.42: ``+-0-0`` to ``+-+0-``). The certificate needs the physics
    (``ocp.sensitivity.parameter_names``) to be what changes: along ``w_max``, ``u_max``
    or ``omega`` every value is searched. ``warm_first=False``: every value searched.
    """
    from ocp.problem import as_problem

    problem = as_problem(problem)
    results = []
    previous = None
    for value in values:
        result = solve(problem.replace(**{name: float(value)}), options, warm_start=previous)
        results.append(result)
        if progress:
            progress(result)
        if result.converged:
            previous = result
    return OcpFamily(results, param=name)


def solve_bounds_path(
    problems: Sequence[RotorProblem], options: SolverOptions | None = None
) -> list[OcpResult]:
    """Solve problems ordered from tight to relaxed, each warm-started from the previous.

    With ``keep_best_of_warm_start`` the optima are then non-decreasing along the path
    wherever each problem relaxes its predecessor.
    """
    return solve_family_list(problems, options)


def solve_family_list(
    problems: Sequence[RotorProblem], options: SolverOptions | None = None
) -> list[OcpResult]:
    results = []
    previous = None
    for problem in problems:
        result = solve(problem, options, warm_start=previous)
        results.append(result)
        if result.converged:
            previous = result
    return results


def solve_grid(
    problems: Sequence[RotorProblem],
    options: SolverOptions | None = None,
    client=None,
) -> list[dict]:
    """Independent OCPs (e.g. a (mu, beta) grid), optionally on a ``dask.distributed`` client.

    Returns ``summary()`` dicts (picklable, small). Without a client a plain loop is used.
    """
    if client is None:
        return [_solve_summary(p, options) for p in problems]
    futures = client.map(_solve_summary, list(problems), options=options, pure=False)
    return client.gather(futures)


def _solve_summary(problem: RotorProblem, options: SolverOptions | None = None) -> dict:
    return solve(problem, options).summary()


def grid_dataset(
    base: RotorProblem | Parameters | Model,
    axes: dict[str, Sequence[float]],
    options: SolverOptions | None = None,
    client=None,
):
    """A Cartesian grid of OCPs (e.g. ``{"mu": [...], "beta": [...]}``) as an ``xarray.Dataset``.

    ``base``: the problem at the other values, or a ``capsule.Parameters`` (``Model``) for
    its physics (``RotorProblem.from_parameters``).

    Points are independent solves (``solve_grid``; on ``client`` with Dask). Variables:
    ``Xp``, ``Xp_verified``, ``Xp_constant_speed`` (NaN where the constant speed lifts
    off: ``constant_speed_lifts_off`` = 1), ``gain`` (``gain_over_constant_speed``, in
    Xp, or in Vp with a free period: attribute ``gain_measure``),
    ``gain_over_best_constant_speed`` (free period only), ``status`` (``ocp.Status``
    codes, CF flags), ``merit_valid``, ``converged`` and
    ``verification_passed`` (1/0), ``iterations`` (IPOPT, all stages): all
    deterministic for the same inputs and commit. ``wall_time_s`` is the one
    machine-dependent variable (wall time of the solve stages, excluding verification):
    ignore it when comparing files. Attributes: ``problem_*`` (the base problem),
    ``solver_*`` (options) and the ``capsule.provenance.provenance()`` keys (package,
    version, commit, dirty, model).
    """
    import dataclasses
    import itertools

    import xarray as xr

    from ocp.problem import as_problem
    from ocp.result import Status, provenance_attributes

    base = as_problem(base)
    options = options or SolverOptions()
    names = list(axes)
    values = [np.asarray(axes[n], float) for n in names]
    points = list(itertools.product(*values))
    problems = [base.replace(**dict(zip(names, map(float, p), strict=True))) for p in points]
    summaries = solve_grid(problems, options, client)
    shape = tuple(len(v) for v in values)

    def field(key, cast=float):
        data = np.array([np.nan if s.get(key) is None else cast(s[key]) for s in summaries], float)
        return (names, data.reshape(shape))

    def flag(test):
        return (names, np.array([test(s) for s in summaries], float).reshape(shape))

    ds = xr.Dataset(
        {
            "Xp": field("Xp"),
            "Xp_verified": field("Xp_verified"),
            "Xp_constant_speed": field("Xp_constant_speed"),
            "constant_speed_lifts_off": flag(
                lambda s: s.get("constant_speed_regime") == "lift_off"
            ),
            "gain": field("gain_over_constant_speed"),
            "gain_over_best_constant_speed": field("gain_over_best_constant_speed"),
            "converged": flag(lambda s: s["status"] == Status.CONVERGED),
            "status": (
                names,
                np.array([s["status"] for s in summaries], np.int8).reshape(shape),
                {
                    "long_name": "status of the solve (ocp.Status)",
                    "flag_values": np.array([int(c) for c in Status], np.int8),
                    "flag_meanings": " ".join(c.value for c in Status),
                    "units": "1",
                },
            ),
            "merit_valid": (
                names,
                np.array([bool(s["merit_valid"]) for s in summaries]).reshape(shape),
                {"long_name": "Xp and the gains may be quoted (converged and verified)"},
            ),
            "verification_passed": field("verification_passed", lambda v: float(bool(v))),
            "iterations": field("iterations"),
            "wall_time_s": field("solve_time_s"),
        },
        coords=dict(zip(names, values, strict=True)),
    )
    ds["Xp_constant_speed"].attrs["meaning"] = "NaN where the constant mean speed lifts off"
    ds["gain"].attrs["meaning"] = "gain_over_constant_speed (measure: attribute gain_measure)"
    ds["wall_time_s"].attrs.update(
        {
            "units": "s",
            "meaning": "wall time of the solve stages (verification excluded)",
            "deterministic": "no: machine and load dependent; ignore when comparing files",
        }
    )
    ds.attrs.update({f"problem_{k}": str(v) for k, v in base.as_dict().items()})
    ds.attrs.update(
        {
            f"solver_{f.name}": str(getattr(options, f.name))
            for f in dataclasses.fields(options)
            if f.name != "ipopt_options"
        }
    )
    ds.attrs["gain_measure"] = "Vp" if base.free_period else "Xp"
    counts = {c.value: sum(s["status"] == int(c) for s in summaries) for c in Status}
    ds.attrs["success"] = int(all(s["success"] for s in summaries))
    ds.attrs["message"] = f"{len(summaries)} points: " + ", ".join(
        f"{n} {name}" for name, n in counts.items() if n
    )
    ds.attrs.update(provenance_attributes())
    return ds
