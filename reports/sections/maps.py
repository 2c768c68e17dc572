"""Section: parameter maps (paper, Figs. 9, 11, 13 and Table 2) and the full cube.

Sweeps come from ``capsule.sweep`` (compiled kernels), plots from ``capsule.maps``.

* Figs. 9 and 11 by the paper's method: smoothed friction, eta = 1e4, k = 5, on the
  three planes through the basic dataset (Table 2 steps). ``--quick`` draws them from a
  coarse exact cube instead (the captions say which).
* The full Table 2 cube (99 x 30 x 41 points), exact Coulomb and exact Stribeck
  (delta = 2), with the periodic steady state at every point: saved as NetCDF beside
  the report, summarised by regime, sliced at several mu, and used to check the
  paper's "higher by about 25%" for Stribeck friction.
* Fig. 13: Xp, Vp against Omega for delta = 0, 1, 2, 3.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from capsule.results import REGIME_CODES, Regime
from reports import markup
from reports.sections import MAP_KERNELS_JOB, BuildContext, Section, load_map_kernels

KEY = "maps"
TITLE = "Parameter maps"

QUICK_GRID = {"mu": "0.1:1:0.1", "beta": "0.1:1.5:0.1", "omega": "0.5:2.5:0.1"}
PLANE_GRIDS = {  # the paper's Table 2 steps on the planes through the basic dataset
    ("omega", "beta"): {"mu": "0.4", "beta": "0.05:1.5:0.05", "omega": "0.5:2.5:0.05"},
    ("mu", "omega"): {"mu": "0.02:1:0.01", "beta": "0.3", "omega": "0.5:2.5:0.05"},
    ("mu", "beta"): {"mu": "0.02:1:0.01", "beta": "0.05:1.5:0.05", "omega": "1.7"},
}
SLICE_MUS = (0.1, 0.2, 0.4, 0.6, 0.8)


def _one_thread() -> None:
    """The worker keeps to one core: the report's main process uses the other."""
    import numba

    numba.set_num_threads(1)


def compute_sweep(
    files_dir: str,
    axes: dict[str, str],
    name: str,
    options: dict[str, Any],
    kept: str | None = None,
) -> str:
    """Run one sweep and write ``<files_dir>/<name>.nc``; returns the path (worker side).

    ``kept``: a folder (the report cache's, ``reports.cache``) where the sweep keeps its
    chunks from one build to the next: the sweep engine's own resume, whose chunks carry
    the code's stamp, so a later build of the same code only assembles them (a chunk of
    other code is computed again). Without it, or while another build holds that sweep,
    it is computed in the build's folder alone.
    """
    import hashlib
    import shutil

    from capsule.kernels import KernelOptions
    from capsule.model import ParameterError
    from capsule.sweep import SweepSpec, run_sweep

    _one_thread()
    options = dict(options)
    law_values = {"delta": options.pop("delta")} if "delta" in options else {}
    spec = SweepSpec(axes=dict(axes), options=KernelOptions(**options), law_values=law_values)
    out = Path(files_dir) / f"{name}.nc"
    if kept is not None:
        grid = hashlib.sha256(
            repr((sorted(axes.items()), sorted(options.items()), law_values)).encode()
        )
        stored = Path(kept) / f"{name}-{grid.hexdigest()[:16]}.nc"
        try:
            stored.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
            run_sweep(spec, stored, progress=False, keep_parts=True)
        except (ParameterError, OSError):  # held by another build, or not writable
            pass
        else:
            shutil.copyfile(stored, out)
            return str(out)
    run_sweep(spec, out, progress=False)
    return str(out)


def compute_fig13(solver: str) -> tuple[Figure, dict[str, Any]]:
    """Fig. 13 and its relative differences at the Table 1 speeds (worker side)."""
    import capsule.maps as maps

    _one_thread()
    return maps.fig_13(solver=solver, k=2), maps.fig_13_relative_differences(solver=solver, k=2)


def sweep_plan(quick: bool) -> dict[str, tuple[dict[str, str], dict[str, Any]]]:
    """Every sweep of the section: name -> (axes, kernel options)."""
    from capsule.sweep import TABLE2_GRID

    cube = QUICK_GRID if quick else dict(TABLE2_GRID)
    plan = {
        "cube_coulomb_exact": (cube, {"solver": "exact", "k": 5, "steady_values": True}),
        "cube_stribeck2_exact": (
            cube,
            {
                "friction": "stribeck",
                "delta": 2.0,
                "solver": "exact",
                "k": 5,
                "steady_values": True,
            },
        ),
    }
    if not quick:
        for plane, axes in PLANE_GRIDS.items():
            tag = "_".join(plane)
            plan[f"plane_{tag}_coulomb_smoothed"] = (
                axes,
                {"solver": "smoothed", "eta": 1e4, "k": 5},
            )
            plan[f"plane_{tag}_stribeck2_smoothed"] = (
                axes,
                {"friction": "stribeck", "delta": 2.0, "solver": "smoothed", "eta": 1e4, "k": 5},
            )
    return plan


def prefetch(ctx: BuildContext) -> None:
    """Start the sweeps and Fig. 13 in the background worker (second core)."""
    # First in the lane: the kernels every sweep (and the tables' smoothed measures) use.
    # (Not reusable: the job is the loading of the kernels into the lane's worker; the
    # sweeps and the figures write files into the build's folder.)
    ctx.submit(MAP_KERNELS_JOB, load_map_kernels, lane="maps", reusable=False)
    cache = ctx.cache
    kept = str(cache.folder / "sweeps") if cache is not None and cache.read else None
    for name, (axes, options) in sweep_plan(ctx.quick).items():
        # The full build's exact Stribeck cube is its longest sweep, and no figure of this
        # lane needs it: a worker of its own, so that the lane is not the build's last chain.
        lane = "maps:stribeck" if name == "cube_stribeck2_exact" and not ctx.quick else "maps"
        ctx.submit(
            f"maps:{name}",
            compute_sweep,
            str(ctx.files_dir),
            axes,
            name,
            options,
            kept,
            lane=lane,
            reusable=False,
        )
    ctx.submit("maps:fig13", compute_fig13, "exact" if ctx.quick else "smoothed", lane="maps")
    ctx.submit(
        "maps:figures", draw_map_figures, str(ctx.files_dir), ctx.quick, lane="maps", reusable=False
    )


def _sweep(ctx: BuildContext, sweep: Any, name: str) -> Any:
    axes, options = sweep_plan(ctx.quick)[name]
    path = ctx.result(f"maps:{name}", compute_sweep, str(ctx.files_dir), axes, name, options)
    ctx.shared.setdefault("netcdf", []).append(Path(path).name)
    return sweep.open_sweep(path)


def _paper_map_figure(
    maps: Any,
    planes: dict[tuple[str, str], Any],
    levels: dict[tuple[tuple[str, str], str], Any],
) -> Figure:
    """Figs. 9/11 from one dataset per plane: rows the planes, columns Xp and Vp."""
    fig = Figure(figsize=(9.0, 9.6), layout="constrained")
    axes = fig.subplots(3, 2, squeeze=False)
    for row, (plane, dataset) in enumerate(planes.items()):
        for col, variable in enumerate(("Xp", "Vp")):
            maps.plane_map(
                dataset, plane, variable, levels=levels[(plane, variable)], ax=axes[row, col]
            )
    return fig


def _shared_levels(
    maps: Any, laws: Sequence[dict[tuple[str, str], Any]], count: int = 12
) -> dict[tuple[tuple[str, str], str], Any]:
    """Contour levels per plane and variable, common to every friction law's map.

    A reader compares the Coulomb and the Stribeck map of one plane by their colours, so
    both use one scale, in round steps, covering the least to the largest value either law
    reaches there.
    """
    levels: dict[tuple[tuple[str, str], str], Any] = {}
    for plane in PLANE_GRIDS:
        for variable in ("Xp", "Vp"):
            finite = []
            for planes in laws:
                sliced, _ = maps.select_plane(planes[plane], maps.parse_plane(plane), None)
                values = np.asarray(sliced[variable].values, dtype=float)
                finite.append(values[np.isfinite(values)])
            values = np.concatenate(finite)
            low, high = (min(0.0, values.min()), values.max()) if values.size else (0.0, 0.0)
            levels[(plane, variable)] = (
                MaxNLocator(count).tick_values(low, high) if high > low else count
            )
    return levels


def _caption_run(ds: Any) -> str:
    a = ds.attrs
    text = f"{str(a.get('friction')).capitalize()} friction"
    if a.get("friction") == "stribeck":
        text += f" with $delta = {float(a.get('delta', 0)):g}$"
    if a.get("solver") == "smoothed":
        eta = float(a.get("eta"))
        exponent = round(np.log10(eta))
        shown = f"10^({exponent})" if np.isclose(eta, 10.0**exponent) else f"{eta:g}"
        text += f", smoothed with $eta = {shown}$ (the paper's method)"
    else:
        text += ", exact stick-slip solver"
    return text + f", $k = {a.get('k')}$, $X(0) = V(0) = 0$"


def _table2(grid: dict[str, str], quick_grid: dict[str, str] | None) -> str:
    """The paper's Table 2 (ranges and steps) with the number of grid values."""
    names = {"mu": "$mu$", "beta": "$beta$", "omega": "$Omega$"}
    rows = []
    for name in ("mu", "beta", "omega"):
        start, stop, step = (float(v) for v in grid[name].split(":"))
        count = round((stop - start) / step) + 1
        row = [names[name], f"{start:g}", f"{stop:g}", f"{step:g}", str(count)]
        if quick_grid is not None:
            row.append(markup.text(quick_grid[name]))
        rows.append(row)
    header = ["parameter", "from", "to", "step", "values"]
    if quick_grid is not None:
        header.append("this quick build")
    return markup.table(
        header,
        rows,
        caption="The paper's Table 2: ranges and steps of the maps (all three planes and, "
        "here, the whole cube).",
        label="tab-table2",
    )


def _regime_summary(ds: Any) -> dict[str, Any]:
    regime = ds["regime"].values
    counts = {r.value: int(np.sum(regime == code)) for r, code in REGIME_CODES.items()}
    counts["failed"] = int(np.sum(regime < 0))
    moving = np.isfinite(ds["Xp"].values)
    steady = ds["steady"].values.astype(bool) & moving
    summary = {
        "points": int(regime.size),
        "regimes": counts,
        "unsteady_at_k": int(np.sum(moving & ~steady)),
    }
    vp = np.where(moving, ds["Vp"].values, -np.inf)
    best = np.unravel_index(int(np.argmax(vp)), vp.shape)
    summary["best_Vp"] = {
        "Vp": float(vp[best]),
        **{dim: float(ds[dim].values[i]) for dim, i in zip(ds["Vp"].dims, best, strict=True)},
    }
    if "Xp_steady" in ds:
        gap = np.abs(ds["Xp"].values - ds["Xp_steady"].values)
        summary["max_gap_k_vs_steady"] = float(np.nanmax(gap)) if np.any(moving) else None
    return summary


def _regime_agreement(coulomb: Any, stribeck: Any) -> str:
    """Whether the two laws give each cube point the same regime, and why they may."""
    same = coulomb["regime"].values == stribeck["regime"].values
    differ = int(same.size - np.count_nonzero(same))
    if differ == 0:
        lead = (
            f"The regime counts of the two laws coincide because the regimes do, point for "
            f"point (all {same.size} points):"
        )
    else:
        lead = f"The regimes differ at {differ} of {same.size} points; elsewhere they agree:"
    return markup.paragraph(
        lead,
        "every slip starts from $V = 0$, when $|F_X| > mu N$ with the friction coefficient",
        "at $V = 0$, where Stribeck's $mu slash (1 + delta |V|)$ equals Coulomb's $mu$; and",
        "lift-off, $N < 0$, involves no friction. The decay $delta$ changes how far the box",
        "slides once it slips, hence $X_p$, $V_p$ and the periods it needs to settle (the",
        'column "not steady"); on this grid it never changes whether the box slips forward',
        "or back.",
    )


def _summary_table(summaries: dict[str, dict[str, Any]]) -> str:
    names = [r.value for r in REGIME_CODES] + ["failed"]
    rows = []
    for label, s in summaries.items():
        best = s["best_Vp"]
        rows.append(
            [markup.caption_symbols(label), str(s["points"])]
            + [str(s["regimes"].get(n, 0)) for n in names]
            + [
                str(s["unsteady_at_k"]),
                f"{markup.number(best['Vp'], 3)} ({best['mu']:g}, {best['beta']:g}, "
                f"{best['omega']:g})",
            ]
        )
    header = [
        "cube",
        "points",
        *[markup.text({"lift_off": "lift-off"}.get(n, n.replace("_", " "))) for n in names],
        "not steady at $k = 5$",
        "largest $V_p$ ($mu$, $beta$, $Omega$)",
    ]
    return markup.table(
        header,
        rows,
        caption="The cube by regime (number of points), exact solver, $k = 5$.",
        label="tab-cube-regimes",
    )


def _gain_table(maps: Any, coulomb: Any, stribeck: Any, grid: str) -> tuple[str, dict[str, Any]]:
    """Stribeck's gain over Coulomb in the working region, per point and of the maxima.

    ``V_p = X_p / tau_p`` with the period ``tau_p = 2 pi / Omega`` of both laws, so the
    pointwise gains in ``V_p`` equal those in ``X_p``: the table gives them once, and
    for ``V_p`` only the gain of its maximum, reached at another speed than that of
    ``X_p``. Both are kept in ``gains`` (report.json).
    """
    gains = {}
    for variable in ("Xp", "Vp"):
        for no_backward in (True, False):
            g = maps.stribeck_gain(coulomb, stribeck, variable=variable, no_backward=no_backward)
            gains[f"{variable}, {'no backward' if no_backward else 'up to Omegamax'}"] = g
    pct = lambda g, key: markup.number(100 * (g[key] - 1), 1) if g.get("points") else "–"  # noqa: E731
    rows = []
    for no_backward in (True, False):
        suffix = "no backward" if no_backward else "up to Omegamax"
        xp, vp = gains[f"Xp, {suffix}"], gains[f"Vp, {suffix}"]
        quartiles = f"{pct(xp, 'q25_ratio')} to {pct(xp, 'q75_ratio')}" if xp.get("points") else "–"
        rows.append(
            [
                '$Omega_1 < Omega < min(Omega_2, Omega_"max")$'
                if no_backward
                else '$Omega_1 < Omega < Omega_"max"$',
                str(xp.get("points", 0)),
                pct(xp, "median_ratio"),
                quartiles,
                pct(xp, "max_ratio"),
                pct(vp, "max_ratio"),
            ]
        )
    table = markup.table(
        [
            "region",
            "points",
            "median gain [%]",
            "quartiles [%]",
            "gain of the largest $X_p$ [%]",
            "gain of the largest $V_p$ [%]",
        ],
        rows,
        caption="Stribeck ($delta = 2$) against Coulomb over the working region of the "
        f"{grid} (exact solver, $k = 5$), pointwise (median, quartiles) and of the largest "
        "values. Pointwise the gains in $V_p = X_p slash tau_p$ are those in $X_p$: both laws "
        'share the period $tau_p = 2 pi slash Omega$. The paper says "higher by about 25%".',
        label="tab-stribeck-gain",
    )
    return table, gains


def _plane_gain_table(planes_gain: dict[str, dict[str, Any]], grid: str) -> str:
    """Table 8 per map plane; as there, ``V_p`` only where it differs from ``X_p``: the
    gain of the plane's largest value."""
    names = {
        "omega,beta": "$(Omega, beta)$",
        "mu,omega": "$(mu, Omega)$",
        "mu,beta": "$(mu, beta)$",
    }
    pct = lambda ratio: markup.number(100 * (ratio - 1), 1)  # noqa: E731
    rows = []
    for plane, g in planes_gain["Xp"].items():
        vp = planes_gain.get("Vp", {}).get(plane, {})
        if not g.get("points"):
            rows.append([names.get(plane, plane), "", "0", "–", "–", "–", "–"])
            continue
        fixed = ", ".join(f"{k} = {v:g}" for k, v in g["fixed"].items())
        rows.append(
            [
                names.get(plane, plane),
                markup.symbols(fixed),
                str(g["points"]),
                pct(g["median_ratio"]),
                pct(g["max_ratio_in_region"]),
                pct(g["max_ratio_whole_plane"]),
                pct(vp["max_ratio_whole_plane"]) if vp.get("points") else "–",
            ]
        )
    return markup.table(
        [
            "plane",
            "at",
            "points",
            "median gain [%]",
            "gain of the largest $X_p$ [%]",
            "plane: largest $X_p$ [%]",
            "plane: largest $V_p$ [%]",
        ],
        rows,
        caption="The same per map plane (others at the basic dataset), in the working region "
        '$Omega_1 < Omega < min(Omega_2, Omega_"max")$; the last two columns compare the '
        "largest values over the whole plane, the tops of the colour scales of the paper's "
        f"Figs. 9 and 11 ({grid}).",
        label="tab-stribeck-gain-planes",
    )


def draw_map_figures(files_dir: str, quick: bool) -> dict[str, Any]:
    """Figs. 9 and 11 and the cube's two figures, written to ``<files_dir>/figures/``
    (worker side, after the sweeps of the same lane); returns what the text needs.

    The figures are drawn where their data was computed, so that the main process builds
    the other sections meanwhile; ``reports.sections.save_figure`` writes them as the main
    process would.
    """
    import capsule.maps as maps
    from capsule.sweep import open_sweep
    from reports.sections import figure_path, save_figure

    folder = Path(files_dir)

    def load(name: str) -> Any:
        return open_sweep(folder / f"{name}.nc")

    coulomb = load("cube_coulomb_exact")
    if quick:
        planes_c = dict.fromkeys(PLANE_GRIDS, coulomb)
        planes_s = dict.fromkeys(PLANE_GRIDS, load("cube_stribeck2_exact"))
    else:
        tags = {plane: "_".join(plane) for plane in PLANE_GRIDS}
        planes_c = {p: load(f"plane_{tag}_coulomb_smoothed") for p, tag in tags.items()}
        planes_s = {p: load(f"plane_{tag}_stribeck2_smoothed") for p, tag in tags.items()}
    levels = _shared_levels(maps, (planes_c, planes_s))
    for number, planes in ((9, planes_c), (11, planes_s)):
        fig = _paper_map_figure(maps, planes, levels)
        save_figure(fig, folder / figure_path(f"paper-fig{number:02d}"), quick=quick)

    slice_mus = [m for m in SLICE_MUS if np.any(np.isclose(coulomb["mu"].values, m))]
    fig = Figure(figsize=(9.0, 2.6 * ((len(slice_mus) + 1) // 2)), layout="constrained")
    axes = fig.subplots((len(slice_mus) + 1) // 2, 2, squeeze=False).ravel()
    # One colour scale for every slice: the panels are read against each other across mu.
    finite = []
    for mu in slice_mus:
        sliced, _ = maps.select_plane(coulomb, ("omega", "beta"), {"mu": mu})
        values = np.asarray(sliced["Vp"].values, dtype=float)
        finite.append(values[np.isfinite(values)])
    values = np.concatenate(finite) if finite else np.empty(0)
    slice_levels = (
        MaxNLocator(12).tick_values(min(0.0, values.min()), values.max())
        if values.size and values.max() > min(0.0, values.min())
        else 12
    )
    for ax, mu in zip(axes, slice_mus, strict=False):
        maps.plane_map(coulomb, ("omega", "beta"), "Vp", at={"mu": mu}, levels=slice_levels, ax=ax)
    for ax in axes[len(slice_mus) :]:
        ax.set_visible(False)
    save_figure(fig, folder / figure_path("cube-slices"), quick=quick)

    fig = Figure(figsize=(9.0, 3.4), layout="constrained")
    axes = fig.subplots(1, 2)
    maps.plane_map(coulomb, ("mu", "omega"), "Xp", at={"beta": 0.3}, ax=axes[0])
    maps.plane_map(coulomb, ("mu", "omega"), "Xp", at={"beta": 0.3}, use_steady=True, ax=axes[1])
    save_figure(fig, folder / figure_path("cube-steady"), quick=quick)
    return {
        "map_colour_scales": {
            f"{','.join(plane)} {variable}": [float(level[0]), float(level[-1])]
            for (plane, variable), level in levels.items()
            if not isinstance(level, int)
        },
        "slice_mus": slice_mus,
    }


def build(ctx: BuildContext) -> Section:
    import capsule.maps as maps
    import capsule.sweep as sweep

    out: list[str] = []
    numbers: dict[str, Any] = {}
    cube_axes = QUICK_GRID if ctx.quick else dict(sweep.TABLE2_GRID)

    # The cubes: exact Coulomb and exact Stribeck (delta = 2), with steady values.
    coulomb = _sweep(ctx, sweep, "cube_coulomb_exact")
    stribeck = _sweep(ctx, sweep, "cube_stribeck2_exact")
    shape = " × ".join(str(coulomb.sizes[d]) for d in ("mu", "beta", "omega"))

    # Figs. 9 and 11.
    if ctx.quick:
        planes_c = dict.fromkeys(PLANE_GRIDS, coulomb)
        planes_s = dict.fromkeys(PLANE_GRIDS, stribeck)
        source = f"the coarse exact cube ({shape} points; quick build)"
    else:
        planes_c, planes_s = {}, {}
        for plane in PLANE_GRIDS:
            tag = "_".join(plane)
            planes_c[plane] = _sweep(ctx, sweep, f"plane_{tag}_coulomb_smoothed")
            planes_s[plane] = _sweep(ctx, sweep, f"plane_{tag}_stribeck2_smoothed")
        source = "the three planes through the basic dataset at the steps of the paper's Table 2"
    out.append(
        markup.paragraph(
            "The paper maps $X_p$ and $V_p$ on three planes through the basic dataset",
            "(the paper's Table 2 ranges and steps: $mu$ 0.02..1 by 0.01, $beta$ 0.05..1.5 by 0.05,",
            "$Omega$ 0.5..2.5 by 0.05), with the limit curves of the paper's Eqs. (11)-(12).",
            "Here they",
            f"are computed on {source} by the compiled kernels of `capsule.sweep`; the",
            "datasets are NetCDF files beside this PDF.",
        )
    )
    out.append(_table2(sweep.TABLE2_GRID, cube_axes if ctx.quick else None))
    ctx.paper_item("Table 2", "tab-table2")
    drawn = ctx.result("maps:figures", draw_map_figures, str(ctx.files_dir), ctx.quick)
    numbers["map_colour_scales"] = drawn["map_colour_scales"]
    other = {9: 11, 11: 9}
    for number, planes in ((9, planes_c), (11, planes_s)):
        first = next(iter(planes.values()))
        caption = (
            f"*Paper Fig. {number}* regenerated: $X_p$ (left) and $V_p$ (right) on the planes "
            "$(Omega, beta)$ at $mu = 0.4$, $(mu, Omega)$ at $beta = 0.3$ and $(mu, beta)$ at "
            f"$Omega = 1.7$; {_caption_run(first)}. Dashed: limit curves "
            '$Omega_1, Omega_2, Omega_"max"$, $beta_1, beta_2, beta_"max"$ '
            "(the paper's Eqs. 11-12); "
            "blank: lift-off; hatched: the measured period is not yet steady. Each panel "
            f"shares its colour scale with the same panel of @fig-paper-fig{other[number]:02d}, "
            "so the two friction laws compare by colour."
        )
        out.append(
            ctx.saved_figure(
                f"paper-fig{number:02d}", caption, paper_item=f"Fig. {number}", width="92%"
            )
        )

    # Fig. 13.
    solver13 = "exact" if ctx.quick else "smoothed"
    fig13, relative = ctx.result("maps:fig13", compute_fig13, solver13)
    numbers["figure13_relative"] = relative
    out.append(
        ctx.figure(
            fig13,
            "paper-fig13",
            "*Paper Fig. 13* regenerated: $X_p$ and $V_p$ against $Omega$ for $delta = 0$ "
            "(Coulomb) and Stribeck $delta = 1, 2, 3$; $mu = 0.4$, $beta = 0.3$, $k = 2$ as in "
            f"the paper's Table 1, {'exact' if ctx.quick else 'smoothed ($eta = 10^4$)'} solver; dots at the "
            "speeds of the paper's Table 1.",
            paper_item="Fig. 13",
            width="92%",
        )
    )
    rel = relative["relative_Xp"]["2"]
    out.append(
        markup.paragraph(
            "At the speeds of the paper's Table 1, $delta = 2$ raises $X_p$ by",
            ", ".join(f"{100 * r:.1f} %" for r in rel),
            f"(for $Omega = {', '.join(f'{w:.4g}' for w in relative['omegas'])}$); the paper",
            'reads "from about 50% for $Omega = 1.3$ to about 20% for $Omega approx 1.94$".',
        )
    )

    # The full cube.
    out.append("== The full cube\n")
    summaries = {"Coulomb": _regime_summary(coulomb), "Stribeck δ = 2": _regime_summary(stribeck)}
    numbers["cube_summary"] = summaries
    out.append(
        markup.paragraph(
            f"Beyond the paper's three planes, the whole cube ({shape} points) is computed, exact",
            "solver, with the periodic steady state at every point.",
        )
    )
    out.append(_summary_table(summaries))
    out.append(_regime_agreement(coulomb, stribeck))
    grid = (
        f"coarse quick-build cube ({shape} points)"
        if ctx.quick
        else (f"full cube of the paper's Table 2 ({shape} points)")
    )
    gain_table, gains = _gain_table(maps, coulomb, stribeck, grid)
    numbers["stribeck_gain"] = gains
    out.append(gain_table)
    planes_gain = {
        v: maps.stribeck_gain_by_plane(coulomb, stribeck, variable=v) for v in ("Xp", "Vp")
    }
    numbers["stribeck_gain_by_plane"] = planes_gain
    out.append(_plane_gain_table(planes_gain, grid))
    main_gain = gains.get("Xp, no backward", {})
    if main_gain.get("points"):
        plane_tops = [
            100 * (g["max_ratio_whole_plane"] - 1)
            for g in numbers.get("stribeck_gain_by_plane", {}).get("Xp", {}).values()
            if g.get("points")
        ]
        tops = (
            f", and {markup.number(min(plane_tops), 0)}-{markup.number(max(plane_tops), 0)} % "
            "for the maxima of the three map planes"
            if plane_tops
            else ""
        )
        out.append(
            markup.paragraph(
                "Pointwise, Stribeck friction raises $X_p$ by a median",
                f"{markup.number(100 * (main_gain['median_ratio'] - 1), 0)} % over the working",
                'region (quartiles in the table). The paper\'s "about 25%" matches the gain of',
                f"the largest values: {markup.number(100 * (main_gain['max_ratio'] - 1), 0)} % for",
                f"$X_p$ over the cube{tops}, which is what comparing the colour scales of",
                "the paper's Figs. 9 and 11 gives.",
            )
        )
    slice_mus = drawn["slice_mus"]
    out.append(
        ctx.saved_figure(
            "cube-slices",
            "Slices of the full cube: $V_p$ on the $(Omega, beta)$ plane at $mu = "
            + ", ".join(f"{m:g}" for m in slice_mus)
            + f"$; {_caption_run(coulomb)}; limit curves dashed, hatched where $k = 5$ is not "
            "steady.",
            width="92%",
        )
    )
    out.append(
        ctx.saved_figure(
            "cube-steady",
            "Transient against steady state on the $(mu, Omega)$ plane at $beta = 0.3$: $X_p$ "
            "of the sixth period ($k = 5$, left) and of the periodic steady state (right); "
            f"{_caption_run(coulomb)}; hatched where they differ.",
            width="92%",
        )
    )
    netcdf = sorted(ctx.shared.get("netcdf", []))
    out.append(
        markup.paragraph(
            "Datasets beside this PDF (in the files folder): "
            + ", ".join(f"`{name}`" for name in netcdf)
            + "."
        )
    )
    numbers["netcdf"] = netcdf
    numbers["settings"] = {
        "cube_grid": cube_axes,
        "plane_grids": {"_".join(p): g for p, g in PLANE_GRIDS.items()} if not ctx.quick else None,
        "k": 5,
        "eta_smoothed": 1e4,
    }
    numbers["lift_off_code"] = REGIME_CODES[Regime.LIFT_OFF]
    return Section(KEY, TITLE, "".join(out), numbers=numbers)
