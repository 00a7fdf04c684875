"""Learning benchmark: train the default PPO config on ``overtake/Rural-v0`` for a fixed budget, then
evaluate it on held-out episodes beside the rule-based baseline and the random agent.

    python benchmarks/learning.py [--timesteps 800000] [--episodes 200] [--quick] [--config ppo_rural]

With ``pretrain.demo_steps`` > 0 in the config (the default configs), the policy is first cloned from
the rule-based baseline (:mod:`agents.pretrain`), and the table shows the cloned policy before RL, the
policy after RL, and (unless ``--no-scratch``) PPO trained from scratch on the same budget.

Prints a table of the overtake success, collision and go-back rates and the mean speed of each agent
(95 % intervals in the JSON), the training throughput (env steps/s) and the share of the training
wall time spent inside the environments: every worker's env is wrapped in a timer
(:class:`agents.factory.EnvStepTimer`) around ``step``/``reset``; the times are summed over the
workers and divided by (wall time × workers), i.e. the share of the workers' time spent in the env
(the rest: IPC, policy inference, PPO updates, during which the workers wait). Writes
``benchmarks/results/learning.json``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import yaml  # noqa: E402
from common import RESULTS, table, write_json  # noqa: E402

from agents.evaluate import evaluate_agent  # noqa: E402
from agents.factory import (  # noqa: E402
    held_out_eval_callback,
    load_train_config,
    make_model,
    make_vec_env,
    train_config_to_dict,
)
from agents.pretrain import ActorWarmup, pretrain  # noqa: E402

#: Held out from training (0..), the periodic evaluations (1e6..) and agents.evaluate's default (2e6..).
EVAL_SEED = 3_000_000


def _time_batched(venv) -> None:
    """Accumulate the wall time of a batched VecEnv's ``step_wait``/``reset`` in ``venv.env_time``."""
    venv.env_time, venv.env_steps = 0.0, 0
    step_wait, reset = venv.step_wait, venv.reset

    def timed_step_wait():
        t0 = time.perf_counter()
        out = step_wait()
        venv.env_time += time.perf_counter() - t0
        venv.env_steps += venv.num_envs
        return out

    def timed_reset():
        t0 = time.perf_counter()
        out = reset()
        venv.env_time += time.perf_counter() - t0
        return out

    venv.step_wait, venv.reset = timed_step_wait, timed_reset


def train_one(cfg, run_dir: Path, timesteps: int) -> dict:
    """Train ``cfg`` (behaviour cloning first if ``pretrain.demo_steps``) with the env timed."""
    run_dir.mkdir(parents=True, exist_ok=True)
    batched = cfg.vec_env == "batched"
    env = make_vec_env(cfg, timer=not batched)
    if batched:  # one process steps all the envs: time its step/reset
        _time_batched(env.venv)
    model = make_model(cfg, env, tensorboard_log=str(run_dir / "tb"))
    eval_env = make_vec_env(cfg, n_envs=1, first_seed=cfg.eval_seed, cycle=cfg.eval_episodes, kind="dummy")
    callbacks, pre, cloned = [], None, None
    validation = None
    if cfg.eval_freq:  # validation on held-out seeds (cfg.eval_seed..), best model kept, as train.py does
        validation = held_out_eval_callback(cfg, eval_env, run_dir)
        validation.seconds, on_step = 0.0, validation._on_step

        def timed_on_step() -> bool:  # validation time is left out of the training throughput
            t0 = time.perf_counter()
            out = on_step()
            validation.seconds += time.perf_counter() - t0
            return out

        validation._on_step = timed_on_step
        callbacks.append(validation)
    if cfg.pretrain.demo_steps:
        print(f"[learning] cloning {cfg.pretrain.demo_steps} steps of the baseline", flush=True)
        pre = pretrain(model, cfg.pretrain, cfg.env_id, dict(cfg.env_config), seed=cfg.seed, progress=False)
        cloned = run_dir / "cloned_model.zip"
        model.save(cloned)
        if cfg.pretrain.value_warmup:
            callbacks.append(ActorWarmup(model, cfg.pretrain.value_warmup))
    print(f"[learning] {cfg.algo.upper()}: {timesteps} steps on {cfg.n_envs} {cfg.vec_env} env(s) -> "
          f"{run_dir}", flush=True)
    if batched:
        env.venv.env_time, env.venv.env_steps = 0.0, 0
    t0 = time.perf_counter()
    model.learn(total_timesteps=timesteps, progress_bar=False, tb_log_name="tb", callback=callbacks or None)
    wall = time.perf_counter() - t0
    validation_s = validation.seconds if validation is not None else 0.0
    wall -= validation_s
    env_times = [env.venv.env_time] if batched else env.get_attr("env_time")
    env_steps = env.venv.env_steps if batched else sum(env.get_attr("env_steps"))
    env.close()
    eval_env.close()
    best = run_dir / "best_model.zip"
    model_path = run_dir / "model.zip"
    model.save(model_path)
    (run_dir / "config.yaml").write_text(yaml.safe_dump(train_config_to_dict(cfg), sort_keys=False))
    steps = int(model.num_timesteps)
    workers = 1 if batched else cfg.n_envs  # processes that step envs
    env_share = sum(env_times) / (wall * workers)
    print(f"[learning] trained {steps} steps in {wall:.0f} s: {steps / wall:.0f} steps/s, "
          f"env share {env_share:.0%} of the workers' time", flush=True)
    return {"model": model_path, "best": best if best.is_file() else None, "cloned": cloned, "steps": steps,
            "wall": wall, "validation_s": validation_s, "env_times": env_times,
            "env_steps": env_steps, "env_share": env_share, "workers": workers, "pretrain": pre}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--config", default="ppo_rural", help="train config (default ppo_rural)")
    parser.add_argument("--timesteps", type=int, default=800_000,
                        help="RL budget (default 800000: with the 200000 demonstration steps, 10⁶ env steps)")
    parser.add_argument("--episodes", type=int, default=200, help="held-out evaluation episodes per agent")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="train config override (e.g. env_config.reward.K_overtake=2); repeatable")
    parser.add_argument("--quick", action="store_true",
                        help="smoke run: 4096 RL steps, 2000 demonstration steps, 5 episodes")
    parser.add_argument("--no-scratch", dest="scratch", action="store_false",
                        help="skip the comparison run without behaviour cloning")
    parser.add_argument("--out", default=str(RESULTS / "learning.json"), help="JSON output path")
    args = parser.parse_args(argv)
    if args.quick:
        args.timesteps, args.episodes = 4096, 5
        args.overrides = [*args.overrides, "pretrain.demo_steps=2000", "pretrain.epochs=2",
                          "pretrain.value_warmup=1024"]
    import torch

    torch.set_num_threads(1)
    overrides = [*args.overrides, f"total_timesteps={args.timesteps}", "progress_bar=false"]
    cfg = load_train_config(args.config, overrides)
    run_dir = ROOT / "runs" / f"learning_{time.strftime('%Y%m%d-%H%M%S')}"
    run_dir.mkdir(parents=True, exist_ok=True)

    trained = [train_one(cfg, run_dir / "ppo", args.timesteps)]
    if args.scratch and cfg.pretrain.demo_steps:
        scratch_cfg = load_train_config(args.config, [*overrides, "pretrain.demo_steps=0"])
        trained.append(train_one(scratch_cfg, run_dir / "ppo_scratch", args.timesteps))

    agents = []
    for t in trained:
        if t["cloned"] is not None:
            agents.append((str(t["cloned"]), "cloned (BC only, 0 RL steps)"))
        label = "ppo, BC + RL" if t["cloned"] is not None else "ppo from scratch"
        agents.append((str(t["model"]), f"{label} ({t['steps'] // 1000}k RL steps)"))
        if t["best"] is not None:
            agents.append((str(t["best"]), f"{label}, best on validation seeds"))
    agents += [("baseline", "baseline"), ("random", "random")]
    main_run = trained[0]
    steps, wall, env_share = main_run["steps"], main_run["wall"], main_run["env_share"]
    workers = main_run["workers"]
    rows, results = [], {}
    for spec, name in agents:
        t1 = time.perf_counter()
        res = evaluate_agent(spec, episodes=args.episodes, seed=EVAL_SEED,
                             out=run_dir / "eval" / name.split(" (")[0].replace(" ", "_").replace(",", ""),
                             plots=1, name=name, verbose=False)
        summ = res["summary"]
        results[name] = {"summary": summ, "eval_wall_s": time.perf_counter() - t1}
        rows.append({"agent": name, "success": summ["success"]["mean"],
                     "collision": summ["collision"]["mean"],
                     "offroad": summ["offroad"]["mean"], "go-back": summ["went_back"]["mean"],
                     "passes/km": summ["passes_per_km"]["mean"], "speed [m/s]": summ["mean_speed"]["mean"],
                     "return": summ["return"]["mean"],
                     "success 95%": "[{:.2f}, {:.2f}]".format(*summ["success"]["ci95"]),
                     "collision 95%": "[{:.2f}, {:.2f}]".format(*summ["collision"]["ci95"])})
        print(f"[learning] evaluated {name}", flush=True)
    cols = ["agent", "success", "success 95%", "collision", "collision 95%", "offroad", "go-back",
            "passes/km", "speed [m/s]", "return"]
    demos = f" after {cfg.pretrain.demo_steps} demonstration steps" if cfg.pretrain.demo_steps else ""
    print(f"\n{args.episodes} held-out episodes per agent (seeds {EVAL_SEED}..), RL budget {steps} steps"
          f"{demos}\n")
    print(table(rows, cols))
    print(f"\nRL training: {steps / wall:.0f} env steps/s, {cfg.n_envs} {cfg.vec_env} envs in {workers} "
          f"process(es); {sum(main_run['env_times']):.0f} s in the env summed over them = {env_share:.0%} of "
          f"their time ({wall:.0f} s wall)")
    if main_run["pretrain"]:
        pre = main_run["pretrain"]
        print(f"behaviour cloning before it: {pre['demo_steps']} baseline steps in "
              f"{pre['demo_seconds']:.0f} s, "
              f"cloned in {pre['clone_seconds']:.0f} s (loss {pre['clone_loss_first']:.4f} -> "
              f"{pre['clone_loss_last']:.4f})")
    path = write_json(args.out, {
        "config": args.config, "overrides": args.overrides, "timesteps": steps, "episodes": args.episodes,
        "eval_seed": EVAL_SEED, "n_envs": cfg.n_envs, "vec_env": cfg.vec_env, "train_wall_s": wall,
        "steps_per_s": steps / wall, "env_time_s": main_run["env_times"], "env_processes": workers,
        "env_steps": main_run["env_steps"], "env_share": env_share, "pretrain": main_run["pretrain"],
        "runs": [{k: (str(v) if isinstance(v, Path) else v) for k, v in t.items()} for t in trained],
        "run_dir": str(run_dir.relative_to(ROOT)), "table": rows, "agents": results})
    print(f"\n[learning] JSON: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
