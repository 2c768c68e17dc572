"""Every script in ``examples/`` runs to completion (smoke test, small sizes).

Scripts run in a fresh temporary folder with ``MPLBACKEND=Agg`` and
``CAPSULE_EXAMPLES_SMALL=1`` (scripts that sweep or solve use small grids then), with
HOME pointing to an empty folder that must stay empty.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SCRIPTS = sorted(EXAMPLES.glob("*.py"))


def test_there_are_examples() -> None:
    names = {script.name for script in SCRIPTS}
    assert {"derive.py", "custom_report_section.py"} <= names


@pytest.mark.slow
@pytest.mark.parametrize("script", SCRIPTS, ids=[s.name for s in SCRIPTS])
def test_example_runs(script: Path, tmp_path: Path) -> None:
    # A HOME of its own: the scripts must write only where they are run (and into the
    # session's MPLCONFIGDIR, see conftest.py), never into the user's home.
    home = tmp_path / "home"
    home.mkdir()
    env = {**os.environ, "MPLBACKEND": "Agg", "CAPSULE_EXAMPLES_SMALL": "1", "HOME": str(home)}
    completed = subprocess.run(
        [sys.executable, str(script)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert completed.returncode == 0, (
        f"{script.name} exited {completed.returncode}\n"
        f"stdout:\n{completed.stdout[-2000:]}\nstderr:\n{completed.stderr[-4000:]}"
    )
    assert completed.stdout.strip(), f"{script.name} printed nothing"
    assert sorted(p.name for p in home.iterdir()) == [], f"{script.name} wrote into HOME"
