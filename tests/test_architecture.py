"""The import direction derivation <- capsule <- ocp <- reports, with no cycles."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ["derivation", "capsule", "ocp", "reports"]


def imported_top_level_packages(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


@pytest.mark.parametrize("layer", LAYERS)
def test_layer_imports_only_lower_layers(layer: str) -> None:
    forbidden = set(LAYERS[LAYERS.index(layer) + 1 :])
    offenders = {}
    for path in sorted((ROOT / layer).rglob("*.py")):
        bad = imported_top_level_packages(path) & forbidden
        if bad:
            offenders[str(path.relative_to(ROOT))] = sorted(bad)
    assert not offenders, f"{layer} imports layers above it: {offenders}"


def test_every_layer_is_a_package() -> None:
    for layer in LAYERS:
        assert (ROOT / layer / "__init__.py").is_file()


def test_every_legend_names_its_location() -> None:
    """Matplotlib warns when a default-placed legend takes over a second of wall time to
    place; with warnings as errors, a figure would then fail only on a loaded machine.
    A legend given ``loc`` (even ``"best"``) is placed the same way and never warns."""
    offenders = []
    for layer in ("capsule", "ocp", "reports", "benchmarks", "examples"):
        for path in sorted((ROOT / layer).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                called = getattr(node, "func", None)
                if (
                    isinstance(node, ast.Call)
                    and isinstance(called, ast.Attribute)
                    and called.attr == "legend"
                    and not any(keyword.arg == "loc" for keyword in node.keywords)
                    and len(node.args) < 3
                ):
                    offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert offenders == []
