"""Reward weights on the full task, from one start: a table, a JSON and a figure of held-out results.

    python docs/learning/full_task_weights.py --arm "K_goback 1=EVAL0,EVAL1,..." --arm "..." \
        [--json docs/learning/full_task_weights.json] [--png docs/learning/full_task_weights.png]
    python docs/learning/full_task_weights.py --from-json docs/learning/full_task_weights.json

Each ``--arm`` is one setting of the full task's weights and lists, seed by seed, the output folders
of ``python -m agents.evaluate --agent <run>/model.zip --episodes 200 --seed 3000000 --out EVAL`` (each
holds ``<agent>/summary.json``). The runs of every arm branch from the same checkpoints (``train.py
--branch``: seed s's last checkpoint before the full task of ``ppo_rural_reverse``), so the arms
differ in the full task's weights alone, seed by seed. The table (printed as markdown) has success and
collisions per seed, the mean over seeds [min, max], the rates pooled over all episodes with a Wilson
95 % interval (``agents.evaluate.wilson``), head-on collisions and passes per km; the figure shows
success, collisions and passes per km per arm, one marker per seed, the pooled interval as a bar.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))  # the checkout: agents.evaluate
RATES = ("success", "collision", "collision_head_on", "collision_rear_end", "collision_side")
MEANS = ("passes_per_km", "went_back", "time_in_oncoming")


def read_eval(folder: Path) -> dict[str, float]:
    """The summary means of the one agent evaluated in ``folder`` and its episode count."""
    files = sorted(folder.glob("*/summary.json"))
    if len(files) != 1:
        raise SystemExit(f"{folder}: expected one <agent>/summary.json, found {len(files)}")
    data = json.loads(files[0].read_text())
    summary = data["summary"]
    missing = [k for k in (*RATES, "passes_per_km") if k not in summary]
    if missing or "n" not in summary["success"]:
        raise SystemExit(f"{files[0]}: no {missing or ['success.n']} (not an agents.evaluate summary?)")
    row = {k: float(summary[k]["mean"]) for k in (*RATES, *MEANS) if k in summary}
    row["episodes"] = float(summary["success"]["n"])
    return row


def aggregate(seeds: list[dict[str, float]]) -> dict[str, Any]:
    """Mean over seeds [min, max] of every value, and the rates pooled with a Wilson interval."""
    from agents.evaluate import wilson

    n = int(sum(s["episodes"] for s in seeds))
    out: dict[str, Any] = {"seeds": seeds, "episodes": n}
    for key in (*RATES, *MEANS):
        values = [s[key] for s in seeds if key in s and s[key] == s[key]]  # NaN: no manoeuvre to go back
        if not values:
            continue
        out[key] = {"mean": sum(values) / len(values), "min": min(values), "max": max(values)}
        if key in RATES:  # every seed has every rate (read_eval)
            k = sum(s[key] * s["episodes"] for s in seeds)
            out[key]["pooled"] = k / n
            out[key]["wilson"] = list(wilson(k, n))
    return out


def table(arms: dict[str, dict[str, Any]]) -> str:
    """Markdown: success / collisions per seed (an arm with fewer seeds has empty cells), mean [min,
    max], pooled with Wilson intervals, head-on collisions and passes per km."""
    pct = "{:.1f}".format
    width = max(len(a["seeds"]) for a in arms.values())
    lines = ["| full task | " + " | ".join(f"seed {i}" for i in range(width))
             + " | mean [min, max] | pooled, Wilson 95 % | head-on | passes/km |",
             "|---" * (5 + width) + "|"]
    for label, a in arms.items():
        cells = [f"{pct(100 * s['success'])} / {pct(100 * s['collision'])} %" for s in a["seeds"]]
        cells += [""] * (width - len(cells))
        su, co = a["success"], a["collision"]
        lines.append(
            f"| {label} | " + " | ".join(cells)
            + f" | {pct(100 * su['mean'])} % [{pct(100 * su['min'])}, {pct(100 * su['max'])}] / "
              f"{pct(100 * co['mean'])} % [{pct(100 * co['min'])}, {pct(100 * co['max'])}]"
            + f" | {pct(100 * su['pooled'])} % [{pct(100 * su['wilson'][0])}, {pct(100 * su['wilson'][1])}]"
              f" / {pct(100 * co['pooled'])} % [{pct(100 * co['wilson'][0])}, {pct(100 * co['wilson'][1])}]"
            + f" | {pct(100 * a['collision_head_on']['mean'])} % | {a['passes_per_km']['mean']:.2f} |")
    return "\n".join(lines)


def figure(arms: dict[str, dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = (("success", "success", True), ("collision", "collisions", True),
              ("passes_per_km", "passes per km", False))
    fig, axes = plt.subplots(1, 3, figsize=(13, 0.55 * len(arms) + 1.6), sharey=True)
    labels = list(arms)
    for ax, (key, title, rate) in zip(axes, panels, strict=True):
        for y, label in enumerate(labels):
            a = arms[label]
            values = [s[key] for s in a["seeds"]]
            ax.scatter([100 * v if rate else v for v in values], [y] * len(values), s=22, zorder=3,
                       color="tab:blue", alpha=0.8)
            if rate:
                lo, hi = a[key]["wilson"]
                ax.plot([100 * lo, 100 * hi], [y, y], color="black", lw=3, alpha=0.5, zorder=2)
                ax.plot([100 * a[key]["pooled"]], [y], "k|", ms=14, zorder=4)
            else:
                ax.plot([a[key]["mean"]], [y], "k|", ms=14, zorder=4)
        ax.set_title(title + (" [%]" if rate else ""))
        ax.grid(alpha=0.3)
    axes[0].set_yticks(range(len(labels)), labels)
    axes[0].invert_yaxis()
    fig.suptitle("Full task of ppo_rural_reverse with other weights, from the same checkpoints: "
                 "dots = seeds, bar = pooled Wilson 95 %", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--arm", action="append", default=[], metavar="LABEL=EVAL,EVAL,...",
                    help="one setting of the full task's weights: its evaluation folders, seed by seed")
    ap.add_argument("--from-json", type=Path, help="redraw the table and figure from a JSON written before")
    ap.add_argument("--json", type=Path, default=HERE / "full_task_weights.json")
    ap.add_argument("--png", type=Path, default=HERE / "full_task_weights.png")
    args = ap.parse_args(argv)
    if args.from_json:
        arms = json.loads(args.from_json.read_text())["arms"]
    elif args.arm:
        arms = {}
        for spec in args.arm:
            label, _, folders = spec.partition("=")
            if not folders:
                ap.error(f"--arm {spec!r}: expected LABEL=EVAL,EVAL,...")
            arms[label] = aggregate([read_eval(Path(f)) for f in folders.split(",")])
        args.json.write_text(json.dumps({"arms": arms}, indent=1))
        print(f"wrote {args.json}")
    else:
        ap.error("give --arm (at least one) or --from-json")
    print(table(arms))
    figure(arms, args.png)
    print(f"wrote {args.png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
