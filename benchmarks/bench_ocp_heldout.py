"""Held-out set and ablation of the OCP search: what each stage of the pipeline pays.

A fixed sample (``--seed``, default 24) of problems no setting was tuned on, drawn from
declared ranges: ``mu`` in [0.15, 0.8], ``beta`` in [0.1, 0.5], mean speed ``omega`` in
[1.2, 2.0] (capped at 97 % of the lift-off speed Omegamax(beta) of Eq. 12, so that the
constant speed is admissible and the problem feasible), ``w_max`` in
[omega + 0.2, 3.5], ``u_max`` in [1, 12] (log-uniform), the friction laws in turn:
Coulomb, Stribeck (``delta`` in [0.5, 3]) and static friction (``mu_static`` 10-50 %
above ``mu``).

For each problem it solves with the default ``SolverOptions`` (the full pipeline,
``ocp.pipeline.PIPELINE``) and once with each removable stage switched off:

* ``grow``: no phase inserted (``grow=0``);
* ``pumped``: no pumped-rotor screening start (``pumped_start=False``);
* ``align``: no align stage (``align_switches=False``);
* ``extra``: no extra finalists when verification rejects the refined ones
  (``settings.policy.extra_finalists = 0``).

It prints the verified Xp reached from rest (the headline) of the full pipeline and,
per stage removed, the relative gap ``(Xp_without - Xp_full) / Xp_full`` in per cent
(negative: the stage gains that much), then the largest loss per stage. A stage whose
removal moves no problem by more than 0.05 % does not pay for itself.

Run: ``nice python benchmarks/bench_ocp_heldout.py [--count 24] [--seed 24]
[--only 0 5] [--ablate grow align]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

import numpy as np

from capsule import characteristic_limits
from ocp.problem import RotorProblem
from ocp.settings import SETTINGS
from ocp.solver import SolverOptions, solve

LAWS = ("coulomb", "stribeck", "static")


def ablations(base: SolverOptions) -> dict[str, SolverOptions]:
    """Each removable stage switched off (module docstring)."""
    no_extra = dataclasses.replace(
        SETTINGS, policy=dataclasses.replace(SETTINGS.policy, extra_finalists=0)
    )
    return {
        "grow": dataclasses.replace(base, grow=0),
        "pumped": dataclasses.replace(base, pumped_start=False),
        "align": dataclasses.replace(base, align_switches=False),
        "extra": dataclasses.replace(base, settings=no_extra),
    }


def heldout_problems(count: int, seed: int) -> list[RotorProblem]:
    """The held-out sample: deterministic for a seed (module docstring)."""
    rng = np.random.default_rng(seed)
    problems = []
    for index in range(count):
        law = LAWS[index % len(LAWS)]
        mu = float(np.round(rng.uniform(0.15, 0.8), 3))
        beta = float(np.round(rng.uniform(0.1, 0.5), 3))
        top = min(2.0, 0.97 * characteristic_limits(mu=mu, beta=beta)["omega_max"])
        omega = float(np.round(rng.uniform(1.2, max(top, 1.2)), 3))
        w_max = float(np.round(rng.uniform(omega + 0.2, 3.5), 2))
        u_max = float(np.round(10 ** rng.uniform(0.0, math.log10(12.0)), 2))
        law_values: dict[str, float] = {}
        if law == "stribeck":
            law_values["delta"] = float(np.round(rng.uniform(0.5, 3.0), 2))
        elif law == "static":
            law_values["mu_static"] = float(np.round(mu * rng.uniform(1.1, 1.5), 3))
        problems.append(
            RotorProblem(
                mu=mu,
                beta=beta,
                omega=omega,
                w_max=w_max,
                u_max=u_max,
                friction=law,
                **law_values,
            )
        )
    return problems


def headline(result) -> float:
    """The verified Xp reached from rest (NaN when there is none)."""
    v = result.verification
    return float(v.Xp_from_rest) if result.verified and v is not None else math.nan


def without(name: str, full, problem: RotorProblem, options: SolverOptions) -> float:
    """The headline with stage ``name`` removed; read off the full solve where it shows
    it exactly, else solved again.

    The align stage acts last, on the verified answer: without it the answer is the
    candidate it aligned (listed with its Xp reached from rest). The extra finalists run
    only when no refined candidate passes verification: when
    every refined candidate converged and none was rejected, removing them changes
    nothing.
    """
    if name == "align":
        aligned = [
            c for c in full.candidates if c.start.startswith("align") and c.status == "accepted"
        ]
        if not aligned:
            return headline(full)
        chosen = [c for c in full.candidates if c.reason == "passed; switch times aligned"]
        if len(chosen) == 1:
            return float(chosen[0].Xp_from_rest)
    if name == "extra":
        refined = [c for c in full.candidates if c.start.startswith("refine")]
        if refined and not any(c.status in ("rejected", "not_converged") for c in refined):
            return headline(full)
    return headline(solve(problem, options))


def describe(problem: RotorProblem) -> str:
    law = problem.friction.value
    short = {"delta": "d", "mu_static": "ms"}
    extra = "".join(
        f" {short[k]}={v:g}" for k, v in problem.model.friction_parameters.items() if k in short
    )
    return (
        f"{law[:4]}{extra} mu={problem.mu:g} b={problem.beta:g} "
        f"O={problem.omega:g} w={problem.w_max:g} u={problem.u_max:g}"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=24)
    parser.add_argument("--seed", type=int, default=24)
    parser.add_argument("--only", type=int, nargs="*", help="indices of the sample to run")
    parser.add_argument("--ablate", nargs="*", help="stages to remove (default: all)")
    args = parser.parse_args(argv)
    base = SolverOptions()
    variants = ablations(base)
    names = list(variants) if not args.ablate else [n for n in variants if n in args.ablate]
    problems = heldout_problems(args.count, args.seed)
    indices = args.only if args.only else range(len(problems))
    print("gap of each stage removed, % of the full pipeline's Xp reached from rest")
    print(f"{'#':>2} {'problem':58} {'Xp full':>9} {'s':>5} " + " ".join(f"{n:>7}" for n in names))
    worst = {n: 0.0 for n in names}
    for index in indices:
        problem = problems[index]
        started = time.perf_counter()
        full = solve(problem, base)
        seconds = time.perf_counter() - started
        reference = headline(full)
        gaps = []
        for name in names:
            value = without(name, full, problem, variants[name])
            gap = 100.0 * (value - reference) / abs(reference) if reference else math.nan
            gaps.append(gap)
            if math.isfinite(gap):
                worst[name] = max(worst[name], abs(gap))
        shown = " ".join(f"{g:7.3f}" if math.isfinite(g) else f"{'nan':>7}" for g in gaps)
        accepted = [c for c in full.candidates if c.status == "accepted"]
        answer = f"{accepted[0].sequence} ({accepted[0].start})" if accepted else full.status.value
        print(
            f"{index:2d} {describe(problem):58} {reference:9.5f} {seconds:5.0f} {shown}  {answer}",
            flush=True,
        )
    print("largest |gap| per stage removed (%): " + ", ".join(f"{n} {worst[n]:.3f}" for n in names))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
