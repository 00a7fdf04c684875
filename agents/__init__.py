"""What acts in the overtaking environments and what evaluates it.

- :mod:`agents.base`: the :class:`Agent` interface (``reset()``, ``act(obs) -> action``), the
  :class:`RandomAgent` and :class:`SB3Agent` (a trained Stable-Baselines3 model, deterministic).
- :mod:`agents.baseline`: :class:`RuleBasedAgent`, a gap-acceptance overtaking driver.
- :mod:`agents.factory`: the train config (:class:`TrainConfig`), vectorised envs and SB3 models from it.
- :mod:`agents.evaluate`: rollouts on held-out seeds, metrics, plots, videos
  (``python -m agents.evaluate --help``).

Importing :mod:`agents` loads neither torch nor matplotlib; the submodules that need them import
them when used.
"""

import sys

if sys.argv[:1] == ["-m"]:  # `python -m agents.<module>`: Ctrl-C while importing gives one line
    from overtake_env.cli import exit_on_startup_interrupt

    exit_on_startup_interrupt()

from .base import Agent, RandomAgent
from .learned import SB3Agent

__all__ = ["Agent", "RandomAgent", "SB3Agent"]
