"""A natively batched vector env: ``gymnasium.make_vec("overtake/Rural-v0", num_envs=N)``.

:class:`OvertakeVectorEnv` steps the ego dynamics, traffic, collisions, rewards and observations of
all N environments as arrays, in the compiled kernels of :class:`~overtake_env.envs.core.OvertakeSim`,
the way gymnasium's ``CartPoleVectorEnv`` does. Every sub-environment is the single
:class:`~overtake_env.envs.OvertakeEnv` with the same seed, step for step and through resets:

- ``reset(seed=s)`` seeds sub-environment i with ``s + i`` (a list gives one seed each), exactly as
  ``OvertakeEnv.reset(seed=s + i)``; unseeded resets draw the episode seed from each
  sub-environment's own generator, as the single env does;
- NEXT_STEP autoreset (``metadata["autoreset_mode"]``): the step after a sub-environment
  terminated or truncated resets it, ignores its action and returns its first observation with
  reward 0 and ``terminated = truncated = False``;
- infos in gymnasium's vector format: ``info[key]`` is an (N,) array and ``info["_" + key]`` its
  mask; ``info["rewards"]`` is a dict of (N,) arrays of the reward terms.
"""

from __future__ import annotations

import operator
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from overtake_env.config import config_to_dict
from overtake_env.envs.config import as_overrides, load_env_config
from overtake_env.envs.core import INFO_KEYS, OvertakeSim
from overtake_env.envs.overtake import make_spaces
from overtake_env.envs.reward import REWARD_TERMS

__all__ = ["BatchedEpisodes", "OvertakeVectorEnv", "vector_infos"]



class BatchedEpisodes:
    """Per-sub-environment seeding shared by the vector env and the SB3 adapter.

    Each sub-environment owns a generator ``np_random[i]`` created like ``gymnasium.Env``'s
    (``seeding.np_random(seed)``); an episode seed is the reset seed when given, else a draw from it.
    """

    def __init__(self, n: int) -> None:
        self.np_random: list[np.random.Generator] = [seeding.np_random(None)[0] for _ in range(n)]

    def episode_seeds(self, idx: np.ndarray, seeds: list[int | None] | None = None) -> list[int]:
        out = []
        for k, i in enumerate(idx):
            seed = None if seeds is None else seeds[k]
            if seed is not None:
                self.np_random[i], _ = seeding.np_random(int(seed))
                out.append(int(seed))
            else:
                out.append(int(self.np_random[i].integers(2**63 - 1)))
        return out


def vector_infos(sim: OvertakeSim, terms: np.ndarray) -> dict[str, Any]:
    """The single env's info keys as (N,) arrays with gymnasium's ``_key`` masks."""
    mask = np.ones(sim.E, dtype=bool)
    out: dict[str, Any] = {}
    for key, value in sim.info_arrays().items():
        out[key] = value
        out[_MASK_KEYS[key]] = mask
    out["rewards"] = dict(zip(REWARD_TERMS, terms.T.copy(), strict=True))
    out["_rewards"] = mask
    return out


#: gymnasium's mask key of every info key
_MASK_KEYS = {key: "_" + key for key in INFO_KEYS}


class OvertakeVectorEnv(VectorEnv):
    """N overtaking environments stepped as arrays (see the module docstring).

    :param num_envs: N.
    :param scenario: ``"rural"`` or ``"highway"`` (set by the registered id).
    :param config: overrides, as for :class:`~overtake_env.envs.OvertakeEnv` (highway-env's keys
        included); ``self.config`` is the validated config of every sub-environment, readable as a nested
        mapping, and :meth:`config_dict` a plain dict of it.
    :param render_mode: None, or ``"rgb_array"``: :meth:`render` returns one (H, W, 3) frame per
        sub-environment (gymnasium's vector convention: vector ``RecordVideo`` and ``HumanRendering``
        work on it), or of the sub-environments ``render_envs`` only.
    :param max_episode_steps: truncate episodes after this many steps (sets ``episode.duration`` to
        max_episode_steps / policy_frequency when that is shorter), as ``gymnasium.make`` does.
    :param render_envs: the sub-environments :meth:`render` draws (default all).
    :param render_view: what a frame shows, as for :class:`~overtake_env.envs.OvertakeEnv`
        (:class:`~overtake_env.render.View`).
    """

    # not a ClassVar: gymnasium declares VectorEnv.metadata an instance attribute (__init__ sets render_fps)
    metadata: dict[str, Any] = {  # noqa: RUF012
        "render_modes": ["rgb_array"], "render_fps": 10, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, scenario: str = "rural", config: Mapping[str, Any] | None = None,
                 render_mode: str | None = None, max_episode_steps: int | None = None,
                 render_envs: Sequence[int] | None = None,
                 render_view: Mapping[str, Any] | None = None) -> None:
        from overtake_env.render import View  # numpy only: pygame is imported by the Renderer

        self.render_view = View.from_mapping(render_view)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array' for the batched env, got "
                             f"{render_mode!r} (a window: gymnasium.wrappers.vector.HumanRendering over it)")
        try:
            num_envs = operator.index(num_envs)
        except TypeError:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}") from None
        if num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        self.num_envs = num_envs
        self.scenario = scenario
        overrides = as_overrides(config)
        self.config = load_env_config(scenario, overrides)
        if max_episode_steps is not None:
            try:
                steps = operator.index(max_episode_steps)
            except TypeError:
                raise ValueError(f"max_episode_steps must be a positive integer, got {max_episode_steps!r}"
                                 ) from None
            duration = steps / self.config.simulation.policy_frequency
            if steps < 1 or duration < 1.0:
                raise ValueError(f"max_episode_steps = {max_episode_steps}: expected at least "
                                 f"{self.config.simulation.policy_frequency} (1 s at "
                                 f"{self.config.simulation.policy_frequency} Hz)")
            if duration < self.config.episode.duration:
                self.config = load_env_config(scenario, {**overrides, "episode.duration": duration})
        self.render_envs = (tuple(range(num_envs)) if render_envs is None
                            else tuple(int(e) for e in render_envs))
        if any(not 0 <= e < num_envs for e in self.render_envs):
            raise ValueError(f"render_envs must name sub-environments 0..{num_envs - 1}, got {render_envs!r}")
        self._renderers: dict[int, Any] = {}
        self._last_terms = np.zeros((num_envs, len(REWARD_TERMS)))
        self.metadata = {**self.metadata, "render_fps": self.config.simulation.policy_frequency}
        self.render_mode = render_mode
        self.sim = OvertakeSim(self.config, n_envs=num_envs)
        self.single_action_space, self.single_observation_space = make_spaces(self.config)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.episodes = BatchedEpisodes(num_envs)
        self.prev_done = np.zeros(num_envs, dtype=bool)
        self._started = False

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        if options:
            raise ValueError("options are not supported by the vector env; pass config= to make_vec")
        N = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * N
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(N)]
        else:
            seeds = list(seed)
            if len(seeds) != N:
                raise ValueError(f"reset(seed=...) needs {N} seeds, got {len(seeds)}")
        idx = np.arange(N)
        obs = self.sim.reset(seeds=self.episodes.episode_seeds(idx, seeds))
        self.prev_done[:] = False
        self._started = True
        return obs.copy(), vector_infos(self.sim, np.zeros((N, len(REWARD_TERMS))))

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if not self._started:
            raise RuntimeError("call reset() before step()")
        actions = self._check_actions(actions)
        restart = self.prev_done.copy()
        any_restart = bool(restart.any())
        if any_restart:
            idx = np.flatnonzero(restart)
            first_obs = self.sim.reset(restart, seeds=self.episodes.episode_seeds(idx))  # a new array
        res = self.sim.step(actions, skip=restart if any_restart else None)
        obs = res.observation
        # reward, terminated and truncated are new arrays of this step; terms is a view of the sim's
        reward = res.reward
        terminated = res.terminated
        truncated = res.truncated
        terms = res.terms.copy()
        if any_restart:
            obs[restart] = first_obs[restart]
            reward[restart] = 0.0
            terminated[restart] = False
            truncated[restart] = False
            terms[restart] = 0.0
        self.prev_done = terminated | truncated
        self._last_terms = terms
        return obs, reward, terminated, truncated, vector_infos(self.sim, terms)

    def render(self) -> tuple[np.ndarray, ...] | None:
        """(H, W, 3) uint8 frames of the sub-environments ``render_envs`` (all by default), in order;
        None without a render mode. Each sub-environment gets its own renderer on first use."""
        if self.render_mode is None:
            return None
        from overtake_env.envs.rendering import render_frames

        return render_frames(self.sim, self._last_terms, self._renderers, self.render_envs,
                             self.metadata["render_fps"], self.render_view)

    def config_dict(self) -> dict[str, Any]:
        """The configuration of every sub-environment as a plain nested dict (every key)."""
        return config_to_dict(self.config)

    def _check_actions(self, actions: Any) -> np.ndarray:
        a = np.asarray(actions)
        if self.sim.discrete:
            n = self.sim.n_actions
            if a.shape != (self.num_envs,) or not np.all((a >= 0) & (a < n) & (a == np.round(a))):
                raise ValueError(f"actions must be {self.num_envs} integers in 0..{n - 1}, got {actions!r}")
            return a.astype(np.int64)
        a = a.astype(np.float64)
        if a.shape != (self.num_envs, 2):
            raise ValueError(f"actions must have shape ({self.num_envs}, 2), got {a.shape}")
        if not np.all(np.isfinite(a)):
            bad = int(np.flatnonzero(~np.all(np.isfinite(a), axis=1))[0])
            raise ValueError(f"actions must be finite; sub-environment {bad} got {a[bad]}")
        return a

    def close_extras(self, **kwargs: Any) -> None:
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()

    def __repr__(self) -> str:
        return f"OvertakeVectorEnv({self.scenario}, num_envs={self.num_envs})"

