"""The interface every evaluable agent implements, the random agent and the SB3 model wrapper."""

from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

__all__ = ["Agent", "RandomAgent", "SB3Agent"]


class Agent:
    """Something that drives an env: ``reset()`` at the start of an episode, then ``act(obs)``.

    :param env: the environment the agent will drive (for its spaces and configuration).
    """

    name = "agent"

    def __init__(self, env: gym.Env) -> None:
        self.action_space = env.action_space

    def reset(self) -> None:
        """Forget the previous episode (called after every ``env.reset``)."""

    def act(self, obs: np.ndarray) -> Any:
        """The action for observation ``obs`` (an element of the env's action space)."""
        raise NotImplementedError


class RandomAgent(Agent):
    """Uniform random actions from the action space.

    :param env: the environment (its action space is sampled).
    :param seed: seed of the agent's own generator.
    """

    name = "random"

    def __init__(self, env: gym.Env, seed: int | None = 0) -> None:
        super().__init__(env)
        self.action_space = copy.deepcopy(env.action_space)  # own generator, the env's is untouched
        self.action_space.seed(seed)

    def act(self, obs: np.ndarray) -> Any:
        return self.action_space.sample()


class SB3Agent(Agent):
    """A trained Stable-Baselines3 model acting deterministically (``model.predict(obs, True)``).

    :param model: a loaded SB3 model (PPO, SAC, TD3, DQN, ...).
    :param name: label in tables.
    """

    def __init__(self, model: Any, name: str = "sb3") -> None:
        self.model = model
        self.action_space = model.action_space
        self.name = name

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
        return cls(model, name=type(model).__name__.lower())

    def act(self, obs: np.ndarray) -> Any:
        action, _ = self.model.predict(obs, deterministic=True)
        return action
