"""Training as a library function, :func:`train`, run by ``train.py``, the sweep and the learning benchmark;
its command line, :func:`main`, is ``python train.py`` (in a checkout) and ``overtake-train``.

    from agents.training import train
    run_dir = train(read_layered("train", "ppo_rural")[0], source="configs/train/ppo_rural.yaml")

A run directory ``<out>/<name>/`` holds

- ``config.yaml``: the resolved config (every key, defaults included),
- ``model.zip``: the final model; ``best_model.zip``: the best on the validation seeds
  (``eval_seed``..); ``cloned_model.zip``: the policy cloned from the baseline before RL
  (``pretrain.demo_steps`` > 0),
- ``obs_normalization.npz`` with ``normalize_observation``: the running mean and variance the policy
  was trained with (``agents.evaluate`` applies them); ``best_obs_normalization.npz`` the ones saved
  with ``best_model.zip``; ``vecnormalize.npz`` (with ``normalize_observation`` or
  ``normalize_reward``): the whole VecNormalize state, observation and return statistics and
  settings, from which ``--resume`` restores it (no pickle; SB3's ``vecnormalize.pkl`` is also
  written, loaded only with ``--trust-model``),
- ``checkpoints/``: periodic checkpoints (resume from any with ``--resume``), each
  ``<algo>_<N>_steps.zip`` with its ``<algo>_vecnormalize_<N>_steps.npz`` (and SB3's ``.pkl``); one
  also at the end, and one when Ctrl-C (SIGINT) stops the training: it ends at the next env step,
  saves that checkpoint and raises :class:`TrainingInterrupted` (the command line prints it in one
  line, exit code 130); a second Ctrl-C quits at once without saving,
- ``logs/``: SB3's ``progress.csv`` (one row per PPO update: losses, entropy, and the
  ``episodes/*`` diagnostics of :class:`EpisodeDiagnostics`) and TensorBoard events,
- ``learning_curve.csv`` / ``learning_curve.png``: validation success, collisions and return against
  env steps (:class:`Validation`),
- ``metrics.json``: steps, wall time, steps/s, the share of it spent in the env, the last training
  episodes' statistics, and the validation of the final and best models.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import signal
import threading
import time
from collections import deque
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, cast

import numpy as np
import yaml

from overtake_env.envs.reward import REWARD_TERMS, is_success
from overtake_env.paths import OutputDirError, check_writable_dir

from .base import normalize
from .factory import (
    ALGORITHMS,
    TrainConfig,
    find_run_config,
    make_model,
    make_vec_env,
    replay_env_count,
    resolve_train_config,
    train_config_to_dict,
)
from .safe_load import UntrustedFileError, inspect_model_file, load_sb3_model

__all__ = ["Checkpoints", "EpisodeDiagnostics", "LiveStats", "StopRequest", "TrainingInterrupted",
           "Validation", "claim_run_dir", "curriculum_callback", "interrupt_message", "load_vecnormalize",
           "main", "plot_diagnostics", "plot_learning_curve", "resume_vecnormalize_file", "save_checkpoint",
           "save_obs_normalization", "save_vecnormalize", "stop_on_sigint", "train"]

#: How an episode ended, in the order of the diagnostics' ``episodes/end_*`` columns.
END_KINDS = ("rear-end", "head-on", "side", "offroad", "lost_control", "timeout")


def episode_end(info: Mapping[str, Any]) -> str:
    """How an episode ended: a collision kind, ``offroad``, ``lost_control`` or ``timeout``."""
    if info.get("collision", False):
        return str(info.get("collision_kind", "side"))
    if info.get("offroad", False):
        return "offroad"
    if info.get("lost_control", False):
        return "lost_control"
    return "timeout"


# ----------------------------------------------------------------------------------------- callbacks
def LiveStats(total: int, window: int, show_bar: bool) -> Any:
    """Callback: a tqdm bar whose postfix shows the mean return, success and collisions of the last
    ``window`` training episodes (or a progress line every 5 % without a bar), those of a curriculum's
    replayed level left out (they would hide how the current level goes)."""

    from stable_baselines3.common.callbacks import BaseCallback

    class _LiveStats(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.returns: deque[float] = deque(maxlen=window)
            self.success: deque[float] = deque(maxlen=window)
            self.collisions: deque[float] = deque(maxlen=window)
            self.episodes = 0
            self.bar = None
            self._last_print = 0

        def _on_training_start(self) -> None:
            if show_bar:
                from tqdm.auto import tqdm

                self.bar = tqdm(total=total, initial=self.num_timesteps, unit="step", dynamic_ncols=True,
                                smoothing=0.05, mininterval=0.5)

        def _on_step(self) -> bool:
            for done, info in zip(self.locals["dones"], self.locals["infos"], strict=True):
                if not done or info.get("curriculum_replay"):
                    continue
                self.episodes += 1
                self.returns.append(float(info["episode"]["r"]) if "episode" in info else float("nan"))
                self.success.append(float(is_success(info)))
                self.collisions.append(float(bool(info.get("collision", False))))
            if self.bar is not None:
                self.bar.n = min(self.num_timesteps, total)
                if self.returns and self.n_calls % 50 == 0:
                    self.bar.set_postfix(self.summary(), refresh=False)
                    self.bar.refresh()
            elif self.num_timesteps - self._last_print >= max(total // 20, 1):
                self._last_print = self.num_timesteps
                print(f"[train] {self.num_timesteps}/{total} steps {self.summary()}", flush=True)
            return True

        def summary(self) -> dict[str, str]:
            if not self.returns:
                return {"ep": "0"}
            n = len(self.returns)
            return {"ep": str(self.episodes), "return": f"{sum(self.returns) / n:.2f}",
                    "success": f"{sum(self.success) / n:.0%}", "collision": f"{sum(self.collisions) / n:.0%}"}

        def rates(self) -> dict[str, float]:
            n = len(self.returns)
            return {"episodes": self.episodes, "window": n,
                    "success_rate": sum(self.success) / n if n else float("nan"),
                    "collision_rate": sum(self.collisions) / n if n else float("nan"),
                    "mean_return": sum(self.returns) / n if n else float("nan")}

        def _on_training_end(self) -> None:
            if self.bar is not None:
                self.bar.n = min(self.num_timesteps, total)
                self.bar.close()

    return _LiveStats()


def EpisodeDiagnostics() -> Any:
    """Callback: statistics of the training episodes that ended during each rollout, recorded in SB3's
    logger (so ``logs/progress.csv`` has one row per update beside ``train/value_loss`` and
    ``train/entropy_loss``):

    - ``episodes/end_<kind>``: share ending in a rear-end, head-on or side collision, off the road,
      with lost control, or at the time limit;
    - ``episodes/reached_oncoming``: share that ever entered the oncoming lane;
      ``episodes/left_home``: ever left the home lane; ``episodes/passed``: completed ≥ 1 pass;
      ``episodes/went_back``: went back after a pass; ``episodes/success``;
    - ``episodes/reward_<term>``: the mean per-episode sum of each reward term;
    - ``episodes/length_s``, ``episodes/mean_speed``, ``episodes/count``.

    The episodes of a curriculum's replayed level (``curriculum.replay``) are left out.
    """

    from stable_baselines3.common.callbacks import BaseCallback

    class _Diagnostics(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self._infos: list[Mapping[str, Any]] = []

        def _on_step(self) -> bool:
            for done, info in zip(self.locals["dones"], self.locals["infos"], strict=True):
                if done and not info.get("curriculum_replay"):
                    self._infos.append(info)
            return True

        def _on_rollout_end(self) -> None:
            infos, self._infos = self._infos, []
            if not infos:
                return
            record = self.logger.record
            ends = [episode_end(i) for i in infos]
            for kind in END_KINDS:
                record(f"episodes/end_{kind.replace('-', '_')}", ends.count(kind) / len(infos))
            record("episodes/count", len(infos))
            record("episodes/reached_oncoming", np.mean([i.get("time_in_oncoming", 0.0) > 0 for i in infos]))
            record("episodes/left_home", np.mean([i.get("time_out_of_home", 0.0) > 0 for i in infos]))
            record("episodes/passed", np.mean([i.get("overtakes", 0) >= 1 for i in infos]))
            record("episodes/went_back", np.mean([i.get("returns_home", 0) >= 1 for i in infos]))
            record("episodes/success", np.mean([is_success(i) for i in infos]))
            times = np.array([float(i.get("time", 0.0)) for i in infos])
            dist = np.array([float(i.get("distance", 0.0)) for i in infos])
            record("episodes/length_s", float(times.mean()))
            record("episodes/mean_speed", float(np.mean(dist / np.maximum(times, 1e-9))))
            for term in REWARD_TERMS:
                values = [i["episode_rewards"][term] for i in infos if "episode_rewards" in i]
                if values:
                    record(f"episodes/reward_{term}", float(np.mean(values)))

        def _on_training_end(self) -> None:
            self._on_rollout_end()

    return _Diagnostics()


def validate_model(model: Any, cfg: TrainConfig, obs_norm: Mapping[str, Any] | None = None
                   ) -> dict[str, float]:
    """Success, collision and off-road rates, mean return, passes per km and speed of the deterministic
    ``model`` on the validation seeds ``eval_seed`` .. + ``eval_episodes`` of the full task (batched)."""
    from .evaluate import rollout_batched

    records, _ = rollout_batched(lambda obs: model.predict(normalize(obs, obs_norm), deterministic=True)[0],
                                 cfg.env_id, dict(cfg.env_config),
                                 range(cfg.eval_seed, cfg.eval_seed + cfg.eval_episodes),
                                 n_envs=min(cfg.eval_episodes, 20))
    return {"success": float(np.mean([r["success"] for r in records])),
            "collision": float(np.mean([r["collision"] for r in records])),
            "offroad": float(np.mean([r["offroad"] for r in records])),
            "return": float(np.mean([r["return"] for r in records])),
            "passes_per_km": float(np.nanmean([r["passes_per_km"] for r in records])),
            "mean_speed": float(np.nanmean([r["mean_speed"] for r in records]))}


def Validation(cfg: TrainConfig, run_dir: Path, normalizer: Any = None) -> Any:
    """Callback: every ``eval_freq`` env steps, the deterministic policy on the ``eval_episodes``
    validation seeds ``eval_seed``.. (the same episodes each time; batched, :func:`agents.evaluate.
    rollout_batched`) on the full task (no curriculum). Appends a row to ``learning_curve.csv`` and
    ``eval/*`` to the logger, and keeps the best model (highest success, then fewest collisions, then
    highest return; the policy at the start of RL, e.g. a clone, included) as ``best_model.zip``.
    Validation time is not counted as training time (attribute ``seconds``)."""

    from stable_baselines3.common.callbacks import BaseCallback

    class _Validation(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.rows: list[dict[str, float]] = []
            self.best: tuple[float, float, float] | None = None
            self.seconds = 0.0
            self._next = 0

        def _on_training_start(self) -> None:
            self._next = self.num_timesteps + cfg.eval_freq
            if self.num_timesteps == 0:
                self.evaluate()

        def evaluate(self) -> dict[str, float]:
            t0 = time.perf_counter()
            obs_norm = obs_normalization(normalizer)
            row = {"steps": int(self.num_timesteps), **validate_model(self.model, cfg, obs_norm)}
            self.rows.append(row)
            write_rows(run_dir / "learning_curve.csv", self.rows)
            for key in ("success", "collision", "offroad", "return"):
                self.logger.record(f"eval/{key}", row[key])
            score = (row["success"], -row["collision"], row["return"])
            if self.best is None or score > self.best:  # step 0 too: a cloned start is a candidate
                self.best = score
                self.model.save(run_dir / "best_model.zip")
                if obs_norm is not None:
                    save_obs_normalization(normalizer, run_dir / "best_obs_normalization.npz")
            self.seconds += time.perf_counter() - t0
            return row

        def _on_step(self) -> bool:
            if cfg.eval_freq and self.num_timesteps >= self._next:
                self._next += cfg.eval_freq
                self.evaluate()
            return True

    return _Validation()


def curriculum_callback(cfg: TrainConfig, venv: Any, run_dir: Path | None = None,
                        resume_steps: int | None = None) -> Any:
    """Callback of ``curriculum:``: the training envs start on ``levels[0]`` (env config overrides) and
    move to the next level at the end of a rollout once the success rate of the last ``window``
    training episodes on the level reaches ``advance_at`` and the share of them that failed is at most
    ``max_failures`` (episodes ended by a collision, off the road or out of control), after at least
    ``min_steps`` on it. With ``demote_below`` > 0 it moves back one level when, under the same
    conditions of steps and window, the success rate is below ``demote_below``. The
    last level is the full task when it is ``{}``. Recorded as ``curriculum/level`` and
    ``curriculum/success``; the levels reached are kept in ``history`` as (env steps, level) and, with
    ``run_dir``, in ``run_dir/curriculum.json`` at every change.

    With ``replay`` > 0 (``venv`` a :class:`~agents.level_mix.LevelMixVecEnv`) its last envs run a level
    drawn uniformly from ``replay_from`` .. level − 1 (the current one while there is none), redrawn at
    the end of the first rollout in which each of them has ended an episode on the drawn level; their
    episodes do not count towards moving. Recorded as ``curriculum/replay_level`` and
    ``curriculum/replay_success`` (the replayed episodes of the rollout).

    :param resume_steps: a resumed run continues on the level it was on at this step count (read from
        ``curriculum.json``; level 0 if there is none).
    """
    cur = cfg.curriculum
    path = run_dir / "curriculum.json" if run_dir is not None else None

    from stable_baselines3.common.callbacks import BaseCallback

    class _Curriculum(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.level = 0
            self.level_start = 0
            self.history: list[tuple[int, int]] = [(0, 0)]
            self.success: deque[float] = deque(maxlen=cur.window)
            self.failed: deque[float] = deque(maxlen=cur.window)
            self.replay_rows = np.asarray(getattr(venv, "replay_rows", np.arange(0)))
            self.replay_level = 0
            self.replay_ended = np.zeros(len(self.replay_rows), dtype=bool)
            self.replay_success: list[float] = []
            self.replay_rng = np.random.default_rng([cfg.seed, 0x5E91A7])
            self.snapshot: dict[str, Any] | None = None  # the level's start (curriculum.restart_after)
            self.snapshot_step = 0  # the step restart_after counts from (the level's start or last restart)
            self.snapshot_taken = 0  # the step whose state the snapshot holds (the level's start)
            self.restarts = 0
            self.restart_due = False
            if resume_steps is not None and path is not None and path.is_file():
                saved = [(int(t), int(lv)) for t, lv in json.loads(path.read_text())["history"]]
                self.history = [h for h in saved if h[0] <= resume_steps] or [(0, 0)]
                self.level_start, self.level = self.history[-1]
                self.level = min(self.level, len(cur.levels) - 1)
                # restarts so far (a level entered twice in a row): a resumed run draws the next stream
                pairs = zip(self.history, self.history[1:], strict=False)
                self.restarts = sum(a[1] == b[1] for a, b in pairs)

        def _save(self) -> None:
            if path is not None:
                path.write_text(json.dumps({"history": self.history, "levels": list(cur.levels)}))

        def _set_level(self, level: int) -> None:
            venv.reconfigure(cur.levels[level])
            if len(self.replay_rows):
                self._draw_replay_level()
                venv.replay.reconfigure(cur.levels[self.replay_level])
            # VecEnv.reset is typed array | dict | tuple; the overtaking env's observations are arrays
            self.model._last_obs = cast(np.ndarray, self.training_env.reset())
            self.model._last_episode_starts = np.ones(self.training_env.num_envs, dtype=bool)
            self._save()

        def _on_training_start(self) -> None:
            if self.level:
                print(f"[train] curriculum: resumed on level {self.level} ({cur.levels[self.level]})",
                      flush=True)
            self._set_level(self.level)
            self._take_snapshot()
            if self.level == len(cur.levels) - 1:  # a run resumed on the last level
                self._start_decay(self.level_start)

        def _start_decay(self, step: int) -> None:
            """``lr_schedule: last_level_linear``: the learning rate decays from ``step`` (the last
            level's start) to 0 at the end of the budget (:class:`~agents.factory.LastLevelSchedule`)."""
            from .factory import LastLevelSchedule

            schedule = self.model.learning_rate
            if isinstance(schedule, LastLevelSchedule) and schedule.decay_from is None:
                schedule.decay_from = 1.0 - step / self.model._total_timesteps

        def _on_rollout_start(self) -> None:
            if self.restart_due:
                self.restart_due = False
                self._restart()

        def _take_snapshot(self) -> None:
            """What :meth:`_restart` goes back to: the policy and optimiser state and the VecNormalize
            statistics as the level begins. A level begins at the end of a rollout, before that
            rollout's update (SB3 calls ``on_rollout_end`` before ``train``), so the snapshot is the
            policy that collected the previous level's last rollout. A resumed run takes it at the
            resume (the snapshot is not saved with checkpoints)."""
            if not cur.restart_after:
                return
            import copy

            norm = self.model.get_vec_normalize_env()
            self.snapshot = copy.deepcopy({
                "policy": self.model.policy.state_dict(),
                "optimizer": self.model.policy.optimizer.state_dict(),
                "obs_rms": getattr(norm, "obs_rms", None), "ret_rms": getattr(norm, "ret_rms", None)})
            self.snapshot_step = self.snapshot_taken = int(self.num_timesteps)

        def _restart(self) -> None:
            """Back to the snapshot with a fresh, seeded stream: new episode seeds and action noise."""
            import copy

            import torch

            assert self.snapshot is not None
            snap = copy.deepcopy(self.snapshot)
            self.model.policy.load_state_dict(snap["policy"])
            self.model.policy.optimizer.load_state_dict(snap["optimizer"])
            norm = self.model.get_vec_normalize_env()
            for name in ("obs_rms", "ret_rms"):  # in place: a frozen statistics object stays frozen
                live, saved = getattr(norm, name, None), snap[name]
                if live is not None and saved is not None:
                    live.mean, live.var, live.count = saved.mean, saved.var, saved.count
            self.restarts += 1
            stream = int(np.random.default_rng([cfg.seed, 0x2E57A27, self.restarts]).integers(2**31 - 1))
            torch.manual_seed(stream)
            self.training_env.seed(stream)
            self.success.clear()
            self.failed.clear()
            self.level_start = self.snapshot_step = int(self.num_timesteps)
            self.history.append((int(self.num_timesteps), self.level))
            self._set_level(self.level)
            if self.model.use_sde:  # SB3 drew this rollout's exploration matrix before the restart
                self.model.policy.reset_noise(self.training_env.num_envs)
            self.logger.record("curriculum/restarts", self.restarts)
            print(f"[train] curriculum: level {self.level} restarted at {self.num_timesteps} steps from the "
                  f"state of step {self.snapshot_taken} with a fresh stream (restart {self.restarts}, "
                  f"seed {stream})", flush=True)

        def _draw_replay_level(self) -> None:
            lo = min(cur.replay_from, self.level)
            self.replay_level = (int(self.replay_rng.integers(lo, self.level)) if self.level > lo
                                 else self.level)
            self.replay_ended[:] = False

        def _on_step(self) -> bool:
            for row, (done, info) in enumerate(zip(self.locals["dones"], self.locals["infos"], strict=True)):
                if done and info.get("curriculum_replay"):
                    self.replay_ended[row - int(self.replay_rows[0])] = True
                    self.replay_success.append(float(is_success(info)))
                elif done:
                    self.success.append(float(is_success(info)))
                    self.failed.append(float(bool(info.get("collision") or info.get("offroad")
                                                  or info.get("lost_control"))))
            return True

        def _on_rollout_end(self) -> None:
            rate = float(np.mean(self.success)) if self.success else 0.0
            failures = float(np.mean(self.failed)) if self.failed else 0.0
            self.logger.record("curriculum/level", self.level)
            self.logger.record("curriculum/success", rate)
            self.logger.record("curriculum/failures", failures)
            if len(self.replay_rows):
                self.logger.record("curriculum/replay_level", self.replay_level)
                if self.replay_success:
                    self.logger.record("curriculum/replay_success", float(np.mean(self.replay_success)))
                self.replay_success = []
                if self.replay_ended.all():
                    self._draw_replay_level()
                    from .level_mix import reset_rows

                    obs = venv.reconfigure_replay(cur.levels[self.replay_level])
                    reset_rows(self.training_env, self.model, self.replay_rows, obs)
            ready = self.num_timesteps - self.level_start >= cur.min_steps and len(self.success) >= cur.window
            if (ready and self.level < len(cur.levels) - 1 and rate >= cur.advance_at
                    and failures <= cur.max_failures):
                self._move(self.level + 1, "")
            elif ready and self.level > 0 and rate < cur.demote_below:
                self._move(self.level - 1, f", back: success {rate:.0%} < demote_below {cur.demote_below:g}")
            elif (cur.restart_after and self.level < len(cur.levels) - 1
                  and self.num_timesteps - self.snapshot_step >= cur.restart_after
                  and self.model._total_timesteps - self.num_timesteps >= cur.restart_after):
                # a fresh try needs restart_after steps of budget: one cut short would end the run on
                # the level's start policy after a few updates at a learning rate near its end
                self.restart_due = True  # before the next rollout: this one's update uses its own data

        def _move(self, level: int, why: str) -> None:
            self.level = level
            self.level_start = self.num_timesteps
            self.success.clear()
            self.failed.clear()
            self.history.append((int(self.num_timesteps), self.level))
            self._set_level(self.level)
            self._take_snapshot()
            if self.level == len(cur.levels) - 1:
                self._start_decay(int(self.num_timesteps))
            print(f"[train] curriculum: level {self.level} at {self.num_timesteps} steps "
                  f"({cur.levels[self.level]}{why})", flush=True)

    return _Curriculum()


# ----------------------------------------------------------------------------------- normalisation
def obs_normalization(normalizer: Any) -> dict[str, Any] | None:
    """The observation statistics of a ``VecNormalize`` (None without one or without ``norm_obs``)."""
    if normalizer is None or not getattr(normalizer, "norm_obs", False):
        return None
    rms = normalizer.obs_rms
    return {"mean": np.asarray(rms.mean, dtype=np.float64), "var": np.asarray(rms.var, dtype=np.float64),
            "clip": float(normalizer.clip_obs), "epsilon": float(normalizer.epsilon)}


#: First episode seed of the warm-up that sets the observation statistics (``normalize_warmup_steps``),
#: plus the train config's seed: apart from training (0..), validation (10⁶..) and evaluation (2·10⁶..).
WARMUP_SEED = 900_000_000


def warmup_observation_statistics(cfg: TrainConfig, steps: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Mean, variance and count of the observations of ``steps`` env steps (rounded up to whole vector
    steps, resets included) of uniformly random actions on ``cfg``'s own env config: the full task, the
    traffic a curriculum's first levels leave out included (``normalize_warmup_steps``)."""
    venv = make_vec_env(cfg, first_seed=WARMUP_SEED + cfg.seed)
    try:
        rng = np.random.default_rng(WARMUP_SEED + cfg.seed)
        space = venv.action_space
        rows = [np.asarray(venv.reset(), dtype=np.float64)]
        for _ in range(-(-steps // venv.num_envs)):
            if hasattr(space, "n"):
                act: np.ndarray = rng.integers(0, int(space.n), size=venv.num_envs)
            else:
                act = rng.uniform(space.low, space.high, size=(venv.num_envs, *space.shape))
            obs, _, _, _ = venv.step(act)
            rows.append(np.asarray(obs, dtype=np.float64))
    finally:
        venv.close()
    x = np.concatenate(rows)
    return x.mean(axis=0), x.var(axis=0), len(x)


def FrozenStatistics(mean: np.ndarray, var: np.ndarray, count: float) -> Any:
    """SB3's ``RunningMeanStd`` with these statistics, which ``update`` leaves as they are
    (``normalize_freeze_observation``)."""
    from stable_baselines3.common.running_mean_std import RunningMeanStd

    class _Frozen(RunningMeanStd):
        def update(self, arr: np.ndarray) -> None:
            pass

        def __reduce__(self) -> tuple[Any, ...]:  # SB3's vecnormalize.pkl: plain statistics
            return (_running_mean_std, (self.mean, self.var, self.count))

    return _running_mean_std(mean, var, count, cls=_Frozen)


def _running_mean_std(mean: np.ndarray, var: np.ndarray, count: float, cls: Any = None) -> Any:
    """An SB3 ``RunningMeanStd`` (or ``cls``) holding these statistics."""
    from stable_baselines3.common.running_mean_std import RunningMeanStd

    rms = (cls or RunningMeanStd)(shape=np.shape(mean))
    rms.mean, rms.var, rms.count = np.array(mean, dtype=np.float64), np.array(var, dtype=np.float64), count
    return rms


def save_obs_normalization(normalizer: Any, path: Path) -> None:
    """Write the statistics of :func:`obs_normalization` as a plain ``.npz`` (no pickle)."""
    stats = obs_normalization(normalizer)
    if stats is not None:
        np.savez(path, **stats)


#: The arrays of a ``vecnormalize.npz`` (``obs_*`` only with ``norm_obs``).
VECNORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon", "ret_mean",
                     "ret_var", "ret_count")


def save_vecnormalize(normalizer: Any, path: Path) -> None:
    """The state of a ``VecNormalize`` as a plain ``.npz`` (no pickle): its settings (``norm_obs``,
    ``norm_reward``, ``clip_obs``, ``clip_reward``, ``gamma``, ``epsilon``), the return statistics
    ``ret_mean`` / ``ret_var`` / ``ret_count`` and, with ``norm_obs``, the observation statistics
    ``obs_mean`` / ``obs_var`` / ``obs_count``. :func:`load_vecnormalize` restores it."""
    state: dict[str, Any] = {
        "norm_obs": bool(normalizer.norm_obs), "norm_reward": bool(normalizer.norm_reward),
        "clip_obs": float(normalizer.clip_obs), "clip_reward": float(normalizer.clip_reward),
        "gamma": float(normalizer.gamma), "epsilon": float(normalizer.epsilon),
        "ret_mean": np.asarray(normalizer.ret_rms.mean, dtype=np.float64),
        "ret_var": np.asarray(normalizer.ret_rms.var, dtype=np.float64),
        "ret_count": float(normalizer.ret_rms.count)}
    if normalizer.norm_obs:
        rms = normalizer.obs_rms
        state.update(obs_mean=np.asarray(rms.mean, dtype=np.float64),
                     obs_var=np.asarray(rms.var, dtype=np.float64), obs_count=float(rms.count))
    np.savez(path, **state)


def load_vecnormalize(path: Path, venv: Any) -> Any:
    """A fresh ``VecNormalize`` around ``venv`` (training mode) with the state
    :func:`save_vecnormalize` wrote to ``path`` (read with ``allow_pickle=False``).

    :raises UntrustedFileError: a key is missing, or the observation statistics do not fit ``venv``.
    """
    from stable_baselines3.common.running_mean_std import RunningMeanStd
    from stable_baselines3.common.vec_env import VecNormalize

    with np.load(path, allow_pickle=False) as z:
        state = {k: z[k] for k in z.files}
    missing = [k for k in VECNORMALIZE_KEYS if k not in state]
    if bool(state.get("norm_obs", False)):
        missing += [k for k in ("obs_mean", "obs_var", "obs_count") if k not in state]
    if missing:
        raise UntrustedFileError("not a VecNormalize state written by the training", source=str(path),
                                 key=missing[0], value=None, expected="keys " + ", ".join(VECNORMALIZE_KEYS)
                                 + " (and obs_mean, obs_var, obs_count with norm_obs)")
    vec = VecNormalize(venv, training=True, norm_obs=bool(state["norm_obs"]),
                       norm_reward=bool(state["norm_reward"]), clip_obs=float(state["clip_obs"]),
                       clip_reward=float(state["clip_reward"]), gamma=float(state["gamma"]),
                       epsilon=float(state["epsilon"]))
    if vec.norm_obs:
        obs_rms = vec.obs_rms
        assert isinstance(obs_rms, RunningMeanStd), "a Box observation space (one set of statistics)"
        shape = obs_rms.mean.shape
        for key in ("obs_mean", "obs_var"):
            if state[key].shape != shape:
                raise UntrustedFileError("observation statistics of another observation space",
                                         source=str(path), key=key, value=f"shape {state[key].shape}",
                                         expected=f"shape {shape} (the env's observation)")
        obs_rms.mean = state["obs_mean"].astype(np.float64)
        obs_rms.var = state["obs_var"].astype(np.float64)
        obs_rms.count = float(state["obs_count"])
    vec.ret_rms.mean = np.asarray(state["ret_mean"], dtype=np.float64).reshape(())
    vec.ret_rms.var = np.asarray(state["ret_var"], dtype=np.float64).reshape(())
    vec.ret_rms.count = float(state["ret_count"])
    return vec


def resume_vecnormalize_file(resume: Path, run_dir: Path, trust: bool = False) -> Path | None:
    """The VecNormalize state a resumed training continues from: the checkpoint's own
    (``<algo>_vecnormalize_<N>_steps.npz`` beside ``<algo>_<N>_steps.zip``), else the run's
    ``vecnormalize.npz``; SB3's ``.pkl`` of either only with ``trust``. None: nothing saved.

    :raises UntrustedFileError: only a ``.pkl`` exists and ``trust`` is false.
    """
    stems = []
    if resume.parent.name == "checkpoints" and resume.stem.endswith("_steps"):
        prefix, _, steps = resume.stem[: -len("_steps")].rpartition("_")
        stems.append(resume.parent / f"{prefix}_vecnormalize_{steps}_steps")
    stems.append(run_dir / "vecnormalize")
    for suffix in (".npz", ".pkl"):
        for stem in stems:
            candidate = stem.parent / (stem.name + suffix)
            if candidate.is_file():
                if suffix == ".pkl" and not trust:
                    raise UntrustedFileError(
                        "the run's VecNormalize statistics exist only as SB3's pickle (unpickling runs code "
                        "stored in the file)", source=str(candidate),
                        expected=f"{stem.name}.npz beside it, or pass --trust-model to load a file you made "
                                 "with SB3's unpickling")
                return candidate
    return None


def Checkpoints(cfg: TrainConfig, run_dir: Path, normalizer: Any = None) -> Any:
    """Callback: SB3's ``CheckpointCallback`` every ``checkpoint_freq`` env steps
    (``checkpoints/<algo>_<N>_steps.zip``, with SB3's ``<algo>_vecnormalize_<N>_steps.pkl``) that also
    writes the VecNormalize state as ``<algo>_vecnormalize_<N>_steps.npz`` (:func:`save_vecnormalize`,
    no pickle), which evaluation and ``--resume`` read."""
    from stable_baselines3.common.callbacks import CheckpointCallback

    class _Checkpoints(CheckpointCallback):
        def _on_step(self) -> bool:
            result = super()._on_step()
            if normalizer is not None and self.n_calls % self.save_freq == 0:
                save_vecnormalize(normalizer, Path(self._checkpoint_path("vecnormalize_", extension="npz")))
            return result

    return _Checkpoints(save_freq=max(cfg.checkpoint_freq // cfg.n_envs, 1),
                        save_path=str(run_dir / "checkpoints"), name_prefix=cfg.algo,
                        save_vecnormalize=normalizer is not None)


# ------------------------------------------------------------------------------------- interrupts
class TrainingInterrupted(KeyboardInterrupt):
    """SIGINT (Ctrl-C) stopped :func:`train` at an env step; the model and its VecNormalize state were
    saved as the checkpoint ``checkpoint`` (``--resume`` continues from it).

    :ivar steps: the env steps trained (``model.num_timesteps``).
    :ivar checkpoint: ``<run_dir>/checkpoints/<algo>_<steps>_steps.zip``.
    :ivar run_dir: the run directory.
    """

    def __init__(self, steps: int, checkpoint: Path, run_dir: Path) -> None:
        super().__init__(f"interrupted at step {steps}: checkpoint saved to {checkpoint}")
        self.steps = steps
        self.checkpoint = checkpoint
        self.run_dir = run_dir


def StopRequest() -> Any:
    """Callback: ends the training at the next env step once its ``requested`` is set (by the SIGINT
    handler of :func:`stop_on_sigint`), so that the model is saved in a consistent state: never in the
    middle of a gradient update, nor of an env step."""

    from stable_baselines3.common.callbacks import BaseCallback

    class _StopRequest(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.requested = False
            self._told = False

        def _on_step(self) -> bool:
            if self.requested and not self._told:
                self._told = True
                print(f"[train] interrupt at step {self.num_timesteps}: saving a checkpoint (Ctrl-C again "
                      "quits without saving)", flush=True)
            return not self.requested

    return _StopRequest()


def StdFloor(floor: Sequence[float]) -> Any:
    """Callback: before every rollout, the Gaussian policy's log std is raised to at least ``floor``
    (one value per action dimension; ``policy_kwargs.min_action_log_std``). PPO shrinks the steering
    noise of the continuous task to 0.04–0.06 of its scale within 10⁶ steps (docs/learning.md); with a
    floor the rollouts keep exploring it while the mean is learnt as before."""
    import torch
    from stable_baselines3.common.callbacks import BaseCallback

    class _StdFloor(BaseCallback):
        def _on_rollout_start(self) -> None:
            log_std = self.model.policy.log_std
            with torch.no_grad():
                log_std.copy_(torch.maximum(log_std, torch.as_tensor(floor, dtype=log_std.dtype)))

        def _on_step(self) -> bool:
            return True

    return _StdFloor()


@contextlib.contextmanager
def stop_on_sigint(stop: Any) -> Iterator[None]:
    """While the block runs, the first SIGINT sets ``stop.requested`` (see :func:`StopRequest`) instead
    of raising ``KeyboardInterrupt``; a second one raises it at once (the handler from before is put
    back on the first). Does nothing off the main thread (e.g. in a Ray Tune trial, where signals are
    not delivered to Python code) or where SIGINT is ignored (a background job)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGINT)
    if previous in (signal.SIG_IGN, None):
        yield
        return

    def request_stop(signum: int, frame: Any) -> None:
        stop.requested = True  # no print here: the handler may run in the middle of another print
        signal.signal(signal.SIGINT, previous)

    signal.signal(signal.SIGINT, request_stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def interrupt_message(err: KeyboardInterrupt) -> str:
    """The one line a command prints for a SIGINT during :func:`train`: the step and checkpoint of a
    :class:`TrainingInterrupted`, else that nothing was saved by the interrupt."""
    if isinstance(err, TrainingInterrupted):
        return (f"[train] interrupted at step {err.steps}: checkpoint saved to {err.checkpoint}; "
                f"continue with --resume {err.checkpoint}")
    return ("[train] interrupted outside the RL training loop (setup, behaviour cloning or the final "
            "validation): no checkpoint saved by the interrupt")


def save_checkpoint(model: Any, normalizer: Any, run_dir: Path, algo: str) -> Path:
    """``<run_dir>/checkpoints/<algo>_<N>_steps.zip`` (N: the model's env steps) and, with a
    VecNormalize, its ``<algo>_vecnormalize_<N>_steps.npz`` (:func:`save_vecnormalize`), which
    ``--resume`` reads (:func:`resume_vecnormalize_file`); returns the ``.zip``."""
    folder = run_dir / "checkpoints"
    folder.mkdir(exist_ok=True)
    steps = int(model.num_timesteps)
    path = folder / f"{algo}_{steps}_steps.zip"
    model.save(path)
    if normalizer is not None:
        save_vecnormalize(normalizer, folder / f"{algo}_vecnormalize_{steps}_steps.npz")
    return path


# ---------------------------------------------------------------------------------------- outputs
def write_rows(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    """A list of flat mappings as CSV (header from the first row)."""
    import csv

    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def read_rows(path: Path) -> list[dict[str, float]]:
    """Rows of a CSV of numbers (empty cells as NaN)."""
    import csv

    with open(path, newline="") as f:
        return [{k: float(v) if v not in ("", None) else math.nan for k, v in row.items()}
                for row in csv.DictReader(f)]


def plot_learning_curve(run_dir: Path, title: str = "") -> Path | None:
    """``learning_curve.png``: validation success and collision rates and the mean return against env
    steps, with the training episodes' success (from ``logs/progress.csv``) for comparison."""
    path = run_dir / "learning_curve.csv"
    if not path.is_file():
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = read_rows(path)
    steps = np.array([r["steps"] for r in rows])
    fig, (ax_rate, ax_ret) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    ax_rate.plot(steps, [r["success"] for r in rows], "o-", color="tab:green", label="success (validation)")
    ax_rate.plot(steps, [r["collision"] for r in rows], "o-", color="tab:red", label="collision (validation)")
    ax_rate.plot(steps, [r["offroad"] for r in rows], "o-", color="tab:orange", ms=3, label="off-road")
    progress = run_dir / "logs" / "progress.csv"
    if progress.is_file():
        train_rows = [r for r in read_rows(progress) if math.isfinite(r.get("episodes/success", math.nan))]
        if train_rows:
            ax_rate.plot([r["time/total_timesteps"] for r in train_rows],
                         [r["episodes/success"] for r in train_rows], color="tab:green", alpha=0.35, lw=1,
                         label="success (training episodes)")
    ax_rate.set_ylim(-0.03, 1.03)
    ax_rate.set_ylabel("rate")
    ax_rate.legend(fontsize=8, loc="center right")
    ax_rate.grid(alpha=0.3)
    ax_ret.plot(steps, [r["return"] for r in rows], "o-", color="tab:blue")
    ax_ret.set_ylabel("return (validation)")
    ax_ret.set_xlabel("env steps")
    ax_ret.grid(alpha=0.3)
    ax_rate.set_title(title or run_dir.name, fontsize=10)
    fig.tight_layout()
    out = run_dir / "learning_curve.png"
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


def plot_diagnostics(run_dir: Path, title: str = "") -> Path | None:
    """``diagnostics.png`` from ``logs/progress.csv`` (the :class:`EpisodeDiagnostics` columns): how
    the training episodes ended, how far they got (oncoming lane, pass, return), the per-episode sum
    of every reward term, and the value loss and entropy of the updates, against env steps."""
    path = run_dir / "logs" / "progress.csv"
    if not path.is_file():
        return None
    rows = [r for r in read_rows(path) if math.isfinite(r.get("episodes/count", math.nan))]
    if not rows:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = np.array([r["time/total_timesteps"] for r in rows])
    window = max(1, len(rows) // 40)  # a rollout holds few episodes: running means over ~2.5 % of training
    counts = np.array([r["episodes/count"] for r in rows])

    def col(name: str) -> np.ndarray:
        """The column as a running mean weighted by the episodes of each rollout."""
        values = np.array([r.get(name, math.nan) for r in rows])
        ok = np.isfinite(values)
        kernel = np.ones(window)
        num = np.convolve(np.where(ok, values * counts, 0.0), kernel, mode="same")
        den = np.convolve(np.where(ok, counts, 0.0), kernel, mode="same")
        return np.where(den > 0, num / np.maximum(den, 1e-12), np.nan)

    fig, axes = plt.subplots(2, 2, figsize=(13, 8), sharex=True)
    ax = axes[0, 0]
    ends = [col(f"episodes/end_{k.replace('-', '_')}") for k in END_KINDS]
    ax.stackplot(steps, *[np.nan_to_num(e) for e in ends], labels=END_KINDS, alpha=0.85,
                 colors=["tab:red", "darkred", "salmon", "tab:orange", "tab:purple", "tab:gray"])
    ax.set_ylim(0, 1)
    ax.set_title("how training episodes ended", fontsize=10)
    ax.legend(fontsize=7, loc="lower left")
    ax = axes[0, 1]
    for key, label in (("reached_oncoming", "entered the oncoming lane"), ("passed", "completed ≥ 1 pass"),
                       ("went_back", "went back after a pass"), ("success", "success")):
        ax.plot(steps, col(f"episodes/{key}"), label=label)
    ax.set_ylim(-0.02, 1.02)
    ax.set_title("share of training episodes that ...", fontsize=10)
    ax.legend(fontsize=7)
    ax = axes[1, 0]
    for term in REWARD_TERMS:
        values = col(f"episodes/reward_{term}")
        if np.any(np.nan_to_num(values) != 0):
            ax.plot(steps, values, label=term)
    ax.axhline(0, color="k", lw=0.6)
    ax.set_title("reward terms summed per episode", fontsize=10)
    ax.legend(fontsize=7, ncol=2)
    ax.set_xlabel("env steps")
    ax = axes[1, 1]
    ax.plot(steps, col("train/value_loss"), color="tab:blue", label="value loss")
    ax.set_yscale("log")
    ax.set_xlabel("env steps")
    ax.legend(fontsize=7, loc="upper left")
    twin = ax.twinx()
    twin.plot(steps, -col("train/entropy_loss"), color="tab:green", label="entropy")
    twin.legend(fontsize=7, loc="upper right")
    ax.set_title("value loss and policy entropy", fontsize=10)
    for a in axes.flat:
        a.grid(alpha=0.3)
    fig.suptitle((title or run_dir.name) + f" (running means over {window} updates)", fontsize=11)
    fig.tight_layout()
    out = run_dir / "diagnostics.png"
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


# ------------------------------------------------------------------------------------------ train
def claim_run_dir(run_dir: Path, *, overwrite: bool) -> None:
    """Check that a new run may write into ``run_dir``: a folder that does not exist, or holds no run
    (no ``config.yaml``, which every run writes first), or ``overwrite`` is set. Nothing is changed.

    :raises OutputDirError: ``run_dir`` holds a run and ``overwrite`` is false; the message names the
        folder, what is in it and the two ways out (``--overwrite``, another ``--name``).
    """
    if overwrite or not (run_dir / "config.yaml").is_file():
        return
    held = ", ".join(name for name in ("config.yaml", "model.zip", "best_model.zip", "checkpoints")
                     if (run_dir / name).exists())
    raise OutputDirError(f"{run_dir} already holds a run ({held}); pass --overwrite to replace it, "
                         "or choose another --name", source="--name",
                         expected="a run directory that does not hold a run yet")


#: SB3 constructor arguments a loaded model takes from its config, not from the file (schedules are
#: rebuilt from the config by :func:`agents.safe_load.load_sb3_model`).
_REBUILT_FROM_CONFIG = frozenset({"learning_rate", "clip_range", "clip_range_vf", "policy_kwargs"})


def _stored_data(model_zip: Path) -> dict[str, Any]:
    """The plain JSON entries of a SB3 ``.zip``'s ``data`` (:func:`agents.safe_load.read_model_data`:
    nothing is unpickled; a file that is no model zip raises its ``UntrustedFileError``)."""
    from .safe_load import read_model_data

    data = read_model_data(Path(model_zip).read_bytes(), model_zip)
    return {k: v for k, v in data.items() if not isinstance(v, dict)}


def stored_num_timesteps(model_zip: Path) -> int:
    """The step count a checkpoint or model was saved at [env steps]."""
    return int(_stored_data(model_zip).get("num_timesteps", 0))


def check_stored_algo_kwargs(model_zip: Path, cfg: TrainConfig, flag: str) -> None:
    """Refuse a config whose ``algo_kwargs`` differ from the ones the model file was trained with:
    SB3's load keeps the file's values (``ent_coef``, ``n_epochs``, ``batch_size``, ``gamma``, ...), so a
    changed value would be recorded in ``config.yaml`` but not trained with. Schedules (learning rate,
    clip range) are rebuilt from the config and may change.

    :raises ConfigError: naming the key, the config's value and the file's, before anything is built.
    """
    from overtake_env.config import ConfigError

    stored = _stored_data(model_zip)
    for key, value in cfg.algo_kwargs.items():
        if key in _REBUILT_FROM_CONFIG or key not in stored:
            continue
        if stored[key] != value:
            raise ConfigError(f"{flag} keeps the hyperparameters of {model_zip.name} (SB3 loads them from "
                              "the file); start a new run to change it", key=f"algo_kwargs.{key}",
                              value=value, expected=f"{stored[key]!r}, the file's")


def train(cfg_data: Mapping[str, Any], *, source: str, overrides: Sequence[str] | None = None,
          out: str | os.PathLike[str] = "runs", run_name: str | None = None,
          resume: str | os.PathLike[str] | None = None, verbose: int = 0, trust_model: bool = False,
          overwrite: bool = False, branch: str | os.PathLike[str] | None = None) -> Path:
    """Train from a config mapping; returns the run directory (see the module docstring).

    :param cfg_data: the raw train config mapping (from YAML).
    :param source: where it came from (named in errors).
    :param overrides: ``key.sub=value`` strings applied over ``cfg_data``.
    :param out: parent folder of the run directory.
    :param run_name: name of the run directory (default ``<config>_<algo>_<YYYYmmdd-HHMMSS>``; with
        ``branch``, ``<source run>_<checkpoint file stem>``).
    :param resume: a checkpoint or model ``.zip`` to continue; its step count carries on. It is loaded
        without running code stored in it (:func:`agents.safe_load.load_sb3_model`: spaces, policy and
        schedules rebuilt from the config, as for a new model), its VecNormalize state from the
        ``.npz`` of :func:`resume_vecnormalize_file`.
    :param verbose: SB3 verbosity.
    :param trust_model: load ``resume`` or ``branch`` and a VecNormalize ``.pkl`` with SB3's unpickling
        (runs code stored in the files: only for files you made).
    :param overwrite: a new run (no ``resume``) may replace a run directory that already holds a run:
        the old one is deleted once the config is valid. Without it such a directory is an error
        (:func:`claim_run_dir`), raised before anything is built.
    :param branch: a checkpoint or model ``.zip`` of another run to start a *new* run from (in
        ``out/run_name``, claimed as a new run): loaded as ``resume`` is (weights, step count, its
        VecNormalize state, which must be the checkpoint's own), and the curriculum continues on the level
        the source run was on at that step (the source's ``curriculum.json`` up to the step). The source
        run is not touched, and the new run may neither be, hold nor lie in it. This is how one start is
        trained on under several configs, e.g. the full task with other reward weights; ``algo_kwargs``
        other than the schedules must be the file's (:func:`check_stored_algo_kwargs`).
    :raises OutputDirError: the run directory already holds a run and ``overwrite`` is false.
    :raises UntrustedFileError: ``resume`` or ``branch`` (or its statistics) cannot be loaded safely;
        before anything is built or written.
    :raises ConfigError: ``resume`` and ``branch`` both given; ``branch`` missing, without VecNormalize
        statistics of its own (when the config normalises), or either with other ``algo_kwargs`` than
        the file was trained with; before anything is built or written.
    """
    from overtake_env.config import ConfigError

    cfg = resolve_train_config(cfg_data, overrides, source=source)  # raises before anything is built
    vecnormalize_state = None
    branch_run: Path | None = None  # the run a branch starts from
    if resume is not None and branch is not None:
        raise ConfigError("--resume and --branch exclude each other", key="branch", value=str(branch),
                          expected="either --resume (continue a run) or --branch (a new run from a "
                                   "checkpoint)")
    branch_history: list[tuple[int, int]] | None = None  # the source's curriculum up to the branch step
    if branch is not None:
        branch = Path(branch)
        if not branch.is_file():
            raise ConfigError("no such checkpoint", key="branch", value=str(branch),
                              expected="a .zip checkpoint or model of an existing run")
        source_cfg = find_run_config(branch)
        branch_run = (source_cfg.parent if source_cfg is not None
                      else branch.parent.parent if branch.parent.name == "checkpoints" else branch.parent)
        run_dir = Path(out) / (run_name or f"{branch_run.name}_{branch.stem}")
        target, origin = run_dir.resolve(), branch_run.resolve()
        if target == origin or target in origin.parents:  # --overwrite would delete the source
            raise OutputDirError(f"--branch starts a new run, not in {branch_run}, the run it branches from, "
                                 "nor in a folder that holds it (continue that run with --resume)",
                                 source="--name", expected="a run directory that neither is nor holds the "
                                                           "source run")
        check_writable_dir(out, flag="--out")
        if not trust_model:
            inspect_model_file(branch, ALGORITHMS[cfg.algo], run_config=cfg, source=source)
        check_stored_algo_kwargs(branch, cfg, flag="--branch")
        if cfg.normalize_observation or cfg.normalize_reward:
            vecnormalize_state = resume_vecnormalize_file(branch, branch_run, trust=trust_model)
            own = (vecnormalize_state is not None
                   and (vecnormalize_state.parent == branch.parent or branch.name == "model.zip"))
            if not own:
                raise ConfigError("the checkpoint has no VecNormalize state of its own (the run's final "
                                  "statistics belong to its model.zip, not to this file)", key="branch",
                                  value=str(branch), expected="a checkpoints/<algo>_<N>_steps.zip with its "
                                  "<algo>_vecnormalize_<N>_steps.npz, or the run's model.zip")
        if cfg.curriculum.levels and (branch_run / "curriculum.json").is_file():
            steps = stored_num_timesteps(branch)
            saved = json.loads((branch_run / "curriculum.json").read_text())["history"]
            branch_history = [(int(t), int(lv)) for t, lv in saved if int(t) <= steps] or [(0, 0)]
        claim_run_dir(run_dir, overwrite=overwrite)
    elif resume is not None:
        resume = Path(resume)
        run_cfg = find_run_config(resume)
        run_dir = run_cfg.parent if run_cfg else Path(out) / resume.stem
        check_writable_dir(run_dir, flag="--resume (its run directory)" if run_cfg else "--out")
        if not trust_model:  # refuse an unsafe file before anything is built or written
            inspect_model_file(resume, ALGORITHMS[cfg.algo], run_config=cfg, source=source)
        check_stored_algo_kwargs(resume, cfg, flag="--resume")
        if cfg.normalize_observation or cfg.normalize_reward:
            vecnormalize_state = resume_vecnormalize_file(resume, run_dir, trust=trust_model)
    else:
        stem = Path(source.split(" ")[0]).stem if source != "<dict>" else "run"
        run_dir = Path(out) / (run_name or f"{stem}_{cfg.algo}_{time.strftime('%Y%m%d-%H%M%S')}")
        check_writable_dir(out, flag="--out")  # before anything is built
        claim_run_dir(run_dir, overwrite=overwrite)

    import torch
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.vec_env import VecNormalize

    torch.set_num_threads(1)
    start = resume if resume is not None else branch  # the checkpoint this run starts from, if any
    if resume is None and overwrite and (run_dir / "config.yaml").exists():
        shutil.rmtree(run_dir)  # the old run's files (checkpoints, best model) must not mix with the new
    run_dir.mkdir(parents=True, exist_ok=True)
    if branch is not None:  # the source's curriculum up to the branch step, which the callback continues
        (run_dir / "curriculum.json").unlink(missing_ok=True)
        if branch_history is not None:
            (run_dir / "curriculum.json").write_text(json.dumps({"history": branch_history,
                                                                 "levels": list(cfg.curriculum.levels)}))
    (run_dir / "config.yaml").write_text(
        f"# resolved train config (source: {source}{' + ' + ' '.join(overrides) if overrides else ''})\n"
        + yaml.safe_dump(train_config_to_dict(cfg), sort_keys=False))

    env = make_vec_env(cfg, replay_envs=replay_env_count(cfg))
    adapter = env.venv if cfg.vec_env == "batched" else None  # the batched env (timed, reconfigurable)
    normalizer = None
    gamma = float(cfg.algo_kwargs.get("gamma", 0.99))
    if cfg.normalize_observation or cfg.normalize_reward:
        if vecnormalize_state is not None and vecnormalize_state.suffix == ".npz":
            env = load_vecnormalize(vecnormalize_state, env)
        elif vecnormalize_state is not None:  # a .pkl, trusted (--trust-model)
            env = VecNormalize.load(str(vecnormalize_state), env)
        else:
            env = VecNormalize(env, norm_obs=cfg.normalize_observation, norm_reward=cfg.normalize_reward,
                               gamma=gamma, clip_obs=10.0, epsilon=cfg.normalize_epsilon)
            if cfg.normalize_warmup_steps:
                t0 = time.perf_counter()
                mean, var, count = warmup_observation_statistics(cfg, cfg.normalize_warmup_steps)
                env.obs_rms = _running_mean_std(mean, var, float(count))
                print(f"[train] observation statistics from {count} observations of random actions on the "
                      f"full task ({time.perf_counter() - t0:.0f} s)", flush=True)
        if cfg.normalize_freeze_observation:
            rms = env.obs_rms
            env.obs_rms = FrozenStatistics(rms.mean, rms.var, rms.count)
        normalizer = env
    if start is not None:
        model = load_sb3_model(start, ALGORITHMS[cfg.algo], run_config=cfg, env=env, device=cfg.device,
                               trust=trust_model, source=source)
        print(f"[train] {'resumed' if resume is not None else 'branched from'} {start} at step "
              f"{model.num_timesteps}", flush=True)
    else:
        model = make_model(cfg, env, verbose=verbose)
    model.set_logger(configure(str(run_dir / "logs"), ["csv", "tensorboard"]))

    live = LiveStats(cfg.total_timesteps, cfg.stats_window, cfg.progress_bar)
    callbacks: list[Any] = [live, EpisodeDiagnostics()]
    pretrained: dict[str, Any] | None = None
    if cfg.pretrain.demo_steps and start is None:
        from .pretrain import pretrain

        print(f"[train] behaviour cloning: {cfg.pretrain.demo_steps} steps of the rule-based baseline "
              f"(noise {cfg.pretrain.demo_noise}), {cfg.pretrain.epochs} epochs", flush=True)
        pretrained = pretrain(model, cfg.pretrain, cfg.env_id, dict(cfg.env_config), seed=cfg.seed,
                              progress=cfg.progress_bar)
        model.save(run_dir / "cloned_model.zip")
        ev = pretrained["eval_after_cloning"] = validate_model(model, cfg)
        print(f"[train] cloned in {pretrained['demo_seconds'] + pretrained['clone_seconds']:.0f} s (loss "
              f"{pretrained['clone_loss_last']:.4f}); validation: success {ev['success']:.0%}, collisions "
              f"{ev['collision']:.0%}", flush=True)
    if cfg.pretrain.demo_steps and cfg.pretrain.value_warmup > int(model.num_timesteps):
        from .pretrain import ActorWarmup

        callbacks.append(ActorWarmup(model, cfg.pretrain.value_warmup))
    if cfg.pretrain.demo_steps and cfg.pretrain.bc_weight > 0 and pretrained is not None:
        from .pretrain import BCRegularizer

        callbacks.append(BCRegularizer(model, pretrained["demos"], cfg.pretrain))
    if pretrained is not None:
        pretrained.pop("demos", None)
    curriculum = None
    if cfg.curriculum.levels:  # a resumed run continues on the level it was on
        if adapter is None:
            raise ConfigError("a curriculum needs the batched env", key="vec_env", value=cfg.vec_env,
                              expected="batched")
        curriculum = curriculum_callback(cfg, adapter, run_dir,
                                         int(model.num_timesteps) if start is not None else None)
        callbacks.append(curriculum)
    validation = None
    if cfg.eval_freq:
        validation = Validation(cfg, run_dir, normalizer)
        callbacks.append(validation)
    if cfg.checkpoint_freq:
        callbacks.append(Checkpoints(cfg, run_dir, normalizer))
    if cfg.policy_kwargs.min_action_log_std is not None:
        callbacks.append(StdFloor(cfg.policy_kwargs.min_action_log_std))
    stop = StopRequest()
    callbacks.insert(0, stop)
    start_steps = int(model.num_timesteps)
    remaining = max(cfg.total_timesteps - start_steps, 0) if start is not None else cfg.total_timesteps
    if adapter is not None:
        adapter.env_time, adapter.env_steps = 0.0, 0
    with stop_on_sigint(stop):
        print(f"[train] {cfg.algo.upper()} on {cfg.env_id}, {cfg.n_envs} env(s), {remaining} steps "
              f"-> {run_dir}", flush=True)
        t0 = time.perf_counter()
        model.learn(total_timesteps=remaining, callback=CallbackList(callbacks),
                    reset_num_timesteps=start is None, tb_log_name="tb", progress_bar=False)
    if stop.requested:  # SIGINT: the training stopped at an env step; keep what it learnt
        checkpoint = save_checkpoint(model, normalizer, run_dir, cfg.algo)
        model.logger.close()
        env.close()
        raise TrainingInterrupted(int(model.num_timesteps), checkpoint, run_dir)
    wall = time.perf_counter() - t0 - (validation.seconds if validation is not None else 0.0)
    model.save(run_dir / "model.zip")
    if normalizer is not None:
        normalizer.save(str(run_dir / "vecnormalize.pkl"))
        save_vecnormalize(normalizer, run_dir / "vecnormalize.npz")
        save_obs_normalization(normalizer, run_dir / "obs_normalization.npz")
    save_checkpoint(model, normalizer, run_dir, cfg.algo)

    final_eval = validation.evaluate() if validation is not None else None
    trained = int(model.num_timesteps) - (start_steps if start is not None else 0)
    metrics: dict[str, Any] = {
        "algo": cfg.algo, "env_id": cfg.env_id, "num_timesteps": int(model.num_timesteps),
        "resumed_from": str(resume) if resume is not None else None,
        "branched_from": str(branch) if branch is not None else None, "trained_steps": trained,
        "wall_time_s": wall, "steps_per_s": trained / wall if wall > 0 else float("nan"),
        "env_time_s": adapter.env_time if adapter is not None else None,
        "env_share": adapter.env_time / wall if adapter is not None and wall > 0 else None,
        "validation_s": validation.seconds if validation is not None else 0.0,
        "train_episodes": live.episodes, "train_window": live.rates(), "final_eval": final_eval,
        "best_eval": None, "curriculum": curriculum.history if curriculum is not None else None,
    }
    if validation is not None and validation.best is not None:
        metrics["best_eval"] = max(validation.rows,
                                   key=lambda r: (r["success"], -r["collision"], r["return"]))
    if pretrained is not None:
        metrics["pretrain"] = pretrained
    (run_dir / "metrics.json").write_text(json.dumps(metrics, indent=2))
    env.close()
    with contextlib.suppress(ImportError):  # matplotlib is the plot extra
        plot_learning_curve(run_dir, title=f"{run_dir.name}: {cfg.algo.upper()} on {cfg.env_id}")
        plot_diagnostics(run_dir, title=f"{run_dir.name}: training episodes")
    ev = final_eval or {}
    shown = (f"validation of model.zip: return {ev['return']:.2f}, success {ev['success']:.0%}, "
             f"collisions {ev['collision']:.0%}") if ev else "no validation (eval_freq 0)"
    print(f"[train] done: {metrics['num_timesteps']} steps in {wall:.0f} s ({metrics['steps_per_s']:.0f} "
          f"steps/s); {shown}", flush=True)
    print(f"[train] run directory: {run_dir}", flush=True)
    return run_dir


def _default_out() -> Path:
    """``runs/`` of the source checkout (``pyproject.toml`` beside ``agents/``), else of the
    current directory (an installed wheel)."""
    checkout = Path(__file__).resolve().parents[1]
    return checkout / "runs" if (checkout / "pyproject.toml").is_file() else Path("runs")


def main(argv: Sequence[str] | None = None, prog: str | None = None) -> int:
    """The command line of ``overtake-train`` (``python train.py`` in a checkout): train from a
    config file, resume from a checkpoint or branch a new run from one; returns the exit status (2: bad
    config, unsafe or mismatched checkpoint)."""
    import argparse
    import sys

    from overtake_env.cli import startup_done
    from overtake_env.config import ConfigError, find_config, read_layered

    startup_done()

    from .factory import fields_doc, load_train_config
    from .safe_load import TRUST_HELP

    parser = argparse.ArgumentParser(
        prog=prog,
        description="Train a Stable-Baselines3 agent on an overtaking environment from a config file."
        "\n\nKeys of a train config (default, meaning):\n" + fields_doc(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Examples:\n  %(prog)s --config ppo_rural\n"
               "  %(prog)s --config my_config.yaml --set total_timesteps=10000 "
               "--set env_config.reward.K_overtake=2\n"
               "  %(prog)s --resume runs/<run>/checkpoints/ppo_25000_steps.zip "
               "--set total_timesteps=100000\n"
               "  %(prog)s --branch runs/<run>/checkpoints/ppo_2500000_steps.zip --name <new run> "
               "--set env_config.reward.K_goback=2")
    parser.add_argument("--config", default=None,
                        help="train config: a YAML path or a name under configs/train/ "
                             "(default: ppo_rural_meta)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a config key (dotted, e.g. env_config.reward.K_goback=2); repeatable")
    parser.add_argument("--out", default=str(_default_out()), help="parent folder of run directories")
    parser.add_argument("--name", default=None,
                        help="run directory name (default: <config>_<algo>_<time>; with --branch, <source "
                             "run>_<checkpoint>); one that already holds a run is an error unless "
                             "--overwrite")
    parser.add_argument("--overwrite", action="store_true",
                        help="let a new run replace the run already in <out>/<name> (its files are deleted)")
    parser.add_argument("--resume", default=None, metavar="ZIP",
                        help="continue from a checkpoint; the run's config.yaml is used unless --config is "
                             "given, and the step count carries on (total_timesteps is the overall budget)")
    parser.add_argument("--branch", default=None, metavar="ZIP",
                        help="start a new run (--name) from a checkpoint of another run: its weights, step "
                             "count, VecNormalize state and curriculum level carry over, the source run is "
                             "not touched; its config.yaml is used unless --config is given (e.g. the same "
                             "start trained on under other reward weights)")
    parser.add_argument("--trust-model", action="store_true",
                        help="--resume, --branch: " + TRUST_HELP + " (default: the checkpoint is loaded "
                             "without unpickling, its spaces, policy and schedules rebuilt from the config, "
                             "its VecNormalize state from the .npz the training wrote)")
    parser.add_argument("--verbose", type=int, default=0, help="SB3 verbosity (0, 1, 2)")
    args = parser.parse_args(argv)
    try:
        if args.resume is not None and args.branch is not None:
            raise ConfigError("--resume and --branch exclude each other", key="branch", value=args.branch,
                              expected="either --resume (continue a run) or --branch (a new run from a "
                                       "checkpoint)")
        if args.resume is None:  # an unwritable --out fails first, before the config is even read
            check_writable_dir(args.out, flag="--out")
        start = args.resume if args.resume is not None else args.branch
        if args.config is None and start is not None:
            run_cfg = find_run_config(start)
            if run_cfg is None:
                raise ConfigError("no config.yaml beside the checkpoint; pass --config", source=start)
            source = str(run_cfg)
        else:
            source = str(find_config("train", args.config or "ppo_rural_meta"))
        load_train_config(source, args.overrides)  # fail early, with the file named
        data, _ = read_layered("train", source)
        train({**data, "extends": None}, source=source, overrides=args.overrides, out=args.out,
              run_name=args.name, resume=args.resume, verbose=args.verbose, trust_model=args.trust_model,
              overwrite=args.overwrite, branch=args.branch)
    except UntrustedFileError as err:  # --resume / --branch of a file that cannot be loaded safely
        print(f"{parser.prog}: cannot {'resume' if args.branch is None else 'branch'}: {err}",
              file=sys.stderr)
        return 2
    except OutputDirError as err:  # an unwritable --out or a --name in use, before anything is built
        print(f"{parser.prog}: {err}", file=sys.stderr)
        return 2
    except ConfigError as err:
        print(f"{parser.prog}: configuration error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:  # Ctrl-C: one line, the checkpoint to resume from
        print(interrupt_message(err), file=sys.stderr)
        return 130
    return 0
