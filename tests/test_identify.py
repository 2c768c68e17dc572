"""Friction from a measured run (``capsule.identification``, ``capsule identify``).

Reference values: the parameters that generated a synthetic record (the fit must give
them back from noiseless data to 1e-6), the energy identity ``W / X = mu / (1 + mu)``
(checked against the simulator's own energy figures), and the paper's basic dataset.
Coverage of the intervals under noise is measured in ``benchmarks/bench_identify.py``.
"""

from __future__ import annotations

import json
import math
import pickle

import numpy as np
import pytest

from capsule import Parameters, simulate
from capsule.cli import main
from capsule.identification import DataError, identify, synthetic_record

BETA = 0.3


def _record(law: str, periods: int = 3, samples: int = 40, noise: float = 0.0, **values):
    """A synthetic record of ``law`` at Omega = 1.5 from rest (columns tau, X, alpha)."""
    params = Parameters(omega=1.5, beta=BETA, friction=law, **values)
    result = simulate(params, k=periods - 1)
    tau, x, alpha = synthetic_record(result, samples, noise, seed=3)
    return {"tau": tau, "X": x, "alpha": alpha}


@pytest.mark.parametrize(
    ("law", "truth"),
    [
        ("coulomb", {"mu": 0.35}),
        ("stribeck", {"mu": 0.35, "delta": 1.5}),
        ("static", {"mu": 0.35, "mu_static": 0.5}),
    ],
)
def test_noiseless_record_gives_the_parameters_back(law, truth) -> None:
    fit = identify(
        _record(law, **truth), beta=BETA, friction=law, intervals="wald", profile_curves=False
    )
    assert fit.law == law
    for name, value in truth.items():
        assert abs(fit.estimates[name] - value) <= 1e-6, (name, fit.estimates[name])
    assert abs(fit.estimates["v0"]) <= 1e-6 and abs(fit.estimates["x0"]) <= 1e-6
    assert fit.residual_rms < 1e-9
    assert all(fit.identifiable[name]["identifiable"] for name in truth)


def test_energy_identity_against_the_simulators_energy_figures() -> None:
    # On a forward-only periodic orbit the drive's work per distance is mu / (1 + mu)
    # (capsule.identification's docstring); the simulator computes W by its own quadrature of
    # the rotor torque (capsule.energy), an independent route.
    for mu in (0.4, 0.5):
        result = simulate(Parameters(mu=mu, omega=1.3), k=4)
        assert result.backward_fraction == 0.0 and result.steady
        ratio = result.energy.mechanical_work_per_period / result.Xp
        assert ratio == pytest.approx(mu / (1.0 + mu), rel=1e-8)


def test_closed_form_cross_check_from_the_record() -> None:
    # Forward-only gait (Omega = 1.3 < Omega2 = 1.59): mu from the record's work per
    # distance (Simpson's rule, 100 samples per period: error ~1e-5).
    params = Parameters(mu=0.4, omega=1.3)
    result = simulate(params, k=3)
    tau, x, alpha = synthetic_record(result, 100)
    fit = identify({"tau": tau, "X": x, "alpha": alpha}, beta=0.3, intervals="wald")
    check = fit.closed_form
    assert check["applies"], check
    assert check["mu_energy"] == pytest.approx(0.4, abs=1e-4)
    assert fit.estimates["mu"] == pytest.approx(0.4, abs=1e-6)


def test_mu_static_is_not_identifiable_when_the_box_never_sticks() -> None:
    # mu = 0.05 at Omega = 1.5: the box slips all the time (no stick phase).
    data = _record("static", mu=0.05, mu_static=0.05)
    fit = identify(data, beta=BETA, friction="static", intervals="wald", profile_curves=False)
    assert fit.motion["stick_exits"] == 0
    assert fit.estimates["mu_static"] is None and fit.intervals["mu_static"] is None
    assert not fit.identifiable["mu_static"]["identifiable"]
    assert "stick" in fit.identifiable["mu_static"]["reason"]
    assert fit.estimates["mu"] == pytest.approx(0.05, abs=1e-6)


def test_noisy_record_interval_and_result_object() -> None:
    fit = identify(_record("coulomb", noise=1e-3, mu=0.35), beta=BETA)
    low, high = fit.intervals["mu"]
    assert low < fit.estimates["mu"] < high
    assert low <= 0.35 <= high  # seed 3: covered (coverage over replicas: the benchmark)
    w_low, w_high = fit.wald_intervals["mu"]
    # A near-linear problem: the profile and Wald intervals agree to a few per cent.
    assert (high - low) == pytest.approx(w_high - w_low, rel=0.1)
    assert fit.noise_sigma == pytest.approx(1e-3, rel=0.2)
    assert "mu" in fit.profiles and min(fit.profiles["mu"]["statistic"]) < 1e-6
    # The profile's threshold: F(0.95; 1, n - p) with p = 3 (mu, v0, x0), s^2 = RSS / (n - p).
    from scipy import stats

    assert fit.dof == fit.samples - 3
    assert fit.noise_sigma**2 == pytest.approx(fit.rss / fit.dof, rel=1e-12)
    assert fit.profiles["mu"]["threshold"] == pytest.approx(stats.f.ppf(0.95, 1, fit.dof), rel=1e-9)
    again = pickle.loads(pickle.dumps(fit))
    assert again.estimates == fit.estimates and repr(again) == repr(fit)
    assert repr(fit).startswith("Identification(law='coulomb', mu=")
    ds = fit.to_xarray()
    assert ds.attrs["law"] == "coulomb" and "profile_mu" in ds
    np.testing.assert_allclose(ds["residual"].values, fit.X - fit.X_fit)


def test_auto_prefers_stribeck_on_stribeck_data() -> None:
    data = _record("stribeck", noise=1e-4, mu=0.35, delta=2.0)
    fit = identify(data, beta=BETA, friction="auto", intervals="wald", profile_curves=False)
    assert fit.law == "stribeck"
    assert fit.selection["chosen"] == "stribeck" and fit.selection["delta_bic"] > 10
    assert set(fit.selection["scores"]) == {"coulomb", "stribeck", "static"}


def test_cli_round_trip_through_a_csv_record(tmp_path, capsys) -> None:
    path = tmp_path / "run.csv"
    assert main(["simulate", "--omega", "1.5", "--k", "2", "--csv", str(path),
                 "--samples-per-period", "40", "--json"]) == 0  # fmt: skip
    capsys.readouterr()
    text = path.read_text()
    assert text.startswith("# ") and "tau,X,alpha" in text and '"version"' in text
    assert main(["identify", str(path), "--beta", "0.3", "--intervals", "wald", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["law"] == "coulomb" and abs(data["mu"] - 0.4) <= 1e-6
    assert len(data["mu_ci"]) == 2 and data["delta"] is None and data["mu_static_ci"] is None
    for key in ("residual_rms", "identifiable", "success", "status", "message", "merit_valid"):
        assert key in data


def test_csv_record_is_deterministic_for_a_seed(tmp_path, capsys) -> None:
    texts = []
    for name in ("a.csv", "b.csv"):
        path = tmp_path / name
        args = ["simulate", "--k", "1", "--csv", str(path), "--noise", "0.01", "--seed", "7"]
        assert main(args) == 0
        texts.append([line for line in path.read_text().splitlines() if line[0] != "#"])
    capsys.readouterr()
    assert texts[0] == texts[1]


def _write(path, text: str):
    path.write_text(text)
    return str(path)


def _rows(tau, x) -> str:
    return "".join(f"{float(t)!r},{float(v)!r}\n" for t, v in zip(tau, x, strict=True))


PERIOD = 2 * np.pi / 1.5


@pytest.mark.parametrize(
    ("name", "make", "expected"),
    [
        ("columns", lambda: "time,pos\n0,0\n1,1\n", "missing columns"),
        ("order", lambda: "tau,X\n0,0\n2,1\n1,2\n" + _rows(np.arange(3, 40), np.arange(3, 40)),
         "time must increase"),
        ("nan", lambda: "tau,X\n0,0\n1,nan\n" + _rows(np.arange(2, 40), np.arange(2, 40)),
         "NaN"),
        ("short", lambda: "tau,X\n" + _rows(np.linspace(0, 1.5 * PERIOD, 50), np.linspace(0, 1, 50)),
         "fewer than two rotor periods"),
        ("still", lambda: "tau,X\n" + _rows(np.linspace(0, 3 * PERIOD, 90), np.zeros(90)),
         "never moves"),
    ],
)  # fmt: skip
def test_bad_records_are_one_line_errors(tmp_path, capsys, name, make, expected) -> None:
    path = _write(tmp_path / f"{name}.csv", make())
    assert main(["identify", path, "--beta", "0.3", "--omega", "1.5"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and expected in err and "Traceback" not in err
    with pytest.raises(DataError, match=expected):
        identify(path, beta=0.3, omega=1.5)


def test_si_columns_need_the_radius(tmp_path, capsys) -> None:
    data = _record("coulomb", mu=0.35)
    r, g = 0.2, 9.81
    t = data["tau"] / np.sqrt(g / r)
    path = _write(tmp_path / "si.csv", "t,x\n" + _rows(t, data["X"] * r))
    assert main(["identify", path, "--beta", "0.3", "--omega", "1.5"]) == 2
    assert "--r" in capsys.readouterr().err
    fit = identify(path, beta=0.3, omega=1.5, r=r, g=g, intervals="wald", profile_curves=False)
    assert abs(fit.estimates["mu"] - 0.35) <= 1e-6


def _program_file(path):
    """A rotor program in the layout of ``capsule ocp --out`` (knots, accelerations,
    alpha and w over tau): speed 1.4 +- 0.3 T / 4 over the period T = 2 pi / 1.5."""
    import xarray as xr

    period = 2 * np.pi / 1.5
    knots = np.linspace(0.0, period, 5)
    u = np.array([0.3, -0.3, -0.3, 0.3])
    xr.Dataset(
        {
            "u_interval": ("interval", u),
            "knot": ("knot", knots),
            "alpha": ("tau", [0.0, 1.0]),
            "w": ("tau", [1.4, 1.4]),
        },
        coords={"tau": ("tau", [0.0, 0.1])},
    ).to_netcdf(path)
    return path


@pytest.mark.slow
def test_rotor_program_record_gives_mu_back(tmp_path, capsys) -> None:
    rotor = _program_file(tmp_path / "program.nc")
    record = tmp_path / "run.csv"
    args = ["simulate", "--rotor", str(rotor), "--k", "2", "--csv", str(record)]
    assert main([*args, "--samples-per-period", "40", "--mu", "0.35"]) == 0
    capsys.readouterr()
    assert main(["identify", str(record), "--beta", "0.3", "--rotor", str(rotor),
                 "--intervals", "wald", "--json"]) == 0  # fmt: skip
    data = json.loads(capsys.readouterr().out)
    assert abs(data["mu"] - 0.35) <= 1e-6
    assert data["rotor"].startswith("rotor program")


def test_rotor_program_file_is_read_and_a_varying_encoder_angle_is_refused(tmp_path) -> None:
    from capsule.identification import read_rotor_program

    rotor = read_rotor_program(_program_file(tmp_path / "program.nc"))
    assert rotor.u == (0.3, -0.3, -0.3, 0.3) and rotor.w0 == 1.4
    assert rotor.period == pytest.approx(2 * np.pi / 1.5, rel=1e-15)
    result = simulate(Parameters(mu=0.35), rotor=rotor, k=2)
    tau, x, alpha = synthetic_record(result, 40)
    with pytest.raises(DataError, match="--rotor"):
        identify({"tau": tau, "X": x, "alpha": alpha}, beta=BETA)


def test_breakaway_cross_check_on_a_noiseless_record() -> None:
    # The first break-away located in the record by a local polynomial (over 0.06 of a
    # period at 100 samples per period: error ~1e-4 in the coefficient) against the
    # truth mu_static = 0.5, through |FX| = mu_static N at that time (Eqs. 4, 9).
    data = _record("static", samples=100, mu=0.35, mu_static=0.5)
    fit = identify(data, beta=BETA, friction="static", intervals="wald", profile_curves=False)
    check = fit.closed_form["breakaway"]
    assert check["applies"], check
    assert check["static_coefficient"] == pytest.approx(0.5, abs=1e-3)
    assert check["tau_breakaway"] == pytest.approx(check["tau_breakaway_fit"], abs=1e-3)


class _LinearProblem:
    """A stand-in for ``_Problem`` with the linear model ``X = mu a + v0 b + x0``, whose
    profile-likelihood interval has a closed form: ``mu_hat +- t SE``, ``t`` the 97.5 %
    Student quantile of ``n - 3`` degrees of freedom and ``SE^2 = s^2 (A^T A)^-1_00``,
    ``s^2 = RSS / (n - 3)`` (the profile of a linear model is its Wald interval)."""

    law_names = ("mu",)

    def __init__(self, seed: int = 5) -> None:
        rng = np.random.default_rng(seed)
        t = np.linspace(0.0, 3.0, 40)
        self.design = np.column_stack([np.sin(2.0 * t) + t, t**2, np.ones_like(t)])
        self.x = self.design @ [0.35, 0.2, -0.1] + rng.normal(0.0, 1e-3, t.size)

    def _bounds(self, name, fixed):
        return (-np.inf, np.inf)

    def solve(self, start, free, fixed=None, max_evaluations=0, tolerance=0.0):
        from capsule.identification import _Solve

        names = ("mu", "v0", "x0")
        fixed = dict(fixed or {})
        held = [names.index(n) for n in fixed]
        loose = [names.index(n) for n in free]
        target = self.x - self.design[:, held] @ [fixed[n] for n in fixed]
        coef, *_ = np.linalg.lstsq(self.design[:, loose], target, rcond=None)
        residual = self.design[:, loose] @ coef - target
        values = {**fixed, **{names[i]: float(c) for i, c in zip(loose, coef, strict=True)}}
        return _Solve(values, float(residual @ residual), self.design[:, loose], tuple(free),
                      1, 1, "linear")  # fmt: skip


def test_profile_interval_of_a_linear_model_is_the_closed_form_t_interval() -> None:
    # The threshold t^2 = F(0.95; 1, n - p) on (RSS(c) - RSS_min) / s^2, s^2 = RSS_min /
    # (n - p), reproduces the exact t interval of a linear model (to the root finder's
    # 1e-4 SE); a wrong quantile (normal 1.96, or n dof) or s^2 (RSS / n) moves an end
    # by more than 5e-3 SE.
    from scipy import stats

    from capsule.identification import _Profile, _t_quantile

    problem = _LinearProblem()
    best = problem.solve({}, ("mu", "v0", "x0"))
    n, p = problem.x.size, 3
    s2 = best.rss / (n - p)
    se = math.sqrt(s2 * np.linalg.inv(problem.design.T @ problem.design)[0, 0])
    t = _t_quantile(n - p)
    assert t == pytest.approx(stats.t.ppf(0.975, n - p), rel=1e-12)
    assert t * t == pytest.approx(stats.f.ppf(0.95, 1, n - p), rel=1e-10)
    low, high = _Profile(problem, best, "mu", s2, t * t, se).interval()
    mu = best.values["mu"]
    assert low == pytest.approx(mu - t * se, abs=1e-3 * se)
    assert high == pytest.approx(mu + t * se, abs=1e-3 * se)


def test_initial_velocity_sensitivity_stays_on_one_side_of_the_kink_at_rest() -> None:
    # From rest the box slips forward: a small v0 < 0 is a backward slip friction stops,
    # so dX/dv0 jumps at v0 = 0. The sensitivity at |v0| below the difference step must
    # be the slope of its own side, as a difference that does not straddle zero
    # (v0 = +-1e-4 and +-2e-4: error O(1e-4) relative); a central difference across zero
    # gives the mean of the two slopes, off by a quarter of their gap or more.
    from capsule.identification import _Problem, measured_run

    run = measured_run(_record("stribeck", mu=0.35, delta=1.5), beta=BETA)
    problem = _Problem(run, "stribeck")
    base = {"mu": 0.35, "delta": 1.5, "v0": 0.0, "x0": 0.0}

    def x_at(v0):
        return problem.residuals({**base, "v0": v0})

    right = (x_at(2e-4) - x_at(1e-4)) / 1e-4
    left = (x_at(-1e-4) - x_at(-2e-4)) / 1e-4
    gap = np.linalg.norm(right - left)
    assert gap > 0.5 * np.linalg.norm(right)  # a kink, not rounding
    for v0, slope in ((3e-7, right), (0.0, right), (-3e-7, left)):
        column = problem.natural_jacobian({**base, "v0": v0}, ["v0"])[:, 0]
        assert np.linalg.norm(column - slope) <= 1e-2 * gap, v0


def test_static_fit_starts_from_every_shape_of_the_law() -> None:
    # A replica (seed 2429 of the benchmark's design) whose two best grid points both
    # have mu_static = mu: fitted from those alone the fit stalled at the evaluation
    # limit at mu_static = 0.374 (545 SE below the truth 0.5). With a start per ratio
    # mu_static / mu it converges to the least-squares fit reached from the truth.
    from capsule.identification import _Problem, measured_run

    result = simulate(Parameters(omega=1.5, beta=BETA, friction="static", mu=0.35,
                                 mu_static=0.5), k=2)  # fmt: skip
    tau, x, alpha = synthetic_record(result, 40, 1e-3, seed=2429)
    data = {"tau": tau, "X": x, "alpha": alpha}
    fit = identify(data, beta=BETA, friction="static", intervals="wald", profile_curves=False)
    problem = _Problem(measured_run(data, beta=BETA), "static")
    from_truth = problem.solve(
        {"mu": 0.35, "mu_static": 0.5, "v0": 0.0, "x0": 0.0}, ["mu", "excess", "v0", "x0"]
    )
    assert fit.success
    assert fit.rss == pytest.approx(from_truth.rss, rel=1e-9)
    assert fit.estimates["mu_static"] == pytest.approx(from_truth.values["mu_static"], abs=1e-7)
    low, high = fit.wald_intervals["mu_static"]
    assert low <= 0.5 <= high


def test_profile_interval_spans_a_second_basin_within_the_threshold() -> None:
    # At noise 1e-2 the record of seed 3004 (the benchmark's design) has two local
    # minima: mu_static = 0.369 (least RSS) and 0.471, whose RSS is higher by 0.83 s^2,
    # inside the threshold t^2 = 3.92. mu = 0.347 held, the fit from the second basin
    # stays inside the threshold, so it belongs to the 95 % profile set: the interval
    # must hold it (continued through the first basin alone the interval began at 0.352,
    # missing it and the truth 0.35).
    from capsule.identification import _Problem, measured_run

    result = simulate(Parameters(omega=1.5, beta=BETA, friction="static", mu=0.35,
                                 mu_static=0.5), k=2)  # fmt: skip
    tau, x, alpha = synthetic_record(result, 40, 1e-2, seed=3004)
    data = {"tau": tau, "X": x, "alpha": alpha}
    fit = identify(data, beta=BETA, friction="static", profile_curves=False)
    assert fit.fit["other_minima"] == 1
    problem = _Problem(measured_run(data, beta=BETA), "static")
    start = {"mu": 0.35, "mu_static": 0.47, "v0": 0.0, "x0": 0.0}
    other = problem.solve(start, ["mu", "excess", "v0", "x0"])
    s2 = fit.noise_sigma**2
    assert 0.0 < (other.rss - fit.rss) / s2 < 3.92
    assert abs(other.values["mu_static"] - 0.471) < 0.01
    held = problem.solve({**other.values, "mu": 0.347}, ["mu_static", "v0", "x0"], {"mu": 0.347})
    assert (held.rss - fit.rss) / s2 < 3.92
    low, high = fit.intervals["mu"]
    assert low < 0.347 < 0.35 < high
