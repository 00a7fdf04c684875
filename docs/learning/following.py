"""How closely agents follow the vehicle ahead, beside how their episodes end: one table and a JSON.

    python docs/learning/following.py --agent [A=]runs/a/model.zip --agent baseline [--episodes 10]
        [--seed 3000000] [--eval-dir A=runs/a/eval ...] [--out docs/learning/following.json] [--merge]

For each agent, single-env episodes on its own run's env (the full task) from ``--seed``: at every
step with a same-direction vehicle ahead of the ego in the ego's path (lateral overlap, as the
headway term of ``envs/reward.py`` sees it) within 60 m, the bumper gap g [m] and the time headway
h = g / V [s] (V the ego's speed). Printed: percentiles of g and h and the share of those steps with
h < 0.5 s (tailgating: the baseline follows at a median of 1.4 s). ``--eval-dir NAME=DIR`` adds the
collision kinds of an ``agents.evaluate`` output (its ``*/episodes.csv``: rear-end, head-on and side
collisions, and how many collisions came before any completed pass). ``--merge`` keeps what ``--out``
already holds (the same agent or name measured again is replaced).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))  # agents/ of this checkout
AHEAD = 60.0  # [m] a vehicle further ahead is not being followed


def following(spec: str, episodes: int, seed: int) -> dict[str, Any]:
    """Bumper gaps and time headways of ``spec`` (a model .zip or ``baseline``) over ``episodes``."""
    import gymnasium as gym

    import overtake_env  # noqa: F401  (registers the envs)
    from agents.evaluate import agent_env, make_agent

    env_id, cfg = agent_env(spec, None, {})
    env = gym.make(env_id, config=cfg)
    agent = make_agent(spec, env)
    gaps: list[float] = []
    headways: list[float] = []
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        agent.reset()
        sim: Any = env.unwrapped.sim  # type: ignore[attr-defined]
        done = False
        while not done:
            obs, _, terminated, truncated, _ = env.step(agent.act(obs))
            done = terminated or truncated
            tr, s, d = sim.traffic, float(sim.frenet_s[0]), float(sim.frenet_d[0])
            overlap = np.abs(tr.d[0] - d) < 0.5 * (tr.width[0] + sim.ego.width[0])
            ahead = (tr.direction[0] > 0) & tr.active[0] & (tr.s[0] > s) & overlap
            if not ahead.any():
                continue
            j = np.flatnonzero(ahead)[np.argmin(tr.s[0][ahead])]
            g = float(tr.s[0][j] - s - 0.5 * (tr.length[0][j] + sim.ego.length[0]))
            if g < AHEAD:
                gaps.append(g)
                headways.append(g / max(float(np.hypot(*sim.x[0, 3:5])), 0.1))
    env.close()
    g_arr, h_arr = np.array(gaps), np.array(headways)
    return {"agent": spec, "episodes": episodes, "seed": seed, "following_steps": len(g_arr),
            "gap_p5_p25_p50": np.percentile(g_arr, [5, 25, 50]).round(2).tolist() if len(g_arr) else [],
            "headway_p5_p25_p50": np.percentile(h_arr, [5, 25, 50]).round(3).tolist() if len(h_arr) else [],
            "share_headway_below_0.5s": float((h_arr < 0.5).mean()) if len(h_arr) else float("nan")}


def collision_kinds(folder: Path) -> dict[str, Any]:
    """Rates of the collision kinds in an ``agents.evaluate`` output, and collisions before a pass."""
    files = sorted(folder.glob("*/episodes.csv")) or sorted(folder.glob("*/*/episodes.csv"))
    if not files:
        raise SystemExit(f"--eval-dir {folder}: no */episodes.csv (an agents.evaluate output folder)")
    rows = list(csv.DictReader(files[0].open()))
    rate = {key: float(np.mean([float(r[key]) for r in rows]))
            for key in ("success", "collision", "collision_rear_end", "collision_head_on", "collision_side")}
    hit = [r for r in rows if float(r["collision"]) > 0]
    return {**rate, "episodes": len(rows), "collisions": len(hit),
            "collisions_before_a_pass": sum(float(r["overtakes"]) == 0 for r in hit)}


def main(argv: list[str] | None = None) -> int:
    from overtake_env.cli import count

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter,
                                     epilog=__doc__.split("\n\n", 2)[2])
    parser.add_argument("--agent", action="append", default=[], metavar="[NAME=]AGENT",
                        help="a model .zip or 'baseline', optionally named; repeatable")
    parser.add_argument("--episodes", type=count(1), default=10, help="episodes per agent (default 10)")
    parser.add_argument("--seed", type=int, default=3_000_000, help="first episode seed (default 3000000)")
    parser.add_argument("--eval-dir", action="append", default=[], metavar="NAME=DIR",
                        help="collision kinds of an agents.evaluate output; repeatable")
    parser.add_argument("--out", default=str(HERE / "following.json"), help="JSON output")
    parser.add_argument("--merge", action="store_true",
                        help="add to what --out holds instead of replacing it")
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    out: dict[str, Any] = {"following": [], "collisions": {}}
    if args.merge and Path(args.out).is_file():
        out = json.loads(Path(args.out).read_text())
    for item in args.agent:
        name, _, spec = item.rpartition("=")
        row = {"name": name or spec, **following(spec, args.episodes, args.seed)}
        out["following"] = [r for r in out["following"] if r["name"] != row["name"]] + [row]
        print(f"{row['name']}: {row['following_steps']} steps following; "
              f"gap p5/p25/p50 {row['gap_p5_p25_p50']} m, "
              f"headway {row['headway_p5_p25_p50']} s, h < 0.5 s in {row['share_headway_below_0.5s']:.1%}")
    for item in args.eval_dir:
        name, _, folder = item.partition("=")
        kinds = collision_kinds(Path(folder))
        out["collisions"][name] = kinds
        print(f"{name}: success {kinds['success']:.1%}, collisions {kinds['collision']:.1%} (rear-end "
              f"{kinds['collision_rear_end']:.1%}, head-on {kinds['collision_head_on']:.1%}, side "
              f"{kinds['collision_side']:.1%}); {kinds['collisions_before_a_pass']} of {kinds['collisions']} "
              "before any pass")
    Path(args.out).write_text(json.dumps(out, indent=1))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
