"""The columns a map kernel fills per point, shared by the compiled kernels and their caller.

A module of its own, without numba, so that ``capsule.kernels`` (which imports no numba)
and ``capsule.kernels.points`` (the compiled code) both read it without importing each
other.
"""

from __future__ import annotations

OUTPUT_FIELDS = (
    "Xp",
    "Vp",
    "stick_fraction",
    "steady",
    "failed",
    "Xp_steady",
    "regime",
    "min_normal_reaction",
    "Vp_steady",
)
STEADY_PERIODS = 400
"""Extra periods allowed when looking for the steady state (``steady_values=True``)."""
