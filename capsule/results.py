"""Shared result vocabulary: motion regimes, statuses and notebook display (paper, Eq. 16).

Every result of the toolkit (``capsule.simulation.SimulationResult``,
``ocp.result.OcpResult``, the one-parameter sweep Dataset) follows one status convention,
after scipy's: ``success`` (bool), an integer ``status`` (``CodedStatus``: it also prints
its name), ``message`` (what happened, in words) and ``merit_valid``, whether the figures
of merit (``Xp``, ``Vp``) may be quoted (False on lift-off, where the planar model does not
hold). Results have a short ``repr`` and an HTML table for notebooks
(``NotebookDisplay``); their plot helpers take ``ax=``, return the Figure and save only
when given ``path=`` (``figure_and_axes``, ``finish_figure``).
"""

from __future__ import annotations

import html
import math
import os
from enum import Enum, StrEnum
from typing import Any, Protocol, runtime_checkable

import numpy as np

from capsule.parameters import ParameterError


class Regime(StrEnum):
    """What the box does over the measured period.

    ``rest``: it never leaves stick (below Omega1 from rest, Eq. 11).
    ``forward``: it slips forward only (Omega1 < Omega < Omega2).
    ``forward_backward``: forward and backward slip (Omega > Omega2).
    ``lift_off``: the normal reaction becomes negative somewhere (Omega > Omegamax, Eq. 12);
    the planar model no longer holds and no displacement is reported.
    ``hopping``: the same, with lift-off allowed: the box flies and lands
    (``simulate(allow_lift_off=True)``, ``capsule.solvers.hopping``).
    """

    REST = "rest"
    FORWARD = "forward"
    FORWARD_BACKWARD = "forward_backward"
    BACKWARD = "backward"  # only for mirrored or reversed drives
    LIFT_OFF = "lift_off"
    HOPPING = "hopping"


REGIME_CODES = {regime: code for code, regime in enumerate(Regime)}
"""Integer codes of the regimes, for arrays (NetCDF maps)."""


class CodedStatus(int, Enum):
    """A status that is an integer (scipy's ``status``) and has a name.

    Members compare and convert as integers (``status == 0``, ``int(status)``) and print
    as their name (``str(status) == "success"``); ``status.value`` is the name, so
    ``Status("converged")`` and ``Status(0)`` both look a member up.
    """

    def __new__(cls, code: int, name: str) -> CodedStatus:
        member = int.__new__(cls, code)
        member._value_ = name
        member.code = code  # type: ignore[attr-defined]
        return member

    @classmethod
    def _missing_(cls, value: object) -> CodedStatus | None:
        if isinstance(value, int) and not isinstance(value, bool):
            for member in cls:
                if int(member) == value:
                    return member
        return None

    def __str__(self) -> str:
        return str(self._value_)

    def __format__(self, spec: str) -> str:
        return format(str(self), spec)

    def __repr__(self) -> str:
        return f"<{type(self).__name__}.{self.name}: {int(self)}>"


class SimulationStatus(CodedStatus):
    """How a simulation ended (the codes of scipy's ``OdeResult.status``).

    ``success`` (0): the run finished; ``lift_off`` (1): stopped because the normal
    reaction turns negative (Eq. 12), the planar model does not hold there; ``failed``
    (-1): the solver failed. ``success`` of a result is ``status >= 0``; whether its
    displacement and velocity may be quoted is ``merit_valid``.
    """

    SUCCESS = (0, "success")
    LIFT_OFF = (1, "lift_off")
    FAILED = (-1, "failed")


@runtime_checkable
class Result(Protocol):
    """What every result of the toolkit offers (simulation, optimal control, ...).

    ``success``: the computation finished as intended; ``status``: an integer code
    (a ``CodedStatus``, 0 is success); ``message``: what happened; ``merit_valid``:
    whether the figures of merit may be quoted. For notebooks: ``to_xarray()`` (units,
    provenance), ``sample(tau)``, ``plot(..., ax=None, path=None)`` returning the Figure,
    and ``NotebookDisplay``'s short ``repr`` and HTML table.
    """

    status: int
    message: str

    @property
    def success(self) -> bool: ...

    @property
    def merit_valid(self) -> bool: ...

    def to_xarray(self) -> Any: ...

    def sample(self, tau: Any) -> Any: ...

    def plot(self, *args: Any, **kwargs: Any) -> Any: ...


REPR_LIMIT = 300
"""Longest ``repr`` of a result (characters): the leading figures, then ``...``."""

MERIT_VALID_DOC = (
    "True when the figures of merit (Xp, Vp) are numbers of the model inside its validity: "
    "the run succeeded and the box never lifts off."
)


class NotebookDisplay:
    """Short ``repr`` and an HTML table for notebooks, from ``_summary_items()``.

    A subclass gives ``_summary_items() -> list[(label, value)]`` (values already
    formatted) and may set ``_display_name``.
    """

    _display_name: str = ""

    def _summary_items(self) -> list[tuple[str, str]]:
        raise NotImplementedError

    def __repr__(self) -> str:
        """``Name(label=value, ...)``, the leading items that fit in ``REPR_LIMIT`` characters."""
        name = self._display_name or type(self).__name__
        shown: list[str] = []
        budget = REPR_LIMIT - len(name) - len("(, ...)")
        for label, value in self._summary_items():
            piece = f"{label}={value}"
            if len(", ".join([*shown, piece])) > budget:
                shown.append("...")
                break
            shown.append(piece)
        return f"{name}({', '.join(shown)})"

    def _repr_html_(self) -> str:
        name = html.escape(self._display_name or type(self).__name__)
        rows = "".join(
            f"<tr><th style='text-align:left'>{html.escape(label)}</th>"
            f"<td style='text-align:left'>{html.escape(value)}</td></tr>"
            for label, value in self._summary_items()
        )
        return f"<table><caption><b>{name}</b></caption>{rows}</table>"


def number(value: float | None, digits: int = 6) -> str:
    """A figure for a summary: ``:.{digits}g`` (``nan``, ``inf``, ``-inf`` as such; ``None``
    as ``None``)."""
    if value is None:
        return "None"
    value = float(value)
    return f"{value:.{digits}g}" if math.isfinite(value) else str(value)


MISSING_TEXT = "n/a"
"""How text output shows a missing value (``None`` in Python, ``null`` in JSON)."""


def format_value(value: Any, digits: int = 6) -> str:
    """One value for text output: numbers to ``digits`` significant digits, ``None`` as
    ``n/a``, sequences comma-separated, statuses and enums by name."""
    if value is None:
        return MISSING_TEXT
    if isinstance(value, bool | np.bool_):
        return str(bool(value))
    if isinstance(value, Enum):
        return str(value)
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        return number(value, digits)
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, list | tuple):
        return ", ".join(format_value(v, digits) for v in value) or "(none)"
    return str(value)


def flatten(data: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested dicts (and lists of dicts) as one level, keys joined: ``a.b``, ``a[0].b``."""
    flat: dict[str, Any] = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(flatten(value, f"{name}."))
        elif isinstance(value, list | tuple) and value and all(isinstance(v, dict) for v in value):
            for index, item in enumerate(value):
                flat.update(flatten(item, f"{name}[{index}]."))
        else:
            flat[name] = value
    return flat


def text_lines(data: dict[str, Any], keys: Any = None, digits: int = 6) -> list[str]:
    """``key: value`` lines of ``data`` for text (non-JSON) output, keys right-aligned.

    Nested dicts are flattened (``flatten``), values formatted by ``format_value``
    (``digits`` significant digits, ``n/a`` for ``None``); ``keys`` keeps only those keys
    (and the flattened keys under them), in their order.
    """
    if keys is not None:
        data = {key: data[key] for key in keys if key in data}
    rows = [(key, format_value(value, digits)) for key, value in flatten(data).items()]
    width = max((len(key) for key, _ in rows), default=0)
    return [f"{key:>{width}}: {text}" for key, text in rows]


class Summary(dict):
    """The figures of a result: a dict (JSON-ready, every key) that prints as a short text.

    ``str(summary)`` (and ``repr``) is the title line and ``key: value`` lines of the
    ``headline`` keys, numbers to 6 significant digits (``text_lines``); the dict holds
    everything the result reports, for ``--json`` and scripts.
    """

    def __init__(self, data: dict[str, Any], *, title: str, headline: Any = ()) -> None:
        super().__init__(data)
        self.title = title
        self.headline = tuple(headline)

    @property
    def text(self) -> str:
        """The short text: the title and the headline figures, one per line."""
        return "\n".join([self.title, *("  " + line for line in text_lines(self, self.headline))])

    def __str__(self) -> str:
        return self.text

    __repr__ = __str__


def figure_and_axes(ax: Any, count: int, *, height: float = 2.2) -> tuple[Any, list[Any]]:
    """``(figure, axes)`` for ``count`` stacked panels: new ones, or those in ``ax``.

    ``ax`` is None (a new ``matplotlib.figure.Figure``, no pyplot state), one Axes
    (``count`` must be 1) or a sequence of ``count`` Axes.
    """
    if ax is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(7.0, 0.8 + height * count), layout="constrained")
        axes = list(np.atleast_1d(fig.subplots(count, 1, sharex=True)))
        return fig, axes
    axes = list(np.atleast_1d(np.asarray(ax, dtype=object)).ravel())
    if len(axes) != count:
        raise ParameterError(f"ax must hold {count} Axes for these panels, got {len(axes)}")
    return axes[0].figure, axes


def finish_figure(fig: Any, path: str | os.PathLike | None) -> Any:
    """Save ``fig`` to ``path`` (``capsule.figures.save_figure``) only when a path is given."""
    if path is not None:
        from capsule.outputs import save_figure

        save_figure(fig, path)
    return fig
