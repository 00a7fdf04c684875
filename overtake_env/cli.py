"""Console scripts: ``overtake-train``, ``overtake-evaluate`` and ``overtake-sweep`` (``overtake-validate``
is :func:`overtake_env.validate.main`), beside ``python train.py`` / ``python -m agents.<module>``.

Installed from a wheel, the agents are the subpackage ``overtake_env.agents`` (the repository's
``agents/``, mapped at build time); in a source checkout, or an editable install that does not map
it, they are the top-level ``agents`` package beside ``overtake_env/``. Importing this module loads
nothing heavy: each command imports its module when it runs.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import signal
import sys
import threading
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

__all__ = ["agents_module", "count", "evaluate", "exit_on_startup_interrupt", "startup_done", "sweep",
           "train"]


_PROG = ["overtake_env"]


def count(low: int) -> Callable[[str], int]:
    """argparse type: a whole number ≥ ``low`` (a clear message otherwise: ``expected an integer >= 1,
    got 0``)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer >= {low}, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"expected an integer >= {low}, got {value}")
        return value

    return parse


def _startup_interrupt(signum: int, frame: object) -> None:
    print(f"[{_PROG[0]}] interrupted while starting", file=sys.stderr, flush=True)
    raise SystemExit(130)


def exit_on_startup_interrupt(prog: str | None = None) -> None:
    """Make Ctrl-C end a starting command with one line and exit code 130 instead of a traceback.

    A command's imports take seconds (torch, Stable-Baselines3); a ``KeyboardInterrupt`` raised inside
    them prints a traceback of the import machinery. Called by the console scripts, by ``train.py`` and,
    when Python runs a module with ``-m`` (``sys.argv[0] == "-m"`` while ``runpy`` imports its
    packages), by the ``__init__`` of ``overtake_env`` and ``agents``. The commands' ``main`` put
    Python's own handler back (:func:`startup_done`) before any work that must end cleanly.

    :param prog: the name in the message (default ``overtake_env``).
    """
    if prog:
        _PROG[0] = prog
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _startup_interrupt)


def startup_done() -> None:
    """Put Python's ``KeyboardInterrupt`` handler back if :func:`exit_on_startup_interrupt` set its own."""
    if threading.current_thread() is threading.main_thread() and \
            signal.getsignal(signal.SIGINT) is _startup_interrupt:
        signal.signal(signal.SIGINT, signal.default_int_handler)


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
    exit_on_startup_interrupt("overtake-train")
    return agents_module("training").main()


def evaluate() -> int:
    """``overtake-evaluate``: :func:`agents.evaluate.main`."""
    exit_on_startup_interrupt("overtake-evaluate")
    return agents_module("evaluate").main(prog="overtake-evaluate")


def sweep() -> int:
    """``overtake-sweep``: :func:`agents.sweep.main`."""
    exit_on_startup_interrupt("overtake-sweep")
    return agents_module("sweep").main()
