"""Regenerate ``derivation/generated_sources.py`` from the SymPy derivation.

Run ``python -m derivation.generate`` after changing anything in ``derivation/``.
"""

from derivation.model import GENERATED_MODULE, derive_sources, render_generated_module


def main() -> None:
    GENERATED_MODULE.write_text(render_generated_module(derive_sources()))
    print(f"wrote {GENERATED_MODULE}")


if __name__ == "__main__":
    main()
