"""Uncertain friction parameters: an interval or a list of values instead of one number.

A floor whose friction is not known exactly is described by the range its coefficient
may take. ``RotorProblem(mu=(0.3, 0.5))`` (or ``mu="0.3:0.5"``, or
``mu=Interval(0.3, 0.5)``) makes ``mu`` an interval; ``mu=[0.3, 0.4, 0.5]`` (or
``mu="0.3,0.4,0.5"``) a list of values. The problem's model then holds the nominal
value (the midpoint of the range), and ``RotorProblem.uncertain`` the ranges, which
``ocp.robust.solve_robust`` uses. Only the friction law's own parameters (``mu``;
``delta`` of the Stribeck law; ``mu_static`` of the static law) may be uncertain.

Bad ranges raise ``UncertaintyError`` (a ``ValueError``, via ``ParameterError``) with a
one-line message naming the parameter: reversed or empty ones, values outside the
parameter's allowed range, or a parameter the law does not have.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from capsule.model import ParameterError


class UncertaintyError(ParameterError):
    """A bad uncertain value (reversed, empty, out of range, or not a parameter of the law)."""


@dataclass(frozen=True)
class Interval:
    """The closed interval ``[low, high]`` of a parameter (``low == high``: one point)."""

    low: float
    high: float

    @property
    def nominal(self) -> float:
        """The midpoint, the value of the nominal problem."""
        return 0.5 * (self.low + self.high)

    @property
    def ends(self) -> tuple[float, ...]:
        """The smallest and largest value (one value for a single point)."""
        return (self.low,) if self.low == self.high else (self.low, self.high)

    def grid(self, points: int) -> tuple[float, ...]:
        """``points`` evenly spaced values from ``low`` to ``high`` (one for a point)."""
        if self.low == self.high:
            return (self.low,)
        step = (self.high - self.low) / (points - 1)
        # 12 significant digits: 0.34, not 0.33999999999999997 (far below any tolerance)
        inner = [float(f"{self.low + k * step:.12g}") for k in range(1, points - 1)]
        return (self.low, *inner, self.high)

    def text(self) -> str:
        """As written on the command line (``0.3:0.5``, ``0.3,0.4``)."""
        return f"{self.low:g}:{self.high:g}"


@dataclass(frozen=True)
class Values:
    """A finite list of values of a parameter (sorted, distinct)."""

    values: tuple[float, ...]

    @property
    def low(self) -> float:
        """The smallest value."""
        return self.values[0]

    @property
    def high(self) -> float:
        """The largest value."""
        return self.values[-1]

    @property
    def nominal(self) -> float:
        """The midpoint of the values' range, the value of the nominal problem."""
        return 0.5 * (self.low + self.high)

    @property
    def ends(self) -> tuple[float, ...]:
        """The smallest and largest value (one value for a single point)."""
        return (self.low,) if self.low == self.high else (self.low, self.high)

    def grid(self, points: int) -> tuple[float, ...]:
        """The values themselves (a list is checked where it is given)."""
        return self.values

    def text(self) -> str:
        """As written on the command line (``0.3:0.5``, ``0.3,0.4``)."""
        return ",".join(f"{v:g}" for v in self.values)


Uncertain = Interval | Values


def is_uncertain(value: Any) -> bool:
    """True for a value that describes a range (interval, list, ``"a:b"``, ``"a,b"``)."""
    if isinstance(value, (Interval, Values, tuple, list)):
        return True
    return isinstance(value, str) and (":" in value or "," in value)


def parse_uncertain(name: str, value: Any) -> Uncertain:
    """An ``Interval`` or ``Values`` from ``(lo, hi)``, ``"lo:hi"``, a list or ``"a,b,c"``.

    Raises ``UncertaintyError`` naming ``name`` for a reversed interval, an empty list or
    a value that is not a finite number (the law's own range is checked by the problem).
    """
    if isinstance(value, (Interval, Values)):
        items, interval = (
            ((value.low, value.high) if isinstance(value, Interval) else value.values),
            isinstance(value, Interval),
        )
    elif isinstance(value, str) and ":" in value:
        items, interval = value.split(":"), True
        if len(items) != 2:
            raise UncertaintyError(f"{name} interval must be LO:HI, got {value!r}")
    elif isinstance(value, str):
        items, interval = [v for v in value.split(",") if v.strip()], False
    elif isinstance(value, tuple):
        items, interval = value, True
        if len(items) != 2:
            raise UncertaintyError(
                f"{name} interval must be a pair (low, high) (a list gives values), got {value!r}"
            )
    else:
        items, interval = list(value), False
    numbers = []
    for item in items:
        try:
            number = float(item)
        except (TypeError, ValueError):
            raise UncertaintyError(f"{name} must be numbers, got {value!r}") from None
        if not math.isfinite(number):
            raise UncertaintyError(f"{name} must be finite numbers, got {value!r}")
        numbers.append(number)
    if not numbers:
        raise UncertaintyError(f"{name} list must hold at least one value, got {value!r}")
    if interval:
        low, high = numbers
        if low > high:
            raise UncertaintyError(
                f"{name} interval must have low <= high, got {low:g}:{high:g} (reversed)"
            )
        return Interval(low, high)
    return Values(tuple(sorted(set(numbers))))
