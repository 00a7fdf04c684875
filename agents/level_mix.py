"""Two batched simulations as one SB3 ``VecEnv``: the curriculum's current level and a replayed one.

``curriculum.replay`` keeps a share of the training envs on an earlier level of the curriculum, so that
what the earlier levels taught (pulling out, passing, going back on an empty road) stays in the rollouts
while the current level makes the task harder: a policy that learns on the current level alone forgets
the manoeuvre as soon as it stops paying there (docs/learning.md, "Two oncoming vehicles"). The rows
``0 .. n_main - 1`` are the current level, the last ``n_replay`` rows the replayed one; each part is an
:class:`~overtake_env.envs.sb3.OvertakeSB3VecEnv` with its own simulation and config, seeded as the rows
of one env of ``n_main + n_replay`` sub-environments would be (row i starts at ``seed + i``). The infos
of the replayed rows carry ``curriculum_replay: True``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, cast

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from overtake_env.envs.sb3 import OvertakeSB3VecEnv

__all__ = ["LevelMixVecEnv", "reset_rows"]


class LevelMixVecEnv(VecEnv):
    """``main`` (the current level) and ``replay`` (an earlier one) stepped as one ``VecEnv``.

    :param main: the envs of the current level.
    :param replay: the replayed envs (same spaces).
    """

    def __init__(self, main: OvertakeSB3VecEnv, replay: OvertakeSB3VecEnv) -> None:
        if (main.observation_space, main.action_space) != (replay.observation_space, replay.action_space):
            raise ValueError("the main and replayed envs must have the same spaces")
        self.main, self.replay = main, replay
        self.n_main = main.num_envs
        #: row indices of the replayed envs
        self.replay_rows = np.arange(main.num_envs, main.num_envs + replay.num_envs)
        self.render_mode = main.render_mode
        super().__init__(main.num_envs + replay.num_envs, main.observation_space, main.action_space)

    @property
    def env_time(self) -> float:
        """Wall time spent in both simulations [s]."""
        return self.main.env_time + self.replay.env_time

    @env_time.setter
    def env_time(self, value: float) -> None:
        self.main.env_time, self.replay.env_time = value, 0.0

    @property
    def env_steps(self) -> int:
        """Env steps taken by both (summed over the sub-environments)."""
        return self.main.env_steps + self.replay.env_steps

    @env_steps.setter
    def env_steps(self, value: int) -> None:
        self.main.env_steps, self.replay.env_steps = value, 0

    def reconfigure(self, overrides: Mapping[str, Any]) -> None:
        """The current level's envs run on ``overrides`` (see :meth:`OvertakeSB3VecEnv.reconfigure`)."""
        self.main.reconfigure(overrides)

    def reconfigure_replay(self, overrides: Mapping[str, Any]) -> np.ndarray:
        """The replayed envs run on ``overrides`` from now: their episodes end here and their first
        observations are returned, (n_replay, obs_dim); put them in with :func:`reset_rows`."""
        self.replay.reconfigure(overrides)
        return self.replay.reset()

    def reset(self) -> np.ndarray:
        obs = np.concatenate([self.main.reset(), self.replay.reset()])
        self.reset_infos = self.main.reset_infos + self.replay.reset_infos
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        a = np.asarray(actions)
        self.main.step_async(a[:self.n_main])
        self.replay.step_async(a[self.n_main:])

    def step_wait(self) -> VecEnvStepReturn:
        obs_m, rew_m, done_m, infos_m = self.main.step_wait()
        obs_r, rew_r, done_r, infos_r = self.replay.step_wait()
        for info in infos_r:
            info["curriculum_replay"] = True
        return (np.concatenate([obs_m, obs_r]), np.concatenate([rew_m, rew_r]),
                np.concatenate([done_m, done_r]), list(infos_m) + list(infos_r))

    def close(self) -> None:
        self.main.close()
        self.replay.close()

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        return (list(self.main.seed(seed))
                + list(self.replay.seed(None if seed is None else seed + self.n_main)))

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        method = getattr(self, method_name, None)
        if method_name.startswith("_") or not callable(method):
            raise AttributeError(f"LevelMixVecEnv has no method {method_name!r}")
        result = method(*method_args, **method_kwargs)
        return [result for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return list(self.main.get_images()) + list(self.replay.get_images())


def reset_rows(training_env: Any, model: Any, rows: np.ndarray, obs: np.ndarray) -> None:
    """Start new episodes in ``rows`` of a model's training env, whose simulations were reset below its
    wrappers (``obs``: their first raw observations): the wrappers' per-env running sums of those rows
    start again (VecMonitor's episode return and length, VecNormalize's discounted return), the
    observations are normalised as the wrappers would, and the model's next rollout starts from them."""
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    env = training_env
    wrappers = []
    while isinstance(env, VecEnv) and hasattr(env, "venv"):
        wrappers.append(env)
        env = env.venv
    out = np.asarray(obs)
    for w in reversed(wrappers):  # innermost first, as the observations travel up
        if isinstance(w, VecMonitor):
            w.episode_returns[rows] = 0.0
            w.episode_lengths[rows] = 0
        elif isinstance(w, VecNormalize):
            cast(np.ndarray, w.old_obs)[rows] = out
            w.returns[rows] = 0.0
            out = cast(np.ndarray, w.normalize_obs(out))
        else:
            raise TypeError(f"cannot reset rows below a {type(w).__name__}")
    model._last_obs[rows] = out
    model._last_episode_starts[rows] = True
