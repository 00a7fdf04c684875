"""Behaviour cloning of the rule-based driver before reinforcement learning (``pretrain:`` of a config).

PPO from a random initialisation does not discover an overtake on the rural road within 10⁶ steps (the
learning benchmark measured 0 % success; see the README): a pass is a coordinated manoeuvre of several
seconds whose reward comes only at its end, behind a −K_collision risk. The standard remedy is to start
RL from a policy that already drives, cloned from demonstrations (e.g. Rajeswaran et al. 2018, "DAPG";
Nair et al. 2018), and let RL improve on it with the env's reward:

1. :func:`collect_demonstrations` drives :class:`~agents.baseline.RuleBasedAgent` for ``demo_steps`` env
   steps on seeds ``demo_seed``, ``demo_seed + 1``, ... (disjoint from the training seeds 0.., the
   periodic evaluations 1 000 000.. and the evaluation rollouts 2 000 000..). The executed action is
   the baseline's plus Gaussian noise of std ``demo_noise``, the recorded label the clean one (DART,
   Laskey et al. 2017): the demonstrations then cover the states the cloned policy drifts into.
2. :func:`clone` fits the policy's mean action to the labels (mean squared error, Adam) for ``epochs``.
   Demonstrations are cached (``pretrain.cache``, under :func:`cache_dir`), keyed by everything that
   changes them but not the reward weights, so the cells of a sweep record them once.
3. :class:`ActorWarmup` freezes the actor (and its log std) for the first ``value_warmup`` RL steps, so
   the critic learns the cloned policy's values before its advantages move the policy; an untrained
   critic's advantages would otherwise undo much of the cloning in the first updates.

Only PPO (a Gaussian or categorical SB3 policy with ``mlp_extractor.forward_actor`` and ``action_net``)
is supported; discrete actions are cloned with cross-entropy.
"""

from __future__ import annotations

import hashlib
import inspect
import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from overtake_env.config import spec

__all__ = ["ActorWarmup", "BCRegularizer", "PretrainConfig", "cache_dir", "clone", "collect_demonstrations",
           "demo_key",
           "pretrain"]


@dataclass(frozen=True, kw_only=True)
class PretrainConfig:
    """Behaviour cloning of the rule-based baseline before RL (``demo_steps: 0`` turns it off)."""

    demo_steps: int = spec(lo=0, hi=1e8, doc="env steps of baseline driving recorded (0: no cloning)")
    demo_noise: float = spec(lo=0.0, hi=2.0, doc="std of the noise added to executed actions (DART)")
    demo_seed: int = spec(lo=0, hi=2**31 - 1, doc="first episode seed of the demonstrations")
    epochs: int = spec(lo=0, hi=10_000, doc="passes over the demonstrations (0: no cloning, e.g. for "
                                                "guidance that fades out: bc_weight with bc_decay_steps)")
    batch_size: int = spec(lo=1, hi=1e6, doc="minibatch size of the cloning")
    learning_rate: float = spec(lo=0.0, lo_open=True, hi=1.0, doc="Adam step size of the cloning")
    value_warmup: int = spec(lo=0, hi=1e10,
                             doc="RL env steps with the actor frozen while the critic fits")
    cache: bool = spec(doc="reuse demonstrations recorded before with the same env and settings")
    bc_weight: float = spec(lo=0.0, hi=1e3,
                            doc="λ of the behaviour-cloning term kept during RL (0: none; BCRegularizer)")
    bc_decay_steps: int = spec(lo=0, hi=1e10,
                               doc="λ decays linearly to 0 over this many RL steps (0: constant)")
    bc_batches: int = spec(lo=1, hi=10_000, doc="cloning minibatches after each PPO update")


def cache_dir() -> Path:
    """Where demonstrations are cached: ``$OVERTAKE_ENV_CACHE`` or ``~/.cache/overtake_env``."""
    return Path(os.environ.get("OVERTAKE_ENV_CACHE") or Path.home() / ".cache" / "overtake_env") / "demos"


def demo_key(env_id: str, env_config: dict[str, Any], steps: int, noise: float, seed: int) -> str:
    """Cache key of a demonstration set: everything that changes it. The reward weights do not (the
    baseline ignores the reward), so every cell of a K_overtake × K_goback sweep shares one set."""
    import overtake_env
    from overtake_env.config import config_to_dict
    from overtake_env.envs import load_env_config

    from . import baseline

    cfg = config_to_dict(load_env_config(overtake_env.ENV_IDS[env_id], env_config))
    cfg.pop("reward", None)
    # the code that records them: the baseline's module and the recording loop (not the cloning)
    source = Path(baseline.__file__).read_bytes() + inspect.getsource(collect_demonstrations).encode()
    blob = json.dumps([env_id, cfg, steps, noise, seed, overtake_env.__version__], sort_keys=True,
                      default=str).encode() + source
    return hashlib.sha1(blob).hexdigest()[:16]


def collect_demonstrations(env_id: str, env_config: dict[str, Any], steps: int, noise: float, seed: int,
                           progress: bool = True) -> dict[str, Any]:
    """Drive the rule-based baseline for ``steps`` env steps with noisy execution (see the module doc).

    :return: ``obs`` (steps, obs_dim) float32, ``actions`` (steps, 2) float32 clean labels (continuous;
        (steps,) int64 for meta-actions), ``episodes`` and ``successes`` (completed passes without a
        collision) of the noisy demonstrations, and the wall time ``seconds``.
    """
    import gymnasium as gym

    from overtake_env.envs.reward import is_success

    from .baseline import RuleBasedAgent

    env = gym.make(env_id, config=env_config)
    agent = RuleBasedAgent(env)
    action_space = env.action_space
    n_actions = action_space.n if isinstance(action_space, gym.spaces.Discrete) else None
    discrete = n_actions is not None
    rng = np.random.default_rng(seed)
    obs_shape = env.observation_space.shape
    assert obs_shape is not None, "the env's observation space is a Box"
    obs_dim = obs_shape[0]
    obs_buf = np.empty((steps, obs_dim), dtype=np.float32)
    act_buf = np.empty(steps, dtype=np.int64) if discrete else np.empty((steps, 2), dtype=np.float32)
    bar = tqdm(total=steps, desc="demonstrations", unit=" steps", leave=False, disable=not progress)
    t0 = time.perf_counter()
    episode_seed = seed
    obs, _ = env.reset(seed=episode_seed)
    agent.reset()
    episodes = successes = 0
    for i in range(steps):
        label = agent.act(obs)
        obs_buf[i] = obs
        if n_actions is not None:
            act_buf[i] = int(label)
            executed = int(label) if rng.random() >= noise else int(rng.integers(n_actions))
        else:
            act_buf[i] = np.clip(label, -1.0, 1.0)
            executed = np.clip(act_buf[i] + rng.normal(0.0, noise, 2), -1.0, 1.0).astype(np.float32)
        obs, _, terminated, truncated, info = env.step(executed)
        if terminated or truncated:
            episodes += 1
            successes += int(is_success(info))
            episode_seed += 1
            obs, _ = env.reset(seed=episode_seed)
            agent.reset()
        if (i + 1) % 1000 == 0:
            bar.update(1000)
    bar.close()
    env.close()
    return {"obs": obs_buf, "actions": act_buf, "episodes": np.int64(episodes),
            "successes": np.int64(successes), "seconds": np.float64(time.perf_counter() - t0)}


def actor_loss(policy: Any, obs: Any, labels: Any) -> Any:
    """The cloning loss of an SB3 actor-critic ``policy`` on a minibatch: MSE of the Gaussian mean to the
    labels (continuous), or cross-entropy of the logits (meta-actions: integer labels)."""
    import torch

    features = policy.extract_features(obs, policy.pi_features_extractor)
    out = policy.action_net(policy.mlp_extractor.forward_actor(features))
    if labels.ndim == 1:
        return torch.nn.functional.cross_entropy(out, labels)
    return ((out - labels) ** 2).mean()


def clone(model: Any, obs: np.ndarray, actions: np.ndarray, *, epochs: int, batch_size: int,
          learning_rate: float, seed: int = 0, progress: bool = True) -> list[float]:
    """Fit the actor of an SB3 PPO ``model`` to (obs, actions): MSE on the Gaussian mean, or
    cross-entropy on the logits of meta-actions. Only the actor's layers change.

    :return: the mean loss of every epoch.
    """
    import torch

    policy = model.policy
    if not (hasattr(policy, "mlp_extractor") and hasattr(policy, "action_net")):
        raise TypeError(f"cannot clone into {type(policy).__name__}: an actor-critic policy is needed")
    params = list(policy.pi_features_extractor.parameters()) + \
        list(policy.mlp_extractor.policy_net.parameters()) + list(policy.action_net.parameters())
    opt = torch.optim.Adam(params, lr=learning_rate)
    X = torch.as_tensor(obs, device=policy.device)
    Y = torch.as_tensor(actions, device=policy.device)
    gen = torch.Generator().manual_seed(seed)
    n = len(X)
    losses = []
    bar = tqdm(total=epochs, desc="cloning", unit=" epochs", leave=False, disable=not progress)
    policy.set_training_mode(True)
    for _ in range(epochs):
        perm = torch.randperm(n, generator=gen)
        total = 0.0
        for i in range(0, n, batch_size):
            idx = perm[i:i + batch_size]
            loss = actor_loss(policy, X[idx], Y[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item() * len(idx)
        losses.append(total / n)
        bar.update(1)
        bar.set_postfix(loss=f"{losses[-1]:.4f}")
    bar.close()
    policy.set_training_mode(False)
    return losses


def actor_parameters(model: Any) -> list[Any]:
    """The parameters of the actor of an SB3 actor-critic policy (log std included)."""
    policy = model.policy
    params = list(policy.mlp_extractor.policy_net.parameters()) + list(policy.action_net.parameters())
    if getattr(policy, "share_features_extractor", True) is False:
        params += list(policy.pi_features_extractor.parameters())
    if hasattr(policy, "log_std"):  # Gaussian policies
        params.append(policy.log_std)
    return params


def ActorWarmup(model: Any, steps: int) -> Any:
    """SB3 callback freezing the actor until ``steps`` env steps have been trained (see the module doc)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class _ActorWarmup(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.frozen = False

        def _set(self, frozen: bool) -> None:
            for p in actor_parameters(model):
                p.requires_grad_(not frozen)
            self.frozen = frozen

        def _on_training_start(self) -> None:
            if self.num_timesteps < steps:
                self._set(True)

        def _on_rollout_start(self) -> None:
            if self.frozen and self.num_timesteps >= steps:
                self._set(False)

        def _on_training_end(self) -> None:
            if self.frozen:
                self._set(False)

        def _on_step(self) -> bool:
            return True

    return _ActorWarmup()


def BCRegularizer(model: Any, demos: dict[str, np.ndarray], cfg: PretrainConfig) -> Any:
    """SB3 callback keeping a behaviour-cloning term during RL (DAPG-style, Rajeswaran et al. 2018):
    after every PPO update (at the start of the next rollout), ``bc_batches`` minibatches of the
    demonstrations take a gradient step of λ · MSE(actor mean, clean label) (cross-entropy for
    meta-actions) on the actor, λ = ``bc_weight`` decaying linearly to 0 over ``bc_decay_steps`` RL
    steps (constant if 0). It keeps RL from drifting away from the safe demonstrated behaviour where
    the reward does not hold it (the clone's collision rate was beaten only with it)."""
    import torch
    from stable_baselines3.common.callbacks import BaseCallback

    policy = model.policy
    X = torch.as_tensor(demos["obs"], device=policy.device)
    Y = torch.as_tensor(demos["actions"], device=policy.device)
    params = list(policy.mlp_extractor.policy_net.parameters()) + list(policy.action_net.parameters())
    opt = torch.optim.Adam(params, lr=cfg.learning_rate * 0.1)
    gen = torch.Generator().manual_seed(0)

    class _BCRegularizer(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.start: int | None = None
            self.updates = 0

        def weight(self) -> float:
            if self.start is None:
                return cfg.bc_weight
            if not cfg.bc_decay_steps:
                return cfg.bc_weight
            return cfg.bc_weight * max(0.0, 1.0 - (self.num_timesteps - self.start) / cfg.bc_decay_steps)

        def _on_training_start(self) -> None:
            self.start = self.num_timesteps

        def _on_rollout_start(self) -> None:
            if self.updates == 0 and self.num_timesteps == self.start:
                self.updates += 1  # no update yet
                return
            lam = self.weight()
            if lam <= 0 or not any(p.requires_grad for p in params):  # none, or the actor is frozen (warm-up)
                return
            total = 0.0
            for _ in range(cfg.bc_batches):
                idx = torch.randint(0, len(X), (cfg.batch_size,), generator=gen)
                loss = actor_loss(policy, X[idx], Y[idx])
                opt.zero_grad()
                (lam * loss).backward()
                opt.step()
                total += loss.item()
            self.updates += 1
            self.logger.record("train/bc_loss", total / cfg.bc_batches)
            self.logger.record("train/bc_weight", lam)

        def _on_step(self) -> bool:
            return True

    return _BCRegularizer()


def pretrain(model: Any, cfg: PretrainConfig, env_id: str, env_config: dict[str, Any], *, seed: int = 0,
             progress: bool = True) -> dict[str, Any]:
    """Collect demonstrations and clone them into ``model`` (see the module doc).

    :return: what happened, for the run's ``metrics.json``.
    """
    path = None
    if cfg.cache:
        key = demo_key(env_id, env_config, cfg.demo_steps, cfg.demo_noise, cfg.demo_seed)
        path = cache_dir() / f"demos_{key}.npz"
    if path is not None and path.is_file():
        with np.load(path) as z:
            demos: dict[str, Any] = {k: z[k] for k in z.files}
        cached = True
    else:
        demos = collect_demonstrations(env_id, env_config, cfg.demo_steps, cfg.demo_noise, cfg.demo_seed,
                                       progress=progress)
        cached = False
        if path is not None:  # written whole, then renamed: parallel trials never read half a file
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
            np.savez(tmp, **demos)
            os.replace(tmp, path)
    t0 = time.perf_counter()
    losses = [math.nan]  # epochs 0: no cloning (guidance by bc_weight only)
    if cfg.epochs:
        losses = clone(model, demos["obs"], demos["actions"], epochs=cfg.epochs, batch_size=cfg.batch_size,
                       learning_rate=cfg.learning_rate, seed=seed, progress=progress)
    return {"demo_steps": cfg.demo_steps, "demo_episodes": int(demos["episodes"]),
            "demo_success_rate": float(demos["successes"]) / max(int(demos["episodes"]), 1),
            "demo_seconds": float(demos["seconds"]), "demo_cache": str(path) if path else None,
            "demo_cached": cached, "clone_seconds": time.perf_counter() - t0,
            "clone_loss_first": losses[0], "clone_loss_last": losses[-1], "value_warmup": cfg.value_warmup,
            "demos": {"obs": demos["obs"], "actions": demos["actions"]}}

