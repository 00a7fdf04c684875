"""The public packages type-check: ``python -m mypy`` with the ``[tool.mypy]`` config of pyproject.toml
(``overtake_env`` and ``agents``) finds nothing.

mypy keeps its cache in ``.mypy_cache/`` of the checkout: a run after the first takes about 5 s on the
2-core machine, a cold one (a fresh clone, as in CI) 50-60 s.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from overtake_env.envs.core import OvertakeSim
from overtake_env.envs.state import EB, EF, EI, VB, VF, VI
from overtake_env.tables import Column, column_names

ROOT = Path(__file__).resolve().parents[1]


def test_mypy_finds_no_error():
    env = {k: v for k, v in os.environ.items() if not k.startswith("MYPY")}  # the config alone decides
    proc = subprocess.run([sys.executable, "-m", "mypy"], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=900)
    report = (proc.stdout + proc.stderr).strip()
    assert proc.returncode == 0, f"mypy (exit {proc.returncode}):\n{report}"
    assert "Success: no issues found" in report, report


def test_simulation_column_annotations_name_the_columns():
    """OvertakeSim declares the table columns that @with_columns makes attributes (for type checkers):
    the declarations are exactly those columns, in order, and each is the Column descriptor."""
    names = [name for table in (EF, EI, EB, VF, VI, VB) for name in column_names(table)]
    assert list(OvertakeSim.__annotations__) == names
    assert all(isinstance(OvertakeSim.__dict__[name], Column) for name in names)
