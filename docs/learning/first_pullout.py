"""When agents first pull out, against the rule-based driver on the same episodes: a table and a JSON.

    python docs/learning/first_pullout.py --agent [NAME=]runs/a/model.zip ... [--episodes 200]
        [--seed 3000000] [--early 15] [--out docs/learning/first_pullout.json]

Every agent and the rule-based driver play the same held-out episodes (seeds ``--seed`` ..), the
driver on the first agent's env (its run's ``config.yaml``: the full task at the agent's decision
rate). For each episode: the time [s] at which the ego first leaves its home lane (its centre more
than half a lane width from the home lane's centre), how the episode ended, and whether a collision
came after a completed manoeuvre (a pass and the return home: ``returns_home`` ≥ 1). The driver waits
for a gap in the oncoming flow, so its first pull-out time says when the episode's first opportunity
came. Printed per agent:

- success on the episodes whose first opportunity came before ``--early`` seconds, and on the rest;
- the clean episodes without a pass, and how many of them the agent never left its lane in;
- the collisions, and how many came after a completed manoeuvre or after 30 s.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))  # agents/ of this checkout
sys.path.insert(0, str(HERE))  # heldout_cli
import heldout_cli  # noqa: E402

LEVEL_DURATION = 30.0  # [s] the curriculum levels' episodes: what comes later is first met on the full task


def episodes(spec: str, env: tuple[str, dict[str, Any]] | None, n: int, seed: int) -> list[dict[str, Any]]:
    """Per-episode outcome and first pull-out time [s] of ``spec`` (a model .zip or ``baseline``) on
    seeds ``seed`` .. ``seed + n - 1``; ``env`` (env id, env config; None: the agent's own run env)."""
    import overtake_env
    from agents.evaluate import agent_env, make_batch_policy, rollout_batched
    from overtake_env.envs.config import load_env_config

    env_id, cfg = agent_env(spec, None, {}) if env is None else env
    config = load_env_config(overtake_env.ENV_IDS[env_id], cfg)
    policy = make_batch_policy(spec, config, n, seed=0)
    records, trajs = rollout_batched(policy, env_id, cfg, list(range(seed, seed + n)), n_envs=n,
                                     config=config, record=range(n))
    half_lane = 0.5 * float(config.road.lane_width)
    out = []
    for k, rec in enumerate(records):
        d, t = np.asarray(trajs[k].d), np.asarray(trajs[k].t)
        away = np.flatnonzero(np.abs(d - d[0]) > half_lane)  # every episode starts at its home lane's centre
        out.append({"seed": int(rec["seed"]), "first_pull_out": float(t[away[0]]) if away.size else None,
                    "success": bool(rec["success"]), "collision": bool(rec["collision"]),
                    "after_return": bool(rec["collision"]) and rec["returns_home"] >= 1,
                    "after_30s": bool(rec["collision"]) and float(rec["duration"]) > LEVEL_DURATION,
                    "no_pass_clean": rec["overtakes"] == 0 and not (rec["collision"] or rec["offroad"]
                                                                     or rec["lost_control"])})
    return out


def compare(agent: list[dict[str, Any]], driver: list[dict[str, Any]], early: float) -> dict[str, Any]:
    """The agent's figures, split by when the driver first pulled out in the same episode."""
    first = [e["first_pull_out"] for e in driver]
    split: dict[str, list[bool]] = {"early": [], "late": []}
    for a, f in zip(agent, first, strict=True):
        if f is not None:
            split["early" if f < early else "late"].append(a["success"])
    no_pass = [a for a in agent if a["no_pass_clean"]]
    driver_first = [f for a, f in zip(agent, first, strict=True) if a["no_pass_clean"] and f is not None]
    own = [a["first_pull_out"] for a in agent if a["first_pull_out"] is not None and not a["no_pass_clean"]]
    collisions = [a for a in agent if a["collision"]]
    n = len(agent)
    return {
        "episodes": n,
        "success": 100.0 * sum(a["success"] for a in agent) / n,
        "success_first_opportunity_early": 100.0 * float(np.mean(split["early"])) if split["early"] else None,
        "success_first_opportunity_late": 100.0 * float(np.mean(split["late"])) if split["late"] else None,
        "episodes_early": len(split["early"]), "episodes_late": len(split["late"]),
        "no_pass_clean": 100.0 * len(no_pass) / n,
        "no_pass_never_left_lane": sum(a["first_pull_out"] is None for a in no_pass),
        "no_pass_count": len(no_pass),
        "driver_first_pull_out_in_no_pass": float(np.median(driver_first)) if driver_first else None,
        "own_first_pull_out_median": float(np.median(own)) if own else None,
        "collisions": len(collisions),
        "collisions_after_return": sum(a["after_return"] for a in collisions),
        "collisions_after_30s": sum(a["after_30s"] for a in collisions),
    }


def _pct(x: float | None) -> str:
    return "–" if x is None else f"{x:.0f} %"


def table(results: dict[str, dict[str, Any]], early: float) -> str:
    """The markdown table of :func:`compare`'s results, one row per agent."""
    head = (f"| agent | success | success, first gap < {early:g} s | ≥ {early:g} s | clean, no pass "
            "(never left its lane) | collisions (after a completed manoeuvre; after 30 s) |\n"
            "|---|---|---|---|---|---|\n")
    rows = []
    for name, r in results.items():
        rows.append(f"| {name} | {r['success']:.1f} % | {_pct(r['success_first_opportunity_early'])} "
                    f"(n {r['episodes_early']}) | {_pct(r['success_first_opportunity_late'])} "
                    f"(n {r['episodes_late']}) "
                    f"| {r['no_pass_clean']:.1f} % ({r['no_pass_never_left_lane']} of {r['no_pass_count']}) "
                    f"| {r['collisions']} ({r['collisions_after_return']}; {r['collisions_after_30s']}) |")
    return head + "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    parser = heldout_cli.parser(__doc__, "a run's model.zip, optionally named; repeat for several")
    parser.add_argument("--early", type=float, default=15.0,
                        help="[s] the driver's first pull-out before this: an early opportunity (default 15)")
    args = parser.parse_args(argv)
    if not args.early > 0:
        parser.error(f"--early must be > 0 s, got {args.early}")
    specs = heldout_cli.agents(parser, args)

    from agents.evaluate import agent_env

    driver = episodes("baseline", agent_env(specs[0][1], None, {}), args.episodes, args.seed)
    firsts = [e["first_pull_out"] for e in driver if e["first_pull_out"] is not None]
    if not firsts:
        raise SystemExit(f"the rule-based driver never left its lane in {args.episodes} episodes: "
                         "no opportunity to compare with")
    results = {"rule-based driver": compare(driver, driver, args.early)}
    for name, path in specs:
        results[name] = compare(episodes(path, None, args.episodes, args.seed), driver, args.early)
    print(f"driver's first pull-out: median {np.median(firsts):.1f} s, quartiles "
          f"{np.percentile(firsts, 25):.1f} / {np.percentile(firsts, 75):.1f} s "
          f"({len(firsts)} of {len(driver)})")
    print(table(results, args.early))
    if args.out:
        args.out.write_text(json.dumps({"episodes": args.episodes, "seed": args.seed, "early": args.early,
                                        "driver_first_pull_out": {"median": float(np.median(firsts)),
                                                                  "q1": float(np.percentile(firsts, 25)),
                                                                  "q3": float(np.percentile(firsts, 75))},
                                        "agents": results}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
