"""An agent whose policy is a trained Stable-Baselines3 model (with its observation statistics).

Apart from :mod:`agents.base`, which the rule-based agent builds on, because loading a model needs
the algorithms of :mod:`agents.factory`, and the factory needs the rule-based agent (to clone it).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from agents.base import Agent, load_normalization, normalization_file, normalize

__all__ = ["SB3Agent"]


class SB3Agent(Agent):
    """A trained Stable-Baselines3 model acting deterministically (``model.predict(obs, True)``),
    on one observation or a batch; with ``normalization`` (the training's VecNormalize statistics) it
    normalises what it sees as during training.

    :param model: a loaded SB3 model (PPO, SAC, TD3, DQN, ...).
    :param name: label in tables.
    :param normalization: ``{"mean", "var", "clip", "epsilon"}`` or None.
    """

    def __init__(self, model: Any, name: str = "sb3", normalization: dict[str, Any] | None = None) -> None:
        self.model = model
        self.action_space = model.action_space
        self.name = name
        self.normalization = normalization

    @classmethod
    def load(cls, path: str | os.PathLike[str], algo: str | None = None) -> SB3Agent:
        """Load ``model.zip`` (or a checkpoint); the algorithm is read from the run's ``config.yaml``
        next to it (or one folder up, for checkpoints) unless ``algo`` names it."""
        from agents.factory import ALGORITHMS, find_run_config, load_train_config

        path = Path(path)
        if algo is None:
            run_cfg = find_run_config(path)
            algo = load_train_config(run_cfg).algo if run_cfg is not None else None
        if algo is not None:
            model = ALGORITHMS[algo].load(path, device="cpu")
        else:  # no config: try every class
            errors = []
            for cls_ in ALGORITHMS.values():
                try:
                    model = cls_.load(path, device="cpu")
                    break
                except Exception as err:
                    errors.append(f"{cls_.__name__}: {err}")
            else:
                raise ValueError(f"cannot load {path} with any of {list(ALGORITHMS)}: " + "; ".join(errors))
        stats = normalization_file(path)
        return cls(model, name=type(model).__name__.lower(),
                   normalization=load_normalization(stats) if stats is not None else None)

    def act(self, obs: np.ndarray) -> Any:
        action, _ = self.model.predict(normalize(obs, self.normalization), deterministic=True)
        return action
