"""Where the time of one env step goes: per compiled kernel, per env step, in µs, and numba's
per-call cost, for this checkout and (side by side) another git revision.

    python benchmarks/step_profile.py [--rev d714df8] [--envs 1 16 256] [--steps 400] [--repeats 3]

For each tree and batch size N (N = 1: ``gymnasium.make``; N > 1: ``gymnasium.make_vec``), random
continuous actions on ``overtake/Rural-v0``. The kernels the simulation calls are wrapped by name at
run time (``interval_kernel``, the vehicle model's step, ``dstp_intervals_kernel`` which fuses the two
for the DSTP, the observation kernels), so the same probe
times any revision: per call µs and calls per env step; the rest of a step is Python (the env
shell, action checks, info dicts, wrappers). The *dispatch* cost is the time of a call that does
no work: ``interval_kernel`` with every environment skipped and the observation kernel with no
rows, with the arguments of a real call (numba unboxes every argument on every call). The DSTP's
own limit is one ``step_many`` of 10 000 vehicles [µs per vehicle-step at 100 Hz, RK4]. Medians
over ``--repeats`` alternating runs (each tree in its own subprocess); JSON in
``benchmarks/results/step_profile.json``.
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
from overtake_env.envs import core, kernels
n_envs, steps, tree, vehicles = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3], int(sys.argv[4])
cfg = {"traffic_vehicles": vehicles} if vehicles > 0 else {}
assert overtake_env.__file__.startswith(tree), (overtake_env.__file__, tree)
mods = {"interval_kernel": kernels}
if hasattr(kernels, "dstp_intervals_kernel"):  # a policy step's vehicle steps and intervals in one call
    mods["dstp_intervals_kernel"] = kernels
try:
    from overtake_env.envs import observation
    mods["observe_kernel"] = observation
except ImportError:  # before envs/observation.py: the observation kernels lived in kernels.py
    mods["observe_kernel"] = kernels
    mods["lane_features_kernel"] = kernels
for name in ("observe_kernel", "lane_features_kernel"):
    if name in mods and name in vars(core):  # core imported the function itself
        mods[name] = core
spent, calls, captured = {}, {}, {}
def wrap(mod, name):
    fn = getattr(mod, name)
    def timed(*a):
        t0 = time.perf_counter(); r = fn(*a); spent[name] = spent.get(name, 0.0) + time.perf_counter() - t0
        calls[name] = calls.get(name, 0) + 1; captured[name] = a; return r
    setattr(mod, name, timed)
    return fn
# compile first (a fresh tree's numba cache is cold): a kernel compiled after the wrapping below would
# find a Python function where it calls another kernel
_warm = (gym.make("overtake/Rural-v0", config=cfg) if n_envs == 1
         else gym.make_vec("overtake/Rural-v0", num_envs=n_envs, config=cfg))
_warm.reset(seed=0)
_warm.step(_warm.action_space.sample())
orig = {name: wrap(mod, name) for name, mod in mods.items()}
if n_envs == 1:
    env = gym.make("overtake/Rural-v0", config=cfg)
    sim = env.unwrapped.sim
else:
    env = gym.make_vec("overtake/Rural-v0", num_envs=n_envs, config=cfg)
    sim = env.sim
model = sim.model
step_many = model.step_many
def timed_model(*a, **k):
    t0 = time.perf_counter(); r = step_many(*a, **k)
    spent["vehicle model"] = spent.get("vehicle model", 0.0) + time.perf_counter() - t0
    calls["vehicle model"] = calls.get("vehicle model", 0) + 1; return r
object.__setattr__(model, "step_many", timed_model)
rng = np.random.default_rng(0)
shape = (steps, 2) if n_envs == 1 else (steps, n_envs, 2)
actions = rng.uniform(-1, 1, size=shape).astype(np.float32)
env.reset(seed=0)
for a in actions[:50]:
    r = env.step(a)
    if n_envs == 1 and (r[2] or r[3]): env.reset()
spent.clear(); calls.clear()
t0 = time.perf_counter()
for a in actions:
    r = env.step(a)
    if n_envs == 1 and (r[2] or r[3]): env.reset()
total = time.perf_counter() - t0
per_step = {k: v / steps * 1e6 for k, v in spent.items()}
per_call = {k: spent[k] / calls[k] * 1e6 for k in spent}
# dispatch: the same arguments, no work
disp = {}
if "interval_kernel" in captured:
    name = "interval_kernel"
    a = list(captured[name]); a[-1] = np.ones_like(a[-1]); a = tuple(a)
else:  # the fused kernel, from past its last interval: no work
    name = "dstp_intervals_kernel"
    a = list(captured[name]); a[-1] = a[-5].shape[0]; a = tuple(a)
for _ in range(200): orig[name](*a)
t0 = time.perf_counter()
for _ in range(5000): orig[name](*a)
disp["interval_kernel"] = (time.perf_counter() - t0) / 5000 * 1e6
disp["interval_kernel arguments"] = len(a)
a = list(captured["observe_kernel"]); a[-1] = np.zeros(0, dtype=np.int64); a = tuple(a)
for _ in range(200): orig["observe_kernel"](*a)
t0 = time.perf_counter()
for _ in range(5000): orig["observe_kernel"](*a)
disp["observe_kernel"] = (time.perf_counter() - t0) / 5000 * 1e6
disp["observe_kernel arguments"] = len(a)
out = {"us_per_env_step": total / steps / n_envs * 1e6, "us_per_step": total / steps * 1e6,
       "per_step_us": per_step, "per_call_us": per_call,
       "calls_per_step": {k: calls[k] / steps for k in calls}, "dispatch_us": disp}
if n_envs == 1:  # the DSTP's limit: 10 000 vehicles in one call
    from overtake_env.vehicle import load_vehicle
    p = sim.params
    x = model.initial_state(p, np.full(10000, 20.0), np.zeros(10000))
    cmd = np.tile([0.01, 0.2], (10000, 1)); deriv = np.zeros_like(x)
    step_many(x, cmd, sim.p, 0.01, 1, deriv, 1)
    t0 = time.perf_counter()
    for _ in range(20): step_many(x, cmd, sim.p, 0.01, 1, deriv, 1)
    out["dstp_us_per_vehicle_step"] = (time.perf_counter() - t0) / 20 / 10000 * 1e6
print(json.dumps(out))
"""


def probe(tree: Path, n_envs: int, steps: int, vehicles: int = 0) -> dict:
    cmd = [sys.executable, "-c", PROBE, str(n_envs), str(steps), str(tree), str(vehicles)]
    out = subprocess.run(cmd, cwd=tree, env={**os.environ, "PYTHONPATH": str(tree)}, capture_output=True,
                         text=True, check=False)
    if out.returncode:
        raise RuntimeError(f"the probe of {tree} with {n_envs} env(s) failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _median(runs: list[dict]) -> dict:
    """Key-wise median of nested dicts of numbers."""
    out: dict = {}
    for key, value in runs[0].items():
        if isinstance(value, dict):
            out[key] = _median([r[key] for r in runs if key in r])
        else:
            out[key] = statistics.median(r[key] for r in runs)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--rev", help="another git revision to profile side by side (e.g. d714df8)")
    ap.add_argument("--envs", type=int, nargs="+", default=[1, 16, 256],
                    help="batch sizes (default 1 16 256)")
    ap.add_argument("--steps", type=int, default=400, help="timed steps per run (default 400)")
    ap.add_argument("--repeats", type=int, default=3, help="alternating runs per tree and size (default 3)")
    add_vehicles_argument(ap)
    ap.add_argument("--out", default=str(RESULTS / "step_profile.json"), help="JSON output path")
    args = ap.parse_args(argv)
    if min([args.steps, args.repeats, *args.envs]) < 1:
        ap.error("--envs, --steps and --repeats must be >= 1")
    trees = {"this": ROOT}
    with tempfile.TemporaryDirectory() as tmp:
        if args.rev:
            sha = subprocess.run(["git", "rev-parse", args.rev], cwd=ROOT, capture_output=True, text=True,
                                 check=True).stdout.strip()
            other = Path(tmp) / "other"
            subprocess.run(["git", "worktree", "add", "--detach", str(other), sha], cwd=ROOT, check=True,
                           capture_output=True)
            trees = {args.rev: other, "this": ROOT}
        try:
            for tree in trees.values():
                probe(tree, 2, 60, args.vehicles)  # not timed: numba compiles and caches the tree's kernels
            runs: dict[tuple[str, int], list[dict]] = {}
            for rep in range(args.repeats):
                for n in args.envs:
                    for name, tree in trees.items():
                        runs.setdefault((name, n), []).append(probe(tree, n, args.steps, args.vehicles))
                print(f"[step_profile] repeat {rep + 1}/{args.repeats} done", flush=True)
        finally:
            if args.rev:
                subprocess.run(["git", "worktree", "remove", "--force", str(trees[args.rev])], cwd=ROOT,
                               check=False, capture_output=True)
    med = {key: _median(v) for key, v in runs.items()}
    traffic = f"{args.vehicles} traffic vehicles" if args.vehicles else "the scenario's traffic"
    print(f"\novertake/Rural-v0, {traffic}, random continuous actions, medians of "
          f"{args.repeats} alternating runs of {args.steps} steps\n")
    print("| tree | N | µs per env-step | µs per step | of which: vehicle model | interval_kernel | "
          "both fused (dstp_intervals_kernel) | observation | Python and the rest | "
          "interval (or fused) kernel dispatch µs (args) | observe dispatch µs (args) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for (name, n), m in med.items():
        ps = m["per_step_us"]
        obs = ps.get("observe_kernel", 0.0) + ps.get("lane_features_kernel", 0.0)
        rest = m["us_per_step"] - sum(ps.values())
        d = m["dispatch_us"]
        print(f"| {name} | {n} | {m['us_per_env_step']:.2f} | {m['us_per_step']:.0f} | "
              f"{ps.get('vehicle model', 0.0):.0f} | {ps.get('interval_kernel', 0.0):.0f} | "
              f"{ps.get('dstp_intervals_kernel', 0.0):.0f} | {obs:.0f} | "
              f"{rest:.0f} | "
              f"{d['interval_kernel']:.1f} ({d['interval_kernel arguments']:.0f}) | "
              f"{d['observe_kernel']:.1f} ({d['observe_kernel arguments']:.0f}) |")
    for (name, _n), m in med.items():
        if "dstp_us_per_vehicle_step" in m:
            limit = 1e6 / m["dstp_us_per_vehicle_step"] / 10
            print(f"\nDSTP alone ({name}): {m['dstp_us_per_vehicle_step']:.3f} µs per vehicle-step "
                  f"(100 Hz, 10 000 vehicles per call): at most {limit:,.0f} env-steps/s of 0.1 s "
                  "on one core")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"rev": args.rev, "envs": args.envs, "vehicles": args.vehicles,
                               "steps": args.steps,
                               "repeats": args.repeats,
                               "medians": {f"{k[0]} N={k[1]}": v for k, v in med.items()}}, indent=2))
    print(f"\n[step_profile] JSON: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
