"""Subcommands of ``capsule``: one module each, with a ``register(subparsers)`` function.

Every module in this package is discovered and registered by ``capsule.cli``;
adding a subcommand means adding a module here, nothing else.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil


def register_all(sub: argparse._SubParsersAction) -> None:
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda i: i.name):
        importlib.import_module(f"{__name__}.{info.name}").register(sub)
