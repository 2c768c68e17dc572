"""Benchmark: the event-driven hopping engine against an independent solve_ivp scheme.

For a few hopping cases above Omegamax (Coulomb or Stribeck friction, beta = 0.3,
mu = 0.4), runs
``simulate(..., allow_lift_off=True, restitution=e)`` (closed-form flight, bracketed
events; ``capsule.solvers.hopping``) and ``capsule.hopping.reference_hopping`` (DOP853
with event functions, rtol 1e-12) in this process, and prints for each: ``Xp``, the flight
fraction, the highest hop, the landing loss of the last period by both, the largest
difference of the period-boundary states, the wall time of each and their ratio, and the
event-driven run's energy-balance residual with the impact losses.

    python benchmarks/bench_hopping.py [--periods 6] [--repeat 3]
"""

from __future__ import annotations

import argparse

import numpy as np
from timing import best_of

from capsule.hopping import reference_hopping
from capsule.parameters import Parameters
from capsule.simulation import simulate

BETA, MU = 0.3, 0.4
# (Omega, e, Stribeck delta; 0: Coulomb)
CASES = ((2.2, 0.0, 0.0), (2.2, 0.5, 0.0), (2.6, 0.0, 0.0), (2.6, 0.5, 0.0), (3.0, 0.3, 0.0))
CASES += ((2.4, 0.3, 1.0), (2.6, 0.5, 2.0))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--periods", type=int, default=6)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    k = args.periods - 1
    header = (
        f"{'Omega':>5} {'e':>4} {'delta':>5} | {'Xp event':>10} {'Xp ivp':>10} | {'flight':>8} {'hop':>8} "
        f"{'loss':>8} | {'max |d state|':>13} | {'t event':>8} {'t ivp':>8} {'ratio':>6} | "
        f"{'balance':>8}"
    )
    print(header)
    print("-" * len(header))
    worst = 0.0
    for omega, e, delta in CASES:
        law = {"friction": "stribeck", "delta": delta} if delta else {}
        params = Parameters(beta=BETA, mu=MU, omega=omega, **law)
        t_event, result = best_of(
            lambda params=params, e=e: simulate(
                params, allow_lift_off=True, restitution=e, k=k, record=False
            ),
            args.repeat,
        )
        t_ivp, ref = best_of(
            lambda omega=omega, e=e, delta=delta: reference_hopping(
                beta=BETA, mu=MU, omega=omega, periods=args.periods, restitution=e, delta=delta
            ),
            args.repeat,
        )
        hop = result.hopping
        gap = max(
            float(np.max(np.abs(a - b)))
            for a, b in (
                (result.boundary_X, ref.boundary_X),
                (result.boundary_V, ref.boundary_V),
                (hop.boundary_Y, ref.boundary_Y),
                (hop.boundary_W, ref.boundary_W),
            )
        )
        gap = max(
            gap,
            abs(hop.flight_fraction - ref.flight_fraction),
            abs(hop.max_hop_height - ref.max_hop_height),
            abs(hop.landing_loss_per_period - ref.landing_loss),
        )
        worst = max(worst, gap)
        ref_xp = ref.boundary_X[-1] - ref.boundary_X[-2]
        print(
            f"{omega:5.2f} {e:4.2f} {delta:5.2f} | {result.Xp:10.6f} {ref_xp:10.6f} | "
            f"{hop.flight_fraction:8.4f} {hop.max_hop_height:8.4f} "
            f"{hop.landing_loss_per_period:8.4f} | {gap:13.2e} | "
            f"{t_event:8.4f} {t_ivp:8.4f} {t_ivp / t_event:6.1f} | "
            f"{result.energy.energy_balance_residual:8.1e}"
        )
    print(f"largest difference of any figure or boundary state: {worst:.2e}")


if __name__ == "__main__":
    main()
