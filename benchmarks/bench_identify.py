"""Benchmark: friction identification from synthetic runs (``capsule.identification``).

For each friction law (Coulomb mu; Stribeck mu, delta; static mu, mu_static) on a record
of ``--periods`` rotor periods at Omega = 1.5, beta = 0.3, ``--samples`` samples per
period, from rest:

1. noiseless recovery: the largest error of the estimates (the target is 1e-6);
2. coverage: the fraction of ``--replicas`` noisy replicas (noise ``--noise`` on X, seeds
   0, 1, ...) whose 95 % intervals hold the truth (the target: at least 90 of 100), with
   the mean interval width, the Wald intervals' coverage, the binomial chance of so few
   covered at the nominal 95 %, and the bias check ``z = (estimate - truth) / SE``;
3. interval width and coverage against the noise level (``--width-replicas`` replicas
   per level);
4. speed: one evaluation of the forward model (the compiled sampled kernel) against the
   baseline run in the same process, ``capsule.simulate`` plus ``sample`` at the record's
   times (the exact solver of the library), with the ratio.

    python benchmarks/bench_identify.py [--replicas 100] [--intervals profile|wald]

A coverage of 100 replicas has a binomial sd of 2.2 at 95 %; the diagnostic run of
many more replicas on other seeds tells a sampling low from a method that undercovers::

    python benchmarks/bench_identify.py --sections 2 --laws stribeck --replicas 1000 \
        --first-seed 2000

Everything is deterministic (seeds, iteration counts); only the timings vary with the
machine's load.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy.stats import binom
from timing import best_of

from capsule import Parameters, simulate
from capsule.identification import (
    CONFIDENCE,
    _Forward,
    identify,
    measured_run,
    synthetic_record,
)

BETA, OMEGA = 0.3, 1.5
TRUTHS = {
    "coulomb": {"mu": 0.35},
    "stribeck": {"mu": 0.35, "delta": 1.5},
    "static": {"mu": 0.35, "mu_static": 0.5},
}
WIDTH_LEVELS = (1e-4, 1e-3, 1e-2)


def record(law: str, periods: int, samples: int, noise: float, seed: int):
    result = simulate(
        Parameters(omega=OMEGA, beta=BETA, friction=law, **TRUTHS[law]), k=periods - 1
    )
    tau, x, alpha = synthetic_record(result, samples, noise, seed)
    return {"tau": tau, "X": x, "alpha": alpha}, result


def fit(data, law: str, intervals: str):
    return identify(data, beta=BETA, friction=law, intervals=intervals, profile_curves=False)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--replicas", type=int, default=100)
    parser.add_argument("--width-replicas", type=int, default=20)
    parser.add_argument("--noise", type=float, default=1e-3)
    parser.add_argument("--periods", type=int, default=3)
    parser.add_argument("--samples", type=int, default=40)
    parser.add_argument("--intervals", choices=("profile", "wald"), default="profile")
    parser.add_argument("--laws", default=",".join(TRUTHS))
    parser.add_argument("--first-seed", type=int, default=0, help="seed of the first replica")
    parser.add_argument(
        "--sections", default="1,2,3,4", help="which of the four measurements to run"
    )
    args = parser.parse_args()
    laws = args.laws.split(",")
    print(
        f"records: {args.periods} periods x {args.samples} samples, Omega = {OMEGA}, "
        f"beta = {BETA}, from rest; intervals: {args.intervals}"
    )

    sections = {int(n) for n in args.sections.split(",")}
    if 1 in sections:
        print("\n1. noiseless recovery (target: error <= 1e-6)")
    for law in laws if 1 in sections else ():
        data, _ = record(law, args.periods, args.samples, 0.0, 0)
        start = time.perf_counter()
        found = fit(data, law, args.intervals)
        seconds = time.perf_counter() - start
        error = max(abs(found.estimates[n] - v) for n, v in TRUTHS[law].items())
        print(
            f"  {law:9s} max |error| = {error:.2e}  ({'pass' if error <= 1e-6 else 'FAIL'}; "
            f"{found.fit['evaluations']} evaluations, {seconds:.2f} s)"
        )

    seeds = range(args.first_seed, args.first_seed + args.replicas)
    if 2 in sections:
        print(
            f"\n2. coverage of the 95 % intervals, noise {args.noise:g}, {args.replicas} "
            f"replicas (seeds {seeds.start} to {seeds.stop - 1})"
        )
        print(
            "  beside: the Wald intervals' coverage from the same fits; P(<= k), the binomial\n"
            "  chance of at most k covered at the nominal 95 %; z = (estimate - truth) / SE\n"
            "  (SE from the Fisher information): mean 0 and sd 1 for an unbiased estimator\n"
            "  with a right SE"
        )
    for law in laws if 2 in sections else ():
        covered = dict.fromkeys(TRUTHS[law], 0)
        wald_covered = dict.fromkeys(TRUTHS[law], 0)
        widths = {n: [] for n in TRUTHS[law]}
        scores = {n: [] for n in TRUTHS[law]}
        start = time.perf_counter()
        for seed in seeds:
            data, _ = record(law, args.periods, args.samples, args.noise, seed)
            found = fit(data, law, args.intervals)
            errors = dict(
                zip(found.covariance_names, np.sqrt(np.diag(found.covariance)), strict=True)
            )
            for name, truth in TRUTHS[law].items():
                low, high = found.intervals[name] or (math.nan, math.nan)
                covered[name] += bool(low <= truth <= high)
                widths[name].append(high - low)
                w_low, w_high = found.wald_intervals[name] or (math.nan, math.nan)
                wald_covered[name] += bool(w_low <= truth <= w_high)
                scores[name].append((found.estimates[name] - truth) / errors.get(name, math.nan))
        seconds = (time.perf_counter() - start) / args.replicas
        for name in TRUTHS[law]:
            verdict = "pass" if covered[name] >= math.ceil(0.9 * args.replicas) else "FAIL"
            tail = binom.cdf(covered[name], args.replicas, CONFIDENCE)
            z = np.asarray(scores[name], float)
            print(
                f"  {law:9s} {name:9s} covered {covered[name]:4d}/{args.replicas} ({verdict}; "
                f"P(<= k) {tail:.3f}), Wald {wald_covered[name]:4d}, mean width "
                f"{np.nanmean(widths[name]):.3e}; z mean {np.nanmean(z):+.3f} "
                f"+- {np.nanstd(z) / math.sqrt(z.size):.3f}, sd {np.nanstd(z):.3f}  "
                f"({seconds:.2f} s per fit)"
            )

    if 3 in sections:
        print(
            f"\n3. mean interval width and coverage against the noise level "
            f"({args.width_replicas} replicas, seeds 1000 on)"
        )
        header = "  law       parameter " + "".join(f"{f'noise {s:g}':>20s}" for s in WIDTH_LEVELS)
        print(header + "   width / noise")
    for law in laws if 3 in sections else ():
        table = {n: [] for n in TRUTHS[law]}
        hits = {n: [] for n in TRUTHS[law]}
        for sigma in WIDTH_LEVELS:
            collected = {n: [] for n in TRUTHS[law]}
            covered = dict.fromkeys(TRUTHS[law], 0)
            for seed in range(args.width_replicas):
                data, _ = record(law, args.periods, args.samples, sigma, 1000 + seed)
                found = fit(data, law, args.intervals)
                for name, truth in TRUTHS[law].items():
                    low, high = found.intervals[name] or (math.nan, math.nan)
                    collected[name].append(high - low)
                    covered[name] += bool(low <= truth <= high)
            for name in TRUTHS[law]:
                table[name].append(float(np.nanmean(collected[name])))
                hits[name].append(covered[name])
        for name, values in table.items():
            ratios = ", ".join(f"{w / s:.3g}" for w, s in zip(values, WIDTH_LEVELS, strict=True))
            cells = "".join(
                f"{f'{w:.3e} ({k}/{args.width_replicas})':>20s}"
                for w, k in zip(values, hits[name], strict=True)
            )
            print(f"  {law:9s} {name:9s} " + cells + f"   {ratios}")

    if 4 in sections:
        print("\n4. one forward evaluation: compiled sampled kernel vs simulate + sample")
    for law in laws if 4 in sections else ():
        data, result = record(law, args.periods, args.samples, 0.0, 0)
        run = measured_run(data, beta=BETA)
        forward = _Forward(run, law)
        values = {**TRUTHS[law], "v0": 0.0, "x0": 0.0}
        fast, (x_fast, _, _) = best_of(
            lambda values=values, forward=forward: forward.simulate(values), 5
        )
        params = result.parameters

        def baseline(params=params, tau=run.tau, periods=args.periods):
            return (
                simulate(params, k=periods - 1, record=False, energy=False).sample(tau)["X"].values
            )

        slow, x_slow = best_of(baseline, 3)
        print(
            f"  {law:9s} kernel {fast * 1e3:8.3f} ms, simulate + sample {slow * 1e3:8.2f} ms, "
            f"ratio {slow / fast:6.1f}x; max |X difference| {np.max(np.abs(x_fast - x_slow)):.1e}"
        )


if __name__ == "__main__":
    main()
