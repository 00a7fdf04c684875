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

import importlib
import time
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

import overtake_env
from overtake_env.config import apply_overrides
from overtake_env.envs.config import as_overrides, load_env_config
from overtake_env.envs.core import OvertakeSim
from overtake_env.envs.overtake import make_spaces
from overtake_env.envs.reward import REWARD_TERMS
from overtake_env.envs.vector import BatchedEpisodes

__all__ = ["OvertakeSB3VecEnv", "resolve_env_id"]


def resolve_env_id(env_id: str) -> tuple[str, dict[str, Any]]:
    """The scenario and base config of a Gymnasium id whose entry point is the overtaking env: a
    registered id, a user's registration of it (``gymnasium.register(..., kwargs={"scenario": ...,
    "config": ...})``) or the module syntax ``"overtake_env:overtake/Rural-v0"``.

    :raises ValueError: naming the id, when it is not registered or not this env.
    """
    name = env_id
    if ":" in name:  # "module:id": import the module that registers it, as gymnasium.make does
        module, name = name.split(":", 1)
        importlib.import_module(module)
    try:
        spec = gym.spec(name)
    except gym.error.Error as err:
        raise ValueError(f"env_id {env_id!r} is not registered ({err}); expected one of "
                         f"{', '.join(overtake_env.ENV_IDS)} or a registration of "
                         "overtake_env.envs:OvertakeEnv") from None
    entry = spec.entry_point
    entry_name = (entry if isinstance(entry, str)
                  else f"{getattr(entry, '__module__', '')}:{getattr(entry, '__qualname__', repr(entry))}")
    if entry_name.replace(".overtake:", ":") != "overtake_env.envs:OvertakeEnv":
        raise ValueError(f"env_id {env_id!r} is {entry_name}, not the overtaking env "
                         "(overtake_env.envs:OvertakeEnv)")
    kwargs = dict(spec.kwargs or {})
    return str(kwargs.get("scenario", "rural")), dict(kwargs.get("config") or {})


class OvertakeSB3VecEnv(VecEnv):
    """``n_envs`` overtaking environments as one SB3 ``VecEnv``.

    :param env_id: ``"overtake/Rural-v0"`` or ``"overtake/Highway-v0"``.
    :param n_envs: number of environments.
    :param config: overrides, as for ``gymnasium.make(env_id, config=...)``.
    :param seed: seed of the first reset (environment i gets ``seed + i``); None draws.
    :param render_mode: None or ``"rgb_array"``: ``get_images()`` (and so SB3's ``render()`` and
        ``VecVideoRecorder``) draws every sub-environment.
    :param render_view: what a frame shows, as for ``gymnasium.make(env_id, render_view=...)``
        (:class:`~overtake_env.render.View`).

    Infos are those of the single env, for every sub-environment at every step (with ``rewards``, the
    reward terms of the step), plus SB3's ``terminal_observation``, ``TimeLimit.truncated`` and
    ``is_success`` where an episode ends.
    """

    def __init__(self, env_id: str, n_envs: int, config: Mapping[str, Any] | None = None,
                 seed: int | None = None, render_mode: str | None = None,
                 render_view: Mapping[str, Any] | None = None) -> None:
        from overtake_env.render import View  # numpy only: pygame is imported by the Renderer

        self.render_view = View.from_mapping(render_view)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.env_id = env_id
        self.scenario, registered = resolve_env_id(env_id)
        self._base_overrides = apply_overrides(registered, as_overrides(config))
        self.config = load_env_config(self.scenario, self._base_overrides)
        action_space, observation_space = make_spaces(self.config)
        self.render_mode = render_mode
        super().__init__(n_envs, observation_space, action_space)
        self._renderers: dict[int, Any] = {}
        self._last_terms = np.zeros((n_envs, len(REWARD_TERMS)))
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
        config = load_env_config(self.scenario, merged)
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

    def step_wait(self) -> VecEnvStepReturn:
        t0 = time.perf_counter()
        res = self.sim.step(self._actions)
        obs = res.observation.copy()
        rewards = res.reward.astype(np.float32)
        done = res.terminated | res.truncated
        self._last_terms = res.terms.copy()
        infos = self.sim.infos()
        terms = self._last_terms.tolist()
        time_limit = (res.truncated & ~res.terminated).tolist()
        for i, info in enumerate(infos):
            info["rewards"] = dict(zip(REWARD_TERMS, terms[i], strict=True))
            info["TimeLimit.truncated"] = time_limit[i]  # as DummyVecEnv gives it, every step
        if done.any():
            idx = np.flatnonzero(done)
            for e in idx:
                infos[e]["is_success"] = infos[e]["success"]  # SB3's convention (EvalCallback, Monitor)
                infos[e]["terminal_observation"] = obs[e].copy()
            first = self.sim.reset(done, seeds=self.episodes.episode_seeds(idx))
            obs[done] = first[done]
        self.env_time += time.perf_counter() - t0
        self.env_steps += self.num_envs
        return obs, rewards, done, infos

    def close(self) -> None:
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        self._seeds = [None if seed is None else seed + i for i in range(self.num_envs)]
        return self._seeds

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        """The sub-environments are rows of one simulation: a method of the adapter (e.g.
        ``reconfigure``) is called once and its result given for each index."""
        method = getattr(self, method_name, None)
        if method_name.startswith("_") or not callable(method):
            raise AttributeError(f"OvertakeSB3VecEnv has no method {method_name!r}")
        result = method(*method_args, **method_kwargs)
        return [result for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        """(H, W, 3) frames of every sub-environment with ``render_mode="rgb_array"`` (else None)."""
        if self.render_mode is None:
            return [None for _ in range(self.num_envs)]
        from overtake_env.envs.rendering import render_frames

        return list(render_frames(self.sim, self._last_terms, self._renderers, range(self.num_envs),
                                  self.config.simulation.policy_frequency, self.render_view))
