"""The paper's figures build, carry captions, and save deterministically."""

from __future__ import annotations

import pytest

from capsule import figures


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


@pytest.mark.parametrize("number", ["7", "8", "10", "12"])
def test_simulated_figures(number, tmp_path):
    fig = figures.FIGURES[number]()
    assert fig.caption and len(fig.axes) >= 1
    assert figures.save_figure(fig, tmp_path / "f.pdf").stat().st_size > 1000


def test_fig5_panels_at_the_characteristic_speeds():
    fig = figures.fig_5()
    titles = [ax.get_title() for ax in fig.axes]
    assert any("Ω1" in t for t in titles) and any("Ωmax" in t for t in titles)
    assert any("1.3" in t for t in titles)


def test_save_rejects_unknown_format(tmp_path):
    with pytest.raises(ValueError, match="format"):
        figures.save_figure(figures.fig_4(), tmp_path / "x.jpg")
