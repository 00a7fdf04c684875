"""Training configuration, vectorised environments and Stable-Baselines3 agents built from it.

A train config (``configs/train/<name>.yaml``) is validated as a whole by :func:`load_train_config`
before anything is trained: its own keys (:class:`TrainConfig`), the env config it carries (through
:func:`overtake_env.envs.load_env_config`), the SB3 constructor keywords of ``algo_kwargs`` (against
the signature of the algorithm class) and the pairing of algorithm and action space. Every problem
raises one :class:`~overtake_env.ConfigError` naming the file, the key and the value.

Episode seeds: training env ``rank`` of ``n_envs`` plays the seeds ``seed + rank``,
``seed + rank + n_envs``, ... (one per episode); the evaluation env cycles through the held-out
seeds ``eval_seed`` .. ``eval_seed + eval_episodes − 1``, so every periodic evaluation sees the same
episodes and the best model is chosen on traffic never trained on.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import inspect
import math
import os
import time
import typing
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Literal

import gymnasium as gym

import overtake_env
from overtake_env.config import (
    ConfigError,
    apply_overrides,
    build,
    config_to_dict,
    read_layered,
    spec,
    with_base,
)
from overtake_env.envs import EnvConfig, load_env_config

from .pretrain import PretrainConfig

__all__ = ["ALGORITHMS", "EnvStepTimer", "EpisodeSeeds", "PolicyKwargs", "TrainConfig", "env_config_of",
           "find_run_config", "held_out_eval_callback", "load_train_config", "make_env", "make_model",
           "make_vec_env", "resolve_train_config"]


class _Lazy(Mapping[str, Any]):
    """``{"ppo": PPO, ...}`` importing stable_baselines3 on first use (keeps imports light)."""

    _names: ClassVar[dict[str, str]] = {"ppo": "PPO", "sac": "SAC", "td3": "TD3", "dqn": "DQN"}

    def __getitem__(self, key: str) -> Any:
        import stable_baselines3

        return getattr(stable_baselines3, self._names[key])

    def __iter__(self):
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)


#: The supported algorithms, by config name.
ALGORITHMS: Mapping[str, Any] = _Lazy()
#: Which action type each algorithm accepts.
ACTION_TYPES = {"ppo": ("continuous", "lateral", "discrete", "manoeuvre"), "sac": ("continuous", "lateral"),
                "td3": ("continuous", "lateral"), "dqn": ("discrete", "manoeuvre")}
#: Constructor arguments set by train.py itself, not by ``algo_kwargs``.
RESERVED_KWARGS = ("self", "policy", "env", "policy_kwargs", "seed", "tensorboard_log", "verbose", "device",
                   "_init_setup_model", "action_noise")


@dataclass(frozen=True, kw_only=True)
class PolicyKwargs:
    """Network of the policy (and of the critics / Q-networks, which use the same layers)."""

    net_arch: tuple[int, ...] = spec(lo=1, hi=4096, doc="hidden layer sizes")
    activation: Literal["tanh", "relu"] = spec(doc="activation of the hidden layers")
    ortho_init: bool = spec(doc="orthogonal initialisation (PPO only)")
    log_std_init: float | None = spec(lo=-5.0, hi=2.0,
                                      doc="initial log std of the Gaussian policy (PPO, SAC; null: SB3's)")
    action_log_std: tuple[float, ...] | None = spec(
        lo=-5.0, hi=2.0, doc="PPO: initial log std per action dimension, e.g. [-2.5, -1.0] for "
                                   "[steer, pedal] (overrides log_std_init; null: all alike)")
    min_action_log_std: tuple[float, ...] | None = spec(
        lo=-5.0, hi=2.0, doc="PPO: floor of the log std per action dimension, restored before every "
                                   "rollout, e.g. [-2.5, -5.0] keeps steering noise (null: none)")
    bounded_mean: bool = spec(doc="PPO on Box actions: tanh on the Gaussian's mean, which then stays "
                                  "inside [-1, 1] (agents/policies.py)")


@dataclass(frozen=True, kw_only=True)
class CurriculumConfig:
    """Training on easier versions of the task first (``levels: []``: none). Validation and evaluation
    always use the full task (``env_config``)."""

    levels: tuple[dict, ...] = spec(doc="env config overrides of each level, easiest first; the last "
                                            "is usually {} (the full task)")
    advance_at: float = spec(lo=0.0, hi=1.0,
                             doc="next level when the training success rate reaches this")
    max_failures: float = spec(lo=0.0, hi=1.0,
                               doc="... and the share of those episodes that ended in a collision, off the "
                                   "road or out of control is at most this (1: success alone decides)")
    window: int = spec(lo=1, hi=100_000, doc="training episodes the success rate is taken over")
    min_steps: int = spec(lo=0, hi=1e10, doc="env steps spent on a level at least")
    demote_below: float = spec(lo=0.0, hi=1.0,
                               doc="back to the previous level when, after min_steps on a level and a full "
                                   "window, the success rate is below this (a policy that stopped passing "
                                   "relearns it where it last could; 0: never)")
    restart_after: int = spec(lo=0, hi=1e10,
                              doc="[env steps] on one level without moving on, after which the policy, "
                                  "its optimiser and the VecNormalize statistics go back to where they were "
                                  "when the level began, and training goes on there with a fresh stream of "
                                  "episodes and action noise (a stall on a level is one run's stream, not "
                                  "its policy: docs/learning.md; the steps spent count towards the budget; "
                                  "no restart once less than restart_after steps of the budget are left, "
                                  "where the fresh try would be cut short; 0: never)")
    replay: float = spec(lo=0.0, hi=0.5,
                         doc="share of the training envs kept on an earlier level, drawn uniformly from "
                             "replay_from .. level - 1 and redrawn once each of them has ended an episode "
                             "there (against forgetting what the earlier levels taught; their episodes do "
                             "not count towards advancing; 0: none)")
    replay_from: int = spec(lo=0, hi=1000, doc="first level the replayed envs are drawn from")


@dataclass(frozen=True, kw_only=True)
class TrainConfig:
    """Everything ``train.py`` reads. Frequencies count environment steps summed over the workers."""

    algo: Literal["ppo", "sac", "td3", "dqn"] = spec(doc="Stable-Baselines3 algorithm")
    env_id: str = spec(doc="registered env id")
    env_config: dict = spec(doc="overrides of configs/env/<scenario>.yaml, given to gymnasium.make")
    total_timesteps: int = spec(lo=1, hi=1e10, doc="training budget [env steps]")
    n_envs: int = spec(lo=1, hi=256, doc="parallel training environments")
    vec_env: Literal["subproc", "dummy", "batched"] = spec(
        doc="SubprocVecEnv (n_envs > 1), DummyVecEnv, or the batched vector env")
    seed: int = spec(lo=0, hi=2**31 - 1, doc="seed of the model and of the training episodes")
    eval_seed: int = spec(lo=0, hi=2**31 - 1, doc="first held-out evaluation seed")
    eval_freq: int = spec(lo=0, hi=1e10, doc="evaluate every this many steps (0: never)")
    eval_episodes: int = spec(lo=1, hi=10_000, doc="held-out episodes per evaluation")
    checkpoint_freq: int = spec(lo=0, hi=1e10,
                                doc="save a checkpoint every this many steps (0: never)")
    normalize_reward: bool = spec(doc="VecNormalize the reward (scaled by a running return std)")
    normalize_observation: bool = spec(doc="VecNormalize the observation (running mean and std, "
                                                  "saved with the model and applied by agents.evaluate)")
    normalize_epsilon: float = spec(lo=1e-12, hi=1.0, doc="ε of VecNormalize: x / sqrt(var + ε); a "
                                    "larger ε bounds how far a feature that did not vary so far is "
                                    "amplified when it does (the first oncoming vehicle of a curriculum)")
    normalize_warmup_steps: int = spec(
        lo=0, hi=1e8, unit="env steps",
        doc="before training, this many env steps of uniformly random actions on the train config's own "
            "env config (the full task, not a curriculum level; seeds from 2 000 000 000 down) set the "
            "observation statistics (0: they start empty; needs normalize_observation)")
    normalize_freeze_observation: bool = spec(
        doc="keep the observation statistics fixed during training (those of the warm-up, or of the run "
            "resumed); the return statistics still update")
    curriculum: CurriculumConfig = spec()
    action_noise: float | None = spec(lo=0.0, hi=2.0,
                                      doc="std of Gaussian action noise (SAC/TD3), in action units")
    policy: str = spec(doc="SB3 policy class name")
    policy_kwargs: PolicyKwargs = spec()
    pretrain: PretrainConfig = spec()
    algo_kwargs: dict = spec(doc="keyword arguments of the SB3 constructor (learning_rate, ...)")
    lr_schedule: Literal["constant", "linear", "last_level_linear"] = spec(
        doc="algo_kwargs.learning_rate constant, or decaying linearly to 0 over the budget, or "
            "(last_level_linear) constant on the curriculum's levels before its last and from there "
            "decaying linearly to 0 over the steps left (without a curriculum: as linear)")
    device: str = spec(doc="torch device")
    progress_bar: bool = spec(doc="tqdm bar with live return and overtake success")
    stats_window: int = spec(lo=1, hi=100_000, doc="episodes in the live statistics")

    def _check(self) -> None:
        if self.env_id not in overtake_env.ENV_IDS:
            raise ConfigError("unknown env id", key="env_id", value=self.env_id,
                              expected="one of " + ", ".join(overtake_env.ENV_IDS))
        for key in ("normalize_warmup_steps", "normalize_freeze_observation"):
            if getattr(self, key) and not self.normalize_observation:
                raise ConfigError("observation statistics need normalize_observation: true", key=key,
                                  value=getattr(self, key),
                                  expected="0 / false, or normalize_observation: true")


def env_config_of(cfg: TrainConfig, overrides: Mapping[str, Any] | None = None) -> EnvConfig:
    """The validated env config a train config trains on (plus ``overrides``)."""
    data = apply_overrides(cfg.env_config, overrides) if overrides else cfg.env_config
    return load_env_config(overtake_env.ENV_IDS[cfg.env_id], data)


def _suggest(key: str, known: Sequence[str]) -> str:
    close = difflib.get_close_matches(key, known, n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


#: Ranges of the SB3 constructor arguments a config may set: key -> (kind, low, high, low open),
#: kind "int" or "float" (a number; a schedule string is not accepted), bounds inclusive unless open.
ALGO_KWARG_RANGES: dict[str, tuple[str, float, float, bool]] = {
    "learning_rate": ("float", 0.0, 1.0, True), "gamma": ("float", 0.0, 1.0, False),
    "gae_lambda": ("float", 0.0, 1.0, False), "clip_range": ("float", 0.0, 10.0, True),
    "clip_range_vf": ("float", 0.0, 1e6, True), "ent_coef": ("float", 0.0, 10.0, False),
    "vf_coef": ("float", 0.0, 100.0, False), "max_grad_norm": ("float", 0.0, 1e6, True),
    "target_kl": ("float", 0.0, 100.0, True), "n_steps": ("int", 1, 1e7, False),
    "batch_size": ("int", 1, 1e7, False), "n_epochs": ("int", 1, 1e4, False),
    "buffer_size": ("int", 1, 1e9, False), "learning_starts": ("int", 0, 1e9, False),
    "tau": ("float", 0.0, 1.0, True), "train_freq": ("int", 1, 1e7, False),
    "gradient_steps": ("int", -1, 1e6, False), "target_update_interval": ("int", 1, 1e9, False),
    "exploration_fraction": ("float", 0.0, 1.0, False), "exploration_initial_eps": ("float", 0.0, 1.0, False),
    "exploration_final_eps": ("float", 0.0, 1.0, False), "policy_delay": ("int", 1, 1e6, False),
    "target_policy_noise": ("float", 0.0, 10.0, False), "target_noise_clip": ("float", 0.0, 10.0, False),
}


def _check_algo_kwarg(key: str, value: Any, source: str) -> None:
    """A known SB3 argument must be a finite number of its kind inside its range (checked before
    anything is built: a NaN discount or a negative epoch count would only fail, or silently train
    nothing, minutes later)."""
    if key not in ALGO_KWARG_RANGES or value is None:
        return
    if key == "ent_coef" and isinstance(value, str) and value.startswith("auto"):
        return  # SAC's learnt entropy coefficient
    kind, lo, hi, lo_open = ALGO_KWARG_RANGES[key]
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if kind == "int":
        ok = number and float(value).is_integer()
        expected = f"an integer in [{lo:g}, {hi:g}]"
    else:
        ok = number and math.isfinite(value)
        expected = f"a number in {'(' if lo_open else '['}{lo:g}, {hi:g}]"
    if ok:
        ok = (value > lo if lo_open else value >= lo) and value <= hi
    if not ok:
        raise ConfigError("out of range" if number else "wrong type", source=source, key=f"algo_kwargs.{key}",
                          value=value, expected=expected)


def _validate(cfg: TrainConfig, source: str) -> None:
    """Cross-checks that need the env config and the SB3 class."""
    try:
        env_cfg = env_config_of(cfg)
    except ConfigError as err:
        key = f"env_config.{err.key}" if err.key else "env_config"
        raise ConfigError(err.message, source=f"{source} (env_config over {err.source})", key=key,
                          value=err.value, expected=err.expected) from None
    if env_cfg.action.type not in ACTION_TYPES[cfg.algo]:
        raise ConfigError(f"{cfg.algo} cannot drive the {env_cfg.action.type} action", source=source,
                          key="env_config.action.type", value=env_cfg.action.type,
                          expected=" or ".join(ACTION_TYPES[cfg.algo]))
    if cfg.vec_env == "batched" and not _batched_available():
        raise ConfigError("the batched vector env is not available yet (overtake_env.envs.sb3 is "
                          "missing)", source=source, key="vec_env", value=cfg.vec_env,
                          expected="subproc or dummy")
    algo_cls = ALGORITHMS[cfg.algo]
    params = inspect.signature(algo_cls.__init__).parameters
    allowed = [p for p in params if p not in RESERVED_KWARGS]
    for key in cfg.algo_kwargs:
        if key in RESERVED_KWARGS:
            raise ConfigError("set by train.py, not by algo_kwargs", source=source, key=f"algo_kwargs.{key}",
                              value=cfg.algo_kwargs[key],
                              expected="a top-level key (seed, policy_kwargs, action_noise, ...)")
        if key not in params:
            raise ConfigError(f"not an argument of {algo_cls.__name__}{_suggest(key, allowed)}",
                              source=source, key=f"algo_kwargs.{key}", value=cfg.algo_kwargs[key],
                              expected="one of " + ", ".join(allowed))
    for key, value in cfg.algo_kwargs.items():
        _check_algo_kwarg(key, value, source)
    gaussian = env_cfg.action.type in ("continuous", "lateral")
    if cfg.policy_kwargs.action_log_std is not None and (cfg.algo != "ppo" or not gaussian):
        raise ConfigError("only for PPO's Gaussian policy on continuous actions", source=source,
                          key="policy_kwargs.action_log_std", value=list(cfg.policy_kwargs.action_log_std),
                          expected="null")
    floor = cfg.policy_kwargs.min_action_log_std
    if floor is not None and (cfg.algo != "ppo" or not gaussian or cfg.algo_kwargs.get("use_sde")):
        raise ConfigError("only for PPO's Gaussian policy on continuous actions, without gSDE", source=source,
                          key="policy_kwargs.min_action_log_std", value=list(floor), expected="null")
    if cfg.policy_kwargs.bounded_mean and (cfg.algo != "ppo" or not gaussian or cfg.policy != "MlpPolicy"):
        raise ConfigError("only for PPO's Gaussian MlpPolicy on Box actions", source=source,
                          key="policy_kwargs.bounded_mean", value=True, expected="false")
    if cfg.policy_kwargs.log_std_init is not None and cfg.algo not in ("ppo", "sac"):
        raise ConfigError("only for the Gaussian policies of PPO and SAC", source=source,
                          key="policy_kwargs.log_std_init", value=cfg.policy_kwargs.log_std_init,
                          expected="null for " + cfg.algo)
    if cfg.pretrain.demo_steps and cfg.algo != "ppo":
        raise ConfigError("behaviour cloning initialises PPO's actor-critic policy only", source=source,
                          key="pretrain.demo_steps", value=cfg.pretrain.demo_steps,
                          expected="0 for " + cfg.algo)
    gamma = float(cfg.algo_kwargs.get("gamma", params["gamma"].default))
    if env_cfg.reward.K_progress > 0 and abs(env_cfg.reward.progress_gamma - gamma) > 1e-12:
        raise ConfigError("the progress shaping leaves the optimal policy unchanged only with the agent's "
                          f"discount (algo_kwargs.gamma = {gamma})", source=source,
                          key="env_config.reward.progress_gamma", value=env_cfg.reward.progress_gamma,
                          expected=f"{gamma}")
    for i, level in enumerate(cfg.curriculum.levels):
        try:
            env_config_of(cfg, level)
        except ConfigError as err:
            raise ConfigError(err.message, source=source, key=f"curriculum.levels[{i}].{err.key}",
                              value=err.value, expected=err.expected) from None
    if cfg.curriculum.levels and cfg.vec_env != "batched":
        raise ConfigError("a curriculum needs the batched env", source=source, key="vec_env",
                          value=cfg.vec_env, expected="batched")
    if cfg.curriculum.replay > 0:
        if not cfg.curriculum.levels:
            raise ConfigError("replaying earlier levels needs a curriculum", source=source,
                              key="curriculum.replay", value=cfg.curriculum.replay,
                              expected="0 without curriculum.levels")
        if cfg.n_envs < 2:
            raise ConfigError("replaying earlier levels needs at least 2 training envs", source=source,
                              key="curriculum.replay", value=cfg.curriculum.replay,
                              expected=f"0 with n_envs = {cfg.n_envs}")
        if cfg.curriculum.replay_from >= len(cfg.curriculum.levels) - 1:
            raise ConfigError("replay_from must name a level before the last", source=source,
                              key="curriculum.replay_from", value=cfg.curriculum.replay_from,
                              expected=f"0 .. {len(cfg.curriculum.levels) - 2}")
    if cfg.curriculum.restart_after > 0:
        if cfg.algo != "ppo":
            raise ConfigError("restarting a level restores PPO's policy and optimiser state only",
                              source=source, key="curriculum.restart_after",
                              value=cfg.curriculum.restart_after, expected="0 for " + cfg.algo)
        if cfg.curriculum.restart_after <= cfg.curriculum.min_steps:
            raise ConfigError("a level restarted before min_steps could never be passed", source=source,
                              key="curriculum.restart_after", value=cfg.curriculum.restart_after,
                              expected=f"0 or more than curriculum.min_steps = {cfg.curriculum.min_steps}")
    if cfg.action_noise is not None and cfg.algo not in ("sac", "td3"):
        raise ConfigError("action noise is for the off-policy continuous algorithms", source=source,
                          key="action_noise", value=cfg.action_noise, expected="null for " + cfg.algo)


def replay_env_count(cfg: TrainConfig) -> int:
    """Training envs kept on an earlier curriculum level: ``curriculum.replay`` of ``n_envs``, rounded,
    at least 1 when the share is above 0 and at most ``n_envs - 1``."""
    if cfg.curriculum.replay <= 0:
        return 0
    return min(max(round(cfg.curriculum.replay * cfg.n_envs), 1), cfg.n_envs - 1)


def _batched_available() -> bool:
    import importlib.util

    try:
        return importlib.util.find_spec("overtake_env.envs.sb3") is not None
    except ImportError:
        return False


def resolve_train_config(data: Mapping[str, Any], overrides: Sequence[str] | Mapping[str, Any] | None = None,
                         source: str = "<dict>") -> TrainConfig:
    """Validate a train config mapping (plus ``--set`` overrides) completely; see the module doc.

    The mapping is merged over its base (``extends``, by default ``configs/train/base.yaml``) first:
    a train config says only what differs from the base."""
    data = with_base("train", data)
    if overrides:
        data = apply_overrides(data, overrides)
        source = f"{source} + --set"
    cfg = build(TrainConfig, data, source=source)
    _validate(cfg, source)
    return cfg


def load_train_config(path: str | os.PathLike[str],
                      overrides: Sequence[str] | Mapping[str, Any] | None = None) -> TrainConfig:
    """Read ``configs/train/<name>.yaml`` (a path or a bare name) and validate it.

    :raises ConfigError: on any bad key or value, before anything is built.
    """

    data, source = read_layered("train", path)
    return resolve_train_config({**data, "extends": None}, overrides, source=source)


def train_config_to_dict(cfg: TrainConfig) -> dict[str, Any]:
    """YAML-safe mapping of ``cfg`` (what the run directory stores as ``config.yaml``)."""
    return config_to_dict(cfg)


def find_run_config(model_path: str | os.PathLike[str]) -> Path | None:
    """``config.yaml`` of the run a model or checkpoint belongs to, if any."""
    path = Path(model_path).resolve()
    for folder in (path.parent, path.parent.parent):
        if (folder / "config.yaml").is_file():
            return folder / "config.yaml"
    return None


# ---------------------------------------------------------------------------------------------- envs
class EpisodeSeeds(gym.Wrapper):
    """Reset every episode from an explicit seed: ``first``, ``first + stride``, ... .

    With ``cycle`` the sequence restarts after that many episodes (the evaluation env: the same held-out
    episodes at every evaluation). A seed passed to ``reset`` restarts the sequence there.

    :param env: the env to wrap.
    :param first: seed of the first episode.
    :param stride: step between consecutive seeds (n_envs for training workers).
    :param cycle: restart after this many episodes (None: never).
    """

    def __init__(self, env: gym.Env, first: int, stride: int = 1, cycle: int | None = None) -> None:
        super().__init__(env)
        self.first, self.stride, self.cycle = int(first), int(stride), cycle
        self.episode = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Any, dict[str, Any]]:
        if seed is not None:
            self.first, self.episode = int(seed), 0
        if self.cycle is not None and self.episode >= self.cycle:
            self.episode = 0
        episode_seed = self.first + self.stride * self.episode
        self.episode += 1
        return self.env.reset(seed=episode_seed, options=options)


class EnvStepTimer(gym.Wrapper):
    """Accumulates the wall time spent in ``env.step`` and ``env.reset`` (attribute ``env_time`` [s])."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.env_time = 0.0
        self.env_steps = 0

    def step(self, action):
        t0 = time.perf_counter()
        out = self.env.step(action)
        self.env_time += time.perf_counter() - t0
        self.env_steps += 1
        return out

    def reset(self, **kwargs):
        t0 = time.perf_counter()
        out = self.env.reset(**kwargs)
        self.env_time += time.perf_counter() - t0
        return out


def _without_sigint(thunk: Callable[[], gym.Env]) -> gym.Env:
    """``thunk()`` in a SubprocVecEnv worker that ignores SIGINT from then on. A Ctrl-C reaches the
    whole process group: the training (main process) stops at the next step and saves a checkpoint
    (``agents.training.stop_on_sigint``), which needs the workers; a worker ending on the signal would
    break that step. The workers end when the main process closes the env, or dies."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    return thunk()


def make_env(env_id: str, env_config: Mapping[str, Any], first_seed: int, stride: int = 1,
             cycle: int | None = None, render_mode: str | None = None, timer: bool = False
             ) -> Callable[[], gym.Env]:
    """A picklable thunk that builds one env in the process that calls it (a SubprocVecEnv worker):
    it limits torch to one thread, imports ``overtake_env`` there (registration) and wraps the env
    in :class:`EpisodeSeeds` (and :class:`EnvStepTimer` with ``timer``)."""
    config = dict(env_config)

    def _thunk() -> gym.Env:
        import torch

        torch.set_num_threads(1)
        import overtake_env  # noqa: F401  (registers the ids in this process)

        env = gym.make(env_id, config=config, render_mode=render_mode)
        if timer:
            env = EnvStepTimer(env)
        return EpisodeSeeds(env, first_seed, stride, cycle)

    return _thunk


def make_vec_env(cfg: TrainConfig, *, n_envs: int | None = None, first_seed: int | None = None,
                 cycle: int | None = None, kind: str | None = None, timer: bool = False,
                 env_overrides: Mapping[str, Any] | None = None, replay_envs: int = 0) -> Any:
    """The VecMonitor-wrapped vector env of ``cfg`` (training seeds unless ``first_seed`` is given).

    :param n_envs: number of envs (default ``cfg.n_envs``).
    :param first_seed: first episode seed (default ``cfg.seed``); env ``rank`` starts at
        ``first_seed + rank`` and steps by ``n_envs``.
    :param cycle: per-env episode count after which the seeds repeat (evaluation).
    :param kind: ``subproc``, ``dummy`` or ``batched`` (default ``cfg.vec_env``; ``subproc`` with one
        env falls back to ``dummy``).
    :param timer: wrap each env in :class:`EnvStepTimer`.
    :param env_overrides: merged over ``cfg.env_config``.
    :param replay_envs: the last this many of the batched envs are a second simulation, for the
        curriculum's replayed level (:class:`agents.level_mix.LevelMixVecEnv`).
    """
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv, VecMonitor

    n = cfg.n_envs if n_envs is None else n_envs
    first = cfg.seed if first_seed is None else first_seed
    kind = cfg.vec_env if kind is None else kind
    env_config = apply_overrides(cfg.env_config, env_overrides) if env_overrides else dict(cfg.env_config)
    if kind == "batched":
        if not _batched_available():
            raise ConfigError("the batched vector env is not available yet", key="vec_env", value=kind,
                              expected="subproc or dummy")
        # The batched simulation as one SB3 VecEnv (overtake_env.envs.sb3, the other engineer's adapter);
        # its episodes are seeded by SB3's env.seed(seed) (model seed), not by EpisodeSeeds.
        from overtake_env.envs.sb3 import OvertakeSB3VecEnv

        main = OvertakeSB3VecEnv(cfg.env_id, n_envs=n - replay_envs, config=env_config)
        venv: VecEnv = main
        if replay_envs:
            from .level_mix import LevelMixVecEnv

            venv = LevelMixVecEnv(main, OvertakeSB3VecEnv(cfg.env_id, n_envs=replay_envs, config=env_config))
        venv.seed(first)
        return VecMonitor(venv, info_keywords=("overtakes", "collision", "returns_home"))
    thunks = [make_env(cfg.env_id, env_config, first + rank, n, cycle, timer=timer) for rank in range(n)]
    # SubprocVecEnv (forkserver): each worker builds its env with gymnasium.make and registers on its own
    if kind == "subproc" and n > 1:
        venv = SubprocVecEnv([functools.partial(_without_sigint, thunk) for thunk in thunks])
    else:
        venv = DummyVecEnv(thunks)
    return VecMonitor(venv, info_keywords=("overtakes", "collision", "returns_home"))


def held_out_eval_callback(cfg: TrainConfig, eval_env: Any, run_dir: str | os.PathLike[str]) -> Any:
    """SB3 ``EvalCallback`` every ``eval_freq`` steps on the held-out seeds ``eval_seed`` ..
    ``eval_seed + eval_episodes − 1`` (the same episodes every time), keeping ``best_model.zip``."""
    from stable_baselines3.common.callbacks import EvalCallback

    class HeldOutEval(EvalCallback):
        def _on_step(self) -> bool:
            if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
                self.eval_env.seed(cfg.eval_seed)
            return super()._on_step()

    return HeldOutEval(eval_env, n_eval_episodes=cfg.eval_episodes,
                       eval_freq=max(cfg.eval_freq // cfg.n_envs, 1), best_model_save_path=str(run_dir),
                       log_path=str(run_dir), deterministic=True, verbose=0)


# --------------------------------------------------------------------------------------------- model
@dataclass(frozen=True)
class LinearSchedule:
    """A learning rate decaying linearly from ``initial`` to 0 (SB3 passes the remaining progress,
    1 at the start, 0 at the end); a picklable class, so that saved models load anywhere."""

    initial: float

    def __call__(self, progress_remaining: float) -> float:
        return self.initial * progress_remaining


@dataclass
class LastLevelSchedule:
    """A learning rate constant at ``initial`` until the curriculum's last level begins, then
    decaying linearly to 0 at the end of the budget (``lr_schedule: last_level_linear``).

    ``decay_from`` is SB3's remaining progress (1 at the start, 0 at the end) when the last level
    began, None before; the curriculum sets it (:func:`agents.training.curriculum_callback`), also
    on a resumed run from its level history. Picklable, like :class:`LinearSchedule`."""

    initial: float
    decay_from: float | None = None

    def __call__(self, progress_remaining: float) -> float:
        if self.decay_from is None or self.decay_from <= 0.0:
            return self.initial
        return self.initial * min(progress_remaining / self.decay_from, 1.0)


def policy_kwargs_of(cfg: TrainConfig) -> dict[str, Any]:
    """The ``policy_kwargs`` of the SB3 constructor for ``cfg`` (:func:`make_model`; the safe loader
    of :mod:`agents.safe_load` rebuilds a saved model's with it)."""
    import torch

    pk = cfg.policy_kwargs
    out: dict[str, Any] = {"net_arch": list(pk.net_arch),
                           "activation_fn": {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}[pk.activation]}
    if cfg.algo == "ppo":
        out["ortho_init"] = pk.ortho_init
    if pk.log_std_init is not None:
        out["log_std_init"] = pk.log_std_init
    return out


def algo_kwargs_of(cfg: TrainConfig, action_space: Any) -> dict[str, Any]:
    """The keyword arguments of the SB3 constructor for ``cfg`` beyond the policy: ``algo_kwargs``
    (lists as tuples), ``learning_rate`` as a :class:`LinearSchedule` with ``lr_schedule: linear`` (or
    a :class:`LastLevelSchedule` with ``last_level_linear`` and a curriculum), and
    Gaussian ``action_noise`` on ``action_space`` (:func:`make_model`; the safe loader rebuilds a saved
    model's schedules with it)."""
    import numpy as np

    algo_cls = ALGORITHMS[cfg.algo]
    kwargs = {k: tuple(v) if isinstance(v, list) else v for k, v in cfg.algo_kwargs.items()}
    if cfg.lr_schedule != "constant":  # SB3 calls a schedule with the progress remaining, 1 -> 0
        lr0 = float(kwargs.get("learning_rate", inspect.signature(algo_cls.__init__).parameters[
            "learning_rate"].default))
        if cfg.lr_schedule == "linear" or not cfg.curriculum.levels:
            kwargs["learning_rate"] = LinearSchedule(lr0)
        else:  # last_level_linear: the curriculum starts the decay
            kwargs["learning_rate"] = LastLevelSchedule(lr0)
    if cfg.action_noise is not None:
        from stable_baselines3.common.noise import NormalActionNoise

        dim = action_space.shape[0]
        kwargs["action_noise"] = NormalActionNoise(np.zeros(dim), cfg.action_noise * np.ones(dim))
    return kwargs


def policy_class_of(cfg: TrainConfig) -> type:
    """The policy class of ``cfg``: SB3's alias ``cfg.policy`` of the algorithm, or
    :class:`~agents.policies.BoundedMeanPolicy` with ``policy_kwargs.bounded_mean``."""
    if cfg.policy_kwargs.bounded_mean:
        from .policies import BoundedMeanPolicy

        return BoundedMeanPolicy
    return ALGORITHMS[cfg.algo].policy_aliases[cfg.policy]


def make_model(cfg: TrainConfig, env: Any, tensorboard_log: str | None = None, verbose: int = 0) -> Any:
    """The SB3 model of ``cfg`` on the vector env ``env``.

    :raises ConfigError: when SB3 rejects a value of ``algo_kwargs`` (named in the message).
    """
    import torch

    algo_cls = ALGORITHMS[cfg.algo]
    pk = cfg.policy_kwargs
    policy_kwargs = policy_kwargs_of(cfg)
    kwargs = algo_kwargs_of(cfg, env.action_space)
    policy = policy_class_of(cfg)
    try:
        model = algo_cls(policy, env, policy_kwargs=policy_kwargs, seed=cfg.seed, device=cfg.device,
                         tensorboard_log=tensorboard_log, verbose=verbose, **kwargs)
    except (TypeError, ValueError, AssertionError) as err:
        raise ConfigError(f"{algo_cls.__name__} rejected the configuration: {err}", key="algo_kwargs",
                          value=cfg.algo_kwargs) from None
    if pk.action_log_std is not None:
        log_std = model.policy.log_std
        if log_std.shape[-1] != len(pk.action_log_std):
            raise ConfigError("one value per action dimension", key="policy_kwargs.action_log_std",
                              value=list(pk.action_log_std), expected=f"{log_std.shape[-1]} values")
        with torch.no_grad():
            log_std.copy_(torch.as_tensor(pk.action_log_std, dtype=log_std.dtype).expand_as(log_std))
    if pk.min_action_log_std is not None and model.policy.log_std.shape[-1] != len(pk.min_action_log_std):
        raise ConfigError("one value per action dimension", key="policy_kwargs.min_action_log_std",
                          value=list(pk.min_action_log_std),
                          expected=f"{model.policy.log_std.shape[-1]} values")
    return model


def fields_doc() -> str:
    """One line per train config key: name, default, description (for ``train.py --help``); the keys
    of nested sections (``policy_kwargs``, ``pretrain``) as ``section.key``."""

    def lines(cls: type, prefix: str = "") -> list[str]:
        out = []
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            default = f.default if f.default is not dataclasses.MISSING else (
                f.default_factory() if f.default_factory is not dataclasses.MISSING else "")
            section = type(default) if dataclasses.is_dataclass(default) else hints.get(f.name)
            if isinstance(section, type) and dataclasses.is_dataclass(section):  # e.g. curriculum
                summary = (section.__doc__ or "").strip().splitlines()[0]
                out.append(f"  {prefix + f.name:<26} {'':<12} {summary}")
                out += lines(section, f"{prefix}{f.name}.")
                continue
            out.append(f"  {prefix + f.name:<26} {default!s:<12} {f.metadata.get('doc', '')}")
        return out

    return "\n".join(lines(TrainConfig))
