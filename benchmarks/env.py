"""Environment speed: overtake_env against highway-env, side by side in one run.

    python benchmarks/env.py [--quick] [--out benchmarks/results/env.json]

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
import warnings
from pathlib import Path

import gymnasium as gym

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import RESULTS, median_time, table, write_json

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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="short runs (smoke test)")
    parser.add_argument("--out", default=str(RESULTS / "env.json"), help="JSON output path")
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
    path = write_json(args.out, {"rows": rows})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
