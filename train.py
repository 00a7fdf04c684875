"""Train a Stable-Baselines3 agent on an overtaking environment from a config file.

    python train.py --config configs/train/ppo_rural.yaml [--set key=value ...] [--out runs/]
    python train.py --resume runs/<run>/checkpoints/<file>.zip [--set total_timesteps=200000]

The config is validated completely (train keys, the env config it carries, the SB3 keyword
arguments) before anything is built; a bad key fails at once with a ``ConfigError`` naming it.

A run directory ``<out>/<config name>_<algo>_<time>/`` holds

- ``config.yaml``: the resolved config (every key, defaults included),
- ``model.zip``: the final model; ``best_model.zip``: the best on the held-out evaluation seeds;
  ``cloned_model.zip``: the policy cloned from the baseline before RL (``pretrain.demo_steps`` > 0),
- ``checkpoints/``: periodic checkpoints (resume from any with ``--resume``),
- ``tb/``: TensorBoard logs (``tensorboard --logdir runs``), ``evaluations.npz``: periodic evaluations,
- ``metrics.json``: steps, wall time, steps/s, the last training episodes' return and success, and
  the evaluation of the final and best models.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import deque
from pathlib import Path
from typing import Any

import yaml

from agents.factory import (
    fields_doc,
    find_run_config,
    held_out_eval_callback,
    load_train_config,
    make_model,
    make_vec_env,
    resolve_train_config,
    train_config_to_dict,
)
from overtake_env.config import ConfigError, load_yaml

ROOT = Path(__file__).resolve().parent


def _live_stats_callback(total: int, window: int, show_bar: bool) -> Any:
    """Callback: a tqdm bar whose postfix shows the mean return and overtake success of the last
    ``window`` episodes; the same figures go to TensorBoard (``rollout/success_rate``, ...)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class LiveStats(BaseCallback):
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
                if not done:
                    continue
                self.episodes += 1
                self.returns.append(float(info["episode"]["r"]) if "episode" in info else float("nan"))
                collided = bool(info.get("collision", False))
                self.success.append(float(info.get("overtakes", 0) >= 1 and not collided))
                self.collisions.append(float(collided))
            if self.returns:
                self.logger.record("rollout/success_rate", sum(self.success) / len(self.success))
                self.logger.record("rollout/collision_rate", sum(self.collisions) / len(self.collisions))
            if self.bar is not None:
                self.bar.n = min(self.num_timesteps, total)
                if self.returns:
                    self.bar.set_postfix(self.summary(), refresh=False)
                self.bar.refresh() if self.n_calls % 50 == 0 else None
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

        def _on_training_end(self) -> None:
            if self.bar is not None:
                self.bar.n = min(self.num_timesteps, total)
                self.bar.close()

    return LiveStats()


def evaluate_model(model: Any, env: Any, n_episodes: int, seed: int | None = None) -> dict[str, float]:
    """Deterministic return, overtake success and collision rate over ``n_episodes`` of ``env``."""
    import numpy as np

    returns, success, collisions = [], [], []
    if seed is not None:
        env.seed(seed)
    obs = env.reset()
    ep_ret = np.zeros(env.num_envs)
    while len(returns) < n_episodes:
        action, _ = model.predict(obs, deterministic=True)
        obs, reward, dones, infos = env.step(action)
        ep_ret += reward
        for i in np.flatnonzero(dones):
            returns.append(float(ep_ret[i]))
            collided = bool(infos[i].get("collision", False))
            success.append(float(infos[i].get("overtakes", 0) >= 1 and not collided))
            collisions.append(float(collided))
            ep_ret[i] = 0.0
    return {"episodes": n_episodes, "mean_return": float(np.mean(returns[:n_episodes])),
            "success_rate": float(np.mean(success[:n_episodes])),
            "collision_rate": float(np.mean(collisions[:n_episodes]))}


def train(cfg_data: dict[str, Any], *, source: str, overrides: list[str] | None = None,
          out: str | Path = "runs", run_name: str | None = None, resume: str | Path | None = None,
          verbose: int = 0) -> Path:
    """Train from a config mapping; returns the run directory. See the module docstring.

    :param cfg_data: the raw train config mapping (from YAML).
    :param source: where it came from (named in errors).
    :param overrides: ``key.sub=value`` strings applied over ``cfg_data``.
    :param out: parent folder of the run directory.
    :param run_name: name of the run directory (default ``<config>_<algo>_<YYYYmmdd-HHMMSS>``).
    :param resume: a checkpoint or model ``.zip`` to continue; its step count carries on.
    :param verbose: SB3 verbosity.
    """
    cfg = resolve_train_config(cfg_data, overrides, source=source)  # raises before anything is built

    import torch
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback
    from stable_baselines3.common.vec_env import VecNormalize

    torch.set_num_threads(1)
    if resume is not None:
        resume = Path(resume)
        run_dir = find_run_config(resume).parent if find_run_config(resume) else Path(out) / resume.stem
    else:
        stem = Path(source.split(" ")[0]).stem if source != "<dict>" else "run"
        run_dir = Path(out) / (run_name or f"{stem}_{cfg.algo}_{time.strftime('%Y%m%d-%H%M%S')}")
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.yaml").write_text(
        f"# resolved train config (source: {source}{' + ' + ' '.join(overrides) if overrides else ''})\n"
        + yaml.safe_dump(train_config_to_dict(cfg), sort_keys=False))

    env = make_vec_env(cfg)
    if cfg.normalize_reward:
        env = VecNormalize(env, norm_obs=False, norm_reward=True, gamma=cfg.algo_kwargs.get("gamma", 0.99))
    eval_env = make_vec_env(cfg, n_envs=1, first_seed=cfg.eval_seed, cycle=cfg.eval_episodes, kind="dummy")
    if resume is not None:
        from agents.factory import ALGORITHMS

        model = ALGORITHMS[cfg.algo].load(resume, env=env, device=cfg.device,
                                          tensorboard_log=str(run_dir / "tb"))
        print(f"[train] resumed {resume} at step {model.num_timesteps}", flush=True)
    else:
        model = make_model(cfg, env, tensorboard_log=str(run_dir / "tb"), verbose=verbose)

    callbacks: list[Any] = [_live_stats_callback(cfg.total_timesteps, cfg.stats_window, cfg.progress_bar)]
    pretrained: dict[str, Any] | None = None
    if cfg.pretrain.demo_steps and resume is None:
        from agents.pretrain import pretrain

        print(f"[train] behaviour cloning: {cfg.pretrain.demo_steps} steps of the rule-based baseline "
              f"(noise {cfg.pretrain.demo_noise}), {cfg.pretrain.epochs} epochs", flush=True)
        pretrained = pretrain(model, cfg.pretrain, cfg.env_id, dict(cfg.env_config), seed=cfg.seed,
                              progress=cfg.progress_bar)
        model.save(run_dir / "cloned_model.zip")
        pretrained["eval_after_cloning"] = evaluate_model(model, eval_env, cfg.eval_episodes, cfg.eval_seed)
        ev = pretrained["eval_after_cloning"]
        print(f"[train] cloned in {pretrained['demo_seconds'] + pretrained['clone_seconds']:.0f} s (loss "
              f"{pretrained['clone_loss_last']:.4f}); held-out eval: success {ev['success_rate']:.0%}, "
              f"collisions {ev['collision_rate']:.0%}", flush=True)
    if cfg.pretrain.demo_steps and cfg.pretrain.value_warmup > int(model.num_timesteps):
        from agents.pretrain import ActorWarmup

        callbacks.append(ActorWarmup(model, cfg.pretrain.value_warmup))
    if cfg.eval_freq:
        callbacks.append(held_out_eval_callback(cfg, eval_env, run_dir))
    if cfg.checkpoint_freq:
        callbacks.append(CheckpointCallback(save_freq=max(cfg.checkpoint_freq // cfg.n_envs, 1),
                                            save_path=str(run_dir / "checkpoints"), name_prefix=cfg.algo))
    start_steps = int(model.num_timesteps)
    remaining = max(cfg.total_timesteps - start_steps, 0) if resume is not None else cfg.total_timesteps
    print(f"[train] {cfg.algo.upper()} on {cfg.env_id}, {cfg.n_envs} env(s), {remaining} steps "
          f"-> {run_dir}", flush=True)
    t0 = time.perf_counter()
    model.learn(total_timesteps=remaining, callback=CallbackList(callbacks),
                reset_num_timesteps=resume is None, tb_log_name="tb", progress_bar=False)
    wall = time.perf_counter() - t0
    model.save(run_dir / "model.zip")
    (run_dir / "checkpoints").mkdir(exist_ok=True)
    model.save(run_dir / "checkpoints" / f"{cfg.algo}_{model.num_timesteps}_steps.zip")

    live = callbacks[0]
    final_eval = evaluate_model(model, eval_env, cfg.eval_episodes, cfg.eval_seed)
    trained = int(model.num_timesteps) - (start_steps if resume is not None else 0)
    metrics: dict[str, Any] = {
        "algo": cfg.algo, "env_id": cfg.env_id, "num_timesteps": int(model.num_timesteps),
        "resumed_from": str(resume) if resume is not None else None, "trained_steps": trained,
        "wall_time_s": wall, "steps_per_s": trained / wall,
        "train_episodes": live.episodes, "train_window": live.summary(),
        "final_eval": final_eval,
    }
    if pretrained is not None:
        metrics["pretrain"] = pretrained
    if (run_dir / "best_model.zip").exists():
        from agents.factory import ALGORITHMS

        best = ALGORITHMS[cfg.algo].load(run_dir / "best_model.zip", device=cfg.device)
        metrics["best_eval"] = evaluate_model(best, eval_env, cfg.eval_episodes, cfg.eval_seed)
    (run_dir / "metrics.json").write_text(json.dumps(metrics, indent=2))
    env.close()
    eval_env.close()
    print(f"[train] done: {metrics['num_timesteps']} steps in {wall:.0f} s ({metrics['steps_per_s']:.0f} "
          f"steps/s); held-out eval of model.zip: return {final_eval['mean_return']:.2f}, success "
          f"{final_eval['success_rate']:.0%}, collisions {final_eval['collision_rate']:.0%}", flush=True)
    print(f"[train] run directory: {run_dir}", flush=True)
    return run_dir


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0] + "\n\nKeys of a train config (default, meaning):\n"
        + fields_doc(), formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Examples:\n  python train.py --config configs/train/ppo_rural.yaml\n"
               "  python train.py --config configs/train/ppo_rural.yaml --set total_timesteps=10000 "
               "--set env_config.reward.K_overtake=2\n"
               "  python train.py --resume runs/<run>/checkpoints/ppo_25000_steps.zip "
               "--set total_timesteps=100000")
    parser.add_argument("--config", default=None,
                        help="train config: a YAML path or a name under configs/train/ (default: ppo_rural)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a config key (dotted, e.g. env_config.reward.K_goback=2); repeatable")
    parser.add_argument("--out", default=str(ROOT / "runs"), help="parent folder of run directories")
    parser.add_argument("--name", default=None, help="run directory name (default: <config>_<algo>_<time>)")
    parser.add_argument("--resume", default=None, metavar="ZIP",
                        help="continue from a checkpoint; the run's config.yaml is used unless --config is "
                             "given, and the step count carries on (total_timesteps is the overall budget)")
    parser.add_argument("--verbose", type=int, default=0, help="SB3 verbosity (0, 1, 2)")
    args = parser.parse_args(argv)
    try:
        if args.config is None and args.resume is not None:
            run_cfg = find_run_config(args.resume)
            if run_cfg is None:
                raise ConfigError("no config.yaml beside the checkpoint; pass --config", source=args.resume)
            source = str(run_cfg)
        else:
            from overtake_env.config import find_config

            source = str(find_config("train", args.config or "ppo_rural"))
        load_train_config(source, args.overrides)  # fail early, with the file named
        train(load_yaml(source), source=source, overrides=args.overrides, out=args.out, run_name=args.name,
              resume=args.resume, verbose=args.verbose)
    except ConfigError as err:
        print(f"train.py: configuration error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
