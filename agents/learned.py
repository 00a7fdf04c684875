"""An agent whose policy is a trained Stable-Baselines3 model (with its observation statistics).

Apart from :mod:`agents.base`, which the rule-based agent builds on, because loading a model needs
the algorithms of :mod:`agents.factory`, and the factory needs the rule-based agent (to clone it).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from .base import Agent, load_normalization, normalization_file, normalize

__all__ = ["SB3Agent"]


class SB3Agent(Agent):
    """A trained Stable-Baselines3 model acting deterministically (``model.predict(obs, True)``: the
    mean of a Gaussian policy, the arg-max of a discrete one) or, with ``deterministic=False``, sampling
    its actions as in training (torch's generator: seed it for repeatable episodes), on one observation
    or a batch; with ``normalization`` (the training's VecNormalize statistics) it normalises what it
    sees as during training.

    :param model: a loaded SB3 model (PPO, SAC, TD3, DQN, ...).
    :param name: label in tables.
    :param normalization: ``{"mean", "var", "clip", "epsilon"}`` or None.
    :param deterministic: act on the policy's mean / arg-max (True) or sample (False).
    """

    def __init__(self, model: Any, name: str = "sb3", normalization: dict[str, Any] | None = None,
                 deterministic: bool = True) -> None:
        self.model = model
        self.deterministic = deterministic
        self.action_space = model.action_space
        self.name = name
        self.normalization = normalization

    @classmethod
    def load(cls, path: str | os.PathLike[str], algo: str | None = None, *, env_config: Any = None,
             trust: bool = False) -> SB3Agent:
        """Load ``model.zip`` (or a checkpoint) without running code stored in it
        (:func:`agents.safe_load.load_sb3_model`): the spaces, policy and schedules SB3 would unpickle
        are rebuilt from the run's ``config.yaml`` next to it (or one folder up, for checkpoints), which
        also names the algorithm unless ``algo`` does; without one from ``env_config`` (the
        :class:`~overtake_env.envs.EnvConfig` it is evaluated on), the algorithm then read from the
        file's keys. Its observation statistics are read from ``.npz`` files only.

        :param trust: SB3's own load and VecNormalize ``.pkl`` statistics: unpickling runs code stored
            in the file, only for files you made.
        :raises agents.safe_load.UntrustedFileError: something in the file cannot be loaded safely, or
            no configuration to rebuild it from.
        """
        from .factory import ALGORITHMS, find_run_config, load_train_config
        from .safe_load import load_sb3_model

        path = Path(path)
        run_cfg_path = find_run_config(path)
        run_cfg = load_train_config(run_cfg_path) if run_cfg_path is not None else None
        if algo is None and run_cfg is not None:
            algo = run_cfg.algo
        if not trust:
            model = load_sb3_model(path, ALGORITHMS[algo] if algo is not None else None, run_config=run_cfg,
                                   env_config=env_config, device="cpu",
                                   source=str(run_cfg_path) if run_cfg_path is not None else None)
        elif algo is not None:  # SB3's own load; a damaged file is an UntrustedFileError all the same
            model = load_sb3_model(path, ALGORITHMS[algo], run_config=run_cfg, device="cpu", trust=True)
        else:  # trusted, no config: try every class
            errors = []
            for cls_ in ALGORITHMS.values():
                try:
                    model = cls_.load(path, device="cpu")
                    break
                except Exception as err:
                    errors.append(f"{cls_.__name__}: {' '.join(str(err).split())[:200]}")  # one line
            else:
                raise ValueError(f"cannot load {path} with any of {list(ALGORITHMS)}: " + "; ".join(errors))
        stats = normalization_file(path)
        if stats is None and run_cfg is not None and run_cfg.normalize_observation \
                and path.name != "cloned_model.zip":
            from overtake_env.config import ConfigError

            raise ConfigError("the run normalised its observations (normalize_observation: true), but "
                              "no statistics are beside the model", source=str(run_cfg_path),
                              key="normalize_observation", value=True,
                              expected=f"{_stats_names(path)} in {path.parent} (a policy that sees raw "
                                       "observations acts on nonsense)")
        return cls(model, name=type(model).__name__.lower(),
                   normalization=load_normalization(stats, trust=trust) if stats is not None else None)

    def act(self, obs: np.ndarray) -> Any:
        action, _ = self.model.predict(normalize(obs, self.normalization), deterministic=self.deterministic)
        return action


def _stats_names(path: Path) -> str:
    """The statistics files :func:`~agents.base.normalization_file` looks for beside ``path``."""
    if path.parent.name == "checkpoints":
        return f"{path.stem.removesuffix('_steps').rpartition('_')[0]}_vecnormalize_<N>_steps.npz"
    if path.name == "best_model.zip":
        return "best_obs_normalization.npz"
    return "obs_normalization.npz, vecnormalize.npz or (trusted) vecnormalize.pkl"
