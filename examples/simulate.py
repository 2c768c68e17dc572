"""Simulate the capsule with both solvers and compare them with the paper's Table 1.

Runs the basic dataset (mu = 0.4, beta = 0.3, Omega = 1.7, Coulomb friction, zero
initial conditions) with the paper's smoothed solver (Eq. 14, eta = 1e4) and with the
exact stick-slip solver, prints Xp and Vp of the third period (k = 2, as in Table 1:
paper Xp = 0.756, Vp = 0.205), the regime and the time spent stuck, and saves the time
history X(tau), V(tau) of both to ``simulate.pdf``.

Run: ``python examples/simulate.py``
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt

from capsule.parameters import Parameters
from capsule.simulation import simulate


def main() -> None:
    params = Parameters(mu=0.4, beta=0.3, omega=1.7)
    results = {solver: simulate(params, solver=solver, k=2) for solver in ("smoothed", "exact")}
    for solver, result in results.items():
        print(
            f"{solver:>8}: Xp = {result.Xp:.4f}, Vp = {result.Vp:.4f}, tau_p = {result.tau_p:.4f}, "
            f"regime = {result.regime.value}, stick fraction = {result.stick_fraction:.3f}"
        )
    print("paper (Table 1): Xp = 0.756, Vp = 0.205, tau_p = 3.70")

    # A Stribeck run through the same entry point.
    stribeck = simulate(params.replace(friction="stribeck", delta=2.0), solver="exact", k=2)
    print(
        f"Stribeck delta = 2, exact: Xp = {stribeck.Xp:.4f} (Coulomb x {stribeck.Xp / results['exact'].Xp:.2f})"
    )

    fig, (ax_x, ax_v) = plt.subplots(2, 1, sharex=True, figsize=(6, 4))
    for solver, result in results.items():
        ax_x.plot(result.tau, result.X, label=solver)
        ax_v.plot(result.tau, result.V, label=solver)
    ax_x.set_ylabel("X")
    ax_v.set_ylabel("V")
    ax_v.set_xlabel("τ")
    ax_x.legend(loc="best")
    fig.savefig("simulate.pdf", metadata={"CreationDate": None})
    print("saved simulate.pdf")


if __name__ == "__main__":
    main()
