"""Does a train config's reward make passing pay? The rule-based driver that passes against the same
driver that never passes, on the full task, scored with the config's reward.

    python benchmarks/reward_margin.py [--config ppo_rural_flat ...] [--grid K_overtake=0.5,1,2,5]
        [--episodes 60] [--seed 7000000] [--out benchmarks/results/reward_margin.json]

A learner maximises the discounted return; it keeps pulling out only while its own passes earn more
than following. This script measures the ceiling of that margin: the rule-based driver (``baseline``,
98 % success, no collisions on the default task) and the same driver with ``slow_margin`` 20 m/s
(``follow``: no leader is ever worth passing), on the same episodes (seeds ``--seed``..), scored with
the reward of each train config's ``env_config`` (the progress shaping ``K_progress`` set to 0: a
potential term leaves the optimal policy unchanged and only shifts the returns). Per driver: the mean
episode return and its terms; per config: the margin per pass, (return of ``baseline`` − return of
``follow``) / passes per episode, and the break-even risk, margin per pass / ``K_collision``: the
probability of a collision per pass at which passing stops paying for a driver that passes as well
as the baseline (a learner that spends longer in the oncoming lane or steers more roughly has less).
``--grid`` repeats the measurement over values of reward weights (``KEY=v1,v2,...``, repeatable).
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from common import RESULTS, table, write_json

#: The never-passing driver: the baseline's constants with no leader slow enough to pass.
FOLLOW = {"slow_margin": 20.0}


def drive(env_config: dict[str, Any], follow: bool, episodes: int, seed: int,
          env_id: str = "overtake/Rural-v0") -> dict[str, Any]:
    """Per-step reward terms of the rule-based driver (``follow``: the one that never passes) over
    ``episodes`` seeds, each term with unit weight: the drivers are scripted, so their episodes do not
    depend on the reward and any weights can be applied afterwards (:func:`score`)."""
    import dataclasses

    import gymnasium as gym

    import overtake_env  # noqa: F401  (registers the envs)
    from agents.baseline import RuleBasedAgent, load_baseline_params
    from overtake_env.envs.reward import REWARD_TERMS, is_success

    unit = {**dict(env_config.get("reward", {})), **{f"K_{t}": 1.0 for t in REWARD_TERMS}, "K_progress": 0.0}
    env = gym.make(env_id, config={**env_config, "reward": unit})
    params = load_baseline_params(env.unwrapped.config.action)  # type: ignore[attr-defined]
    if follow:
        params = dataclasses.replace(params, **FOLLOW)
    agent = RuleBasedAgent(env, params)
    steps, passes, success = [], [], []
    for i in range(episodes):
        obs, info = env.reset(seed=seed + i)
        agent.reset()
        rows, done = [], False
        while not done:
            obs, _, terminated, truncated, info = env.step(agent.act(obs))
            rows.append([info["rewards"][t] for t in REWARD_TERMS])
            done = terminated or truncated
        steps.append(np.array(rows))
        passes.append(info["overtakes"])
        success.append(is_success(info))
    env.close()
    return {"steps": steps, "passes": float(np.mean(passes)), "success": float(np.mean(success))}


def score(run: dict[str, Any], weights: dict[str, float], gamma: float) -> dict[str, Any]:
    """Mean return, discounted return from the start state and mean terms of :func:`drive`'s
    episodes under the reward weights ``weights`` (``K_<term>``)."""
    from overtake_env.envs.reward import REWARD_TERMS

    w = np.array([0.0 if t == "progress" else weights[f"K_{t}"] for t in REWARD_TERMS])
    per_episode = [steps * w for steps in run["steps"]]
    returns = [float(x.sum()) for x in per_episode]
    discounted = [float((x.sum(axis=1) * gamma ** np.arange(len(x))).sum()) for x in per_episode]
    terms = {t: float(np.mean([x[:, k].sum() for x in per_episode])) for k, t in enumerate(REWARD_TERMS)}
    return {"return": float(np.mean(returns)), "return_sd": float(np.std(returns)),
            "discounted_return": float(np.mean(discounted)), "passes": run["passes"],
            "success": run["success"], "terms": terms}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter,
                                     epilog=__doc__.split("\n\n", 2)[2])
    parser.add_argument("--config", action="append", default=None,
                        help="train config (name under configs/train/ or a path); repeatable "
                             "(default: ppo_rural_flat, the config of the committed results)")
    parser.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2",
                        help="reward weight and its values, e.g. K_overtake=0.5,1,2,5; repeatable")
    parser.add_argument("--episodes", type=int, default=60, help="episodes per driver (default 60)")
    parser.add_argument("--seed", type=int, default=7_000_000, help="first episode seed (default 7000000)")
    parser.add_argument("--out", default=str(RESULTS / "reward_margin.json"), help="JSON output")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes {args.episodes}: expected at least 1")

    import overtake_env
    from agents.factory import resolve_train_config
    from overtake_env.config import ConfigError, read_layered
    from overtake_env.envs.config import load_env_config
    from overtake_env.envs.reward import REWARD_TERMS

    grid: list[tuple[str, list[float]]] = []
    weights_known = [f"K_{t}" for t in REWARD_TERMS if t != "progress"]
    for spec in args.grid:
        key, _, values = spec.partition("=")
        if key.strip() not in weights_known:  # other reward keys change the episodes, not their score
            parser.error(f"--grid {spec!r}: {key.strip()!r} is not a weight of a reward term "
                         f"(expected one of {', '.join(weights_known)})")
        try:
            grid.append((key.strip(), [float(v) for v in values.split(",")]))
        except ValueError:
            parser.error(f"--grid {spec!r}: expected KEY=V1,V2,... with numbers")
    rows: list[dict[str, Any]] = []
    for name in args.config or ["ppo_rural_flat"]:
        data, source = read_layered("train", name)
        cfg = resolve_train_config(data, source=source)
        gamma = float(cfg.algo_kwargs.get("gamma", 0.99))
        base = dict(cfg.env_config)
        scenario = overtake_env.ENV_IDS[cfg.env_id]
        points = list(itertools.product(*[[(k, v) for v in vals] for k, vals in grid])) if grid else [()]
        rewards = []
        for point in points:  # every grid point validated before anything is simulated
            overrides = {**base, "reward": {**dict(base.get("reward", {})), **dict(point)}}
            try:
                rewards.append(load_env_config(scenario, overrides).reward)
            except ConfigError as err:
                parser.error(f"--grid: {err}")
        runs = {label: drive(base, follow, args.episodes, args.seed, cfg.env_id)
                for label, follow in (("baseline", False), ("follow", True))}
        for point, reward in zip(points, rewards, strict=True):
            weights = {f"K_{t}": float(getattr(reward, f"K_{t}")) for t in REWARD_TERMS}
            scored = {label: score(run, weights, gamma) for label, run in runs.items()}
            margin = ((scored["baseline"]["return"] - scored["follow"]["return"])
                      / max(scored["baseline"]["passes"], 1e-9))
            risk = margin / reward.K_collision if reward.K_collision > 0 else math.inf
            label_w = ", ".join(f"{k}={v:g}" for k, v in point) or "as configured"
            for label, r in scored.items():
                rows.append({"config": Path(str(name)).stem, "weights": label_w, "driver": label,
                             "return": r["return"], "discounted": r["discounted_return"],
                             "passes": r["passes"], "success": r["success"],
                             **{f"r_{t}": v for t, v in r["terms"].items()},
                             "margin_per_pass": margin if label == "baseline" else "",
                             "break_even_risk": risk if label == "baseline" else ""})
            print(f"{Path(str(name)).stem} [{label_w}]: margin per pass {margin:.2f}, "
                  f"break-even collision risk per pass {risk:.2%}", flush=True)
    cols = ["config", "weights", "driver", "return", "discounted", "passes", "success", "r_overtake",
            "r_goback", "r_speed", "r_oncoming", "r_comfort", "margin_per_pass", "break_even_risk"]
    print(table(rows, cols))
    path = write_json(args.out, {"episodes": args.episodes, "seed": args.seed, "rows": rows})
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
