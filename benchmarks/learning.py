"""Learning benchmark: the default train configs, several training seeds each, on held-out episodes.

    python benchmarks/learning.py [--configs ppo_rural ppo_rural_meta ppo_rural_bc] [--seeds 5]
                                  [--episodes 200] [--jobs 2] [--quick]

Every config is trained with :func:`agents.training.train` (exactly what ``train.py`` runs) once per
training seed 0 .. ``--seeds`` − 1 (``--jobs`` trainings side by side, one torch thread each), and
each model is evaluated deterministically on the same ``--episodes`` held-out episodes
(seeds 3 000 000.., disjoint from training 0.., validation 1 000 000.., ``agents.evaluate``'s default
2 000 000.. and the demonstrations 500 000..). The rule-based baseline (on each action interface the
configs use) and the random agent are evaluated on the same episodes.

Both the final ``model.zip`` and the ``best_model.zip`` of each run (best on its validation seeds 1 000
000.., never on the held-out ones) are evaluated, and for configs with a cloning stage the
``cloned_model.zip`` each run started RL from, so that RL is compared with its own clone seed by seed.
Printed and written to ``benchmarks/results/learning.json``: per config and model the mean and the
spread (min, max, standard deviation) over the training seeds of success, collision (head-on), off-road,
go-back rate, passes per km, speed and return, the pooled rate over all its episodes with a Wilson 95 %
interval, the budget (env steps, demonstrations included) and the training throughput (env steps/s and
the share of it spent in the env). ``docs/learning_curves.png`` shows the validation success and
collision rates of every run against env steps (mean over seeds, band min-max).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from common import RESULTS, table, write_json  # noqa: E402

#: Held out from training (0..), validation (1e6..), agents.evaluate's default (2e6..) and the
#: demonstrations (5e5..).
EVAL_SEED = 3_000_000
DEFAULT_CONFIGS = ("ppo_rural", "ppo_rural_meta", "ppo_rural_bc")
METRICS = ("success", "collision", "collision_head_on", "offroad", "went_back", "passes_per_km", "mean_speed",
           "return")


def _train_job(config: str, seed: int, out: str, overrides: list[str]) -> dict[str, Any]:
    """One training run in a worker process; returns where it went and its metrics."""
    import torch

    torch.set_num_threads(1)
    from agents.factory import load_train_config  # noqa: F401  (imports before timing)
    from agents.training import train
    from overtake_env.config import read_layered

    data, source = read_layered("train", config)
    t0 = time.perf_counter()
    run = train({**data, "extends": None}, source=source,
                overrides=[*overrides, f"seed={seed}", "progress_bar=false"], out=out,
                run_name=f"{config}_seed{seed}", overwrite=True)  # a rerun replaces its runs
    metrics = json.loads((run / "metrics.json").read_text())
    return {"config": config, "seed": seed, "run": str(run), "wall_s": time.perf_counter() - t0,
            "metrics": metrics}


def _evaluate_job(spec: str, episodes: int, env_id: str | None, overrides: dict[str, Any]) -> dict[str, Any]:
    import torch

    torch.set_num_threads(1)
    from agents.evaluate import evaluate_agent

    res = evaluate_agent(spec, episodes=episodes, seed=EVAL_SEED, env_id=env_id, overrides=overrides,
                         verbose=False)
    return {"spec": spec, "summary": res["summary"], "episodes": res["episodes"]}


def pooled_rate(records: list[dict[str, Any]], metric: str) -> dict[str, Any]:
    """A 0/1 metric pooled over the episodes of all seeds, with its Wilson 95 % interval."""
    from agents.evaluate import wilson

    values = [r[metric] for r in records if math.isfinite(r[metric])]
    k, n = sum(values), len(values)
    return {"rate": k / n if n else math.nan, "ci95": list(wilson(k, n)), "n": n}


#: The model a run with a cloning stage saved before RL (``cloned_model.zip``).
CLONE = "clone before RL"


def model_kinds(runs: list[dict[str, Any]]) -> list[tuple[str, str]]:
    """Which models of a config's runs are evaluated: final, best on validation, and the clone before
    RL when every run has one."""
    kinds = [("final", "model.zip"), ("best on validation", "best_model.zip")]
    if runs and all((Path(r["run"]) / "cloned_model.zip").exists() for r in runs):
        kinds.append((CLONE, "cloned_model.zip"))
    return kinds


def paired_vs_clone(after: list[dict[str, Any]], clone: list[dict[str, Any]]) -> dict[str, Any]:
    """Per training seed, the change of success and collision rate from the seed's own clone to the model
    after RL (both on the same held-out episodes), and how many seeds end ≥ / ≤ their clone."""
    out: dict[str, Any] = {}
    for metric, better in (("success", 1.0), ("collision", -1.0)):
        diffs = [a["summary"][metric]["mean"] - c["summary"][metric]["mean"]
                 for a, c in zip(after, clone, strict=True)]
        out[metric] = {"diff_per_seed": diffs, "mean_diff": float(sum(diffs) / len(diffs)),
                       "seeds_not_worse": int(sum(better * d >= 0 for d in diffs)), "seeds": len(diffs)}
    return out


def aggregate(evals: list[dict[str, Any]]) -> dict[str, Any]:
    """Mean and spread over training seeds of every metric, and pooled rates with Wilson intervals."""
    import numpy as np

    out: dict[str, Any] = {"seeds": len(evals)}
    for m in METRICS:
        per_seed = np.array([e["summary"][m]["mean"] for e in evals], dtype=float)
        finite = per_seed[np.isfinite(per_seed)]
        out[m] = {"per_seed": per_seed.tolist(),
                  "mean": float(finite.mean()) if finite.size else math.nan,
                  "std": float(finite.std(ddof=1)) if finite.size > 1 else 0.0,
                  "min": float(finite.min()) if finite.size else math.nan,
                  "max": float(finite.max()) if finite.size else math.nan}
    records = [r for e in evals for r in e["episodes"]]
    for m in ("success", "collision", "collision_head_on", "offroad"):
        out[m]["pooled"] = pooled_rate(records, m)
    return out


def plot_curves(runs: dict[str, list[dict[str, Any]]], path: Path) -> Path:
    """Validation success and collision rate against env steps, one colour per config (mean over seeds,
    band min-max)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from agents.training import read_rows

    fig, (ax_s, ax_c) = plt.subplots(1, 2, figsize=(13, 4.5), sharex=True)
    for (config, jobs), colour in zip(runs.items(), plt.rcParams["axes.prop_cycle"].by_key()["color"],
                                      strict=False):
        curves = [read_rows(Path(j["run"]) / "learning_curve.csv") for j in jobs]
        curves = [c for c in curves if c]
        if not curves:
            continue
        n = min(len(c) for c in curves)
        steps = np.array([r["steps"] for r in curves[0][:n]])
        offset = max(j["metrics"].get("pretrain", {}).get("demo_steps", 0) for j in jobs)
        for ax, key in ((ax_s, "success"), (ax_c, "collision")):
            values = np.array([[r[key] for r in c[:n]] for c in curves])
            label = f"{config} ({len(curves)} seeds)" + (f", after {offset:.0e} demo steps" if offset else "")
            ax.plot(steps + offset, values.mean(axis=0), color=colour, label=label)
            ax.fill_between(steps + offset, values.min(axis=0), values.max(axis=0), color=colour, alpha=0.2)
    for ax, title in ((ax_s, "validation success"), (ax_c, "validation collisions")):
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("env steps (demonstrations included)")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
    ax_s.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    parser.add_argument("--configs", nargs="+", default=list(DEFAULT_CONFIGS), help="train configs")
    parser.add_argument("--seeds", type=int, default=5, help="training seeds per config (default 5)")
    parser.add_argument("--episodes", type=int, default=200, help="held-out episodes per agent (default 200)")
    parser.add_argument("--jobs", type=int, default=2, help="trainings side by side (default 2: the cores)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="train config override for every run; repeatable")
    parser.add_argument("--quick", action="store_true", help="smoke run: 2 seeds, 4096 steps, 10 episodes")
    parser.add_argument("--out", default=str(RESULTS / "learning.json"), help="JSON output path")
    parser.add_argument("--figure", default=str(ROOT / "docs" / "learning_curves.png"), help="curves PNG")
    parser.add_argument("--runs", default=None, help="run folder (default runs/learning_<time>)")
    parser.add_argument("--eval-only", action="store_true",
                        help="evaluate the runs an earlier invocation left in --runs instead of training")
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.episodes < 1 or args.jobs < 1:
        parser.error("--seeds, --episodes and --jobs must be >= 1")
    if args.eval_only and not args.runs:
        parser.error("--eval-only needs the --runs folder of the training")
    overrides = list(args.overrides)
    if args.quick:
        args.seeds, args.episodes = 2, 10
        overrides += ["total_timesteps=4096", "eval_freq=2048", "eval_episodes=4", "pretrain.demo_steps=2000",
                      "pretrain.epochs=2", "pretrain.value_warmup=1024", "curriculum.min_steps=0"]
    from agents.factory import load_train_config

    cfgs = {c: load_train_config(c, overrides) for c in args.configs}  # every config valid before training
    out_dir = Path(args.runs) if args.runs else ROOT / "runs" / f"learning_{time.strftime('%Y%m%d-%H%M%S')}"
    out_dir.mkdir(parents=True, exist_ok=True)
    jobs = [(c, s) for c in args.configs for s in range(args.seeds)]
    t0 = time.perf_counter()
    trained: dict[str, list[dict[str, Any]]] = {c: [] for c in args.configs}
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        if args.eval_only:  # the finished runs (metrics.json written) of earlier invocations in --runs
            for c in args.configs:
                for run in sorted(out_dir.glob(f"{c}_seed*"), key=lambda p: int(p.name.rsplit("seed", 1)[1])):
                    if (run / "metrics.json").exists():
                        trained[c].append({"config": c, "seed": int(run.name.rsplit("seed", 1)[1]),
                                           "run": str(run),
                                           "metrics": json.loads((run / "metrics.json").read_text())})
                if not trained[c]:
                    parser.error(f"--eval-only: no finished run of {c} in {out_dir} "
                                 f"(expected {c}_seed<N>/metrics.json)")
        else:
            futures = {pool.submit(_train_job, c, s, str(out_dir), overrides): (c, s) for c, s in jobs}
            for fut in futures:
                c, s = futures[fut]
                res = fut.result()
                trained[c].append(res)
                m = res["metrics"]
                print(f"[learning] {c} seed {s}: {m['num_timesteps']} steps, {m['steps_per_s']:.0f} steps/s, "
                      f"validation success {m['final_eval']['success']:.0%}", flush=True)
        # every final model and every model best on the validation seeds, and the reference agents, on
        # the same held-out episodes
        kinds = {c: model_kinds(trained[c]) for c in args.configs}
        models = [(c, which, str(Path(r["run"]) / name)) for c in args.configs
                  for which, name in kinds[c] for r in trained[c]]
        refs, seen = [], set()
        for c in args.configs:  # the baseline on each config's own env (action interface, decision rate)
            env_cfg = {k: v for k, v in cfgs[c].env_config.items() if k != "reward"}
            key = json.dumps(env_cfg, sort_keys=True)
            if key not in seen:
                seen.add(key)
                action = env_cfg.get("action", {}).get("type", "continuous")
                refs.append((f"baseline ({action}, env of {c})", "baseline", env_cfg))
        refs.append(("random", "random", {}))
        futures_eval = [pool.submit(_evaluate_job, spec, args.episodes, None, {}) for _, _, spec in models]
        futures_eval += [pool.submit(_evaluate_job, spec, args.episodes, None, ov) for _, spec, ov in refs]
        evals = [f.result() for f in futures_eval]
    wall = time.perf_counter() - t0
    by_config: dict[str, Any] = {}
    rows = []
    k = 0
    for c in args.configs:
        steps = [r["metrics"]["num_timesteps"] + r["metrics"].get("pretrain", {}).get("demo_steps", 0)
                 for r in trained[c]]
        speed = [r["metrics"]["steps_per_s"] for r in trained[c]]
        share = [r["metrics"]["env_share"] for r in trained[c] if r["metrics"].get("env_share") is not None]
        demos = [r["metrics"].get("pretrain", {}).get("demo_steps", 0) for r in trained[c]]
        per_kind = {}
        for which, _ in kinds[c]:
            results = evals[k:k + len(trained[c])]
            k += len(trained[c])
            per_kind[which] = results
            budget = max(demos) if which == CLONE else max(steps)  # the clone saw the demonstrations only
            agg = aggregate(results)
            agg.update({"model": which, "budget_env_steps": budget, "steps_per_s": speed,
                        "env_share": share, "runs": [r["run"] for r in trained[c]]})
            by_config[f"{c} ({which})"] = agg
            rows.append(_row(f"{c} ({which})", agg, budget))
        if CLONE in per_kind:  # RL against its own starting point, seed by seed
            for which in ("final", "best on validation"):
                by_config[f"{c} ({which})"]["vs_clone"] = paired_vs_clone(per_kind[which], per_kind[CLONE])
    references = {}
    for (label, _, _), res in zip(refs, evals[k:], strict=True):
        agg = aggregate([res])
        references[label] = agg
        rows.append(_row(label, agg, 0))
    columns = ["agent", "seeds", "budget", "success", "collisions", "head-on", "off-road", "go-back",
               "passes/km", "speed [m/s]", "success (pooled, 95 %)", "collisions (pooled, 95 %)"]
    n_seeds = {c: len(trained[c]) for c in args.configs}
    print(f"\n{args.episodes} held-out episodes per agent (seeds {EVAL_SEED}..); learnt agents: mean over "
          f"their training seeds [min, max] ({', '.join(f'{c}: {n}' for c, n in n_seeds.items())})\n")
    print(table(rows, columns))
    for key, agg in by_config.items():
        if "vs_clone" in agg:
            vs = agg["vs_clone"]
            print(f"{key} against its own clone, per seed: success "
                  f"{', '.join(f'{d:+.1%}' for d in vs['success']['diff_per_seed'])} "
                  f"({vs['success']['seeds_not_worse']}/{vs['success']['seeds']} not worse); collisions "
                  f"{', '.join(f'{d:+.1%}' for d in vs['collision']['diff_per_seed'])} "
                  f"({vs['collision']['seeds_not_worse']}/{vs['collision']['seeds']} not worse)")
    for c in args.configs:
        sp = by_config[f"{c} (final)"]["steps_per_s"]
        print(f"{c}: {min(sp):.0f}-{max(sp):.0f} env steps/s per run, "
              f"env share {_fmt_list(by_config[f'{c} (final)']['env_share'])}")
    figure = plot_curves(trained, Path(args.figure))
    path = write_json(args.out, {"configs": args.configs, "seeds": n_seeds, "episodes": args.episodes,
                                 "eval_seed": EVAL_SEED, "overrides": overrides, "jobs": args.jobs,
                                 "wall_s": wall, "results": by_config, "references": references,
                                 "table": rows, "run_dir": str(out_dir)})
    print(f"\n[learning] JSON: {path}; curves: {figure}; runs: {out_dir}")
    return 0


def _fmt_list(values: list[float]) -> str:
    return ", ".join(f"{v:.0%}" for v in values) if values else "-"


def _row(label: str, agg: dict[str, Any], budget: int) -> dict[str, Any]:
    def spread(m: str, pct: bool = True) -> str:
        a = agg[m]
        fmt = (lambda v: f"{v:.1%}") if pct else (lambda v: f"{v:.2f}")
        if not math.isfinite(a["mean"]):
            return "–"
        if agg["seeds"] == 1:
            return fmt(a["mean"])
        return f"{fmt(a['mean'])} [{fmt(a['min'])}, {fmt(a['max'])}]"

    def pooled(m: str) -> str:
        p = agg[m]["pooled"]
        return f"{p['rate']:.1%} [{p['ci95'][0]:.1%}, {p['ci95'][1]:.1%}]"

    return {"agent": label, "seeds": str(agg["seeds"]) if budget else "–",
            "budget": f"{budget:.2g}" if budget else "–", "success": spread("success"),
            "collisions": spread("collision"), "head-on": spread("collision_head_on"),
            "off-road": spread("offroad"), "go-back": spread("went_back"),
            "passes/km": spread("passes_per_km", pct=False), "speed [m/s]": spread("mean_speed", pct=False),
            "success (pooled, 95 %)": pooled("success"), "collisions (pooled, 95 %)": pooled("collision")}


if __name__ == "__main__":
    sys.exit(main())
