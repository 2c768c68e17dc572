"""One-parameter sweeps: a Dataset over the swept parameter only, and its 1-D plot.

``sweep_line(params, "omega", values)`` computes the paper's measures (Eq. 16) with
the map kernels (``capsule.sweep``) at every value of one parameter, the others taken
from ``params``, and returns an ``xarray.Dataset`` whose only dimension is the swept
parameter. Besides the map variables (``Xp``, ``Vp``, ``regime`` codes, the status
convention of every sweep: per-point ``status`` and ``merit_valid``, attributes
``success``, ``status``, ``message``) it holds ``regime_name`` (the
``capsule.results.Regime`` names, ``failed`` where the solver failed). The parameters
held fixed are scalar coordinates; provenance is in the attributes.

``with_status(ds)`` adds ``regime_name`` to any sweep Dataset (maps too).
``plot_sweep_line(ds)`` draws one variable against the swept parameter over shaded
regime bands (rest, forward, forward-backward, backward, lift-off, failed).
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from capsule.parameters import ParameterError, Parameters
from capsule.results import REGIME_CODES, Regime, figure_and_axes, finish_figure

SWEPT = ("mu", "beta", "omega", "delta", "alpha0")
FAILED_NAME = "failed"
REGIME_COLOURS = {
    Regime.REST.value: "0.88",
    Regime.FORWARD.value: "#cfe8cf",
    Regime.FORWARD_BACKWARD.value: "#f5d76e",
    Regime.BACKWARD.value: "#f3d3d3",
    Regime.LIFT_OFF.value: "#c9d7f0",
    FAILED_NAME: "#e0a0a0",
}
"""Band colour of each regime in ``plot_sweep_line`` (lift-off blue, hatched)."""


def sweep_line(
    params: Parameters | None = None,
    name: str = "omega",
    values: Sequence[float] | np.ndarray | None = None,
    *,
    solver: str = "exact",
    k: int = 5,
    steady_values: bool = False,
):
    """Measures (Eq. 16) along one parameter, as a Dataset over that parameter only.

    Parameters
    ----------
    params : Parameters, optional
        The fixed parameters (friction law, ``eta``, ``delta``, ``x0``, ``v0``,
        ``alpha0`` and the values of the parameters not swept); the basic dataset
        (Eq. 8) by default.
    name : str
        The swept parameter: ``mu``, ``beta``, ``omega`` (rotor speed ``Omega``),
        ``delta`` (Stribeck only) or ``alpha0``.
    values : sequence of float
        Its values, finite, distinct and within the parameter's range; by default
        ``Omega = 0.5, 0.55, ..., 2.5`` (Table 2) when ``name`` is ``omega``.
    solver : str
        ``"exact"`` (stick-slip) or ``"smoothed"`` (the paper's Eqs. 14-15 at
        ``params.eta``).
    k : int
        The measured period is ``[k tau_p, (k + 1) tau_p]`` (Eq. 16).
    steady_values : bool
        Also compute ``Xp_steady``, ``Vp_steady`` of the periodic steady state.

    Returns
    -------
    xarray.Dataset
        One dimension, ``name``; variables ``Xp`` [r], ``Vp`` [r omega0], ``regime``
        (integer codes), ``regime_name``, ``status``, ``merit_valid``,
        ``stick_fraction``, ``steady``, ``min_normal_reaction`` [M g] and, when asked,
        the steady values. ``Xp`` and ``Vp`` are NaN where ``merit_valid`` is False.
        Attributes ``success`` (1: no point failed), ``status``, ``message``.

    Examples
    --------
    >>> import numpy as np
    >>> from capsule import Parameters, sweep_line
    >>> ds = sweep_line(Parameters(mu=0.4, beta=0.3), "omega", [0.8, 1.3, 1.7, 2.2])
    >>> list(ds.dims), [str(r) for r in ds.regime_name.values]
    (['omega'], ['rest', 'forward', 'forward_backward', 'lift_off'])
    >>> [int(s) for s in ds.status.values], [bool(v) for v in ds.merit_valid.values]
    ([0, 0, 0, 1], [True, True, True, False])
    """
    from capsule.sweep import SweepSpec, sweep_dataset

    params = Parameters() if params is None else params
    if not isinstance(params, Parameters):
        raise ParameterError("params must be a capsule.Parameters")
    if name not in SWEPT:
        raise ParameterError(f"name must be one of {', '.join(SWEPT)}, got {name!r}")
    if values is None:
        if name != "omega":
            raise ParameterError(f"values must be given when sweeping {name}")
        values = np.round(np.arange(0.5, 2.5 + 1e-9, 0.05), 12)
    values = np.atleast_1d(np.asarray(values, dtype=float))
    if values.ndim != 1 or values.size == 0:
        raise ParameterError(f"values of {name} must be a non-empty 1-D sequence")
    spec = SweepSpec.from_parameters(
        params, solver=solver, k=k, steady_values=steady_values, **{name: values}
    )
    full = sweep_dataset(spec)
    ds = full.isel({dim: 0 for dim in spec.dims if dim != name})
    if name in ("delta", "alpha0"):
        ds.attrs.pop(name, None)
    for fixed in ("delta", "alpha0"):
        if fixed != name:
            value = getattr(params, fixed)  # delta None: the law's value, 0 without one
            if value is None:
                value = params.model.friction_parameters.get(fixed, 0.0)
            ds = ds.assign_coords({fixed: value})
    return with_status(ds, name)


def with_status(ds, name: str | None = None):
    """A sweep Dataset with ``regime_name`` beside ``regime``, and the status convention.

    Works on any sweep Dataset (``sweep_dataset``, ``open_sweep``: one or more
    dimensions). ``regime_name`` is the ``capsule.results.Regime`` name of each point,
    ``failed`` where ``status`` is -1. Every sweep Dataset already holds ``status``
    (``capsule.results.SimulationStatus``: 0 success, 1 lift-off, -1 failed),
    ``merit_valid`` and the attributes ``success``, ``status``, ``message``; a file of
    an older version without them gets them here. ``name``: the swept parameter of a
    line, recorded in the ``swept`` attribute for ``plot_sweep_line``.
    """
    from capsule.sweep import STATUS_ATTRS, merit_valid, point_status, status_summary

    dims = ds["regime"].dims
    codes = ds["regime"].values.astype(int)
    if "status" not in ds.data_vars:
        failed = ds["failed"].values if "failed" in ds else None
        status = point_status(codes, failed)
        ds = ds.drop_vars("failed", errors="ignore").assign(
            status=(dims, status, STATUS_ATTRS["status"]),
            merit_valid=(dims, merit_valid(status, ds["Xp"].values), STATUS_ATTRS["merit_valid"]),
        )
        ds.attrs.update(status_summary(codes, failed))
    names_by_code = {code: regime.value for regime, code in REGIME_CODES.items()}
    lookup = np.vectorize(lambda c: names_by_code.get(int(c), FAILED_NAME), otypes=[object])
    regime_name = lookup(codes) if codes.size else np.empty(codes.shape, dtype=object)
    regime_name = np.where(ds["status"].values < 0, FAILED_NAME, regime_name)
    ds = ds.assign(
        regime_name=(dims, regime_name.astype(str), {"long_name": "motion regime (name)"})
    )
    if name is not None:
        ds.attrs["title"] = f"{ds.attrs.get('title', 'capsule parameter map')} (line over {name})"
        ds.attrs["swept"] = name
    return ds


def regime_bands(ds) -> list[tuple[str, float, float]]:
    """``(regime name, start, end)`` of the runs of equal regime along the swept axis.

    Band ends are midway between neighbouring samples (the first and last samples
    close the outer bands), so the bands tile the swept range.
    """
    name = ds.attrs.get("swept") or next(iter(ds.dims))
    x = np.asarray(ds[name].values, dtype=float)
    order = np.argsort(x)
    x = x[order]
    regimes = np.asarray(ds["regime_name"].values)[order]
    edges = np.concatenate(([x[0]], 0.5 * (x[1:] + x[:-1]), [x[-1]]))
    bands: list[tuple[str, float, float]] = []
    for i, regime in enumerate(regimes):
        if bands and bands[-1][0] == regime:
            bands[-1] = (str(regime), bands[-1][1], float(edges[i + 1]))
        else:
            bands.append((str(regime), float(edges[i]), float(edges[i + 1])))
    return bands


def plot_sweep_line(
    ds,
    variable: str = "Vp",
    *,
    ax=None,
    path: str | os.PathLike | None = None,
    limits: bool = True,
):
    """``variable`` against the swept parameter over shaded regime bands.

    Bands: rest grey, forward green, forward-backward yellow, backward red, lift-off
    blue and hatched (no value: the planar model does not hold), failed dark red.
    ``limits``: when the swept parameter is ``omega``, mark ``Omega1``, ``Omega2`` and
    ``Omegamax`` (Eqs. 11-12) as vertical lines. ``ax``: an Axes to draw into (default:
    a new Figure). Returns the Figure; saves it to ``path`` only when given.
    """
    if "regime_name" not in ds:
        raise ParameterError("ds must come from sweep_line (it has no regime_name)")
    if variable not in ds:
        raise ParameterError(
            f"variable must be one of {', '.join(sorted(map(str, ds.data_vars)))}, got {variable!r}"
        )
    name = ds.attrs.get("swept") or next(iter(ds.dims))
    fig, (axis,) = figure_and_axes(ax, 1, height=3.0)
    seen: set[str] = set()
    for regime, start, end in regime_bands(ds):
        lift = regime == Regime.LIFT_OFF.value
        axis.axvspan(
            start,
            end,
            facecolor=REGIME_COLOURS.get(regime, "white"),
            edgecolor="0.55" if lift else "none",
            hatch="//" if lift else None,
            lw=0,
            label=None if regime in seen else regime.replace("_", "-"),
        )
        seen.add(regime)
    x = ds[name].values
    axis.plot(x, ds[variable].values, "k.-", lw=1.0, ms=3)
    if limits and name == "omega":
        from capsule.limits import characteristic_limits

        found = characteristic_limits(float(ds["mu"]), float(ds["beta"]))
        for key, style in (("omega1", ":"), ("omega2", "--"), ("omega_max", "-.")):
            value = found.get(key)
            if value is not None and x.min() <= value <= x.max():
                axis.axvline(value, color="k", ls=style, lw=0.8)
                axis.annotate(
                    key.replace("omega", "Ω").replace("_max", "max"),
                    (value, 1.0),
                    xycoords=("data", "axes fraction"),
                    fontsize=7,
                    ha="center",
                    va="bottom",
                )
    units = ds[variable].attrs.get("units")
    axis.set_xlabel(name)
    axis.set_ylabel(f"{variable} [{units}]" if units else variable)
    axis.set_xlim(float(np.min(x)), float(np.max(x)))
    axis.legend(fontsize=7, loc="upper left")
    axis.grid(alpha=0.3)
    return finish_figure(fig, path)
