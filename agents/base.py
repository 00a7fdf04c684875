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
    """The observation statistics saved with a model, if any:

    - beside ``model.zip`` (and any other ``<name>.zip`` but the two below): ``obs_normalization.npz``
      (written with ``normalize_observation``), else the run's whole VecNormalize state,
      ``vecnormalize.npz`` (no pickle), else SB3's ``vecnormalize.pkl`` (a pickle: loaded only when
      trusted), as a plain SB3 run saves it;
    - beside ``best_model.zip``: ``best_obs_normalization.npz`` (the statistics of the moment it was
      saved; the run's final ones would not be its);
    - beside a checkpoint ``<prefix>_<N>_steps.zip``: the ``<prefix>_vecnormalize_<N>_steps.npz`` the
      training writes, else SB3's ``<prefix>_vecnormalize_<N>_steps.pkl``;
    - ``cloned_model.zip``: none (cloned before any statistics were gathered)."""
    path = Path(model_path)
    if path.parent.name == "checkpoints":
        stem = path.stem
        if stem.endswith("_steps"):
            prefix, _, steps = stem[: -len("_steps")].rpartition("_")
            for suffix in (".npz", ".pkl"):
                candidate = path.parent / f"{prefix}_vecnormalize_{steps}_steps{suffix}"
                if candidate.is_file():
                    return candidate
        return None
    if path.name == "cloned_model.zip":
        return None
    names = (("best_obs_normalization.npz",) if path.name == "best_model.zip" else
             ("obs_normalization.npz", "vecnormalize.npz", "vecnormalize.pkl"))
    return next((path.parent / name for name in names if (path.parent / name).is_file()), None)


def load_normalization(path: str | os.PathLike[str], trust: bool = False) -> dict[str, Any] | None:
    """``{"mean", "var", "clip", "epsilon"}`` from an ``.npz``: ``obs_normalization.npz`` (keys
    ``mean``, ``var``, ``clip``, ``epsilon``) or a ``vecnormalize.npz`` of the training (``obs_mean``,
    ``obs_var``, ``clip_obs``, ``epsilon``, ``norm_obs``; None when it did not normalise observations).
    Read with ``allow_pickle=False``. SB3's VecNormalize ``.pkl`` (a pickle: unpickling runs code
    stored in the file) only with ``trust``.

    :raises UntrustedFileError: a ``.pkl`` without ``trust``, or another kind of file.
    :raises ConfigError: an ``.npz`` without the keys above.
    """
    from .safe_load import UntrustedFileError

    path = Path(path)
    if path.suffix == ".npz":
        with np.load(path, allow_pickle=False) as z:
            keys = set(z.files)
            if {"mean", "var", "clip", "epsilon"} <= keys:
                return {"mean": z["mean"], "var": z["var"], "clip": float(z["clip"]),
                        "epsilon": float(z["epsilon"])}
            if {"norm_obs", "clip_obs", "epsilon"} <= keys:
                if not bool(z["norm_obs"]):
                    return None
                if {"obs_mean", "obs_var"} <= keys:
                    return {"mean": z["obs_mean"], "var": z["obs_var"], "clip": float(z["clip_obs"]),
                            "epsilon": float(z["epsilon"])}
        raise UntrustedFileError("not a file of observation statistics", source=str(path), key="keys",
                                 value=sorted(keys),
                                 expected="mean, var, clip, epsilon (or obs_mean, obs_var, clip_obs, "
                                          "epsilon, norm_obs)")
    if path.suffix != ".pkl":
        raise UntrustedFileError("unknown kind of statistics file", source=str(path), key="suffix",
                                 value=path.suffix, expected=".npz (or a trusted .pkl)")
    if not trust:
        raise UntrustedFileError(
            "SB3's VecNormalize statistics are a pickle: unpickling runs code stored in the file",
            source=str(path), expected="the .npz beside it written by the training, or pass --trust-model "
                                       "to load a file you made with SB3's unpickling")
    import pickle

    with open(path, "rb") as f:  # trusted: SB3's CheckpointCallback wrote it beside a checkpoint of the run
        vec = pickle.load(f)
    if not getattr(vec, "norm_obs", True):
        return None
    return {"mean": np.asarray(vec.obs_rms.mean), "var": np.asarray(vec.obs_rms.var),
            "clip": float(vec.clip_obs), "epsilon": float(vec.epsilon)}


def normalize(obs: np.ndarray, stats: Mapping[str, Any] | None) -> np.ndarray:
    """Observations as a VecNormalize with the statistics ``stats`` gives them to the policy
    (unchanged for None): clip((obs − mean) / sqrt(var + ε), ±clip)."""
    if stats is None:
        return obs
    out = (obs - stats["mean"]) / np.sqrt(stats["var"] + stats["epsilon"])
    return np.clip(out, -stats["clip"], stats["clip"]).astype(np.float32)
