"""The documentation: docstring examples run, the API reference lists every public name
with its methods and properties (each with a docstring), the CLI page is written from the
parser, and one docs command is named by the README, run by CI and installable from the
extra."""

from __future__ import annotations

import doctest
import importlib
import inspect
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


def _members(cls: type) -> dict[str, object]:
    """Public methods and properties a class defines (not those of builtins or enum)."""
    found = {}
    for name in dir(cls):
        if name.startswith("_"):
            continue
        owner = next((k for k in cls.__mro__ if name in vars(k)), None)
        if owner is None or owner.__module__ in ("builtins", "enum", "typing"):
            continue
        raw = vars(owner)[name]
        if isinstance(raw, staticmethod | classmethod):
            raw = raw.__func__
        if isinstance(raw, property) or inspect.isfunction(raw):
            found[name] = raw
    return found


def _public_classes(package: str) -> dict[str, type]:
    module = importlib.import_module(package)
    return {
        name: getattr(module, name)
        for name in module.__all__
        if not name.startswith("_") and inspect.isclass(getattr(module, name))
    }


@pytest.mark.parametrize("package", ("capsule", "ocp"))
def test_every_public_name_method_and_property_has_a_docstring(package: str) -> None:
    module = importlib.import_module(package)
    missing = []
    for name in module.__all__:
        value = getattr(module, name)
        if callable(value) and not (value.__doc__ or "").strip():
            missing.append(name)
        if inspect.isclass(value):
            for member, raw in _members(value).items():
                doc = raw.__doc__  # a property's own, else its getter's
                if not (doc or "").strip():
                    missing.append(f"{name}.{member}")
    assert not missing, f"{package}: no docstring on {missing}"


def _directives(text: str) -> dict[str, str | None]:
    """``target -> members option`` of the autodoc directives of the API reference
    (``""`` for a bare ``:members:``, None without one)."""
    found: dict[str, str | None] = {}
    for match in re.finditer(r"\.\. auto\w+:: ([\w.]+)\n((?:   :[^\n]*\n)*)", text):
        option = re.search(r":members:(.*)", match.group(2))
        found[match.group(1)] = None if option is None else option.group(1).strip()
    return found


@pytest.mark.parametrize("package", ("capsule", "ocp"))
def test_api_reference_lists_every_method_and_property(package: str) -> None:
    directives = _directives((ROOT / "docs" / "api.md").read_text(encoding="utf-8"))
    for name, cls in _public_classes(package).items():
        members = set(_members(cls))
        if not members:
            continue
        option = directives.get(f"{package}.{name}")
        assert option is not None, f"docs/api.md: {package}.{name} lists no members"
        listed = {m.strip() for m in option.split(",") if m.strip()}
        assert not listed or members <= listed, (
            f"docs/api.md: {package}.{name} leaves out {sorted(members - listed)}"
        )


def test_cli_reference_is_written_from_the_parser() -> None:
    import argparse
    import sys

    sys.path.insert(0, str(ROOT / "docs" / "_ext"))
    try:
        import capsule_cli
    finally:
        sys.path.pop(0)
    from capsule.cli import build_parser

    assert "```{capsule-cli}" in (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
    text = "\n".join(capsule_cli.reference_lines())
    action = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert len(action.choices) >= 10
    for name, sub in action.choices.items():
        assert f"capsule {name}\n" in text, name
        for option in (o for a in sub._actions for o in a.option_strings):
            assert option in text, f"capsule {name} {option}"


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
    local = {path.stem for path in (ROOT / "docs" / "_ext").glob("*.py")}  # docs/_ext
    needed |= {
        ext.split(".")[0].replace("_", "-") for ext in conf["extensions"] if ext not in local
    }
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
        "steady_orbit(basic)",
        "continue_steady_state(basic,",
        ".summary()",
        "capsule report",
    ):
        assert step in text, step
    model = (ROOT / "docs" / "model.md").read_text(encoding="utf-8")
    assert "Limits of validity" in model and "Omegamax" in model
