"""The paper's figures build, carry captions, and save deterministically."""

from __future__ import annotations

import math

import pytest

from capsule import figures


@pytest.mark.slow
@pytest.mark.parametrize("number", ["3", "4", "5", "6"])
def test_static_figures(number, tmp_path):
    fig = figures.FIGURES[number]()
    assert "μ" in fig.caption or "η" in fig.caption
    first = figures.save_figure(fig, tmp_path / "a.pdf").read_bytes()
    second = figures.save_figure(figures.FIGURES[number](), tmp_path / "b.pdf").read_bytes()
    assert first == second  # deterministic PDF
    svg1 = figures.save_figure(fig, tmp_path / "a.svg").read_bytes()
    svg2 = figures.save_figure(figures.FIGURES[number](), tmp_path / "b.svg").read_bytes()
    assert svg1 == svg2


@pytest.mark.slow
@pytest.mark.parametrize("number", ["7", "8", "10", "12"])
def test_simulated_figures(number, tmp_path):
    fig = figures.FIGURES[number]()
    assert fig.caption and len(fig.axes) >= 1
    assert figures.save_figure(fig, tmp_path / "f.pdf").stat().st_size > 1000


@pytest.mark.slow
def test_fig5_panels_at_the_characteristic_speeds():
    fig = figures.fig_5()
    titles = [ax.get_title() for ax in fig.axes]
    assert any(r"$\Omega_1$" in t for t in titles) and any(r"$\Omega_{\max}$" in t for t in titles)
    assert any("1.3" in t for t in titles)
    # Every row of panels says what its values are; symbols are typeset (mathtext).
    assert [ax.get_ylabel() for ax in fig.axes[::2]] == ["force / (M g)"] * 2
    labels = [line.get_label() for line in fig.axes[0].get_lines() if line.get_label()[0] != "_"]
    assert labels and all(label.startswith("$") for label in labels), labels


@pytest.mark.slow
def test_phase_tags_stay_clear_of_the_panel_edges():
    """A phase cut by the panel's edge is tagged where it is wide enough, never clipped:
    every FM/BM tag lies inside its panel, at least 4 % of its width from either edge."""
    fig = figures.fig_5()
    tags = 0
    for ax in fig.axes:
        low, high = ax.get_xlim()
        for text in ax.texts:
            if text.get_text() in ("FM", "BM"):
                tags += 1
                x = text.get_position()[0]
                assert low + 0.04 * (high - low) <= x <= high - 0.04 * (high - low), x
    assert tags >= 4


def test_save_rejects_unknown_format(tmp_path):
    with pytest.raises(ValueError, match="format"):
        figures.save_figure(figures.fig_4(), tmp_path / "x.jpg")


def test_generated_friction_closes_the_motion_equation():
    """friction_force and smoothed_acceleration come from one derivation: at random states
    (1 + 2 beta) X'' = FX - T holds with T = smoothed_friction (Eq. 7), to rounding."""
    import numpy as np

    from derivation.model import numpy_functions

    rng = np.random.default_rng(6)
    n = 50
    v, alpha = rng.uniform(-1, 1, n), rng.uniform(0, 2 * np.pi, n)
    alpha_d, alpha_dd = rng.uniform(0.5, 2, n), rng.uniform(-1, 1, n)
    mu, beta = rng.uniform(0.05, 1, n), rng.uniform(0.05, 1.5, n)
    eta, delta = 10 ** rng.uniform(1, 4, n), rng.uniform(0, 3, n)
    f = numpy_functions()
    for law, values in (("stribeck", (mu, delta)), ("static", (mu, mu + 0.2, delta))):
        args = (v, alpha, alpha_d, alpha_dd, beta, eta, *values)
        acc, fx, normal = f[f"{law}__smoothed_acceleration"](*args)
        smoothed, kinetic, normal_2 = f[f"{law}__friction_force"](*args)
        np.testing.assert_allclose(normal_2, normal, rtol=0, atol=1e-14)
        np.testing.assert_allclose((1 + 2 * beta) * acc, fx - smoothed, rtol=1e-12, atol=1e-12)
    smoothed, kinetic, normal = f["stribeck__friction_force"](
        v, alpha, alpha_d, alpha_dd, beta, eta, mu, delta
    )
    # eta -> infinity: the smoothed law tends to the kinetic one (Eq. 13), gap ~ 2/(pi eta V)
    gap = np.abs(smoothed - kinetic) / (mu * np.abs(normal))
    assert np.all(gap <= 2 / (np.pi * eta * np.abs(v)) + 1e-12)


@pytest.mark.slow
def test_fig6_curves_are_the_friction_laws():
    """Fig. 6: T/(mu N) saturates at sgn V for Coulomb (eta = 1e4, Eq. 14) and falls to
    1/(1 + delta) at |V| = 1 for Stribeck (Eq. 15)."""
    import numpy as np

    fig = figures.fig_6()
    coulomb_eta_1e4 = fig.axes[0].lines[2].get_ydata()
    stribeck = {d: fig.axes[2].lines[i].get_ydata() for i, d in enumerate((0.0, 1.0, 2.0, 3.0))}
    assert coulomb_eta_1e4[-1] == pytest.approx(1.0, abs=1e-4)
    assert coulomb_eta_1e4[0] == pytest.approx(-1.0, abs=1e-4)
    for d, y in stribeck.items():
        assert y[-1] == pytest.approx(1 / (1 + d), rel=1e-4), d
        assert np.all(np.abs(y) <= 1.0)


@pytest.mark.slow
def test_fig5_custom_speeds_are_not_named_as_the_limits():
    fig = figures.fig_5(omegas=[1.2, 1.4, 1.6, 1.8])
    titles = [ax.get_title() for ax in fig.axes if ax.get_visible()]
    assert [t.split("$\\Omega$ = ")[1] for t in titles] == ["1.2", "1.4", "1.6", "1.8"]
    assert not any(name in fig.caption for name in ("Ω1", "Ω2", "Ωmax"))


@pytest.mark.slow
def test_fig7_time_histories_share_one_time_axis():
    """Every speed is drawn over the same tau range (three periods of the slowest rotor):
    no curve stops where another goes on."""
    fig = figures.fig_7(solver="exact")
    for ax in fig.axes:
        ends = [line.get_xdata()[-1] for line in ax.get_lines() if len(line.get_xdata()) > 2]
        assert ends and max(ends) - min(ends) < 0.02 * max(ends), ends
        assert ax.get_xlim()[1] == pytest.approx(3 * 2 * math.pi / 1.3)
