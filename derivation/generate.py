"""Regenerate the generated sources from the SymPy derivation.

Run ``python -m derivation.generate`` after changing anything in ``derivation/``. Writes
``derivation/generated_sources.py`` (the printed sources, as data) and
``derivation/generated_numpy.py`` (the same sources as a numpy module, which numba
compiles with an on-disk cache) and ``derivation/generated_expressions.py`` (the derived
expressions and the checks, which the report reads instead of re-deriving).
"""

from pathlib import Path

from derivation import hopping
from derivation.artifacts import STORED_MODULE, render_stored_module
from derivation.model import (
    GENERATED_MODULE,
    derive_sources,
    numpy_module_text,
    render_generated_module,
)

GENERATED_NUMPY_MODULE = Path(__file__).with_name("generated_numpy.py")


def main() -> None:
    sources = derive_sources()
    GENERATED_MODULE.write_text(render_generated_module(sources))
    print(f"wrote {GENERATED_MODULE}")
    GENERATED_NUMPY_MODULE.write_text(numpy_module_text())
    print(f"wrote {GENERATED_NUMPY_MODULE}")
    STORED_MODULE.write_text(render_stored_module())
    print(f"wrote {STORED_MODULE}")
    hopping.main()  # derivation/generated_hopping.py (flight, landing, free-body energy)


if __name__ == "__main__":
    main()
