"""Batched-env throughput of this checkout against another git revision, measured side by side.

    python benchmarks/revision.py --rev d1fcfe4 [--envs 256] [--steps 200] [--repeats 5]

The other revision is checked out into a temporary ``git worktree`` and both are imported in their own
subprocess (same interpreter, same installed dependencies). Each repeat times ``--steps`` steps of
``gym.make_vec("overtake/Rural-v0", num_envs=--envs)`` with uniformly random continuous actions drawn
before timing (resets included), after an untimed run per tree that compiles its kernels, alternating
between the two trees so that the machine's load falls on both alike. Also timed for this checkout
only: the manoeuvre actions (``action.type: manoeuvre``, random FOLLOW / PASS), which the older
revision may not have. Prints a table of medians and the ratio, and writes JSON
(``benchmarks/results/revision.json``).

The batched speed targets of issue 13 were written as multiples of the figures that a60d307 measured
(``benchmarks/env.py``, 20 traffic vehicles per environment) on a faster machine:
``--rev a60d307 --vehicles 20`` measures this checkout against that code on this machine, so the
target can be read as a ratio (150 000 / 95 986 = 1.56x at 256 envs, 100 000 / 52 916 = 1.89x at 16).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from common import RESULTS, add_vehicles_argument

ROOT = Path(__file__).resolve().parents[1]

PROBE = r"""
import json, sys, time
import numpy as np
import gymnasium as gym
import overtake_env
envs, steps, action_type, tree = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3], sys.argv[4]
vehicles = int(sys.argv[5])
assert overtake_env.__file__.startswith(tree), (overtake_env.__file__, tree)  # the tree under test
config = {} if action_type == "continuous" else {"action": {"type": action_type}}
if vehicles > 0:
    config["traffic_vehicles"] = vehicles
env = gym.make_vec("overtake/Rural-v0", num_envs=envs, config=config)
env.reset(seed=0)
rng = np.random.default_rng(0)
space = env.single_action_space
if action_type == "continuous":
    actions = rng.uniform(-1, 1, size=(steps, envs, 2)).astype(np.float32)
else:
    actions = rng.integers(0, space.n, size=(steps, envs))
for a in actions[:10]:  # warm-up (numba compilation, caches)
    env.step(a)
t0 = time.perf_counter()
for a in actions:
    env.step(a)
dt = time.perf_counter() - t0
print(json.dumps({"steps_per_s": steps * envs / dt}))
"""


def probe(tree: Path, envs: int, steps: int, action_type: str, vehicles: int = 0) -> float:
    """Env steps per second (summed over the ``envs`` environments) of the tree at ``tree``, with
    ``vehicles`` traffic vehicles per environment (0: the scenario's own traffic)."""
    cmd = [sys.executable, "-c", PROBE, str(envs), str(steps), action_type, str(tree), str(vehicles)]
    out = subprocess.run(cmd, cwd=tree, env={**os.environ, "PYTHONPATH": str(tree)}, capture_output=True,
                         text=True, check=True)
    return float(json.loads(out.stdout.strip().splitlines()[-1])["steps_per_s"])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    parser.add_argument("--rev", required=True, help="the git revision to compare with (e.g. a commit)")
    parser.add_argument("--envs", type=int, default=256, help="environments in the batch (default 256)")
    parser.add_argument("--steps", type=int, default=200, help="timed steps per repeat (default 200)")
    parser.add_argument("--repeats", type=int, default=5, help="alternating repeats (default 5)")
    add_vehicles_argument(parser)
    parser.add_argument("--out", default=str(RESULTS / "revision.json"), help="JSON output path")
    args = parser.parse_args(argv)
    if min(args.envs, args.steps, args.repeats) < 1:
        parser.error("--envs, --steps and --repeats must be >= 1")
    sha = subprocess.run(["git", "rev-parse", args.rev], cwd=ROOT, capture_output=True, text=True,
                         check=True).stdout.strip()
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                          check=True).stdout.strip()
    times: dict[str, list[float]] = {"other": [], "this": [], "this_manoeuvre": []}
    with tempfile.TemporaryDirectory() as tmp:
        other = Path(tmp) / "other"
        subprocess.run(["git", "worktree", "add", "--detach", str(other), sha], cwd=ROOT, check=True,
                       capture_output=True)
        try:
            for tree, kind in ((other, "continuous"), (ROOT, "continuous"), (ROOT, "manoeuvre")):
                # not timed: numba compiles (and caches) each tree's kernels
                probe(tree, 8, 5, kind, args.vehicles)
            for i in range(args.repeats):
                times["other"].append(probe(other, args.envs, args.steps, "continuous", args.vehicles))
                times["this"].append(probe(ROOT, args.envs, args.steps, "continuous", args.vehicles))
                times["this_manoeuvre"].append(probe(ROOT, args.envs, args.steps, "manoeuvre", args.vehicles))
                print(f"[revision] repeat {i + 1}/{args.repeats}: " + ", ".join(
                    f"{k} {v[-1]:.0f}" for k, v in times.items()), flush=True)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(other)], cwd=ROOT, check=False,
                           capture_output=True)
    med = {k: statistics.median(v) for k, v in times.items()}
    rows = [(f"{args.rev} ({sha[:8]}), continuous", med["other"], 1.0),
            (f"this checkout ({head[:8]}), continuous", med["this"], med["this"] / med["other"]),
            (f"this checkout ({head[:8]}), manoeuvre", med["this_manoeuvre"],
             med["this_manoeuvre"] / med["other"])]
    traffic = f"{args.vehicles} traffic vehicles" if args.vehicles else "the scenario's traffic"
    print(f"\novertake/Rural-v0, gym.make_vec num_envs={args.envs}, {traffic}, {args.steps} steps x "
          f"{args.repeats} alternating repeats, medians\n")
    print("| tree, actions | env steps/s | vs the other revision |\n|---|---|---|")
    for name, value, ratio in rows:
        print(f"| {name} | {value:,.0f} | {ratio:.2f}x |")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"rev": args.rev, "rev_sha": sha, "head": head, "envs": args.envs,
                               "vehicles": args.vehicles, "steps": args.steps, "repeats": args.repeats,
                               "samples": times,
                               "medians": med}, indent=2))
    print(f"\n[revision] JSON: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
