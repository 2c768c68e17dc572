"""Sphinx configuration of the capsule documentation (built offline, warnings are errors).

Build: ``python -m sphinx -W -b html docs build/docs`` after ``pip install -e '.[docs]'``.
The tutorial is a MyST notebook executed on every build; a failing cell fails the build.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
# Extensions of this documentation (docs/_ext): the command-line reference.
sys.path.insert(0, str(ROOT / "docs" / "_ext"))
# The tutorial's kernel runs in its own process: it must import this checkout too.
os.environ["PYTHONPATH"] = os.pathsep.join(
    [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]
)
os.environ.setdefault("MPLBACKEND", "Agg")

from capsule import __version__  # noqa: E402

project = "capsule"
author = "capsule contributors"
copyright = "capsule contributors, MIT licence"
version = release = __version__

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "capsule_cli",  # docs/_ext: the CLI page written from capsule's argparse parser
]

# MathJax loads in the reader's browser; the build itself needs no network.
exclude_patterns = ["_build", "jupyter_execute", ".jupyter_cache"]
source_suffix = {".md": "myst-nb", ".rst": "restructuredtext"}
root_doc = "index"

html_theme = "furo"
html_title = f"capsule {release}"
html_static_path: list[str] = []

# Docstrings: the toolkit mixes NumPy ("Parameters" / "Returns") and Google ("Args:")
# sections; napoleon reads both.
napoleon_google_docstring = True
napoleon_numpy_docstring = True
napoleon_use_rtype = False
autodoc_member_order = "bysource"
autodoc_typehints = "none"
autodoc_default_options = {"members": False}

myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3

# Execute the tutorial on every build and fail on any error in a cell.
nb_execution_mode = "force"
nb_execution_raise_on_error = True
nb_execution_timeout = 300
nb_execution_show_tb = True
nb_merge_streams = True
