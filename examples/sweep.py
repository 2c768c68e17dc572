"""Sweep a parameter plane with the compiled kernels, save NetCDF, plot a paper-style map.

Computes Xp and Vp on the (Omega, beta) plane at mu = 0.4 (paper, Fig. 9a,b; Table 2
steps 0.05 by default) with the exact stick-slip Coulomb kernel (k = 5, zero initial
conditions), writes ``sweep.nc`` (xarray/NetCDF with the parameters, solver settings,
package version and git commit as attributes), prints the largest Vp on the plane (lift-off
points excluded) and draws ``sweep_map.pdf`` with the limit curves beta1, beta2, betamax.
With ``CAPSULE_EXAMPLES_SMALL=1`` the grid is coarser (steps 0.1).

Run: ``python examples/sweep.py``
"""

from __future__ import annotations

import os

import numpy as np

from capsule import Parameters
from capsule.figures import save_figure
from capsule.maps import plane_map
from capsule.sweep import SweepSpec, run_sweep


def main() -> None:
    step = "0.1" if os.environ.get("CAPSULE_EXAMPLES_SMALL") == "1" else "0.05"
    # The fixed values (mu, Coulomb friction, zero initial conditions) from Parameters;
    # the swept ones by name; how the points are computed (solver, k) beside them.
    spec = SweepSpec.from_parameters(
        Parameters(mu=0.4, friction="coulomb"),
        beta=f"0.1:1.5:{step}",
        omega=f"0.5:2.5:{step}",
        solver="exact",
        k=5,
    )
    print(f"{spec.n_points} points, dims {spec.dims}")
    ds = run_sweep(spec, "sweep.nc", progress=False)
    print(
        f"wrote sweep.nc: {dict(ds.sizes)}, attrs solver={ds.attrs['solver']}, "
        f"commit={ds.attrs['git_commit'][:12]}"
    )
    print(f"success={bool(ds.attrs['success'])}: {ds.attrs['message']}")

    plane = ds.sel(mu=0.4)
    vp = plane["Vp"].where(plane["merit_valid"]).values  # (beta, omega); lift-off is NaN
    best = np.unravel_index(np.nanargmax(vp), vp.shape)
    print(
        f"largest Vp = {vp[best]:.4f} at beta = {plane['beta'].values[best[0]]:g}, "
        f"Omega = {plane['omega'].values[best[1]]:g}; "
        f"basic dataset Vp = {float(plane['Vp'].sel(beta=0.3, omega=1.7)):.4f} (paper 0.205, k = 2)"
    )
    fig = plane_map(ds, ("omega", "beta"), "Vp")
    save_figure(fig, "sweep_map.pdf")
    print("saved sweep_map.pdf:", fig.caption)


if __name__ == "__main__":
    main()
