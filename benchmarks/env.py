"""Environment speed: overtake_env against highway-env, side by side in one run.

    python benchmarks/env.py [--quick] [--no-batched] [--out benchmarks/results/env.json]

Three sections: single envs against highway-env; the natively batched vector env at N = 16 ... 1024
beside gymnasium's SyncVectorEnv and SB3's SubprocVecEnv over the single env; PPO training steps/s
with each vectorisation (and highway-env's) and the share of training wall time spent in the env.

Random actions (drawn before the timed loop) through ``gymnasium.make`` (so both go through the
same wrappers), resets included.
Pairs at matching vehicle counts: ``overtake/Rural-v0`` against highway-env's ``two-way-v0`` and
``overtake/Highway-v0`` against ``highway-fast-v0``. Steps/s counts agent decisions; the real-time
factor (simulated seconds per wall second) is the comparison that matters, since one
``overtake_env`` step is 0.1 s (DSTP at 100 Hz) and one highway-env step is 1 s (at 15 Hz or 5 Hz).
Medians over repeats; the machine is shared, so compare the ratios measured in the same run.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import gymnasium as gym

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import BATCHED_VEHICLES, RESULTS, median_time, table, write_json

import overtake_env  # noqa: F401  (registers the ids)


def count_vehicles(env: gym.Env) -> int:
    """Vehicles on the road other than the ego."""
    u = env.unwrapped
    if hasattr(u, "sim"):
        return int(u.sim.traffic.active.sum())
    return len(u.road.vehicles) - 1


def measure(env_id: str, config: dict | None, steps: int, repeats: int) -> dict:
    env = gym.make(env_id, config=config) if config is not None else gym.make(env_id)
    env.reset(seed=0)
    env.action_space.seed(0)
    n_vehicles = count_vehicles(env)
    u = env.unwrapped
    policy_hz = u.config.simulation.policy_frequency if hasattr(u, "sim") else u.config["policy_frequency"]
    sim_dt = 1.0 / policy_hz

    # Actions are drawn before timing (gymnasium's Box.sample costs ~20 µs, more than half an
    # overtake_env step): the figure is the env's, not the sampler's.
    actions = [env.action_space.sample() for _ in range(steps)]

    def run() -> None:
        for a in actions:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()

    wall = median_time(run, repeats=repeats)
    env.close()
    return {"env": env_id, "config": config or {}, "vehicles": n_vehicles, "sim_s_per_step": sim_dt,
            "steps_per_s": steps / wall, "real_time_factor": steps * sim_dt / wall}


class TimedVecEnv:
    """Wraps an SB3 VecEnv and accumulates the wall time spent inside it [s]."""

    def __init__(self, venv) -> None:
        from stable_baselines3.common.vec_env import VecEnvWrapper

        outer = self

        class _Timed(VecEnvWrapper):
            def reset(self):
                t0 = time.perf_counter()
                obs = self.venv.reset()
                outer.seconds += time.perf_counter() - t0
                return obs

            def step_wait(self):
                t0 = time.perf_counter()
                out = self.venv.step_wait()
                outer.seconds += time.perf_counter() - t0
                return out

            def step_async(self, actions):
                t0 = time.perf_counter()
                self.venv.step_async(actions)
                outer.seconds += time.perf_counter() - t0

        self.seconds = 0.0
        self.env = _Timed(venv)


def batched_rows(sizes: list[int], steps: int, repeats: int) -> list[dict]:
    """The natively batched env at several N, and gymnasium's / SB3's vectorisation of the single env."""
    import numpy as np

    rows = []
    cfg = {"traffic_vehicles": BATCHED_VEHICLES}

    def rate(step_fn, reset_fn, n: int, n_steps: int) -> float:
        rng = np.random.default_rng(0)
        actions = [np.column_stack([rng.uniform(-0.3, 0.3, n), rng.uniform(-0.3, 1.0, n)]).astype(np.float32)
                   for _ in range(n_steps)]
        reset_fn()

        def run() -> None:
            for a in actions:
                step_fn(a)

        return n * n_steps / median_time(run, repeats=repeats)

    for n in sizes:
        venv = gym.make_vec("overtake/Rural-v0", num_envs=n, config=cfg)
        r = rate(venv.step, lambda v=venv: v.reset(seed=0), n, max(10, steps // n))
        rows.append({"vectorisation": "overtake_env batched (make_vec)", "num_envs": n, "env_steps_per_s": r,
                     "real_time_factor": r * 0.1})
        print(f"  batched N={n}: {r:,.0f} env-steps/s", flush=True)
    n = 16
    sync = gym.vector.SyncVectorEnv([lambda: gym.make("overtake/Rural-v0", config=cfg) for _ in range(n)])
    r = rate(sync.step, lambda: sync.reset(seed=0), n, max(10, steps // n))
    rows.append({"vectorisation": "gymnasium SyncVectorEnv", "num_envs": n, "env_steps_per_s": r,
                 "real_time_factor": r * 0.1})
    sync.close()
    from stable_baselines3.common.vec_env import SubprocVecEnv

    sub = SubprocVecEnv([lambda: gym.make("overtake_env:overtake/Rural-v0", config=cfg) for _ in range(2)])

    def sub_step(a):
        sub.step(a)

    r = rate(sub_step, sub.reset, 2, max(10, steps // 4))
    rows.append({"vectorisation": "SB3 SubprocVecEnv (2 workers)", "num_envs": 2, "env_steps_per_s": r,
                 "real_time_factor": r * 0.1})
    sub.close()
    return rows


def ppo_rows(timesteps: int) -> list[dict]:
    """PPO training steps/s and the share of its wall time spent in the env, per vectorisation."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    from overtake_env.envs.sb3 import OvertakeSB3VecEnv

    torch.set_num_threads(1)
    cfg = {"traffic_vehicles": BATCHED_VEHICLES}
    setups = [
        ("overtake_env batched (SB3 adapter)", 256,
         lambda: OvertakeSB3VecEnv("overtake/Rural-v0", n_envs=256, config=cfg, seed=0), timesteps),
        ("SB3 DummyVecEnv over OvertakeEnv", 16,
         lambda: make_vec_env("overtake/Rural-v0", 16, seed=0, env_kwargs={"config": cfg},
                              vec_env_cls=DummyVecEnv), timesteps),
        ("SB3 SubprocVecEnv over OvertakeEnv", 2,
         lambda: make_vec_env("overtake_env:overtake/Rural-v0", 2, seed=0, env_kwargs={"config": cfg},
                              vec_env_cls=SubprocVecEnv), timesteps // 2),
        ("highway-env highway-fast-v0 (DummyVecEnv)", 4,
         lambda: make_vec_env("highway-fast-v0", 4, seed=0, vec_env_cls=DummyVecEnv),
         max(512, timesteps // 32)),
    ]
    rows = []
    for name, n, make, steps in setups:
        timed = TimedVecEnv(VecMonitor(make()))
        # SB3's PPO defaults with a [64, 64] tanh net (the continuous default of an early session).
        n_steps = max(32, 2048 // n)
        model = PPO("MlpPolicy", timed.env, n_steps=n_steps, batch_size=min(256, n_steps * n), n_epochs=10,
                    learning_rate=3e-4, policy_kwargs={"net_arch": [64, 64], "activation_fn": torch.nn.Tanh},
                    device="cpu", seed=0, verbose=0)
        t0 = time.perf_counter()
        model.learn(steps)
        wall = time.perf_counter() - t0
        rows.append({"vectorisation": name, "num_envs": n, "timesteps": model.num_timesteps,
                     "train_steps_per_s": model.num_timesteps / wall, "env_share": timed.seconds / wall})
        print(f"  PPO {name}: {model.num_timesteps / wall:,.0f} steps/s, env {timed.seconds / wall:.0%}",
              flush=True)
        timed.env.close()
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="short runs (smoke test)")
    parser.add_argument("--out", default=str(RESULTS / "env.json"), help="JSON output path")
    parser.add_argument("--no-batched", action="store_true", help="skip the vector-env and PPO sections")
    parser.add_argument("--ppo-timesteps", type=int, default=32768, help="PPO budget per vectorisation")
    args = parser.parse_args()
    warnings.filterwarnings("ignore")
    import highway_env  # noqa: F401  (registers highway-env's ids)

    ours_steps, theirs_steps = (200, 20) if args.quick else (3000, 150)
    repeats = 3 if args.quick else 5
    # highway-env's two-way-v0 carries 5 vehicles besides the ego; highway-fast-v0 20.
    pairs = [
        ("rural", measure("two-way-v0", None, theirs_steps, repeats),
         [("overtake/Rural-v0", {"traffic_vehicles": 5}), ("overtake/Rural-v0", None),
          ("overtake/Rural-v0", {"traffic_vehicles": 5, "vehicle_model": "full"})]),
        ("highway", measure("highway-fast-v0", None, theirs_steps, repeats),
         [("overtake/Highway-v0", {"traffic_vehicles": 20}),
          ("overtake/Highway-v0", {"traffic_vehicles": 20, "action.type": "discrete"}),
          ("overtake/Highway-v0", {"traffic_vehicles": 20, "vehicle_model": "full"})]),
    ]
    rows = []
    for scenario, ref, ours in pairs:
        ref["scenario"] = scenario
        ref["ratio_vs_highway_env"] = 1.0
        rows.append(ref)
        for env_id, config in ours:
            row = measure(env_id, config, ours_steps, repeats)
            row["scenario"] = scenario
            row["ratio_vs_highway_env"] = row["real_time_factor"] / ref["real_time_factor"]
            rows.append(row)
            print(f"  {env_id} {config or ''}: RTF {row['real_time_factor']:,.0f}", flush=True)
    for r in rows:
        r["variant"] = ", ".join(f"{k}={v}" for k, v in r["config"].items()) or "default"
    print("\nRandom actions, medians (real-time factor = simulated s per wall s):\n")
    print(table(rows, ["scenario", "env", "variant", "vehicles", "steps_per_s", "real_time_factor",
                       "ratio_vs_highway_env"]))
    payload: dict = {"rows": rows}
    if not args.no_batched:
        sizes = [16, 64] if args.quick else [16, 64, 256, 1024]
        vec = batched_rows(sizes, 2000 if args.quick else 20000, repeats)
        print("\nVectorised rural env, 20 vehicles per env, DSTP at 100 Hz (env-steps/s: agent decisions):\n")
        print(table(vec, ["vectorisation", "num_envs", "env_steps_per_s", "real_time_factor"]))
        ppo = ppo_rows(4096 if args.quick else args.ppo_timesteps)
        print("\nPPO training (SB3 defaults, a [64, 64] tanh net, 1 torch thread), steps/s "
              "and share of wall time in the env:\n")
        print(table(ppo, ["vectorisation", "num_envs", "timesteps", "train_steps_per_s", "env_share"]))
        payload.update({"vector": vec, "ppo": ppo})
    path = write_json(args.out, payload)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
