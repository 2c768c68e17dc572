"""Shared result vocabulary: motion regimes and per-period measures (paper, Eq. 16)."""

from __future__ import annotations

from enum import StrEnum


class Regime(StrEnum):
    """What the box does over the measured period.

    ``rest``: it never leaves stick (below Omega1 from rest, Eq. 11).
    ``forward``: it slips forward only (Omega1 < Omega < Omega2).
    ``forward_backward``: forward and backward slip (Omega > Omega2).
    ``lift_off``: the normal reaction becomes negative somewhere (Omega > Omegamax, Eq. 12);
    the planar model no longer holds and no displacement is reported.
    """

    REST = "rest"
    FORWARD = "forward"
    FORWARD_BACKWARD = "forward_backward"
    BACKWARD = "backward"  # only for mirrored or reversed drives
    LIFT_OFF = "lift_off"


REGIME_CODES = {regime: code for code, regime in enumerate(Regime)}
"""Integer codes of the regimes, for arrays (NetCDF maps)."""
