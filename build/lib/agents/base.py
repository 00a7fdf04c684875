"""The interface every evaluable agent implements, the random agent and the observation statistics
of trained models (the SB3 model wrapper is :class:`agents.learned.SB3Agent`)."""

from __future__ import annotations

import copy
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

__all__ = ["Agent", "RandomAgent", "load_normalization", "normalization_file", "normalize"]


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


def normalization_file(model_path: str | os.PathLike[str]) -> Path | None:
    """The observation statistics saved with a model by ``normalize_observation``, if any:
    ``obs_normalization.npz`` beside ``model.zip`` (and any other ``<name>.zip`` but
    ``best_model.zip``, whose are ``best_obs_normalization.npz``); SB3's
    ``<prefix>_vecnormalize_<N>_steps.pkl`` beside a checkpoint ``<prefix>_<N>_steps.zip``."""
    path = Path(model_path)
    if path.parent.name == "checkpoints":
        stem = path.stem
        if stem.endswith("_steps"):
            prefix, _, steps = stem[: -len("_steps")].rpartition("_")
            pkl = path.parent / f"{prefix}_vecnormalize_{steps}_steps.pkl"
            if pkl.is_file():
                return pkl
        return None
    name = "best_obs_normalization.npz" if path.name == "best_model.zip" else "obs_normalization.npz"
    if path.name == "cloned_model.zip":
        return None  # cloned before any statistics were gathered
    candidate = path.parent / name
    return candidate if candidate.is_file() else None


def load_normalization(path: str | os.PathLike[str]) -> dict[str, Any]:
    """``{"mean", "var", "clip", "epsilon"}`` from an ``.npz`` (or SB3's VecNormalize ``.pkl``)."""
    path = Path(path)
    if path.suffix == ".npz":
        with np.load(path) as z:
            return {"mean": z["mean"], "var": z["var"], "clip": float(z["clip"]),
                    "epsilon": float(z["epsilon"])}
    import pickle

    with open(path, "rb") as f:  # written by SB3's CheckpointCallback beside a checkpoint of this run
        vec = pickle.load(f)
    return {"mean": np.asarray(vec.obs_rms.mean), "var": np.asarray(vec.obs_rms.var),
            "clip": float(vec.clip_obs), "epsilon": float(vec.epsilon)}


def normalize(obs: np.ndarray, stats: Mapping[str, Any] | None) -> np.ndarray:
    """Observations as a VecNormalize with the statistics ``stats`` gives them to the policy
    (unchanged for None): clip((obs − mean) / sqrt(var + ε), ±clip)."""
    if stats is None:
        return obs
    out = (obs - stats["mean"]) / np.sqrt(stats["var"] + stats["epsilon"])
    return np.clip(out, -stats["clip"], stats["clip"]).astype(np.float32)
