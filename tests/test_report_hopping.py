"""The report section 'When the box hops': it builds in the quick mode, its numbers are
those of direct ``simulate(..., allow_lift_off=True)`` runs, its text typesets symbols."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_report_polish import ASCII_SYMBOL, PLAIN_GREEK, body_text

from capsule.limits import characteristic_limits
from capsule.parameters import Parameters
from capsule.simulation import simulate
from reports.sections import hopping

BASIC = Parameters()


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """The quick build of a report holding only this section."""
    from reports.build import build_report

    return build_report(
        tmp_path_factory.mktemp("hopping") / "report.pdf",
        quick=True,
        sections=[hopping.build],
        log=lambda message: None,
    )


@pytest.fixture(scope="module")
def numbers(built):
    return built.sections[hopping.KEY].numbers


def test_the_section_builds_with_its_figures_and_table(built) -> None:
    section = built.sections[hopping.KEY]
    assert not section.missing
    names = {f.name for f in section.figures}
    assert names == {"hopping-curves", "hopping-run", "hopping-map"}
    for figure in section.figures:
        assert (built.files_dir / figure.path).stat().st_size > 1000
    for label in ("@fig-hopping-curves", "@fig-hopping-run", "@fig-hopping-map"):
        assert label in section.markup  # every figure is referred to from the text
    assert "<tab-hopping>" in section.markup


def test_steady_states_of_the_curves_are_the_long_runs_last_period(numbers) -> None:
    """The table's speeds (1.25 to 2 Omegamax) on both curves (e = 0 and e = 0.2): a run
    of 40 periods from rest has the same Xp, flight fraction and highest hop in its last
    period to 1e-9 (a motion of m > 1 periods, which settles more slowly: Xp the mean of
    the last m of 80 periods)."""
    omegas = numbers["curves"]["omega"]
    omega_max = numbers["omega_max"]
    table = [int(np.argmin(np.abs(np.asarray(omegas) - f * omega_max)))
             for f in hopping.TABLE_MULTIPLES]  # fmt: skip
    checked = 0
    for key, rows in numbers["curves"]["by_restitution"].items():
        for index in table:
            omega = omegas[index]
            if rows["Xp"][index] is None:
                continue
            m = rows["multiple"][index]
            run = simulate(
                BASIC.replace(omega=omega), k=39 if m == 1 else 79, allow_lift_off=True,
                restitution=float(key), record=False, energy=False,
            )  # fmt: skip
            if run.regime == "lift_off" or run.hopping is None:
                continue  # the long run itself failed (a chattering landing): nothing to compare
            steps = np.diff(run.boundary_X)
            assert rows["Xp"][index] == pytest.approx(np.mean(steps[-m:]), abs=1e-9), (key, omega)
            if m == 1:
                assert rows["flight_fraction"][index] == pytest.approx(
                    run.hopping.flight_fraction, abs=1e-9
                )
                assert rows["max_hop_height"][index] == pytest.approx(
                    run.hopping.max_hop_height, abs=1e-9
                )
            checked += 1
    assert checked >= 6


def test_below_omega_max_the_curve_is_the_planar_motion(numbers) -> None:
    omega_max = characteristic_limits(BASIC.mu, BASIC.beta)["omega_max"]
    assert numbers["omega_max"] == pytest.approx(omega_max, abs=1e-15)
    plastic = numbers["curves"]["by_restitution"]["0"]
    for index, omega in enumerate(numbers["curves"]["omega"]):
        if omega > omega_max:
            flight = plastic["flight_fraction"][index]
            assert flight is None or flight > 0.0
            continue
        planar = simulate(BASIC.replace(omega=omega), k=9, record=False, energy=False)
        assert planar.regime != "lift_off"
        assert plastic["Xp"][index] == pytest.approx(planar.Xp, abs=1e-9)
        assert plastic["flight_fraction"][index] == 0.0
    # The paper's Table 1 value at Omegamax, 0.979, is smoothed friction after k = 2
    # periods; the exact steady state is 0.9777 (within the rounding and the transient).
    assert numbers["planar_Xp_at_omega_max"] == pytest.approx(0.979, abs=1.5e-3)


def test_the_drawn_run_is_the_direct_simulation(numbers) -> None:
    drawn = numbers["trajectory"]
    run = simulate(
        BASIC.replace(omega=drawn["omega"]), k=drawn["periods"] - 1, allow_lift_off=True,
        restitution=drawn["restitution"], record=False, energy=False,
    )  # fmt: skip
    assert drawn["Xp_per_period"] == pytest.approx(np.diff(run.boundary_X).tolist(), abs=1e-12)
    assert drawn["landings"] == len(run.hopping.impacts) and drawn["flights"] >= drawn["landings"]
    assert drawn["settled_from_period"] is not None  # the text says from which period


def test_the_take_off_boundary_separates_the_map(numbers) -> None:
    """On the (Omega, beta) grid the box flies exactly where Omega > Omegamax(beta)."""
    plane = numbers["map"]
    for i, beta in enumerate(plane["beta"]):
        limit = characteristic_limits(BASIC.mu, beta)["omega_max"]
        for j, omega in enumerate(plane["omega"]):
            flight = plane["flight_fraction"][i][j]
            if flight is None:
                assert omega > limit  # only hopping points may lack a periodic motion
                continue
            assert (flight > 0.0) == (omega > limit), (omega, beta, flight)
            if omega < limit:
                planar = simulate(
                    BASIC.replace(omega=omega, beta=beta), k=9, record=False, energy=False
                )
                assert plane["Xp"][i][j] == pytest.approx(planar.Xp, abs=1e-9)


def test_the_text_typesets_every_symbol(built) -> None:
    """The checks every section passes (tests/test_report_polish.py): no plain-text Greek,
    no ASCII symbol names outside math; the captions carry their symbols as math."""
    hits = []
    for text in body_text(built.pdf):
        hits += [m.group(0) for p in (PLAIN_GREEK, ASCII_SYMBOL) for m in p.finditer(text)]
    assert hits == []
    section = built.sections[hopping.KEY]
    captions = {f.name: f.caption for f in section.figures}
    assert '$Omega_"max" (beta)$' in captions["hopping-map"]
    assert "$X_p$" in captions["hopping-curves"] and "$e = 0$" in captions["hopping-curves"]
    assert "$tau$" in captions["hopping-run"]


def test_no_number_in_the_text_is_missing(built) -> None:
    """No unfilled value: an en dash appears only in the table's rows of no orbit."""
    section = built.sections[hopping.KEY]
    body = section.markup.split("#figure(")[0]
    assert "–" not in body and "None" not in section.markup and "nan" not in section.markup
    assert all(
        v is None or math.isfinite(v)
        for rows in section.numbers["curves"]["by_restitution"].values()
        for v in rows["Xp"]
    )


@pytest.mark.slow
def test_the_hopping_optimum_beats_the_no_lift_off_optimum() -> None:
    """The full build's optimum (two NLPs, ocp.hopping): both verified from rest; the
    no-lift-off sequence gives the full search's optimum (1.47825, ocp.solve at w_max 3,
    u_max 3); flying part of the period beats it and any constant speed at Omega = 1.7."""
    data = hopping.compute_optimum()
    assert data["verified_hopping"] and data["verified_no_lift_off"]
    assert data["Xp_no_lift_off"] == pytest.approx(1.47825, abs=1e-4)
    assert "^" in data["modes_hopping"] and 0.0 < data["flight_share"] < 1.0
    assert data["Xp_hopping"] > data["Xp_no_lift_off"] > simulate(BASIC, k=9).Xp
    assert data["gain"] == pytest.approx(data["Xp_hopping"] / data["Xp_no_lift_off"], rel=1e-12)
