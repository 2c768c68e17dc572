"""Parameter maps continued above Omegamax: the lift-off points of a sweep, hopping.

``continue_above_lift_off`` takes a sweep Dataset (``capsule.sweep_dataset``,
``capsule.open_sweep``) and simulates every ``lift_off`` point again with the box free
to fly and land (``capsule.simulation.simulate(..., allow_lift_off=True)``); ``capsule
sweep --allow-lift-off`` runs it after the planar sweep.
"""

from __future__ import annotations

import sys

import numpy as np

from capsule.solvers.hopping import REST_SPEED

HOPPING_VARIABLES = {
    "flight_fraction": {"long_name": "share of the measured period in flight", "units": "1"},
    "max_hop_height": {"long_name": "highest Y = y / r over the measured period", "units": "r"},
    "landing_loss_per_period": {
        "long_name": "energy the landings of the measured period dissipate",
        "units": "(M + 2m) g r",
    },
}
"""Variables ``continue_above_lift_off`` adds to a sweep Dataset (zero on the floor)."""


def continue_above_lift_off(dataset, restitution: float = 0.0, *, progress: bool = False):
    """A sweep Dataset (``capsule.sweep_dataset``, ``capsule.open_sweep``) continued past
    lift-off: every ``lift_off`` point simulated again with the box free to fly and land.

    The planar points keep their values exactly. At each lift-off point the exact hopping
    solver (``simulate(..., allow_lift_off=True, restitution=restitution)``, the sweep's own
    ``k``, ``x0``, ``v0``) gives ``Xp``, ``Vp``, ``stick_fraction``, ``steady`` and regime
    ``hopping`` (status ``success``, ``merit_valid``); ``flight_fraction``,
    ``max_hop_height`` (units of ``r``) and ``landing_loss_per_period`` are added (0 on the
    floor, NaN where a point failed). Exact-solver sweeps at constant speed only.
    """
    import xarray as xr

    from capsule.parameters import ParameterError, Parameters, check_range
    from capsule.results import REGIME_CODES, Regime, SimulationStatus
    from capsule.simulation import simulate
    from capsule.sweep import status_summary

    check_range("restitution", restitution, low=0.0, high=1.0)
    attrs = dict(dataset.attrs)
    if attrs.get("solver") != "exact":
        raise ParameterError(
            f"allow_lift_off needs a sweep of solver='exact', got solver={attrs.get('solver')!r}"
        )
    out = dataset.copy(deep=True)
    regime = out["regime"].values
    lift = np.argwhere(regime == REGIME_CODES[Regime.LIFT_OFF])
    dims = out["regime"].dims
    laws = ("mu", "delta", "mu_static")
    names = ("beta", "omega", "alpha0", *laws)
    added = {name: np.zeros(regime.shape) for name in HOPPING_VARIABLES}
    status = out["status"].values
    for done, index in enumerate(map(tuple, lift)):
        point = dict(zip(dims, index, strict=True))
        values = {}
        for name in names:
            if name in out.coords and name in dims:
                values[name] = float(out[name].values[point[name]])
            elif name in attrs:
                values[name] = float(attrs[name])
        params = Parameters(
            friction=attrs["friction"], x0=float(attrs["x0"]), v0=float(attrs["v0"]), **values
        )
        result = simulate(
            params,
            k=int(attrs["k"]),
            allow_lift_off=True,
            restitution=restitution,
            record=False,
            energy=False,
        )
        if result.status != SimulationStatus.SUCCESS or result.hopping is None:
            regime[index], status[index] = -1, int(SimulationStatus.FAILED)
            for name in added:
                added[name][index] = np.nan
            continue
        regime[index] = REGIME_CODES[result.regime]
        status[index] = int(SimulationStatus.SUCCESS)
        for name, value in (
            ("Xp", result.Xp),
            ("Vp", result.Vp),
            ("stick_fraction", result.stick_fraction),
            ("steady", result.steady),
        ):
            if name in out:
                out[name].values[index] = value
        figures = result.hopping.json_keys()
        for name in added:
            added[name][index] = figures[name]
        if progress:
            print(f"hopping: {done + 1}/{len(lift)} lift-off points", end="\r", file=sys.stderr)
    if progress and len(lift):
        print(file=sys.stderr)
    out["regime"].values[...] = regime
    out["status"].values[...] = status
    if "merit_valid" in out:
        out["merit_valid"].values[...] = (status == 0) & np.isfinite(out["Xp"].values)
    for name, values in added.items():
        out[name] = xr.DataArray(values, dims=dims, attrs=dict(HOPPING_VARIABLES[name]))
    out.attrs.update(status_summary(regime, status < 0))
    out.attrs.update(
        {
            "allow_lift_off": 1,
            "restitution": float(restitution),
            "rest_speed": REST_SPEED,
            "lift_off": "hopping beyond lift-off: the box flies and lands (capsule.solvers."
            "hopping); regime hopping, flight_fraction, max_hop_height, landing_loss_per_period",
        }
    )
    return out


__all__ = ["HOPPING_VARIABLES", "continue_above_lift_off"]
