"""The documentation: docstring examples run, the API reference lists every public name,
and one docs command is named by the README, run by CI and installable from the extra."""

from __future__ import annotations

import doctest
import importlib
import os
import re
import runpy
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS_COMMAND = "-m sphinx -W -b html docs build/docs"
PACKAGES = ("capsule", "ocp", "derivation", "reports")


def modules_with_examples() -> list[str]:
    """Every module of the toolkit whose docstrings hold a ``>>>`` example."""
    names = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            if ">>>" in path.read_text(encoding="utf-8"):
                relative = path.relative_to(ROOT).with_suffix("")
                names.append(".".join(relative.parts))
    return names


def test_there_are_docstring_examples() -> None:
    assert {"capsule.simulation", "capsule.line_sweep", "ocp.result"} <= set(
        modules_with_examples()
    )


@pytest.mark.slow
@pytest.mark.parametrize("name", modules_with_examples())
def test_docstring_examples_pass(name: str) -> None:
    module = importlib.import_module(name)
    outcome = doctest.testmod(
        module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE, verbose=False
    )
    assert outcome.attempted > 0, f"{name}: no example ran"
    assert outcome.failed == 0, f"{name}: {outcome.failed} of {outcome.attempted} failed"


@pytest.mark.parametrize("package", ("capsule", "ocp", "derivation"))
def test_api_reference_lists_every_public_name(package: str) -> None:
    text = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    documented = set(re.findall(rf"\.\. auto\w+:: {package}\.(\w+)", text))
    module = importlib.import_module(package)
    public = {name for name in module.__all__ if not name.startswith("_")}
    # BASIC_DATASET is a Parameters value, documented with Parameters' defaults.
    missing = public - documented - {"BASIC_DATASET"}
    assert not missing, f"docs/api.md does not document {sorted(missing)}"


def test_one_docs_command_in_readme_and_ci() -> None:
    assert DOCS_COMMAND in (ROOT / "README.md").read_text(encoding="utf-8")
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert DOCS_COMMAND in ci and ".[test,docs]" in ci
    # The tests run last, so the test runner's summary closes the CI output.
    assert ci.index(DOCS_COMMAND) < ci.index("python -m pytest")


def test_docs_extra_installs_what_the_configuration_loads() -> None:
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    docs = " ".join(extras["project"]["optional-dependencies"]["docs"])
    saved = dict(os.environ)  # the configuration sets the tutorial kernel's environment
    try:
        conf = runpy.run_path(str(ROOT / "docs" / "conf.py"))
    finally:
        os.environ.clear()
        os.environ.update(saved)
    needed = {"sphinx", "ipykernel", conf["html_theme"]}
    needed |= {ext.split(".")[0].replace("_", "-") for ext in conf["extensions"]}
    for package in needed:
        assert re.search(rf"\b{re.escape(package)}\b", docs), f"docs extra lacks {package}"
    # A failing tutorial cell must fail the build, and the build must execute it.
    assert conf["nb_execution_raise_on_error"] is True
    assert conf["nb_execution_mode"] == "force"


def test_tutorial_covers_the_workflow() -> None:
    text = (ROOT / "docs" / "tutorial.md").read_text(encoding="utf-8")
    for step in (
        "run_checks()",
        'solver="smoothed"',
        "sweep_line(",
        "plane_map(",
        "solve(problem",
        "warm_start=optimum",
        "rotor=optimum.rotor",
        "optimum.plot()",
        "capsule report",
    ):
        assert step in text, step
    model = (ROOT / "docs" / "model.md").read_text(encoding="utf-8")
    assert "Limits of validity" in model and "Omegamax" in model
