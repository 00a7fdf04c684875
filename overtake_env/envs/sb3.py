"""Stable-Baselines3 ``VecEnv`` over the batched simulation (imports stable_baselines3).

SB3 expects SAME_STEP autoreset: the step that ends an episode returns the first observation of
the next one, with the last observation in ``info["terminal_observation"]`` and
``info["TimeLimit.truncated"]`` telling a time-limit end from a termination. Episodes are seeded per
sub-environment exactly as :class:`~overtake_env.envs.vector.OvertakeVectorEnv` does.

    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor
    env = VecMonitor(OvertakeSB3VecEnv("overtake/Rural-v0", n_envs=64))
    PPO("MlpPolicy", env).learn(100_000)
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

import overtake_env
from overtake_env.config import apply_overrides
from overtake_env.envs.config import load_env_config
from overtake_env.envs.core import OvertakeSim
from overtake_env.envs.overtake import make_spaces
from overtake_env.envs.vector import BatchedEpisodes

__all__ = ["EPISODE_INFO_KEYS", "OvertakeSB3VecEnv"]

#: Info keys copied into the SB3 info dict of an environment whose episode ends (for VecMonitor).
EPISODE_INFO_KEYS = ("overtakes", "returns_home", "manoeuvres", "success", "collision", "collision_kind",
                     "offroad", "lost_control", "time", "time_in_oncoming", "time_out_of_home", "distance",
                     "min_ttc", "peak_lateral_accel", "pass_durations", "episode_rewards")


class OvertakeSB3VecEnv(VecEnv):
    """``n_envs`` overtaking environments as one SB3 ``VecEnv``.

    :param env_id: ``"overtake/Rural-v0"`` or ``"overtake/Highway-v0"``.
    :param n_envs: number of environments.
    :param config: overrides, as for ``gymnasium.make(env_id, config=...)``.
    :param seed: seed of the first reset (environment i gets ``seed + i``); None draws.
    """

    def __init__(self, env_id: str, n_envs: int, config: Mapping[str, Any] | None = None,
                 seed: int | None = None) -> None:
        if env_id not in overtake_env.ENV_IDS:
            raise ValueError(f"env_id must be one of {', '.join(overtake_env.ENV_IDS)}, got {env_id!r}")
        self.env_id = env_id
        self.config = load_env_config(overtake_env.ENV_IDS[env_id], dict(config or {}))
        action_space, observation_space = make_spaces(self.config)
        self.render_mode = None  # the batched env does not render
        super().__init__(n_envs, observation_space, action_space)
        self._base_overrides = dict(config or {})
        self.sim = OvertakeSim(self.config, n_envs=n_envs)
        self.episodes = BatchedEpisodes(n_envs)
        #: wall time spent in reset / step_wait [s] and env steps taken (summed over the sub-envs)
        self.env_time = 0.0
        self.env_steps = 0
        self._seeds: list[int | None] = ([seed + i for i in range(n_envs)] if seed is not None
                                         else [None] * n_envs)
        self._actions: np.ndarray | None = None

    # ------------------------------------------------------------------ VecEnv API
    def reset(self) -> np.ndarray:
        t0 = time.perf_counter()
        idx = np.arange(self.num_envs)
        obs = self.sim.reset(seeds=self.episodes.episode_seeds(idx, self._seeds))
        self._seeds = [None] * self.num_envs
        self.reset_infos = [{} for _ in range(self.num_envs)]
        self.env_time += time.perf_counter() - t0
        return obs.copy()

    def reconfigure(self, overrides: Mapping[str, Any]) -> None:
        """Run the next episodes of every sub-environment on ``config`` (given at construction) plus
        ``overrides``, e.g. a curriculum level; ``{}`` goes back to ``config`` itself (overrides do not
        accumulate). The spaces may not change; the simulation is rebuilt, so call :meth:`reset` next
        (the episodes under way end there)."""
        merged = apply_overrides(self._base_overrides, overrides)
        config = load_env_config(overtake_env.ENV_IDS[self.env_id], merged)
        if make_spaces(config) != (self.action_space, self.observation_space):
            raise ValueError("a reconfiguration may not change the action or observation space")
        self.config = config
        self.sim = OvertakeSim(config, n_envs=self.num_envs)

    def step_async(self, actions: np.ndarray) -> None:
        a = np.asarray(actions)
        if not self.sim.discrete:
            a = np.clip(a.astype(np.float64).reshape(self.num_envs, 2), -1.0, 1.0)
            if not np.all(np.isfinite(a)):
                raise ValueError("actions must be finite")
        self._actions = a

    def step_wait(self):
        t0 = time.perf_counter()
        res = self.sim.step(self._actions)
        obs = res.observation.copy()
        rewards = res.reward.astype(np.float32)
        done = res.terminated | res.truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if done.any():
            idx = np.flatnonzero(done)
            for i in idx:
                info = self.sim.info(int(i))
                infos[i] = {k: info[k] for k in EPISODE_INFO_KEYS}
                infos[i]["is_success"] = info["success"]  # SB3's convention (EvalCallback, Monitor)
                infos[i]["terminal_observation"] = obs[i].copy()
                infos[i]["TimeLimit.truncated"] = bool(res.truncated[i] and not res.terminated[i])
            first = self.sim.reset(done, seeds=self.episodes.episode_seeds(idx))
            obs[done] = first[done]
        self.env_time += time.perf_counter() - t0
        self.env_steps += self.num_envs
        return obs, rewards, done, infos

    def close(self) -> None:
        pass

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        self._seeds = [None if seed is None else seed + i for i in range(self.num_envs)]
        return self._seeds

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        raise NotImplementedError(f"OvertakeSB3VecEnv has no per-environment method {method_name!r}")

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None for _ in range(self.num_envs)]
