"""Section: provenance — package version, git commit, library versions, parameters, settings.

Everything printed here is deterministic for a given checkout and installation; run
times and the machine are machine-dependent and go to the JSON beside the PDF only.
"""

from __future__ import annotations

import math
import platform
from collections.abc import Sequence
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import capsule
from capsule.parameters import BASIC_DATASET
from reports import markup
from reports.sections import BuildContext, Section

KEY = "provenance"
TITLE = "Provenance"

LIBRARIES = ("numpy", "scipy", "sympy", "casadi", "numba", "xarray", "matplotlib", "typst")


def _library_versions() -> dict[str, str]:
    versions = {}
    for name in LIBRARIES:
        try:
            versions[name] = version(name)
        except PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def collect(own_paths: Sequence[Path] = ()) -> dict[str, Any]:
    """Version, commit and libraries (deterministic); also used for the title page.

    ``own_paths``: what the report build writes (files, folders, ``*`` patterns). An
    untracked or changed path among them does not make the checkout dirty: a report
    rebuilt in the checkout's top folder describes the code, not its own earlier output.
    """
    from capsule.provenance import provenance

    record = provenance()
    commit = record["commit"]
    dirty = record["dirty"]
    if dirty and own_paths:
        dirty = _dirty_apart_from(own_paths)
    return {
        "version": capsule.__version__,
        "libraries": _library_versions(),
        "commit": commit,
        "commit_short": commit[:12] if isinstance(commit, str) else "unknown",
        "commit_date": record["commit_date"],
        "dirty": dirty,
    }


def _dirty_apart_from(own_paths: Sequence[Path]) -> bool | None:
    """Whether the package's checkout has changes other than ``own_paths`` (None: unknown)."""
    import fnmatch
    import subprocess

    from capsule.provenance import PACKAGE_ROOT

    try:
        listed = subprocess.run(
            ["git", "status", "--porcelain", "-z"],
            cwd=PACKAGE_ROOT,
            capture_output=True,
            timeout=10,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    if listed.returncode != 0:
        return None
    root = PACKAGE_ROOT.resolve()
    patterns = [Path(p).resolve().as_posix() for p in own_paths]
    entries = listed.stdout.decode("utf-8", "surrogateescape").split("\0")
    skip_next = False
    for entry in entries:
        if skip_next or len(entry) < 4:  # the source path of a rename, or the last ""
            skip_next = False
            continue
        skip_next = entry[0] in "RC"
        path = (root / entry[3:].rstrip("/")).as_posix()
        if not any(
            fnmatch.fnmatchcase(path, pattern) or path.startswith(pattern + "/")
            for pattern in patterns
        ):
            return True
    return False


# The parameters of the basic dataset as the report typesets them, with their meaning.
PARAMETER_SYMBOLS = {
    "mu": ("$mu$", "friction coefficient"),
    "beta": ("$beta$", "mass ratio $m slash M$"),
    "omega": ("$Omega$", "rotor speed $omega slash omega_0$"),
    "r": ("$r$", "radius of the particles' circles [m]"),
    "alpha0": ("$alpha_0$", "rotor angle at $tau = 0$ [rad]"),
    "x0": ("$X_0$", "initial position"),
    "v0": ("$V_0$", "initial velocity"),
    "friction": ("friction law", ""),
    "eta": ("$eta$", "smoothing of the sign function"),
    "delta": ("$delta$", "Stribeck decay (0: Coulomb)"),
    "g": ("$g$", "gravity [m/s²]"),
}


def setting_value(value: Any) -> str:
    """A parameter or solver setting as Typst markup: numbers as numbers, no Python repr.

    ``None`` and empty values are "none", booleans "yes"/"no", powers of ten are typeset as such, lists and
    mappings are spelled out item by item.
    """
    if value is None or (isinstance(value, list | tuple | dict | str) and len(value) == 0):
        return "none"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if value != 0 and (abs(value) >= 1e4 or abs(value) < 1e-3):
            exponent = round(math.log10(abs(value)))
            if math.isclose(abs(value), 10.0**exponent):
                return f"${'-' if value < 0 else ''}10^({exponent})$"
            return markup.scientific(value, 2)
        return f"{value:g}"
    if isinstance(value, dict):
        return ", ".join(f"{markup.raw(k)} = {setting_value(v)}" for k, v in sorted(value.items()))
    if isinstance(value, list | tuple):
        return ", ".join(setting_value(v) for v in value)
    return markup.symbols(value)


def machine() -> dict[str, Any]:
    """Machine-dependent facts: for the JSON only."""
    return {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "processor": platform.processor(),
    }


def build(ctx: BuildContext) -> Section:
    info = ctx.shared.setdefault("provenance", collect())
    out = []
    commit = info.get("commit")
    rows = [
        ["package", f"capsule {markup.text(info['version'])}"],
        [
            "git commit",
            f"`{commit}`" + (" (uncommitted changes)" if info.get("dirty") else "")
            if commit
            else "unknown — " + markup.text(info.get("commit_reason", "")),
        ],
        ["build", "quick (coarse grids)" if ctx.quick else "full"],
        ["Python", markup.text(platform.python_version())],
    ]
    rows += [[markup.text(k), markup.text(v)] for k, v in sorted(info["libraries"].items())]
    out.append(markup.table(["item", "value"], rows, caption="Software.", label="tab-software"))
    basic = BASIC_DATASET.as_dict()
    out.append(
        markup.table(
            ["parameter", "basic dataset (the paper's Eq. 8)", "meaning"],
            [
                [
                    PARAMETER_SYMBOLS.get(k, (markup.text(k), ""))[0],
                    setting_value(v),
                    PARAMETER_SYMBOLS.get(k, ("", ""))[1],
                ]
                for k, v in basic.items()
            ],
            caption="Default parameters; each figure caption states its own.",
            label="tab-parameters",
        )
    )
    settings_rows = []
    for key, section in ctx.results.items():
        for name, value in sorted(section.numbers.get("settings", {}).items()):
            settings_rows.append([markup.raw(key), markup.raw(name), setting_value(value)])
    if settings_rows:
        out.append(
            markup.table(
                ["section", "setting", "value"],
                settings_rows,
                caption="Solver settings used by the sections.",
                label="tab-settings",
            )
        )
    missing = [(key, gap) for key, s in ctx.results.items() for gap in s.missing]
    if missing:
        out.append(
            markup.paragraph(
                f"*Failed in this build* ({len(missing)}): each stands in the report as a",
                "labelled paragraph where its section would be; the build's status is failed.",
            )
        )
        out.append("".join(f"- {markup.text(k)}: {markup.text(g)}\n" for k, g in missing))
    out.append(
        markup.paragraph(
            "Run times and the machine are not printed here, so that identical inputs give",
            "a byte-identical PDF: they are in the JSON file beside this PDF",
            "(`run_times_s`, `machine`), and the build prints them per section on stderr.",
        )
    )
    return Section(KEY, TITLE, "".join(out), numbers={"provenance": info})
