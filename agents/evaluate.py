"""Evaluation rollouts on held-out seeds: metrics per episode, summaries with 95 % intervals, plots, videos.

    python -m agents.evaluate --agent runs/<run>/model.zip --agent baseline --agent random \\
        --episodes 50 --seed 2000000 [--env overtake/Rural-v0] [--set key=value] \\
        [--vehicle-model full] [--video DIR] [--out DIR]

Episode ``i`` of every agent is played on seed ``S + i`` (the same traffic for every agent). A model
from a run directory is evaluated on its run's env (``env_id`` and ``env_config`` of its
``config.yaml``); ``--set`` overrides apply on top, to every agent.

Metrics (``overtaking-task.md``, Evaluation metrics), one row per episode in ``episodes.csv``:

=====================  =========================================================================
success                a whole, clean manoeuvre: ≥ 1 completed pass followed by going back, and the
                       episode ended by neither a collision, leaving the road nor loss of control
                       (:func:`overtake_env.envs.reward.is_success`)
collision              the episode ended in a collision; ``collision_rear_end`` / ``_head_on`` /
                       ``_side`` by ``info["collision_kind"]``
offroad, lost_control  the episode ended off the paved road / with a spin or excessive sideslip
overtakes, returns     completed passes (``info["overtakes"]``) and returns home after one
                       (``info["returns_home"]``); ``manoeuvres``: manoeuvres with ≥ 1 pass
passes_per_km          overtakes / distance · 1000
went_back              go-back rate: returns / manoeuvres with a pass (empty without one); the summary
                       pools it over the episodes' manoeuvres (Wilson interval over manoeuvres)
pass_time              mean of ``info["pass_durations"]`` [s] (time out of the home lane per manoeuvre)
time_in_oncoming       [s]; ``time_out_of_home`` [s]
mean_speed             distance / time [m/s]
peak_lateral_accel     max |a_y| [m/s²]; ``peak_jerk`` max |da_y/dt| [m/s³]
min_ttc                minimum time-to-collision [s] (capped at 100)
return                 sum of rewards; ``reward_<term>``: the sum of each term of ``info["rewards"]``
=====================  =========================================================================

Rollouts are batched (:func:`rollout_batched`: ``--batch`` episodes side by side in one simulation,
episode ``i`` on slot ``i mod batch``), which is bit-for-bit the single env per episode; a model's
observation statistics (beside ``model.zip``: ``obs_normalization.npz``, else the run's VecNormalize
state ``vecnormalize.npz``, else SB3's ``vecnormalize.pkl`` with ``--trust-model``; see
:func:`agents.base.normalization_file`) are applied to what it sees, and a run that normalised its
observations without statistics beside the model is refused (exit 2). A model is loaded without
running code stored in its zip (:mod:`agents.safe_load`: what SB3 would unpickle is rebuilt from the
run's ``config.yaml``, or from the evaluation env without one; anything else is refused, exit 2);
``--trust-model`` loads it with SB3's unpickling, which runs code stored in the file: only for files
you made.

``summary.json`` holds, for every metric, the mean over the episodes where it is defined, with a
95 % interval: the Wilson score interval for the 0/1 metrics (rates) and a percentile bootstrap
(2000 resamples, fixed seed) for the others. ``--vehicle-model full`` replays each agent on the full
10-DOF model on the same seeds and reports, per metric, full − dstp (difference of means, with a
paired bootstrap interval): the sim-to-sim gap.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
import time
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import overtake_env
from overtake_env.cli import count, startup_done
from overtake_env.config import ConfigError, apply_overrides, parse_overrides
from overtake_env.envs.reward import REWARD_TERMS, is_success
from overtake_env.paths import check_writable_dir
from overtake_env.vehicle.base import lateral_accel

from .base import Agent, RandomAgent
from .learned import SB3Agent
from .safe_load import TRUST_HELP

__all__ = ["BINARY_METRICS", "METRICS", "Trajectory", "episode_record", "evaluate_agent", "make_agent",
           "paired_difference", "plot_episode", "run_episode", "summarise"]

#: Per-episode metrics, in CSV order (after ``seed``).
METRICS = ("success", "collision", "collision_rear_end", "collision_head_on", "collision_side", "offroad",
           "lost_control", "overtakes", "returns_home", "manoeuvres", "passes_per_km", "went_back",
           "pass_time", "time_in_oncoming", "time_out_of_home", "mean_speed", "peak_lateral_accel",
           "peak_jerk", "min_ttc", "return", "distance", "duration", "steps",
           *(f"reward_{term}" for term in REWARD_TERMS))
#: The 0/1 metrics: their mean is a rate, with a Wilson interval.
BINARY_METRICS = ("success", "collision", "collision_rear_end", "collision_head_on", "collision_side",
                  "offroad", "lost_control", "went_back")
#: Columns of the printed comparison table.
TABLE = (("success", "success", "{:.0%}"), ("collision", "collision", "{:.0%}"),
         ("offroad", "off-road", "{:.0%}"), ("went_back", "go-back", "{:.0%}"),
         ("passes_per_km", "passes/km", "{:.2f}"), ("pass_time", "pass [s]", "{:.1f}"),
         ("time_in_oncoming", "oncoming [s]", "{:.1f}"), ("mean_speed", "speed [m/s]", "{:.1f}"),
         ("peak_lateral_accel", "a_y max", "{:.1f}"), ("min_ttc", "TTC min [s]", "{:.1f}"),
         ("return", "return", "{:.2f}"))


# ----------------------------------------------------------------------------------------- metrics
def episode_record(info: Mapping[str, Any], episode_return: float, steps: int, seed: int | None = None
                   ) -> dict[str, Any]:
    """The metrics of one episode from the env's final ``info`` (see the module docstring)."""
    collision = bool(info.get("collision", False))
    kind = str(info.get("collision_kind", "none")) if collision else "none"
    overtakes = int(info.get("overtakes", 0))
    returns = int(info.get("returns_home", 0))
    manoeuvres = int(info.get("manoeuvres", 1 if overtakes else 0))
    distance = float(info.get("distance", 0.0))
    duration = float(info.get("time", 0.0))
    durations = list(info.get("pass_durations", []))
    terms = info.get("episode_rewards", {})
    nan = float("nan")
    return {
        "seed": seed,
        "success": float(is_success(info)),
        "collision": float(collision),
        "collision_rear_end": float(kind == "rear-end"),
        "collision_head_on": float(kind == "head-on"),
        "collision_side": float(kind == "side"),
        "offroad": float(bool(info.get("offroad", False))),
        "lost_control": float(bool(info.get("lost_control", False))),
        "overtakes": float(overtakes),
        "returns_home": float(returns),
        "manoeuvres": float(manoeuvres),
        "passes_per_km": overtakes / distance * 1000.0 if distance > 1.0 else nan,
        "went_back": min(returns / manoeuvres, 1.0) if manoeuvres else nan,
        "pass_time": float(np.mean(durations)) if durations else nan,
        "time_in_oncoming": float(info.get("time_in_oncoming", 0.0)),
        "time_out_of_home": float(info.get("time_out_of_home", 0.0)),
        "mean_speed": distance / duration if duration > 0 else nan,
        "peak_lateral_accel": float(info.get("peak_lateral_accel", nan)),
        "peak_jerk": float(info.get("peak_jerk", nan)),
        "min_ttc": float(info.get("min_ttc", nan)),
        "return": float(episode_return),
        "distance": distance,
        "duration": duration,
        "steps": float(steps),
        **{f"reward_{term}": float(terms.get(term, nan)) for term in REWARD_TERMS},
    }


def wilson(successes: float, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval of a proportion (95 % by default)."""
    if n == 0:
        return (float("nan"), float("nan"))
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def bootstrap(values: np.ndarray, n_resamples: int = 2000, seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap 95 % interval of the mean."""
    if values.size == 0:
        return (float("nan"), float("nan"))
    if values.size == 1:
        return (float(values[0]), float(values[0]))
    rng = np.random.default_rng(seed)
    means = values[rng.integers(0, values.size, size=(n_resamples, values.size))].mean(axis=1)
    return (float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5)))


def summarise(records: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """Mean and 95 % interval of every metric over the episodes where it is defined (not NaN)."""
    out: dict[str, dict[str, Any]] = {}
    for m in METRICS:
        values = np.array([r.get(m, np.nan) for r in records], dtype=np.float64)
        values = values[np.isfinite(values)]
        if m == "went_back":  # pooled over manoeuvres: returns / manoeuvres with a pass
            n = int(sum(r["manoeuvres"] for r in records if np.isfinite(r["manoeuvres"])))
            k = float(sum(min(r["returns_home"], r["manoeuvres"]) for r in records
                          if np.isfinite(r["manoeuvres"])))
            lo, hi = wilson(k, n)
            out[m] = {"mean": k / n if n else float("nan"), "ci95": [lo, hi], "n": n,
                      "interval": "wilson over manoeuvres"}
            continue
        if m in BINARY_METRICS:
            lo, hi = wilson(float(values.sum()), values.size)
            method = "wilson"
        else:
            lo, hi = bootstrap(values)
            method = "bootstrap"
        out[m] = {"mean": float(values.mean()) if values.size else float("nan"), "ci95": [lo, hi],
                  "n": int(values.size), "interval": method}
    return out


def paired_difference(a: Sequence[Mapping[str, Any]], b: Sequence[Mapping[str, Any]]
                      ) -> dict[str, dict[str, Any]]:
    """Per metric, mean(b) − mean(a) over the episodes of both, with a paired bootstrap 95 % interval
    (episodes paired by position: the same seed); NaN pairs are dropped."""
    out: dict[str, dict[str, Any]] = {}
    for m in METRICS:
        x = np.array([r[m] for r in a], dtype=np.float64)
        y = np.array([r[m] for r in b], dtype=np.float64)
        ok = np.isfinite(x) & np.isfinite(y)
        diff = y[ok] - x[ok]
        lo, hi = bootstrap(diff)
        mean_a = float(np.nanmean(x)) if np.isfinite(x).any() else float("nan")
        mean_b = float(np.nanmean(y)) if np.isfinite(y).any() else float("nan")
        out[m] = {"dstp": mean_a, "full": mean_b, "full_minus_dstp": mean_b - mean_a,
                  "paired_mean": float(diff.mean()) if diff.size else float("nan"), "ci95": [lo, hi],
                  "n_pairs": int(diff.size)}
    return out


# ---------------------------------------------------------------------------------------- rollouts
@dataclass
class Trajectory:
    """Per-step record of one episode, for the plots."""

    t: list[float] = field(default_factory=list)
    s: list[float] = field(default_factory=list)
    d: list[float] = field(default_factory=list)
    speed: list[float] = field(default_factory=list)
    lateral_accel: list[float] = field(default_factory=list)
    overtakes: list[int] = field(default_factory=list)
    traffic_s: list[np.ndarray] = field(default_factory=list)
    traffic_d: list[np.ndarray] = field(default_factory=list)
    traffic_direction: list[np.ndarray] = field(default_factory=list)
    traffic_active: list[np.ndarray] = field(default_factory=list)

    def add(self, env: gym.Env, info: Mapping[str, Any]) -> None:
        """Append the state of a single env (its last ``info``)."""
        inner: Any = env.unwrapped  # an OvertakeEnv
        self.add_row(inner.sim, 0)

    def add_row(self, sim: Any, e: int) -> None:
        """Append the state of environment ``e`` of an :class:`~overtake_env.envs.core.OvertakeSim`."""
        x = sim.x[e]
        self.t.append(float(sim.t[e]))
        self.s.append(float(sim.frenet_s[e]))
        self.d.append(float(sim.frenet_d[e]))
        self.speed.append(math.hypot(x[3], x[4]))
        self.lateral_accel.append(float(lateral_accel(sim.deriv[e, 4], x[5], x[3])))
        self.overtakes.append(int(sim.overtakes[e]))
        traffic = sim.traffic
        self.traffic_s.append(np.array(traffic.s[e], dtype=np.float64))
        self.traffic_d.append(np.array(traffic.d[e], dtype=np.float64))
        self.traffic_direction.append(np.array(traffic.direction[e], dtype=np.float64))
        self.traffic_active.append(np.array(traffic.active[e], dtype=bool))


def run_episode(env: gym.Env, agent: Agent, seed: int, record: bool = False
                ) -> tuple[dict[str, Any], Trajectory | None]:
    """Play one episode of ``agent`` on a single ``env`` from ``seed``; returns its metrics (and
    trajectory). :func:`rollout_batched` does the same for many episodes at once."""
    obs, info = env.reset(seed=seed)
    agent.reset()
    traj = Trajectory() if record else None
    if traj is not None:
        traj.add(env, info)
    total, steps, done = 0.0, 0, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(agent.act(obs))
        total += float(reward)
        steps += 1
        done = terminated or truncated
        if traj is not None:
            traj.add(env, info)
    return episode_record(info, total, steps, seed), traj


class BatchPolicy:
    """What :func:`rollout_batched` drives: ``reset(mask)`` when the episodes of the slots in
    ``mask`` start, then ``act(obs)`` with the (B, obs_dim) observations of every slot (also the idle
    ones, so that a model always sees a batch of the same size: its output is then the same bit for
    bit whatever the other slots hold)."""

    def reset(self, mask: np.ndarray) -> None:
        """New episodes start in the slots where ``mask`` is True."""

    def act(self, obs: np.ndarray) -> np.ndarray:
        """(B, 2) continuous or (B,) discrete actions."""
        raise NotImplementedError


class SlotAgents(BatchPolicy):
    """One stateful :class:`~agents.base.Agent` per slot (the rule-based and the random agent)."""

    def __init__(self, agents: Sequence[Agent]) -> None:
        self.agents = list(agents)

    def reset(self, mask: np.ndarray) -> None:
        for i in np.flatnonzero(mask):
            self.agents[i].reset()

    def act(self, obs: np.ndarray) -> np.ndarray:
        return np.stack([np.asarray(agent.act(o)) for agent, o in zip(self.agents, obs, strict=True)])


class FunctionPolicy(BatchPolicy):
    """A stateless batch policy from a function ``(B, obs_dim) -> actions`` (e.g. an SB3 model)."""

    def __init__(self, fn: Any) -> None:
        self.fn = fn

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.fn(obs)


def rollout_batched(policy: BatchPolicy | Any, env_id: str, env_config: Mapping[str, Any],
                    seeds: Sequence[int], *, n_envs: int = 20, record: Sequence[int] = (),
                    config: Any = None) -> tuple[list[dict[str, Any]], dict[int, Trajectory]]:
    """Play one episode per seed in ``seeds`` with ``n_envs`` of them side by side in one batched
    simulation (slot ``i`` plays the seeds ``i, i + n_envs, ...`` in turn); each episode is exactly
    the single env's with that seed and the same actions.

    :param policy: a :class:`BatchPolicy` or a function ``(B, obs_dim) -> actions``.
    :param env_id: registered id; ``env_config``: its overrides (or a ready ``config``).
    :param record: indices of ``seeds`` whose trajectories to record.
    :return: the :func:`episode_record` of every episode, in the order of ``seeds``, and the
        ``{index: Trajectory}`` of the recorded ones.
    """
    from overtake_env.envs.config import load_env_config
    from overtake_env.envs.core import OvertakeSim

    if not hasattr(policy, "act"):
        policy = FunctionPolicy(policy)
    cfg = config if config is not None else load_env_config(overtake_env.ENV_IDS[env_id], dict(env_config))
    seeds = [int(s) for s in seeds]
    n = max(1, min(int(n_envs), len(seeds)))
    if not seeds:
        return [], {}
    queues = [list(range(i, len(seeds), n)) for i in range(n)]
    position = [0] * n
    current = [q[0] for q in queues]  # episode index played by each slot
    sim = OvertakeSim(cfg, n_envs=n)
    obs = sim.reset(seeds=[seeds[k] for k in current])
    policy.reset(np.ones(n, dtype=bool))
    live = np.ones(n, dtype=bool)
    returns = np.zeros(n)
    steps = np.zeros(n, dtype=np.int64)
    wanted = set(record)
    trajectories: dict[int, Trajectory] = {}

    def start_trajectory(i: int) -> None:
        if current[i] in wanted:
            trajectories[current[i]] = Trajectory()
            trajectories[current[i]].add_row(sim, i)

    for slot in range(n):
        start_trajectory(slot)
    records: list[dict[str, Any] | None] = [None] * len(seeds)
    while live.any():
        actions = np.asarray(policy.act(obs))
        if sim.discrete:
            actions = actions.reshape(n).astype(np.int64)
        else:
            actions = np.clip(np.asarray(actions, dtype=np.float64).reshape(n, 2), -1.0, 1.0)
            if not np.all(np.isfinite(actions[live])):
                raise ValueError("the policy returned a non-finite action")
        res = sim.step(actions, skip=None if live.all() else ~live)
        obs = res.observation
        returns[live] += res.reward[live]
        steps[live] += 1
        for i in np.flatnonzero(live):
            if current[i] in trajectories:
                trajectories[current[i]].add_row(sim, int(i))
        done = (res.terminated | res.truncated) & live
        if not done.any():
            continue
        restart = np.zeros(n, dtype=bool)
        restart_seeds = []
        for i in np.flatnonzero(done):
            k = current[i]
            records[k] = episode_record(sim.info(int(i)), float(returns[i]), int(steps[i]), seeds[k])
            returns[i], steps[i] = 0.0, 0
            position[i] += 1
            if position[i] < len(queues[i]):
                current[i] = queues[i][position[i]]
                restart[i] = True
                restart_seeds.append(seeds[current[i]])
            else:
                live[i] = False
        if restart.any():
            first = sim.reset(restart, seeds=restart_seeds)
            obs[restart] = first[restart]
            policy.reset(restart)
            for i in np.flatnonzero(restart):
                start_trajectory(int(i))
    return [r for r in records if r is not None], trajectories


def _env_stub(config: Any) -> Any:
    """What an :class:`~agents.base.Agent` reads of an env (its spaces and ``unwrapped.config``)."""
    from types import SimpleNamespace

    from overtake_env.envs.overtake import make_spaces

    action_space, observation_space = make_spaces(config)
    stub = SimpleNamespace(action_space=action_space, observation_space=observation_space, config=config)
    stub.unwrapped = stub
    return stub


def make_agent(spec: str, env: gym.Env | Any, seed: int = 0, trust_model: bool = False) -> Agent:
    """``baseline``, ``random`` or the path of an SB3 ``.zip`` (for one env), loaded without running
    code stored in it unless ``trust_model`` (:meth:`SB3Agent.load`; the env's config rebuilds what
    the file would unpickle when the model has no run ``config.yaml``)."""
    if spec == "baseline":
        from .baseline import RuleBasedAgent

        return RuleBasedAgent(env)
    if spec == "random":
        return RandomAgent(env, seed=seed)
    if not Path(spec).is_file():
        raise FileNotFoundError(f"--agent {spec!r}: not 'baseline', 'random' or an existing model .zip")
    return SB3Agent.load(spec, env_config=getattr(getattr(env, "unwrapped", env), "config", None),
                         trust=trust_model)


def make_batch_policy(spec: str, config: Any, n_envs: int, seed: int = 0, trust_model: bool = False,
                      stochastic: bool = False) -> BatchPolicy:
    """The :class:`BatchPolicy` of an agent spec for ``n_envs`` slots of the env ``config``: a model
    acts on the whole batch (with ``stochastic``, sampling its actions, torch seeded with ``seed``), the
    baseline and the random agent have one instance per slot (the random one seeded ``seed + slot``)."""
    if spec in ("baseline", "random"):
        stub = _env_stub(config)
        return SlotAgents([make_agent(spec, stub, seed=seed + i) for i in range(n_envs)])
    agent = make_agent(spec, _env_stub(config), trust_model=trust_model)
    if stochastic:
        _sample_actions(agent, seed)
    return FunctionPolicy(agent.act)


def _sample_actions(agent: Any, seed: int) -> None:
    """Make a model agent sample its actions, torch's generator seeded with ``seed`` (repeatable);
    the rule-based and random agents are left as they are."""
    if isinstance(agent, SB3Agent):
        import torch

        agent.deterministic = False
        torch.manual_seed(seed)


def agent_label(spec: str) -> str:
    """Name of an agent in tables and output folders: ``baseline``, ``random``, the run folder of a
    ``model.zip`` (``runs/a/model.zip`` -> ``a``), or run folder and stem for other files
    (``runs/a/cloned_model.zip`` -> ``a/cloned_model``, ``runs/a/best_model.zip`` -> ``a/best_model``)."""
    if spec in ("baseline", "random"):
        return spec
    path = Path(spec)
    if not path.parent.name:
        return path.stem
    if path.parent.name == "checkpoints" and path.parent.parent.name:
        return f"{path.parent.parent.name}/{path.stem}"
    return path.parent.name if path.name == "model.zip" else f"{path.parent.name}/{path.stem}"


def agent_env(spec: str, env_id: str | None, overrides: Mapping[str, Any]) -> tuple[str, dict[str, Any]]:
    """The env id and config an agent is evaluated on: a run's own env for a model, plus overrides."""
    base_id, base_cfg = "overtake/Rural-v0", {}
    if spec not in ("baseline", "random"):
        from .factory import find_run_config, load_train_config

        run_cfg = find_run_config(spec)
        if run_cfg is not None:
            cfg = load_train_config(run_cfg)
            base_id, base_cfg = cfg.env_id, dict(cfg.env_config)
    return env_id or base_id, apply_overrides(base_cfg, overrides)


def outcome_text(record: Mapping[str, Any]) -> str:
    """How an episode went, for plot titles: passes, returns and how it ended."""
    if record["collision"]:
        kind = next(k for k in ("rear_end", "head_on", "side") if record[f"collision_{k}"])
        end = f"{kind.replace('_', '-')} collision"
    elif record["offroad"]:
        end = "left the road"
    elif record["lost_control"]:
        end = "lost control"
    else:
        end = "time-out"
    return (f"{int(record['overtakes'])} pass(es), {int(record['returns_home'])} return(s), {end}"
            + (", success" if record["success"] else ""))


def evaluate_agent(spec: str, *, episodes: int, seed: int, env_id: str | None = None,
                   overrides: Mapping[str, Any] | None = None, out: str | Path | None = None,
                   video: str | Path | None = None, video_episodes: int = 2, plots: int = 2,
                   name: str | None = None, verbose: bool = True, batch: int = 20,
                   trust_model: bool = False, stochastic: bool = False) -> dict[str, Any]:
    """Evaluate one agent on ``episodes`` seeds ``seed, seed + 1, ...`` (batched, :func:`rollout_batched`).

    :param spec: ``baseline``, ``random`` or a model ``.zip``.
    :param env_id: env to use (default: the run's, or ``overtake/Rural-v0``).
    :param overrides: env config overrides (nested or dotted).
    :param out: folder for ``episodes.csv``, ``summary.json`` and the plots (nothing written if None).
    :param video: folder for MP4s of the first ``video_episodes`` episodes.
    :param plots: trajectory plots of the first this many episodes.
    :param name: label (default: from ``spec``).
    :param batch: episodes simulated side by side.
    :param trust_model: load the model with SB3's unpickling (runs code stored in the file).
    :param stochastic: a model samples its actions (torch seeded with ``seed``; the episodes then also
        depend on ``batch``) instead of acting on its mean.
    :returns: ``{"agent", "env_id", "env_config", "episodes": [records], "summary": {...}}``.
    """
    from overtake_env.envs.config import load_env_config

    if episodes < 1:
        raise ConfigError("at least one episode is needed", key="--episodes", value=episodes, expected=">= 1")
    env_id, env_cfg = agent_env(spec, env_id, overrides or {})
    if env_id not in overtake_env.ENV_IDS:
        raise ConfigError("unknown env id", key="--env", value=env_id,
                          expected="one of " + ", ".join(overtake_env.ENV_IDS))
    config = load_env_config(overtake_env.ENV_IDS[env_id], env_cfg)
    label = name or agent_label(spec)
    out_dir = Path(out) if out is not None else None
    seeds = list(range(seed, seed + episodes))
    n = min(batch, episodes)
    policy = make_batch_policy(spec, config, n, seed=seed, trust_model=trust_model, stochastic=stochastic)
    t0 = time.perf_counter()
    records, trajectories = rollout_batched(policy, env_id, env_cfg, seeds, n_envs=n, config=config,
                                            record=range(min(plots, episodes)) if out_dir is not None else ())
    if verbose:
        print(f"[evaluate] {label}: {episodes} episodes in {time.perf_counter() - t0:.1f} s", flush=True)
    for k, traj in sorted(trajectories.items()):
        assert out_dir is not None  # episodes are recorded only with an output folder
        plot_episode(traj, out_dir / "plots" / f"episode_{seeds[k]}.png",
                     title=f"{label}, {env_id}, seed {seeds[k]}: {outcome_text(records[k])}",
                     road=config.road)
    if video:
        _record_videos(spec, env_id, env_cfg, seeds[:video_episodes], Path(video), label, trust_model,
                       stochastic)
    result = {"agent": label, "spec": spec, "env_id": env_id, "env_config": env_cfg, "first_seed": seed,
              "stochastic": stochastic, "episodes": records, "summary": summarise(records)}
    if out_dir is not None:
        write_outputs(result, out_dir)
    return result


def _record_videos(spec: str, env_id: str, env_cfg: Mapping[str, Any], seeds: Sequence[int], folder: Path,
                   label: str, trust_model: bool = False, stochastic: bool = False) -> None:
    """MP4s of the episodes ``seeds`` (single env, rendered; a ``stochastic`` model samples its actions,
    torch seeded with the first seed)."""
    from gymnasium.wrappers import RecordVideo

    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    folder.mkdir(parents=True, exist_ok=True)
    env = gym.make(env_id, config=dict(env_cfg), render_mode="rgb_array")
    agent = make_agent(spec, env, seed=seeds[0] if seeds else 0, trust_model=trust_model)
    if stochastic:
        _sample_actions(agent, seeds[0] if seeds else 0)
    env = RecordVideo(env, str(folder), episode_trigger=lambda i: True, name_prefix=label.replace("/", "_"),
                      disable_logger=True)
    for s in seeds:
        run_episode(env, agent, s)
    env.close()


def write_outputs(result: Mapping[str, Any], out_dir: Path) -> None:
    """``episodes.csv`` and ``summary.json`` of one agent's evaluation."""
    out_dir.mkdir(parents=True, exist_ok=True)
    with open(out_dir / "episodes.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=["seed", *METRICS])
        writer.writeheader()
        writer.writerows(result["episodes"])
    summary = {k: v for k, v in result.items() if k != "episodes"}
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=str))


# ------------------------------------------------------------------------------------------- plots
def _broken(values: np.ndarray, jump: float = 30.0) -> np.ndarray:
    """NaN where a vehicle was recycled (a jump in s), so lines are not drawn across it."""
    out = values.copy()
    if out.size > 1:
        out[1:][np.abs(np.diff(values)) > jump] = np.nan
    return out


def plot_episode(traj: Trajectory, path: str | Path, title: str = "", road: Any = None) -> Path:
    """Four panels: space-time diagram of the ego and the traffic, the ego's path (d over s) with the
    traffic it met, its speed and its lateral acceleration over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    t, s, d = np.array(traj.t), np.array(traj.s), np.array(traj.d)
    fig, axes = plt.subplots(4, 1, figsize=(10, 11), gridspec_kw={"height_ratios": [3, 1.6, 1.1, 1.1]})
    ax_st, ax_path, ax_v, ax_ay = axes
    if traj.traffic_s:
        ts, td = np.stack(traj.traffic_s), np.stack(traj.traffic_d)
        direction, active = np.stack(traj.traffic_direction), np.stack(traj.traffic_active)
        near = active & (np.abs(ts - s[:, None]) < 250.0)
        for j in range(ts.shape[1]):
            sj = np.where(near[:, j], ts[:, j], np.nan)
            if not np.isfinite(sj).any():
                continue
            colour = "tab:red" if np.nanmean(np.where(near[:, j], direction[:, j], np.nan)) < 0 else "0.45"
            ax_st.plot(_broken(sj), t, color=colour, lw=0.8, alpha=0.7)
            # in the path panel: the traffic within 60 m of the ego, as dots
            close = near[:, j] & (np.abs(ts[:, j] - s) < 60.0)
            ax_path.plot(ts[close, j], td[close, j], ".", ms=1.5, color=colour, alpha=0.35)
    ax_st.plot(s, t, color="tab:blue", lw=2.2, label="ego")
    passes = np.flatnonzero(np.diff(np.array(traj.overtakes), prepend=traj.overtakes[0]) > 0)
    ax_st.plot(s[passes], t[passes], "*", color="gold", mec="k", ms=12, label="pass completed")
    ax_st.plot([], [], color="0.45", label="same direction")
    ax_st.plot([], [], color="tab:red", label="oncoming")
    ax_st.set_ylabel("time [s]")
    ax_st.set_xlabel("s along the road [m]")
    ax_st.legend(loc="upper left", fontsize=8)
    ax_st.set_title(title, fontsize=10)
    ax_st.set_xlim(s.min() - 60, s.max() + 150)
    if road is not None:
        n = road.lanes_forward + road.lanes_oncoming
        for k in range(n + 1):
            y = (k - 0.5 * n) * road.lane_width
            ax_path.axhline(y, color="0.6", lw=0.8, ls="-" if k in (0, n) else "--")
        edge = 0.5 * n * road.lane_width + road.shoulder_width
        ax_path.axhline(edge, color="k", lw=1.2)
        ax_path.axhline(-edge, color="k", lw=1.2)
        ax_path.set_ylim(-edge - 0.5, edge + 0.5)
    sc = ax_path.scatter(s, d, c=t, s=3, cmap="viridis")
    ax_path.plot(s[passes], d[passes], "*", color="gold", mec="k", ms=10)
    fig.colorbar(sc, ax=ax_path, label="t [s]", pad=0.01)
    ax_path.set_xlim(ax_st.get_xlim())
    ax_path.set_xlabel("s [m]")
    ax_path.set_ylabel("d [m] (left +)")
    ax_v.plot(t, traj.speed, color="tab:blue")
    if road is not None:
        ax_v.axhline(road.speed_limit, color="0.5", ls="--", lw=0.8, label="speed limit")
        ax_v.legend(loc="lower right", fontsize=8)
    ax_v.set_ylabel("speed [m/s]")
    ax_ay.plot(t, traj.lateral_accel, color="tab:purple")
    ax_ay.set_ylabel("a_y [m/s²]")
    ax_ay.set_xlabel("time [s]")
    for ax in (ax_v, ax_ay):
        ax.grid(alpha=0.3)
        ax.set_xlim(t[0], t[-1] if t[-1] > t[0] else t[0] + 1)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


# --------------------------------------------------------------------------------------------- CLI
def format_table(results: Sequence[Mapping[str, Any]]) -> str:
    """Markdown table of the summaries (mean [95 % interval] of the main metrics)."""
    head = "| agent | " + " | ".join(label for _, label, _ in TABLE) + " |"
    lines = [head, "|---|" + "---|" * len(TABLE)]
    for r in results:
        cells = []
        for key, _, fmt in TABLE:
            m = r["summary"][key]
            cells.append("–" if not math.isfinite(m["mean"]) else fmt.format(m["mean"]))
        lines.append(f"| {r['agent']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    startup_done()
    parser = argparse.ArgumentParser(
        prog=prog or f"python -m {__package__}.evaluate", description=__doc__.split("\n\n")[0],
        epilog=__doc__.split("\n\n", 2)[2], formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--agent", action="append", required=True,
                        help="runs/<run>/model.zip (or best_model.zip, a checkpoint), 'baseline' or "
                             "'random'; "
                             "repeat to compare several on the same seeds")
    parser.add_argument("--episodes", type=int, default=20, help="episodes per agent (default 20)")
    parser.add_argument("--seed", type=int, default=2_000_000,
                        help="first episode seed (default 2000000: held out from training 0.. and the "
                             "periodic evaluations 1000000..)")
    parser.add_argument("--env", default=None, help="env id (default: the run's, else overtake/Rural-v0)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="env config override, e.g. episode.duration=30; repeatable")
    parser.add_argument("--vehicle-model", choices=("dstp", "full"), default="dstp",
                        help="'full': also replay every agent on the full 10-DOF model, report full − dstp")
    parser.add_argument("--video", default=None, metavar="DIR", help="write MP4s of the first episodes")
    parser.add_argument("--video-episodes", type=count(0), default=2, help="videos per agent (default 2)")
    parser.add_argument("--batch", type=int, default=20,
                        help="episodes simulated side by side (default 20; results depend on it only "
                             "through a model's batched inference)")
    parser.add_argument("--plots", type=count(0), default=2, help="trajectory plots per agent (default 2)")
    parser.add_argument("--out", default="runs/eval", help="output folder (default runs/eval)")
    parser.add_argument("--trust-model", action="store_true", help=TRUST_HELP + " (default: a model "
                        "is loaded without unpickling, its spaces, policy and schedules rebuilt from its "
                        "run's config.yaml or the evaluation env)")
    parser.add_argument("--stochastic", action="store_true",
                        help="a model samples its actions as in training (torch seeded with --seed) instead "
                             "of acting on its mean: for a Gaussian policy whose manoeuvres come from its "
                             "noise (default: deterministic)")
    args = parser.parse_args(argv)
    results: list[dict[str, Any]] = []
    gaps: dict[str, Any] = {}
    try:
        overrides = parse_overrides(args.overrides)
        if args.episodes < 1:
            raise ConfigError("at least one episode is needed", key="--episodes", value=args.episodes,
                              expected="an integer >= 1")
        out = check_writable_dir(args.out, flag="--out")  # before any episode is run
        if args.video:
            check_writable_dir(args.video, flag="--video")
        for spec in args.agent:
            label = agent_label(spec)
            res = evaluate_agent(spec, episodes=args.episodes, seed=args.seed, env_id=args.env,
                                 overrides=overrides, out=out / label,
                                 video=Path(args.video) / label if args.video else None,
                                 video_episodes=args.video_episodes, plots=args.plots, name=label,
                                 batch=args.batch, trust_model=args.trust_model, stochastic=args.stochastic)
            results.append(res)
            if args.vehicle_model == "full":
                full = evaluate_agent(spec, episodes=args.episodes, seed=args.seed, env_id=args.env,
                                      overrides=apply_overrides(overrides, {"vehicle_model": "full"}),
                                      out=out / f"{label}_full", plots=args.plots, name=f"{label} (full)",
                                      batch=args.batch, trust_model=args.trust_model,
                                      stochastic=args.stochastic)
                results.append(full)
                gaps[label] = paired_difference(res["episodes"], full["episodes"])
                (out / f"{label}_sim_to_sim_gap.json").write_text(json.dumps(gaps[label], indent=2))
    except (ConfigError, FileNotFoundError) as err:
        print(f"agents.evaluate: {err}", file=sys.stderr)
        return 2
    except gym.error.Error as err:  # an unknown --env id
        print(f"agents.evaluate: --env {args.env}: {err}", file=sys.stderr)
        return 2
    except OSError as err:  # e.g. an unwritable --out
        print(f"agents.evaluate: {err.strerror or err}: {err.filename or args.out}", file=sys.stderr)
        return 2
    except (ValueError, KeyError, zipfile.BadZipFile) as err:  # a model.zip SB3 cannot read
        print(f"agents.evaluate: cannot load the agent: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        done = ", ".join(r["agent"] for r in results) or "none"
        print(f"{parser.prog}: interrupted; agents evaluated completely: {done} (their results are under "
              f"{args.out}/<agent>/)", file=sys.stderr)
        return 130
    table = format_table(results)
    print(f"\n{args.episodes} episodes per agent, seeds {args.seed}..{args.seed + args.episodes - 1} "
          "(rates: Wilson 95 % intervals in summary.json; others: bootstrap)\n")
    print(table)
    for label, gap in gaps.items():
        print(f"\nsim-to-sim gap of {label} (full − dstp):")
        for key, lab, fmt in TABLE:
            g = gap[key]
            if math.isfinite(g["full_minus_dstp"]):
                print(f"  {lab:<14} {fmt.format(g['dstp'])} -> {fmt.format(g['full'])}  "
                      f"(Δ {g['full_minus_dstp']:+.3g}, paired 95 % "
                      f"[{g['ci95'][0]:+.3g}, {g['ci95'][1]:+.3g}])")
    out.mkdir(parents=True, exist_ok=True)
    (out / "comparison.md").write_text(table + "\n")
    (out / "comparison.json").write_text(json.dumps(
        {r["agent"]: {k: v["mean"] for k, v in r["summary"].items()} for r in results}, indent=2))
    print(f"\n[evaluate] per-episode CSVs, summary.json and plots under {out}/<agent>/; table in "
          f"{out}/comparison.md" + (f"; videos in {args.video}" if args.video else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
