"""Lazy public names for the toolkit's package tops (``capsule``, ``ocp``, ``derivation``).

A package lists ``name -> module`` and gets a module ``__getattr__`` that imports the
module on first use, so ``import capsule`` stays light while ``from capsule import
simulate`` works. It lives in the lowest layer so that every layer can use it.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any


def lazy_exports(
    package: str, namespace: dict[str, Any], names: Mapping[str, str]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for ``package``, whose globals are ``namespace``.

    ``names`` maps each public name to the module that defines it. A name is imported on
    first access and then stored in ``namespace``, so later look-ups skip the hook.
    """

    def __getattr__(name: str) -> Any:
        if name in names:
            value = getattr(importlib.import_module(names[name]), name)
            namespace[name] = value
            return value
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(names))

    return __getattr__, __dir__
