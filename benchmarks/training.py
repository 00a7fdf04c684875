"""Training throughput of the default train configs: env steps per second of a real ``train.py`` run.

    python benchmarks/training.py [--configs ppo_rural ppo_rural_meta] [--steps 200000] [--repeats 3]
                                  [--parallel 1 2] [--out benchmarks/results/training.json]

Each run is ``train.py --config C`` in its own process (one torch thread, as train.py sets) with
``total_timesteps`` = ``--steps``, no validation and no checkpoints; its ``metrics.json`` gives the
env steps it trained and the wall time of ``learn`` (``steps_per_s``: env steps summed over the
configs' environments, per second). Two task settings per config:

- ``curriculum``: the config as it is, so the first ``--steps`` of its curriculum (the easy levels);
- ``full task``: ``curriculum.levels: []`` (and no replay), every episode the full task (the rural
  road with its oncoming traffic, 60 s), the costliest env and the one a finished run trains on.

``--parallel 2`` starts two identical runs side by side and reports each one's rate: how runs go
when the two cores are shared, as in every learning experiment of docs/learning.md. The machine is
shared and noisy: medians over ``--repeats``, the settings interleaved in each repeat.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # agents (train configs)
sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import RESULTS, table, write_json

from overtake_env.cli import count

ROOT = Path(__file__).resolve().parents[1]
SETTINGS: dict[str, list[str]] = {"curriculum": [],
                                  "full task": ["curriculum.levels=[]", "curriculum.replay=0"]}


def _command(config: str, steps: int, out: Path, name: str, extra: list[str]) -> list[str]:
    sets = [f"total_timesteps={steps}", "eval_freq=0", "checkpoint_freq=0", "progress_bar=false", *extra]
    cmd = [sys.executable, str(ROOT / "train.py"), "--config", config, "--out", str(out), "--name", name,
           "--verbose", "0"]
    for item in sets:
        cmd += ["--set", item]
    return cmd


def run_batch(config: str, setting: str, steps: int, parallel: int, out: Path) -> list[float]:
    """Start ``parallel`` identical runs at once; each one's env steps per second."""
    names = [f"{Path(config).stem}_{setting.replace(' ', '_')}_x{parallel}_{i}" for i in range(parallel)]
    procs = [subprocess.Popen(_command(config, steps, out, n, SETTINGS[setting]), cwd=ROOT,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) for n in names]
    rates = []
    for name, proc in zip(names, procs, strict=True):
        _, err = proc.communicate()
        if proc.returncode != 0:
            raise RuntimeError(f"train.py --config {config} ({setting}) failed with exit code "
                               f"{proc.returncode}:\n{err[-2000:]}")
        metrics = json.loads((out / name / "metrics.json").read_text())
        rates.append(float(metrics["steps_per_s"]))
    return rates


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--configs", nargs="+", default=["ppo_rural", "ppo_rural_meta"],
                        help="train configs (names under configs/train/ or paths)")
    parser.add_argument("--steps", type=count(1), default=200_000, help="env steps per run (total_timesteps)")
    parser.add_argument("--repeats", type=count(1), default=3, help="repeats of every setting (medians)")
    parser.add_argument("--parallel", type=count(1), nargs="+", default=[1, 2],
                        help="runs side by side (1: the machine to itself)")
    parser.add_argument("--out", default=str(RESULTS / "training.json"), help="JSON output")
    args = parser.parse_args(argv)
    from agents.factory import load_train_config
    from overtake_env.config import ConfigError

    for config in args.configs:  # a bad name fails here, before minutes of runs
        try:
            load_train_config(config)
        except ConfigError as err:
            parser.error(f"--configs {config}: {err}")

    samples: dict[tuple[str, str, int], list[float]] = {}
    failure = ""
    with tempfile.TemporaryDirectory(prefix="overtake_training_bench_") as tmp:
        try:
            for repeat in range(args.repeats):
                for config in args.configs:
                    for setting in SETTINGS:
                        for parallel in args.parallel:
                            rates = run_batch(config, setting, args.steps, parallel, Path(tmp) / f"r{repeat}")
                            samples.setdefault((config, setting, parallel), []).extend(rates)
                            done = ", ".join(f"{r:,.0f}" for r in rates)
                            print(f"  repeat {repeat + 1}/{args.repeats} {config} ({setting}, {parallel} "
                                  f"side by side): {done} steps/s", flush=True)
        except RuntimeError as err:  # keep what was measured: the table and JSON of the runs done so far
            failure = str(err)
            print(f"training.py: {failure}", file=sys.stderr)
    rows: list[dict[str, Any]] = []
    for (config, setting, parallel), rates in samples.items():
        rows.append({"config": config, "task": setting, "side_by_side": parallel, "steps": args.steps,
                     "runs": len(rates), "median_steps_per_s": statistics.median(rates),
                     "min_steps_per_s": min(rates), "max_steps_per_s": max(rates),
                     "machine_steps_per_s": statistics.median(rates) * parallel, "samples": rates})
    print(f"\nTraining throughput, env steps/s per run (median of {args.repeats} repeats; "
          f"{args.steps:,} steps per run; 'machine' = per run x runs side by side)\n")
    print(table(rows, ["config", "task", "side_by_side", "median_steps_per_s", "min_steps_per_s",
                       "max_steps_per_s", "machine_steps_per_s"]))
    path = write_json(args.out, {"steps": args.steps, "repeats": args.repeats, "rows": rows,
                                 **({"failed": failure} if failure else {})})
    print(f"\nwrote {path}")
    return 1 if failure else 0


if __name__ == "__main__":
    raise SystemExit(main())
