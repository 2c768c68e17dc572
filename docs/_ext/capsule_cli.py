"""Sphinx extension: the command-line reference, written from ``capsule``'s own parser.

The directive ``capsule-cli`` builds ``capsule.cli.build_parser()`` when the docs are
built and writes one section per subcommand: its ``--help`` text
(argparse's, at a fixed width), so the page lists every subcommand and option the
installed command has and cannot fall behind it.
"""

from __future__ import annotations

import argparse
import os
from contextlib import contextmanager

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles

HELP_WIDTH = 88
"""Columns of the help text (argparse reads ``COLUMNS``): the same page on every machine."""


@contextmanager
def _columns(width: int):
    saved = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(width)
    try:
        yield
    finally:
        if saved is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = saved


def subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """Every subcommand's parser by name, sorted (aliases left out)."""
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    seen: dict[int, str] = {}
    for name, sub in action.choices.items():
        seen.setdefault(id(sub), name)
    return {name: action.choices[name] for name in sorted(seen.values())}


def reference_lines() -> list[str]:
    """The reference as reStructuredText lines: the top-level help, then each subcommand."""
    from capsule.cli import build_parser

    with _columns(HELP_WIDTH):
        parser = build_parser()
        lines = ["Synopsis", "--------", "", ".. code-block:: text", ""]
        lines += ["   " + line for line in parser.format_help().rstrip().splitlines()]
        for name, sub in subcommands(parser).items():
            title = f"capsule {name}"
            lines += ["", title, "-" * len(title), "", ".. code-block:: text", ""]
            lines += ["   " + line for line in sub.format_help().rstrip().splitlines()]
    return [line.rstrip() for line in lines]


class CapsuleCli(SphinxDirective):
    """``.. capsule-cli::``: the whole command-line reference (no arguments)."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        container = nodes.section()
        container.document = self.state.document
        source = StringList(reference_lines(), source="capsule.cli.build_parser()")
        nested_parse_with_titles(self.state, source, container)
        return container.children


def setup(app):
    app.add_directive("capsule-cli", CapsuleCli)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
