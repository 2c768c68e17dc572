"""A regular (non-editable) install ships every package of the four layers.

The editable install used for development hides a subpackage that the wheel would
leave out (``capsule.kernels`` missing from an explicit package list, say), so this
test checks the packaging configuration against the source tree, with setuptools'
own matching rule (``fnmatch`` of the dotted name against the include patterns).
"""

from __future__ import annotations

import fnmatch
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = ROOT / "pyproject.toml"
LAYERS = ("derivation", "capsule", "ocp", "reports")


def test_every_package_is_included_in_the_distribution() -> None:
    config = tomllib.loads(PYPROJECT.read_text())["tool"]["setuptools"]
    include = config["packages"]["find"]["include"]
    packages = sorted(
        ".".join(init.parent.relative_to(ROOT).parts)
        for layer in LAYERS
        for init in (ROOT / layer).rglob("__init__.py")
    )
    assert len(packages) > len(LAYERS), packages  # subpackages exist and are seen
    left_out = [p for p in packages if not any(fnmatch.fnmatchcase(p, pat) for pat in include)]
    assert not left_out, f"left out of the wheel: {left_out}"


def test_report_templates_are_package_data() -> None:
    config = tomllib.loads(PYPROJECT.read_text())["tool"]["setuptools"]
    patterns = config["package-data"]["reports"]
    for template in (ROOT / "reports").glob("*.typ"):
        assert any(fnmatch.fnmatchcase(template.name, pat) for pat in patterns), template
