"""Which gaps agents take: the rule-based driver's gap check run on the agent's own observations.

    python docs/learning/gap_acceptance.py --agent [NAME=]runs/a/model.zip ... [--episodes 200]
        [--seed 3000000] [--horizon 3] [--out docs/learning/gap_acceptance.json]

Each agent plays the held-out episodes (seeds ``--seed`` ..) of its own run's env (its ``config.yaml``:
the full task at its decision rate); ``baseline``, the rule-based driver, plays on the first model's env
(it takes its own opportunities, a check of the method). At every decision at which the ego is centred
in its home lane (within 0.5 m of the lane's centre), the rule-based driver is asked whether it would
pull out now (:meth:`agents.baseline.RuleBasedAgent.would_pull_out`: a slow leader close enough, and its
simulated pass clear of oncoming traffic). Such a decision is an *opportunity*; the agent *takes* it if
its ego crosses the lane line (its centre more than half a lane width from the home lane's centre)
within ``--horizon`` seconds. Opportunities are counted by the distance to the nearest oncoming vehicle
the agent sees ahead (none, < 250 m, 250–330 m, ≥ 330 m: the observation reaches 400 m). Printed per
agent, with a JSON of the same:

- success and collisions of the episodes;
- the opportunities per episode and the share taken, in all and per distance bin;
- the time headway [s] at which it follows (bumper gap / speed, home lane centred, a leader within 60 m);
- its pull-outs (crossings of the lane line), by the driver's verdict in the ``--horizon`` seconds
  before (:meth:`~agents.baseline.RuleBasedAgent.gap_verdict`): a go now; a go once closer (the driver
  would first close up in its lane); no gap; no slow leader close enough to pass; and of each, the
  share that ended in a collision before the ego was back in its lane's centre.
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

BINS = (250.0, 330.0)  # [m] edges of the nearest-oncoming-vehicle distance bins
BIN_NAMES = ("none", "< 250 m", "250-330 m", ">= 330 m")
CENTRED = 0.5  # [m] the ego counts as following in its lane within this of the lane's centre
FOLLOW_GAP = 60.0  # [m] a leader within this bumper gap is followed (for the headway)


def _bin(nearest: float | None) -> int:
    return 0 if nearest is None else 1 + int(np.searchsorted(BINS, nearest, side="right"))


Decision = tuple[float, int, float | None]  # offset [m], opportunity bin or verdict code, headway [s]
# the driver's other verdicts: no slow leader to pass; no gap; would close up first; the ego not centred
NO, NO_GAP, APPROACH, NOT_CENTRED = -1, -4, -3, -2
VERDICT = {"approach": APPROACH, "no gap": NO_GAP, "no": NO}


def play(spec: str, env: tuple[str, dict[str, Any]], n: int, seed: int
         ) -> tuple[list[dict[str, Any]], list[list[Decision]], float]:
    """Play ``n`` held-out episodes of agent ``spec`` (a model .zip or ``baseline``) side by side on
    ``env`` (env id, env config); per episode the record and, per decision, (offset from the home
    lane's centre [m], the opportunity bin of a "now" or the code of another verdict (``APPROACH``,
    ``NO_GAP``, ``NO``, or ``NOT_CENTRED``), headway [s] or None); and the decision period [s]."""
    import overtake_env
    from agents.baseline import RuleBasedAgent
    from agents.evaluate import BatchPolicy, _env_stub, make_batch_policy, rollout_batched
    from overtake_env.envs.config import load_env_config

    env_id, cfg = env
    config = load_env_config(overtake_env.ENV_IDS[env_id], cfg)
    inner = make_batch_policy(spec, config, n, seed=0)
    drivers = [RuleBasedAgent(_env_stub(config)) for _ in range(n)]
    rows: list[list[Decision]] = [[] for _ in range(n)]

    class Observer(BatchPolicy):
        def reset(self, mask: np.ndarray) -> None:
            inner.reset(mask)

        def act(self, obs: np.ndarray) -> np.ndarray:
            for i in range(n):
                driver = drivers[i]
                ego, vehicles = driver.decode(obs[i])
                offset = abs(ego["d"] - driver.lane_centers[driver.home])
                if offset > CENTRED or ego["lane"] != driver.home:
                    rows[i].append((offset, NOT_CENTRED, None))
                    continue
                oncoming = [v.ds for v in vehicles if v.oncoming and v.ds > 0.0]
                nearest = min(oncoming) if oncoming else None
                verdict = driver.gap_verdict(obs[i])
                opportunity = _bin(nearest) if verdict == "now" else VERDICT[verdict]
                leader = driver._leader(vehicles, driver.home)
                gap = None if leader is None else leader.ds - 0.5 * (leader.length + driver.ego_length)
                headway = gap / max(ego["V"], 1.0) if gap is not None and 0.0 < gap < FOLLOW_GAP else None
                rows[i].append((offset, opportunity, headway))
            return inner.act(obs)

    seeds = list(range(seed, seed + n))
    records, _ = rollout_batched(Observer(), env_id, cfg, seeds, n_envs=n, config=config)
    # one episode per slot: the decisions after its end (the slot idles) are dropped
    played = [rows[i][:int(records[i]["steps"])] for i in range(n)]
    return records, played, 1.0 / config.simulation.policy_frequency


def summarise(records: list[dict[str, Any]], rows: list[list[Decision]], dt: float,
              horizon: float, half_lane: float) -> dict[str, Any]:
    """The figures of the module docstring from :func:`play`'s output."""
    ahead = max(1, round(horizon / dt))
    offered = np.zeros(len(BIN_NAMES), dtype=int)
    taken = np.zeros(len(BIN_NAMES), dtype=int)
    headways: list[float] = []
    pull_outs = {"yes": [0, 0], "approach": [0, 0], "no gap": [0, 0], "no": [0, 0],
                 "unjudged": [0, 0]}  # [count, collided]
    for rec, ep in zip(records, rows, strict=True):
        offsets = np.array([r[0] for r in ep])
        judged = np.array([r[1] for r in ep])
        for k in np.flatnonzero((offsets[1:] > half_lane) & (offsets[:-1] <= half_lane)) + 1:
            window = judged[max(0, k - ahead):k]
            verdict = ("yes" if np.any(window >= 0) else "approach" if np.any(window == APPROACH)
                       else "no gap" if np.any(window == NO_GAP) else "no" if np.any(window == NO)
                       else "unjudged")
            # the episode ended in a collision before the ego was back in its lane's centre
            collided = bool(rec["collision"]) and not np.any(offsets[k:] <= CENTRED)
            pull_outs[verdict][0] += 1
            pull_outs[verdict][1] += collided
        for k, (_, opportunity, headway) in enumerate(ep):
            if headway is not None:
                headways.append(headway)
            if opportunity >= 0:
                offered[opportunity] += 1
                taken[opportunity] += bool(np.any(offsets[k + 1:k + 1 + ahead] > half_lane))
    n = len(records)
    per_bin = {name: {"opportunities": int(o), "taken_percent": 100.0 * t / o if o else None}
               for name, o, t in zip(BIN_NAMES, offered, taken, strict=True)}
    return {
        "episodes": n,
        "success": 100.0 * sum(bool(r["success"]) for r in records) / n,
        "collisions": 100.0 * sum(bool(r["collision"]) for r in records) / n,
        "opportunity_seconds_per_episode": float(offered.sum()) * dt / n,
        "episodes_with_an_opportunity": sum(any(r[1] >= 0 for r in ep) for ep in rows),
        "taken_percent": 100.0 * float(taken.sum()) / offered.sum() if offered.sum() else None,
        "by_nearest_oncoming": per_bin,
        "pull_outs_per_episode": sum(v[0] for v in pull_outs.values()) / n,
        "pull_outs": {verdict: {"count": c, "collided_percent": 100.0 * x / c if c else None}
                      for verdict, (c, x) in pull_outs.items()},
        "headway_median": float(np.median(headways)) if headways else None,
        "headway_quartiles": [float(np.percentile(headways, q)) for q in (25, 75)] if headways else None,
    }


def _pct(x: float | None) -> str:
    return "–" if x is None else f"{x:.0f} %"


def _share(r: dict[str, Any], verdict: str) -> str:
    total = sum(v["count"] for v in r["pull_outs"].values())
    p = r["pull_outs"][verdict]
    return "–" if not total else f"{100.0 * p['count'] / total:.0f} % ({_pct(p['collided_percent'])})"


def table(results: dict[str, dict[str, Any]]) -> str:
    """The markdown table of :func:`summarise`'s results, one row per agent."""
    head = ("| agent | success / collisions | opportunities [s per episode] | taken | "
            + " | ".join(f"taken, nearest oncoming {b}" for b in BIN_NAMES)
            + " | headway median [q1, q3] | pull-outs per episode | on the driver's go (collided) "
            "| its go from further back (collided) | its no gap (collided) "
            "| no slow leader for it (collided) |\n|"
            + "---|" * (10 + len(BIN_NAMES)) + "\n")
    lines = []
    for name, r in results.items():
        bins = " | ".join(f"{_pct(r['by_nearest_oncoming'][b]['taken_percent'])} "
                          f"(n {r['by_nearest_oncoming'][b]['opportunities']})" for b in BIN_NAMES)
        q = r["headway_quartiles"]
        hw = "–" if q is None else f"{r['headway_median']:.2f} s [{q[0]:.2f}, {q[1]:.2f}]"
        lines.append(f"| {name} | {r['success']:.1f} / {r['collisions']:.1f} % | "
                     f"{r['opportunity_seconds_per_episode']:.2f} | {_pct(r['taken_percent'])} | {bins} | "
                     f"{hw} | {r['pull_outs_per_episode']:.2f} | "
                     + " | ".join(_share(r, v) for v in ("yes", "approach", "no gap", "no")) + " |")
    return head + "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = heldout_cli.parser(__doc__, "a run's model.zip, optionally named, or `baseline` (the rule-based "
                                         "driver, on the first model's env); repeat for several")
    parser.add_argument("--horizon", type=float, default=3.0,
                        help="[s] an opportunity is taken if the ego crosses the lane line within this "
                             "(default 3)")
    args = parser.parse_args(argv)
    if not args.horizon > 0:
        parser.error(f"--horizon must be > 0 s, got {args.horizon}")
    specs = heldout_cli.agents(parser, args, baseline=True)

    import overtake_env
    from agents.evaluate import agent_env
    from overtake_env.envs.config import load_env_config

    models = [path for _, path in specs if path != "baseline"]
    if not models:
        parser.error("--agent baseline plays on a model's env: give at least one model too")
    results = {}
    for k, (name, path) in enumerate(specs, 1):
        print(f"[gap_acceptance] {k}/{len(specs)} {name}: {args.episodes} episodes", flush=True)
        env_id, cfg = agent_env(models[0] if path == "baseline" else path, None, {})
        half_lane = 0.5 * float(load_env_config(overtake_env.ENV_IDS[env_id], cfg).road.lane_width)
        records, rows, dt = play(path, (env_id, cfg), args.episodes, args.seed)
        results[name] = summarise(records, rows, dt, args.horizon, half_lane)
    print(table(results))
    if args.out:
        args.out.write_text(json.dumps({"episodes": args.episodes, "seed": args.seed, "horizon": args.horizon,
                                        "bins_m": list(BINS), "agents": results}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
