"""Console scripts: ``overtake-train``, ``overtake-evaluate`` and ``overtake-sweep`` (``overtake-validate``
is :func:`overtake_env.validate.main`), beside ``python train.py`` / ``python -m agents.<module>``.

Installed from a wheel, the agents are the subpackage ``overtake_env.agents`` (the repository's
``agents/``, mapped at build time); in a source checkout, or an editable install that does not map
it, they are the top-level ``agents`` package beside ``overtake_env/``. Importing this module loads
nothing heavy: each command imports its module when it runs.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from pathlib import Path
from types import ModuleType

__all__ = ["agents_module", "evaluate", "sweep", "train"]


def agents_module(name: str) -> ModuleType:
    """The agents' module ``name`` (``"training"``, ``"evaluate"``, ``"sweep"``):
    ``overtake_env.agents.<name>`` when installed, else ``agents.<name>`` of the source checkout
    holding this package.

    :raises ModuleNotFoundError: neither is there.
    """
    if importlib.util.find_spec("overtake_env.agents") is not None:
        return importlib.import_module(f"overtake_env.agents.{name}")
    checkout = Path(__file__).resolve().parents[1]
    if not (checkout / "agents" / "__init__.py").is_file():
        raise ModuleNotFoundError("the agents are not installed (no overtake_env.agents) and no source "
                                  f"checkout holds agents/ beside {Path(__file__).parent}",
                                  name="overtake_env.agents")
    if str(checkout) not in sys.path:
        sys.path.insert(0, str(checkout))  # the checkout's agents/, not another top-level `agents`
    return importlib.import_module(f"agents.{name}")


def train() -> int:
    """``overtake-train``: :func:`agents.training.main`."""
    return agents_module("training").main()


def evaluate() -> int:
    """``overtake-evaluate``: :func:`agents.evaluate.main`."""
    return agents_module("evaluate").main(prog="overtake-evaluate")


def sweep() -> int:
    """``overtake-sweep``: :func:`agents.sweep.main`."""
    return agents_module("sweep").main()
