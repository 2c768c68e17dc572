"""Parameter maps of the paper (Figs. 9, 11, 13) from sweep Datasets (``capsule.sweep``).

- ``plane_map(ds, plane, variable)``: filled contours of ``Xp`` or ``Vp`` on one of the
  planes ``(omega, beta)``, ``(mu, omega)``, ``(mu, beta)`` of a sweep, the other
  parameters held at ``at`` (default: the basic dataset, Eq. 8), with the limit curves
  overlaid (dashed): ``beta1, beta2, beta_max`` on planes with a ``beta`` axis,
  ``Omega1, Omega2, Omegamax`` on the ``(mu, omega)`` plane (Eqs. 11, 12; values from
  ``derivation.model`` ``limits``). Lift-off points (NaN) stay blank.
- ``map_figure(ds)``: the 3 x 2 layout of Figs. 9 (Coulomb) and 11 (Stribeck): rows
  the three planes, columns ``Xp`` and ``Vp``.
- ``fig_13()``: ``Xp`` and ``Vp`` against ``Omega`` for ``delta`` in 0, 1, 2, 3.
- ``stribeck_gain(coulomb, stribeck)``: the ratio of the two maps over the working
  region, to check the paper's "higher by about 25%".

Steady values: where ``k = 5`` is not yet the periodic steady state (small ``mu``, no
stick), ``use_steady=True`` draws the steady value (``Xp_steady``, sweeps with
``steady_values``) and ``mark_unsteady=True`` hatches the points whose measured period
is not steady.

Every function returns a ``matplotlib.figure.Figure`` with a ``caption`` attribute
stating the parameters; save with ``capsule.figures.save_figure`` (deterministic).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from capsule.outputs import attach_caption
from capsule.results import REGIME_CODES, Regime
from derivation.model import LIMIT_NAMES, numpy_functions

PLANES = {
    ("omega", "beta"): "mu",
    ("mu", "omega"): "beta",
    ("mu", "beta"): "omega",
}
"""Each plane (x axis, y axis) of the paper's maps and the parameter held fixed."""

BASIC_POINT = {"mu": 0.4, "beta": 0.3, "omega": 1.7, "delta": 0.0, "alpha0": 0.0}
SYMBOLS = {
    "mu": r"\mu",
    "beta": r"\beta",
    "omega": r"\Omega",
    "delta": r"\delta",
    "alpha0": r"\alpha_0",
    "eta": r"\eta",
}
r"""Each parameter's symbol in mathtext (captions and labels typeset it: ``$\mu = 0.4$``)."""
AXIS_LABELS = {name: f"${symbol}$" for name, symbol in SYMBOLS.items() if name != "eta"}
VARIABLE_LABELS = {
    "Xp": r"$X_p$",
    "Vp": r"$V_p$",
    "Xp_steady": r"$X_p$ (steady)",
    "Vp_steady": r"$V_p$ (steady)",
    "stick_fraction": "stick fraction",
    "flight_fraction": "flight fraction",  # sweeps continued past lift-off (hopping)
    "max_hop_height": r"highest hop $Y_{max}$ [r]",
    "landing_loss_per_period": "landing loss per period [(M + 2m) g r]",
}
LIMIT_LABELS = {
    "omega1": r"$\Omega_1$",
    "omega2": r"$\Omega_2$",
    "omega_max": r"$\Omega_{max}$",
    "beta1": r"$\beta_1$",
    "beta2": r"$\beta_2$",
    "beta_max": r"$\beta_{max}$",
}
LIMIT_STYLES = {
    "omega1": "--",
    "omega2": "-.",
    "omega_max": ":",
    "beta1": "--",
    "beta2": "-.",
    "beta_max": ":",
}


def parse_plane(plane: str | Sequence[str]) -> tuple[str, str]:
    """``"omega,beta"`` or ``("omega", "beta")`` -> a key of ``PLANES``."""
    if isinstance(plane, str):
        names = tuple(p.strip().lower() for p in plane.split(","))
    else:
        names = tuple(str(p).lower() for p in plane)
    if names not in PLANES:
        choices = ", ".join(",".join(p) for p in PLANES)
        raise ValueError(f"plane must be one of {choices}, got {','.join(names)!r}")
    return names  # type: ignore[return-value]


def limit_values(mu: Any, beta: Any, omega: Any) -> dict[str, np.ndarray]:
    """The six limit functions (Eqs. 11, 12) by the generated ``limits``; NaN where none."""
    with np.errstate(all="ignore"):
        raw = numpy_functions()["limits"](
            np.asarray(mu, dtype=float),
            np.asarray(beta, dtype=float),
            np.asarray(omega, dtype=float),
        )
    out = {}
    for name, value in zip(LIMIT_NAMES, raw, strict=True):
        value = np.broadcast_to(np.asarray(value, dtype=float), np.broadcast(mu, beta, omega).shape)
        out[name] = np.where(np.isfinite(value) & (value > 0), value, np.nan)
    return out


def select_plane(ds, plane: tuple[str, str], at: dict[str, float] | None = None):
    """The 2-D slice of ``ds`` on ``plane`` (nearest grid values of the others to ``at``).

    A value given in ``at`` must be finite and inside the sweep's range of that axis
    (``ValueError`` otherwise): the nearest grid value is taken between grid points, never
    an edge standing in for a value beyond it.
    """
    for dim, value in (at or {}).items():
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"--at {dim}={value}: the value must be finite")
        if dim in ds.dims:
            low, high = float(ds[dim].min()), float(ds[dim].max())
            if not low <= value <= high:
                raise ValueError(
                    f"--at {dim}={value:g} is outside the sweep's {dim} range "
                    f"{low:g} <= {dim} <= {high:g}"
                )
    at = {**BASIC_POINT, **(at or {})}
    selection = {}
    for dim in ds["Xp"].dims:
        if dim in plane:
            continue
        selection[dim] = at[dim]
    for dim in plane:
        if dim not in ds.dims:
            raise ValueError(f"the sweep has no {dim} axis; plane {','.join(plane)} needs one")
        if ds.sizes[dim] < 2:
            raise ValueError(
                f"the sweep has a single {dim} value ({float(ds[dim].values.ravel()[0]):g}); "
                f"plane {','.join(plane)} needs at least 2 values on the {dim} axis"
            )
    sliced = ds.sel(selection, method="nearest") if selection else ds
    return sliced.transpose(plane[1], plane[0], ...), {
        d: float(sliced[d].values) for d in selection
    }


SWEEP_NUMBER_VARIABLES = (
    "Xp", "Vp", "Xp_steady", "Vp_steady", "stick_fraction", "min_normal_reaction",
)  # fmt: skip
"""The sweep variables the maps draw or read as numbers (those present are checked)."""
SWEEP_NUMBER_ATTRIBUTES = ("eta", "x0", "v0", "delta", "alpha0")
SWEEP_TEXT_ATTRIBUTES = ("friction", "solver")


def read_sweep(path):
    """The sweep file at ``path`` (``capsule.sweep.open_sweep``), checked for the maps.

    Every fault of the file is a ``ValueError`` naming it, on one line: a damaged file
    (HDF5 checksum or structure errors surface as KeyError, RuntimeError or OSError), an
    axis that is not numbers, finite and distinct, a drawn variable that is not numbers, a
    regime code outside ``capsule.results.Regime``, or an attribute of the wrong type.
    """
    from capsule.sweep import open_sweep

    _check_hdf5_metadata(path)
    try:
        ds = open_sweep(path)
    except (FileNotFoundError, ValueError):
        raise  # already one line naming the file
    except Exception as error:  # h5py / netCDF decoding of a damaged file
        reason = " ".join(str(error).split())[:160] or type(error).__name__
        _close_abandoned_files()
        raise ValueError(f"{path} is damaged or not a sweep file ({reason})") from None
    problem = _sweep_problem(ds)
    if problem:
        raise ValueError(f"{path} is not a valid capsule sweep file: {problem}")
    return ds


def _check_hdf5_metadata(path) -> None:
    """Read every attribute and variable header of the HDF5 file at ``path`` with h5py,
    which closes the file on an error: damaged metadata (HDF5 checksums) is found here,
    not halfway through xarray's open, which leaves its half-opened file behind."""
    from pathlib import Path

    if not Path(path).is_file():
        return  # open_sweep names a missing file or a folder
    import h5py

    def visit(name: str, item: Any) -> None:
        dict(item.attrs)
        if isinstance(item, h5py.Dataset):
            _ = item.dtype, item.shape

    try:
        with open(path, "rb") as handle:
            if handle.read(8) != b"\x89HDF\r\n\x1a\n":
                return  # not HDF5: open_sweep says "not a NetCDF sweep file"
        with h5py.File(path, "r") as file:
            dict(file.attrs)
            file.visititems(visit)
    except Exception as error:
        reason = " ".join(str(error).split())[:160] or type(error).__name__
        raise ValueError(f"{path} is damaged or not a sweep file ({reason})") from None


def _close_abandoned_files() -> None:
    """Close the file objects a failed open left unreferenced now, silently: their
    finalizers warn (ResourceWarning) or raise (a half-built h5netcdf File) otherwise."""
    import gc
    import warnings

    hook = sys.unraisablehook
    sys.unraisablehook = lambda unraisable: None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ResourceWarning)
            gc.collect()
    finally:
        sys.unraisablehook = hook


def _is_real(values: np.ndarray) -> bool:
    return values.dtype.kind in "fiu"  # float, signed or unsigned integer


def _sweep_problem(ds) -> str | None:
    """What makes ``ds`` unusable for a map, or None."""
    for dim in ds["Xp"].dims:
        if dim not in ds.coords:
            return f"the axis {dim!r} has no values"
        axis = np.asarray(ds[dim].values)
        if axis.size == 0:
            return f"the axis {dim!r} has no values"
        if not _is_real(axis):
            return f"the axis {dim!r} holds {axis.dtype} values, not numbers"
        if not np.all(np.isfinite(axis)) or np.unique(axis).size != axis.size:
            return f"the axis {dim!r} values are not finite and distinct"
    for name in SWEEP_NUMBER_VARIABLES:
        if name in ds.data_vars:
            values = np.asarray(ds[name].values)
            if not _is_real(values):
                return f"{name} holds {values.dtype} values, not numbers"
            if ds[name].dims != ds["Xp"].dims:
                return f"{name} is not on the axes of Xp {ds['Xp'].dims}"
    for name in ("regime", "steady"):
        if name in ds.data_vars and ds[name].dims != ds["Xp"].dims:
            return f"{name} is not on the axes of Xp {ds['Xp'].dims}"
    regime = np.asarray(ds["regime"].values)
    if regime.dtype.kind not in "iu":
        return f"regime holds {regime.dtype} values, not integer codes"
    if regime.size and (regime.min() < -1 or regime.max() >= len(Regime)):
        return f"regime codes must be -1 (failed) to {len(Regime) - 1}"
    if "steady" in ds.data_vars and np.asarray(ds["steady"].values).dtype.kind not in "biu":
        return "steady holds values that are not true/false"
    for name in SWEEP_NUMBER_ATTRIBUTES:
        if name in ds.attrs:
            try:
                number = float(ds.attrs[name])
            except (TypeError, ValueError):
                return f"the attribute {name} = {_plain(ds.attrs[name])!r} is not a number"
            if not math.isfinite(number):
                return f"the attribute {name} = {number} is not finite"
    for name in SWEEP_TEXT_ATTRIBUTES:
        if name in ds.attrs and not isinstance(ds.attrs[name], str):
            return f"the attribute {name} = {_plain(ds.attrs[name])!r} is not text"
    return None


def _plain(value: Any) -> Any:
    """A numpy scalar as the Python number it holds (for messages)."""
    return value.item() if isinstance(value, np.generic) else value


def _fixed_value(ds, dim: str, fixed: dict[str, float]) -> float:
    if dim in fixed:
        return fixed[dim]
    if dim in ds.attrs:
        return float(ds.attrs[dim])
    return float(BASIC_POINT[dim])


def _overlay_limits(ax, ds, plane: tuple[str, str], fixed: dict[str, float]) -> None:
    x_name, y_name = plane
    x = np.linspace(float(ds[x_name].min()), float(ds[x_name].max()), 400)
    y_min, y_max = float(ds[y_name].min()), float(ds[y_name].max())
    if y_name == "beta":
        mu = x if x_name == "mu" else _fixed_value(ds, "mu", fixed)
        omega = x if x_name == "omega" else _fixed_value(ds, "omega", fixed)
        limits = limit_values(mu, 1.0, omega)
        names = ("beta1", "beta2", "beta_max")
    else:  # (mu, omega): Omega limits against mu at fixed beta
        limits = limit_values(x, _fixed_value(ds, "beta", fixed), 1.0)
        names = ("omega1", "omega2", "omega_max")
    ends = []  # (name, x at the curve's end, label centre in axes fraction)
    for name in names:
        curve = np.asarray(limits[name], dtype=float)
        curve = np.where((curve >= y_min) & (curve <= y_max), curve, np.nan)
        if np.all(np.isnan(curve)):
            continue
        ax.plot(x, curve, LIMIT_STYLES[name], color="k", lw=1.0, label=LIMIT_LABELS[name])
        last = np.flatnonzero(np.isfinite(curve))[-1]
        # The label sits inside the axes at the curve's end, so it never runs into the
        # panel title (a curve leaving through the top) or the colour bar (the right edge):
        # just above the end, or just below it near the top.
        height = (curve[last] - y_min) / (y_max - y_min)
        centre = height - LIMIT_LABEL_GAP if height > 0.85 else height + LIMIT_LABEL_GAP
        ends.append((name, float(x[last]), centre))
    # The least distance of two labels' centres, in axes heights: a 7-point label with
    # its box is about 10 points tall, whatever the panel's size.
    height_pt = ax.get_position().height * ax.figure.get_figheight() * 72.0
    spacing = max(LIMIT_LABEL_HEIGHT, LIMIT_LABEL_POINTS / max(height_pt, 1.0))
    for name, x_end, centre in _spread_labels(ends, x[-1] - x[0], spacing):
        ax.annotate(
            LIMIT_LABELS[name],
            (x_end - 0.01 * (x[-1] - x[0]), centre),
            xycoords=("data", "axes fraction"),
            ha="right",
            va="center",
            fontsize=7,
            bbox={
                "boxstyle": "round,pad=0.1",
                "facecolor": "white",
                "edgecolor": "none",
                "alpha": 0.7,
            },
            annotation_clip=True,
        )


LIMIT_LABEL_GAP = 0.04
"""Distance of a limit curve's label from the curve's end, in axes heights."""

LIMIT_LABEL_HEIGHT = 0.075
"""Least distance between the centres of two limit labels at nearby ends (axes heights)."""

LIMIT_LABEL_POINTS = 11.0
"""The same in points: a 7-point label with its box and a little air (small panels)."""


def _spread_labels(
    ends: list[tuple[str, float, float]], width: float, spacing: float = LIMIT_LABEL_HEIGHT
) -> list[tuple[str, float, float]]:
    """Labels ``(name, x_end, centre)`` moved apart vertically where two curves end close
    together (within a fifth of the axis width), so that no label covers another: each
    is pushed up from the one below it, and the stack down again if it leaves the axes."""
    ordered = sorted(ends, key=lambda end: end[2])
    placed: list[list[Any]] = []
    for name, x_end, centre in ordered:
        for other in placed:
            if abs(other[1] - x_end) < 0.2 * width:
                centre = max(centre, other[2] + spacing)
        placed.append([name, x_end, centre])
    top = 1.0 - spacing / 2
    for index in range(len(placed) - 1, -1, -1):
        if placed[index][2] > top:
            placed[index][2] = top
            top -= spacing
    return [(name, x_end, centre) for name, x_end, centre in placed]


def plane_map(
    ds,
    plane: str | Sequence[str] = ("omega", "beta"),
    variable: str = "Xp",
    *,
    at: dict[str, float] | None = None,
    use_steady: bool = False,
    mark_unsteady: bool = True,
    levels: int | Sequence[float] = 12,
    ax=None,
) -> Figure:
    """Filled contours of ``variable`` on ``plane`` with the limit curves (Figs. 9, 11)."""
    plane = parse_plane(plane)
    sliced, fixed = select_plane(ds, plane, at)
    name = variable
    if use_steady:
        name = f"{variable}_steady"
        if name not in sliced:
            raise ValueError(f"the sweep has no {name}; run it with steady values (--steady)")
    own = ax is None
    fig = Figure(figsize=(4.6, 3.6), layout="constrained") if own else ax.figure
    ax = fig.add_subplot() if own else ax
    x = sliced[plane[0]].values
    y = sliced[plane[1]].values
    z = np.asarray(sliced[name].values, dtype=float)
    fixed_text = ", ".join(_equals(d, v) for d, v in fixed.items())
    if np.any(np.isfinite(z)):
        filled = ax.contourf(x, y, np.ma.masked_invalid(z), levels=levels, cmap="viridis")
        fig.colorbar(filled, ax=ax, label=VARIABLE_LABELS.get(name, name))
    else:
        # Lift-off or solver failure at every point: say so on the panel and to the caller
        # (``fig.empty_panels``), so an empty panel is never mistaken for a drawn one.
        ax.text(0.5, 0.5, "no finite values\n(lift-off or failure everywhere)",
                transform=ax.transAxes, ha="center", va="center", fontsize=8)  # fmt: skip
        where = ", ".join(f"{d} = {v:g}" for d, v in fixed.items())
        empty = getattr(fig, "empty_panels", [])
        empty.append(f"{name} on the ({plane[0]}, {plane[1]}) plane at {where}")
        fig.empty_panels = empty  # type: ignore[attr-defined]
    if mark_unsteady and "steady" in sliced:
        unsteady = (~sliced["steady"].values.astype(bool)) & np.isfinite(sliced[variable].values)
        if use_steady:
            # Mark where the measured period (k) differs from the steady value.
            unsteady = unsteady & ~np.isclose(
                sliced[variable].values, sliced[name].values, rtol=0, atol=1e-6
            )
        if np.any(unsteady):
            ax.contourf(
                x, y, unsteady.astype(float), levels=[0.5, 1.5], colors="none", hatches=["////"]
            )
    lift = sliced["regime"].values == REGIME_CODES[Regime.LIFT_OFF]
    if np.any(lift):
        ax.contour(x, y, lift.astype(float), levels=[0.5], colors="0.4", linewidths=0.6)
    _overlay_limits(ax, ds, plane, fixed)
    ax.set_xlabel(AXIS_LABELS[plane[0]])
    ax.set_ylabel(AXIS_LABELS[plane[1]])
    ax.set_xlim(x.min(), x.max())
    ax.set_ylim(y.min(), y.max())
    ax.set_title(f"{VARIABLE_LABELS.get(name, name)}; {fixed_text}", fontsize=9)
    caption = (
        f"{VARIABLE_LABELS.get(name, name)} on the {_plane_text(plane)} plane at "
        f"{_describe_fixed(ds, fixed)}; {_describe_run(ds)}. Dashed, dash-dotted, dotted: "
        f"the limit curves {_limit_names(plane)} (the paper's Eqs. 11, 12); "
        + (
            "past the lift-off curve the box hops (lift-off allowed, restitution "
            f"$e = {float(ds.attrs.get('restitution', 0.0)):g}$)"
            if ds.attrs.get("allow_lift_off")
            else r"blank: lift-off ($\min N < 0$)"
        )
        + ("; hatched: the measured period is not yet steady" if mark_unsteady else "")
        + "."
    )
    if own:
        attach_caption(fig, caption)
    return fig


def _equals(name: str, value: float) -> str:
    return f"${SYMBOLS.get(name, name)} = {value:g}$"


def _plane_text(plane: tuple[str, str]) -> str:
    return f"$({SYMBOLS[plane[0]]}, {SYMBOLS[plane[1]]})$"


def _limit_names(plane: tuple[str, str]) -> str:
    if plane[1] == "beta":
        return r"$\beta_1, \beta_2, \beta_{max}$"
    return r"$\Omega_1, \Omega_2, \Omega_{max}$"


def _describe_fixed(ds, fixed: dict[str, float]) -> str:
    parts = [_equals(d, v) for d, v in fixed.items()]
    for attr in ("delta", "alpha0"):
        if attr in ds.attrs and attr not in fixed:
            parts.append(_equals(attr, float(ds.attrs[attr])))
    return ", ".join(parts)


def _describe_run(ds) -> str:
    """The run as the report states it: friction, solver, measured period, start."""
    from capsule.figures import number_label

    a = ds.attrs
    text = f"{str(a.get('friction', '?')).capitalize()} friction"
    if a.get("solver") == "smoothed":
        eta = number_label(float(a.get("eta", np.nan))).strip("$")
        text += rf", smoothed with $\eta = {eta}$ (the paper's method)"
    elif a.get("solver") == "exact":
        text += ", exact stick-slip solver"
    else:
        text += f", {a.get('solver', '?')} solver"
    x0, v0 = float(a.get("x0", 0.0)), float(a.get("v0", 0.0))
    start = "$X(0) = V(0) = 0$" if x0 == v0 == 0 else f"$X(0) = {x0:g}$, $V(0) = {v0:g}$"
    return f"{text}, $k = {a.get('k', '?')}$, {start}"


def map_figure(
    ds,
    *,
    at: dict[str, float] | None = None,
    use_steady: bool = False,
    mark_unsteady: bool = True,
    planes: Sequence[tuple[str, str]] = tuple(PLANES),
    levels: int = 12,
) -> Figure:
    """Figs. 9 / 11: rows the planes, columns ``Xp`` and ``Vp``, with limit curves."""
    fig = Figure(figsize=(9.0, 3.2 * len(planes)), layout="constrained")
    axes = fig.subplots(len(planes), 2, squeeze=False)
    fixed_all = {}
    for row, plane in enumerate(planes):
        for col, variable in enumerate(("Xp", "Vp")):
            plane_map(
                ds,
                plane,
                variable,
                at=at,
                use_steady=use_steady,
                mark_unsteady=mark_unsteady,
                levels=levels,
                ax=axes[row, col],
            )
        fixed_all.update(select_plane(ds, parse_plane(plane), at)[1])
    figure_number = 11 if ds.attrs.get("friction") == "stribeck" else 9
    limits = ", ".join(dict.fromkeys(_limit_names(parse_plane(p)) for p in planes))
    caption = (
        f"The paper's Fig. {figure_number} regenerated: $X_p$ (left) and $V_p$ (right) on the "
        + ("planes " if len(planes) > 1 else "plane ")
        + ", ".join(_plane_text(parse_plane(p)) for p in planes)
        + f", the others fixed at {_describe_fixed(ds, fixed_all)}; {_describe_run(ds)}"
        + ("; steady values" if use_steady else "")
        + f". Dashed: the limit curves {limits} (the paper's Eqs. 11, 12); blank: lift-off"
        + ("; hatched: the measured period is not yet steady" if mark_unsteady else "")
        + "."
    )
    attach_caption(fig, caption)
    return fig


def working_region(ds, *, no_backward: bool = True) -> np.ndarray:
    """Mask of ``Omega1 < Omega < min(Omega2, Omegamax)`` (or ``< Omegamax``) on the grid of ``ds``."""
    mu = ds["mu"].values[:, None, None]
    beta = ds["beta"].values[None, :, None]
    omega = ds["omega"].values[None, None, :]
    lim = limit_values(mu, beta, omega)
    upper = lim["omega_max"]
    if no_backward:
        upper = np.fmin(upper, np.where(np.isnan(lim["omega2"]), np.inf, lim["omega2"]))
    lower = np.where(np.isnan(lim["omega1"]), 0.0, lim["omega1"])
    mask = (omega > lower) & (omega < upper)
    shape = tuple(ds.sizes[d] for d in ("mu", "beta", "omega"))
    return np.broadcast_to(mask, shape)


def stribeck_gain(
    coulomb, stribeck, *, variable: str = "Xp", no_backward: bool = True
) -> dict[str, Any]:
    """Ratio Stribeck / Coulomb of ``variable`` over the working region of the full grid.

    Both Datasets must be on the same ``(mu, beta, omega)`` grid (a ``delta`` axis of the
    Stribeck sweep must already be selected). Points where either value is NaN or the
    Coulomb value is not positive are left out. Returns the number of points and the
    median, mean, quartiles of the ratio, and the ratio of the maxima.
    """
    a = np.asarray(coulomb[variable].transpose("mu", "beta", "omega").values, dtype=float)
    b = np.asarray(stribeck[variable].transpose("mu", "beta", "omega").values, dtype=float)
    if a.shape != b.shape:
        raise ValueError("the two sweeps are not on the same grid")
    mask = (
        working_region(coulomb, no_backward=no_backward) & np.isfinite(a) & np.isfinite(b) & (a > 0)
    )
    ratio = b[mask] / a[mask]
    if ratio.size == 0:
        return {"points": 0}
    return {
        "variable": variable,
        "region": "Omega1 < Omega < min(Omega2, Omegamax)"
        if no_backward
        else "Omega1 < Omega < Omegamax",
        "points": int(ratio.size),
        "median_ratio": float(np.median(ratio)),
        "mean_ratio": float(np.mean(ratio)),
        "q25_ratio": float(np.quantile(ratio, 0.25)),
        "q75_ratio": float(np.quantile(ratio, 0.75)),
        "max_ratio": float(np.max(b[mask]) / np.max(a[mask])),
    }


def stribeck_gain_by_plane(
    coulomb, stribeck, *, at: dict[str, float] | None = None, variable: str = "Xp"
) -> dict[str, dict[str, Any]]:
    """Per plane of the maps (others at ``at``, default the basic dataset): the number of
    working-region points (``Omega1 < Omega < min(Omega2, Omegamax)``), the median ratio
    Stribeck / Coulomb there, the ratio of the maxima there, and the ratio of the maxima
    over the whole plane (lift-off excluded) -- the colour-scale tops of Figs. 9 and 11."""
    region = working_region(coulomb)
    at = {**BASIC_POINT, **(at or {})}
    out: dict[str, dict[str, Any]] = {}
    for plane, fixed_dim in PLANES.items():
        index = int(np.argmin(np.abs(coulomb[fixed_dim].values - at[fixed_dim])))
        a = np.asarray(coulomb[variable].transpose("mu", "beta", "omega").values, dtype=float)
        b = np.asarray(stribeck[variable].transpose("mu", "beta", "omega").values, dtype=float)
        axis = ("mu", "beta", "omega").index(fixed_dim)
        a, b, m = (np.take(arr, index, axis=axis) for arr in (a, b, region))
        m = m & np.isfinite(a) & np.isfinite(b) & (a > 0)
        key = ",".join(plane)
        if not m.any():
            out[key] = {"points": 0}
            continue
        out[key] = {
            "fixed": {fixed_dim: float(coulomb[fixed_dim].values[index])},
            "points": int(m.sum()),
            "median_ratio": float(np.median(b[m] / a[m])),
            "max_ratio_in_region": float(b[m].max() / a[m].max()),
            "max_ratio_whole_plane": float(np.nanmax(b) / np.nanmax(a)),
        }
    return out


def table1_omegas(mu: float = 0.4, beta: float = 0.3) -> np.ndarray:
    """The speeds of Table 1: 1.3, Omega2, 1.7, Omegamax (the paper's 1.59 and 1.94 unrounded)."""
    lim = limit_values(mu, beta, 1.0)
    return np.array([1.3, float(lim["omega2"]), 1.7, float(lim["omega_max"])])


def fig_13_data(
    deltas: Sequence[float] = (0.0, 1.0, 2.0, 3.0),
    omegas: Sequence[float] | np.ndarray | None = None,
    *,
    mu: float = 0.4,
    beta: float = 0.3,
    solver: str = "exact",
    eta: float = 1e4,
    k: int = 5,
) -> dict[str, np.ndarray]:
    """``Xp``, ``Vp`` (shape ``(len(deltas), len(omegas))``) for Fig. 13 by the kernels.

    ``delta = 0`` is Coulomb friction, ``delta > 0`` Stribeck (Eq. 15). Default speeds:
    from ``Omega1`` to ``Omegamax`` (the working region).
    """
    from capsule.kernels import KernelOptions, compute_points

    if omegas is None:
        lim = limit_values(mu, beta, 1.0)
        omegas = np.linspace(float(lim["omega1"]) + 1e-3, float(lim["omega_max"]), 120)
    omegas = np.asarray(omegas, dtype=float)
    xp = np.empty((len(deltas), omegas.size))
    vp = np.empty_like(xp)
    for i, delta in enumerate(deltas):
        options = KernelOptions(
            friction="coulomb" if delta == 0 else "stribeck", solver=solver, eta=eta, k=k
        )
        result = compute_points(mu, beta, omegas, options, delta=delta)
        xp[i], vp[i] = result["Xp"], result["Vp"]
    return {"deltas": np.asarray(deltas, dtype=float), "omegas": omegas, "Xp": xp, "Vp": vp}


def fig_13(
    deltas: Sequence[float] = (0.0, 1.0, 2.0, 3.0),
    *,
    mu: float = 0.4,
    beta: float = 0.3,
    solver: str = "exact",
    eta: float = 1e4,
    k: int = 5,
    marks: Sequence[float] | None = None,
) -> Figure:
    """Fig. 13: ``Xp`` and ``Vp`` against ``Omega`` for Coulomb (delta = 0) and Stribeck."""
    data = fig_13_data(deltas, mu=mu, beta=beta, solver=solver, eta=eta, k=k)
    marks = table1_omegas(mu, beta) if marks is None else marks
    marked = fig_13_data(deltas, np.asarray(marks), mu=mu, beta=beta, solver=solver, eta=eta, k=k)
    fig = Figure(figsize=(9.0, 3.4), layout="constrained")
    axes = fig.subplots(1, 2)
    styles = ("-", "--", "-.", ":")
    for col, variable in enumerate(("Xp", "Vp")):
        ax = axes[col]
        for i, delta in enumerate(data["deltas"]):
            label = "Coulomb (δ = 0)" if delta == 0 else f"Stribeck δ = {delta:g}"
            (line,) = ax.plot(data["omegas"], data[variable][i], styles[i % 4], label=label)
            ax.plot(marked["omegas"], marked[variable][i], "o", ms=3.5, color=line.get_color())
        lim = limit_values(mu, beta, 1.0)
        for name in ("omega1", "omega2", "omega_max"):
            value = float(lim[name])
            if np.isfinite(value):
                ax.axvline(value, color="0.6", lw=0.7, ls=LIMIT_STYLES[name])
                ax.annotate(LIMIT_LABELS[name], (value, 0), xytext=(2, 2),
                            textcoords="offset points", fontsize=7)  # fmt: skip
        ax.set_xlabel(r"$\Omega$")
        ax.set_ylabel(VARIABLE_LABELS[variable])
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    from capsule.figures import number_label

    method = (
        rf"smoothed with $\eta = {number_label(eta).strip('$')}$ (the paper's method)"
        if solver == "smoothed"
        else f"{solver} stick-slip solver"
        if solver == "exact"
        else f"{solver} solver"
    )
    caption = (
        r"The paper's Fig. 13 regenerated: (a) $X_p$ and (b) $V_p$ against $\Omega$ for "
        rf"$\delta$ = {', '.join(f'{d:g}' for d in deltas)} ($\delta = 0$: Coulomb), "
        f"{_equals('mu', mu)}, {_equals('beta', beta)}, {method}, $k = {k}$, "
        "$X(0) = V(0) = 0$; dots at the speeds of the paper's Table 1; vertical lines "
        r"$\Omega_1, \Omega_2, \Omega_{max}$."
    )
    attach_caption(fig, caption)
    return fig


def fig_13_relative_differences(
    deltas: Sequence[float] = (1.0, 2.0, 3.0),
    omegas: Sequence[float] | None = None,
    **kwargs: Any,
) -> dict[str, Any]:
    """Relative differences ``(Xp(delta) - Xp(0)) / Xp(0)`` (same for ``Vp``) at ``omegas``
    (default: the speeds of Table 1)."""
    if omegas is None:
        omegas = table1_omegas(kwargs.get("mu", 0.4), kwargs.get("beta", 0.3))
    data = fig_13_data((0.0, *deltas), np.asarray(omegas, dtype=float), **kwargs)
    base_x, base_v = data["Xp"][0], data["Vp"][0]
    return {
        "omegas": data["omegas"].tolist(),
        "Xp_coulomb": base_x.tolist(),
        "relative_Xp": {
            f"{d:g}": ((data["Xp"][i + 1] - base_x) / base_x).tolist() for i, d in enumerate(deltas)
        },
        "relative_Vp": {
            f"{d:g}": ((data["Vp"][i + 1] - base_v) / base_v).tolist() for i, d in enumerate(deltas)
        },
    }


__all__ = [
    "PLANES",
    "fig_13",
    "fig_13_data",
    "fig_13_relative_differences",
    "limit_values",
    "map_figure",
    "parse_plane",
    "plane_map",
    "read_sweep",
    "select_plane",
    "stribeck_gain",
    "stribeck_gain_by_plane",
    "table1_omegas",
    "working_region",
]
