"""The report's tables say each thing once: no column that is zero by construction, no
rows that repeat others, no empty setting, and a sentence where two laws agree.

Unit tests of the table writers on small inputs (the whole report is read in
tests/test_report.py).
"""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from reports.sections import maps as maps_section
from reports.sections.provenance import setting_value
from reports.sections.table1 import _table1_markup


def _row(label: float, smoothed_xp: float, paper_xp: float = 0.756) -> dict:
    figures = {"tau_p": 3.70, "Xp": smoothed_xp, "Vp": 0.2051}
    return {
        "label": label,
        "omega": label,
        "paper": {"tau_p": 3.70, "Xp": paper_xp, "Vp": 0.205},
        "smoothed": figures,
        "exact": {**figures, "Xp": smoothed_xp - 1e-5},
    }


def test_the_smoothed_minus_paper_columns_appear_only_where_a_digit_differs() -> None:
    agreeing = _table1_markup([_row(1.30, 0.7559), _row(1.70, 0.7561)])
    assert "smoothed − paper" not in agreeing
    assert "equal the paper's in every row" in agreeing
    differing = _table1_markup([_row(1.30, 0.7559), _row(1.70, 0.7581)])  # 0.758 vs 0.756
    assert "smoothed − paper" in differing
    assert "+0.002" in differing


@pytest.mark.parametrize("empty", [None, [], (), {}, ""])
def test_an_empty_setting_reads_none(empty) -> None:
    assert setting_value(empty) == "none"


def test_a_mode_sequence_list_reads_as_its_codes() -> None:
    assert setting_value(["+0-", "+0-0"]) != ""
    assert "," in setting_value(["+0-", "+0-0"])


def _cube(regimes: np.ndarray) -> xr.Dataset:
    return xr.Dataset({"regime": (("mu", "omega"), regimes)})


def test_the_regime_sentence_says_whether_the_laws_agree_point_for_point() -> None:
    regimes = np.array([[0, 1, 2], [1, 2, 4]])
    same = maps_section._regime_agreement(_cube(regimes), _cube(regimes.copy()))
    assert "coincide because the regimes do, point for point (all 6 points)" in same
    other = regimes.copy()
    other[0, 1] = 2
    differ = maps_section._regime_agreement(_cube(regimes), _cube(other))
    assert "differ at 1 of 6 points" in differ


def _gain(points: int, ratio: float) -> dict:
    return {
        "points": points,
        "median_ratio": ratio,
        "q25_ratio": ratio - 0.1,
        "q75_ratio": ratio + 0.1,
        "max_ratio": ratio + 0.2,
    }


class _GainMaps:
    """``capsule.maps.stribeck_gain`` stand-in: V_p's maximum gains differ from X_p's."""

    @staticmethod
    def stribeck_gain(coulomb, stribeck, *, variable, no_backward):
        gain = _gain(10 if no_backward else 20, 1.4)
        if variable == "Vp":
            gain["max_ratio"] = 1.25
        return gain


def test_the_gain_table_gives_the_pointwise_gains_once_and_both_maxima() -> None:
    table, gains = maps_section._gain_table(_GainMaps, None, None, "test grid")
    assert set(gains) == {
        "Xp, no backward",
        "Xp, up to Omegamax",
        "Vp, no backward",
        "Vp, up to Omegamax",
    }  # report.json keeps all four
    assert table.count("40.0") == 2  # the median gain, once per region, not once per variable
    assert "25.0" in table and "60.0" in table  # the two maxima: V_p's and X_p's


def test_figure_captions_typeset_subscripted_and_hatted_symbols() -> None:
    from reports.markup import caption_symbols

    markup_text = caption_symbols("F̂X against α; Ω1 < Ω < Ωmax; T̂max = μN̂; β2 ≈ 0.24")
    for typeset in ("$hat(F)_X$", "$Omega_1$", '$Omega_"max"$', '$hat(T)_"max"$', "$beta_2$"):
        assert typeset in markup_text
    for plain in ("Ω1", "Ωmax", "F̂X", "T̂max", "β2"):
        assert plain not in markup_text
