"""The paper's numerical cases, with the parameter values that reproduce its numbers.

Findings (checked by ``tests/test_simulator_paper.py``; print with
``python -m capsule.paper_cases``):

* **Table 1** (Coulomb, smoothed eta = 1e4, mu = 0.4, beta = 0.3, k = 2): the rows
  labelled 1.59 and 1.94 were computed at ``Omega2 = 1.585609...`` and
  ``Omegamax = 1.941967...`` unrounded. Their tau_p (3.96, 3.24) are ``2 pi / Omega``
  of those, and only they reproduce Xp, Vp to the printed digits: at Omega = 1.59 the
  smoothed solver gives Xp = 0.634, at 1.94 Xp = 0.978 (paper 0.629, 0.979). All four
  rows are reproduced by the smoothed solver; the exact stick-slip solver differs in the
  3rd digit at Omega = 1.3 (0.238 vs 0.242): the smoothed law creeps during what is a
  true stick phase.
* **Figure 10 quotes** (Coulomb, basic dataset otherwise, smoothed eta = 1e4): the
  labels are rounded characteristic values, but the runs used other values. Vp/Xp =
  1/tau_p gives the speed; a scan at 0.001 steps leaves exactly one value each:

  ======================  ==============  ============  =============================
  quote (paper)           Xp, Vp          reproduced by  note
  ======================  ==============  ============  =============================
  "Omegamax ~ 1.94"       0.943, 0.285    Omega = 1.90   1.94 gives 0.978, 0.302
  "betamax ~ 0.48"        1.255, 0.339    beta = 0.47    0.48 > betamax = 0.4791 lifts
                                          (Omega 1.7)    off (min N = -0.0018)
  "Omega2 ~ 1.59"         0.622, 0.156    Omega = 1.58   Omega2 = 1.5856 gives 0.629
  "beta2 ~ 0.24"          0.539, 0.146    beta = 0.24    beta2 = 0.2421 gives 0.547
                                          (Omega 1.7)
  ======================  ==============  ============  =============================

  k does not matter for these cases (the box sticks every period: steady after k = 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

from capsule.limits import characteristic_limits
from capsule.parameters import Parameters

BASIC = Parameters()
_LIMITS = characteristic_limits(BASIC.mu, BASIC.beta, BASIC.omega)
OMEGA1 = float(_LIMITS["omega1"])  # 1.03803
OMEGA2 = float(_LIMITS["omega2"])  # 1.58561
OMEGA_MAX = float(_LIMITS["omega_max"])  # 1.94197
BETA2 = float(_LIMITS["beta2"])  # 0.24209 at Omega = 1.7
BETA_MAX = float(_LIMITS["beta_max"])  # 0.47914 at Omega = 1.7


@dataclass(frozen=True)
class PaperCase:
    """One published number set and the parameters that reproduce it."""

    label: str  # how the paper labels the case
    parameters: Parameters
    tau_p: float | None  # published tau_p (Table 1 only)
    Xp: float  # published, to the printed digits
    Vp: float
    k: int = 2
    solver: str = "smoothed"
    note: str = ""


TABLE1_CASES = (
    PaperCase("1.30", BASIC.replace(omega=1.3), 4.83, 0.242, 0.050),
    PaperCase("1.59", BASIC.replace(omega=OMEGA2), 3.96, 0.629, 0.159, note="Omega2 unrounded"),
    PaperCase("1.70", BASIC.replace(omega=1.7), 3.70, 0.756, 0.205),
    PaperCase(
        "1.94",
        BASIC.replace(omega=OMEGA_MAX),
        3.24,
        0.979,
        0.303,
        note="Omegamax unrounded; min N = 0 there (touching, not lift-off)",
    ),
)
"""Table 1 (Coulomb, smoothed eta = 1e4, k = 2) with the speeds that reproduce it."""

TABLE1_ROUNDED = (
    BASIC.replace(omega=1.59),
    BASIC.replace(omega=1.94),
)
"""The rounded speeds of the Table 1 labels; they do not reproduce its Xp."""

FIGURE10_CASES = (
    PaperCase(
        "Ωmax ≈ 1.94", BASIC.replace(omega=1.9), None, 0.943, 0.285, note="run at Omega = 1.90"
    ),
    PaperCase(
        "βmax ≈ 0.48",
        BASIC.replace(beta=0.47),
        None,
        1.255,
        0.339,
        note="run at beta = 0.47 (0.48 > betamax = 0.479 would lift off)",
    ),
    PaperCase(
        "Ω2 ≈ 1.59", BASIC.replace(omega=1.58), None, 0.622, 0.156, note="run at Omega = 1.58"
    ),
    PaperCase("β2 ≈ 0.24", BASIC.replace(beta=0.24), None, 0.539, 0.146, note="run at beta = 0.24"),
)
"""The Figure 10 quotes of Sec. 4 with the parameter values that reproduce them."""


def rounds_to(value: float, published: float) -> bool:
    """``value`` printed with the published number of decimals equals ``published``."""
    text = repr(published)
    decimals = len(text.split(".")[1]) if "." in text else 0
    return math.isfinite(value) and round(value, decimals) == published


@cache
def evaluate(case: PaperCase, solver: str | None = None) -> dict[str, object]:
    """Simulate one case; values and whether they reproduce the published digits."""
    from capsule.simulation import simulate

    r = simulate(case.parameters, solver=solver or case.solver, k=case.k, record=False)
    return {
        "label": case.label,
        "omega": case.parameters.omega,
        "beta": case.parameters.beta,
        "solver": solver or case.solver,
        "tau_p": r.period,
        "Xp": r.displacement_per_period,
        "Vp": r.mean_velocity,
        "regime": r.regime.value if r.regime else None,
        "min_normal_reaction": r.min_normal_reaction,
        "paper_Xp": case.Xp,
        "paper_Vp": case.Vp,
        "reproduced": rounds_to(r.displacement_per_period, case.Xp)
        and rounds_to(r.mean_velocity, case.Vp),
    }


ETAS = (1e2, 1e3, 1e4, 1e5, 1e6)


def eta_convergence(
    omega: float = 1.3, etas: tuple[float, ...] = ETAS, k: int = 5
) -> list[dict[str, float]]:
    """``|Xp_smoothed(eta) - Xp_exact|`` at the basic dataset with ``omega`` (Coulomb)."""
    from capsule.simulation import simulate

    params = BASIC.replace(omega=omega)
    exact = simulate(params, k=k, record=False).displacement_per_period
    rows = []
    for eta in etas:
        xp = simulate(
            params.replace(eta=eta), solver="smoothed", k=k, record=False
        ).displacement_per_period
        rows.append({"eta": eta, "Xp_smoothed": xp, "Xp_exact": exact, "gap": abs(xp - exact)})
    return rows


def steady_state_check(
    mus: tuple[float, ...] = (0.02, 0.05, 0.1, 0.2, 0.4), omegas: tuple[float, ...] = (1.3, 1.7)
) -> list[dict[str, object]]:
    """Xp at k = 5 against the periodic steady state (exact Coulomb, basic beta)."""
    from capsule.simulation import simulate

    rows = []
    for mu in mus:
        for omega in omegas:
            r = simulate(BASIC.replace(mu=mu, omega=omega), k=5, steady_state=True, record=False)
            rows.append(
                {
                    "mu": mu,
                    "omega": omega,
                    "regime": r.regime.value if r.regime else None,
                    "Xp_k5": r.displacement_per_period,
                    "Xp_steady": r.steady_displacement_per_period,
                    "difference": None
                    if r.steady_displacement_per_period is None
                    else r.displacement_per_period - r.steady_displacement_per_period,
                    "steady": r.steady,
                    "stick_fraction": r.stick_fraction,
                }
            )
    return rows


def main() -> None:  # pragma: no cover - a printing script
    from capsule.simulation import simulate

    print("Table 1 (Coulomb, k = 2): paper | smoothed eta=1e4 | exact")
    print(
        f"{'label':>6} {'Omega':>9} {'tau_p':>6} | {'paper Xp, Vp':>13} | "
        f"{'smoothed Xp, Vp':>17} | {'exact Xp, Vp':>17}"
    )
    for case in TABLE1_CASES:
        s, e = evaluate(case, "smoothed"), evaluate(case, "exact")
        print(
            f"{case.label:>6} {case.parameters.omega:9.6f} {s['tau_p']:6.3f} | "
            f"{case.Xp:6.3f} {case.Vp:6.3f} | {s['Xp']:8.5f} {s['Vp']:8.5f} | "
            f"{e['Xp']:8.5f} {e['Vp']:8.5f}  reproduced={s['reproduced']}"
        )
    for p in TABLE1_ROUNDED:
        s = simulate(p, solver="smoothed", k=2, record=False)
        e = simulate(p, solver="exact", k=2, record=False)
        print(
            f"{'(rounded)':>6} {p.omega:9.6f} {s.period:6.3f} | {'':>13} | "
            f"{s.Xp:8.5f} {s.Vp:8.5f} | {e.Xp:8.5f} {e.Vp:8.5f}"
        )
    print("\nFigure 10 quotes (Coulomb, k = 2): paper | smoothed eta=1e4 | exact")
    for case in FIGURE10_CASES:
        s, e = evaluate(case, "smoothed"), evaluate(case, "exact")
        print(
            f"{case.label:>12} Omega={case.parameters.omega:<5g} beta={case.parameters.beta:<5g}"
            f" | {case.Xp:6.3f} {case.Vp:6.3f} | {s['Xp']:8.5f} {s['Vp']:8.5f} | "
            f"{e['Xp']:8.5f} {e['Vp']:8.5f}  reproduced={s['reproduced']}"
        )

    print("\neta convergence at Omega = 1.3 (basic dataset, Coulomb, k = 5)")
    for row in eta_convergence():
        print(
            f"  eta={row['eta']:8.0e}  Xp_smoothed={row['Xp_smoothed']:.10f}  "
            f"Xp_exact={row['Xp_exact']:.10f}  gap={row['gap']:.3e}"
        )
    print("\nk = 5 against the periodic steady state (exact Coulomb, beta = 0.3)")
    for row in steady_state_check():
        mark = "" if row["Xp_steady"] is None else f"{row['Xp_steady']:.6f}"
        print(
            f"  mu={row['mu']:<5g} Omega={row['omega']:<4g} {row['regime']:>16}  "
            f"Xp(k=5)={row['Xp_k5']:.6f}  Xp(steady)={mark}  diff={row['difference']:+.2e}  "
            f"steady={row['steady']}  stick={row['stick_fraction']:.3f}"
        )


if __name__ == "__main__":  # pragma: no cover
    main()
